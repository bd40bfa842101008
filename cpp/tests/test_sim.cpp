// The simulator's native loops (sim.hpp) on MuJoCo models written by armweight.sim, built with
// the sanitizers by tests/test_native.py:
//   test_sim ABLE.xml ARM.xml URDF
// ABLE.xml: the ABLE-like plant with a user (armweight.sim.able.able_mjcf); ARM.xml: the
// ARMin-like plant with a user (armweight.sim.armin.arm_mjcf) of the robot URDF; each with the
// plant's reset state as its first keyframe. Checks: the loop
// runs a block of V's task under BC and J's holding condition under an arm model without one
// allocation, every logged value is finite, the motor torques stay within their limits, and a
// rerun from the same state gives the same log (nothing in the loop depends on anything else).
#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>
#include <string>
#include <vector>

#include "armweight/arm.hpp"
#include "armweight/law.hpp"
#include "armweight/sim.hpp"

#include "counting_new.hpp"

namespace {

namespace sim = armweight::sim;
int failures = 0;

void fail(const std::string &what) {
  if (++failures <= 20) std::fprintf(stderr, "FAIL %s\n", what.c_str());
}

mjModel *load(const char *path) {
  char error[1000] = "";
  mjModel *model = mj_loadXML(path, nullptr, error, sizeof error);
  if (model == nullptr) fail(std::string(path) + ": " + error);
  return model;
}

int id(const mjModel *m, int type, const char *name) {
  const int found = mj_name2id(m, type, name);
  if (found < 0) fail(std::string("no ") + name + " in the model");
  return found < 0 ? 0 : found;
}

std::vector<double> normals(std::size_t n, unsigned seed) {
  std::mt19937_64 engine(seed);
  std::normal_distribution<double> normal;
  std::vector<double> out(n);
  for (double &v : out) v = normal(engine);
  return out;
}

// V's block under BC: 6 movements of 60 degrees between T_bot and T_up, then a hold.
std::vector<double> able_block(const mjModel *m, mjData *d) {
  sim::AblePlant plant;
  plant.model = m;
  plant.data = d;
  plant.q_qpos = m->jnt_qposadr[id(m, mjOBJ_JOINT, "q")];
  plant.q_dof = m->jnt_dofadr[id(m, mjOBJ_JOINT, "q")];
  plant.elbow_qpos = m->jnt_qposadr[id(m, mjOBJ_JOINT, "elbow")];
  plant.elbow_dof = m->jnt_dofadr[id(m, mjOBJ_JOINT, "elbow")];
  plant.force_adr = m->sensor_adr[id(m, mjOBJ_SENSOR, "cuff_force")];
  plant.motor_ctrl = id(m, mjOBJ_ACTUATOR, "motor");
  plant.muscle_ctrl = id(m, mjOBJ_ACTUATOR, "muscle");
  plant.torque_limit_Nm = 20.0;
  const double dt = 1e-3;
  const int substeps = static_cast<int>(std::lround(dt / m->opt.timestep));
  sim::Loop loop(plant, sim::ForceSensorSpec{}, dt, substeps, 1, 2 * 3.141592653589793 / (16384 * 70.7), 50.0);

  armweight::RobotCompensation robot;
  robot.inertia_kgm2 = 0.014;
  robot.gravity_cos_Nm = 1.8;
  robot.coulomb_Nm = 0.05;
  robot.viscous_Nms_rad = 0.0366;
  armweight::SupportModel support;
  support.m_eq_kg = 1.93;
  support.phi_poly_rad[0] = 0.21;
  support.lever_m = 0.18;
  armweight::ForceLaw force_law(robot, &support, nullptr, armweight::LawSettings{});
  sim::ForceLawRef law(force_law);
  sim::MotorParameters motor;
  sim::PointingUser user(motor, 1.8, 0.06, 0.0);
  user.prepare(dt);

  mj_resetDataKeyframe(m, d, 0);  // the plant's reset state, written by the test
  mj_forward(m, d);
  loop.start(law, user, 0.3);
  const std::size_t per_trial = 3000;
  const std::vector<double> draws = normals(2 * per_trial * 7, 7);
  std::vector<double> log(per_trial * 7 * sim::kColumns);
  for (std::size_t trial = 0; trial < 7; ++trial) {
    user.set_target(trial % 2 == 0 ? -0.5 : 0.5, d->time + 0.2, 0.6);  // reserves, off the path
    counting = true;
    const std::size_t rows = loop.run(law, user, per_trial, draws.data() + 2 * per_trial * trial,
                                      nullptr, nullptr, log.data() + per_trial * trial * sim::kColumns);
    counting = false;
    if (rows != per_trial) fail("the ABLE loop stopped early");
  }
  if (allocations != 0) fail("the ABLE loop allocated " + std::to_string(allocations) + " times");
  if (user.history().size() != 7) fail("the pointing user did not make its 7 movements");
  for (std::size_t r = 0; r < log.size() / sim::kColumns; ++r) {
    const double *row = &log[r * sim::kColumns];
    for (int c = 0; c < sim::kColumns; ++c) {
      if (c != sim::kFTarget && !std::isfinite(row[c])) {
        fail("the ABLE log has a non-finite value in column " + std::to_string(c));
        break;
      }
    }
    if (std::fabs(row[sim::kTauMotor]) > 20.0) fail("the ABLE motor torque exceeds its limit");
  }
  return log;
}

// J's holding condition: the arm held at the strap pose, Equilibrium support blended in.
std::vector<double> arm_hold(const mjModel *m, mjData *d, const std::string &urdf) {
  sim::ArmPlantSpec spec;
  spec.model = m;
  spec.data = d;
  for (int a = 0; a < m->nu; ++a) {
    const int joint = m->actuator_trnid[2 * a];
    spec.robot_qpos.push_back(m->jnt_qposadr[joint]);
    spec.robot_dof.push_back(m->jnt_dofadr[joint]);
    spec.actuators.push_back(a);
  }
  const int shoulder = id(m, mjOBJ_JOINT, "h_shoulder");
  spec.ball_qpos = m->jnt_qposadr[shoulder];
  const int elbow = id(m, mjOBJ_JOINT, "h_elbow"), pronation = id(m, mjOBJ_JOINT, "h_pronation");
  const int dof = m->jnt_dofadr[shoulder];
  spec.human_dof = {dof, dof + 1, dof + 2, m->jnt_dofadr[elbow], m->jnt_dofadr[pronation]};
  spec.hinge_qpos = {m->jnt_qposadr[elbow], m->jnt_qposadr[pronation]};
  int k = 0;
  for (const char *segment : {"upper_arm", "forearm"}) {
    const int force = m->sensor_adr[id(m, mjOBJ_SENSOR, (std::string("force_") + segment).c_str())];
    const int torque = m->sensor_adr[id(m, mjOBJ_SENSOR, (std::string("torque_") + segment).c_str())];
    for (int c = 0; c < 3; ++c) spec.sensor_index[static_cast<std::size_t>(k++)] = force + c;
    for (int c = 0; c < 3; ++c) spec.sensor_index[static_cast<std::size_t>(k++)] = torque + c;
  }
  spec.upper_arm_body = id(m, mjOBJ_BODY, "h_upper_arm");
  armweight::RobotGravity gravity(urdf, {0.0, 0.0, -armweight::kStandardGravity});
  const auto nq = static_cast<std::size_t>(gravity.nq());
  if (nq != static_cast<std::size_t>(m->nu)) fail("one motor per URDF joint expected");
  sim::ArmGains gains;
  gains.limits.assign(nq, 40.0);
  for (std::size_t j = 0; j < nq; ++j) {
    gains.kp.push_back(400.0);
    gains.kd.push_back(20.0);
    gains.ki.push_back(1600.0);
  }
  gains.human_kp = {40.0, 40.0, 40.0, 20.0, 4.0};
  gains.human_kd = {2.0, 2.0, 2.0, 0.8, 0.15};
  gains.human_ki = {120.0, 120.0, 120.0, 60.0, 10.0};
  gains.tone_scale = {0.06, 0.06, 0.06, 0.03, 0.012};
  const double dt = 1e-3;
  const int substeps = static_cast<int>(std::lround(dt / m->opt.timestep));
  sim::ArmLoop loop(spec, std::move(gravity), gains, dt, substeps);
  armweight::ArmModel model(urdf, {"ua_cuff", "fa_cuff"},
                            R"({"kind": "arm_weight", "method": "equilibrium",
                                "support_N": {"upper_arm": 20.0, "forearm": 12.0}})");
  armweight::ArmData data(model);
  sim::ArmSupport support(model, data);

  mj_resetDataKeyframe(m, d, 0);  // strapped on at the pose, written by the test
  mj_forward(m, d);
  std::vector<double> strap(nq);
  for (std::size_t j = 0; j < nq; ++j) strap[j] = d->qpos[spec.robot_qpos[j]];
  loop.set_target(strap.data());
  const std::size_t n = 4000;
  const std::vector<double> draws = normals(5 * n, 11);
  std::vector<double> log(n * static_cast<std::size_t>(loop.columns()));
  counting = true;
  std::size_t rows = loop.run(1000, nullptr, 0.0, draws.data(), log.data());
  const double hinges[2] = {d->qpos[spec.hinge_qpos[0]], d->qpos[spec.hinge_qpos[1]]};
  loop.hold(d->qpos + spec.ball_qpos, hinges);
  loop.set_support(&support);
  loop.set_blend(0.0);
  rows += loop.run(n - 1000, nullptr, 0.5, draws.data() + 5 * 1000,
                   log.data() + 1000 * static_cast<std::size_t>(loop.columns()));
  counting = false;
  if (rows != n) fail("the arm loop stopped early");
  if (allocations != 0) fail("the arm loop allocated " + std::to_string(allocations) + " times");
  if (loop.blend() != 1.0) fail("the hand-over to the support did not complete");
  for (double v : log) {
    if (!std::isfinite(v)) {
      fail("the arm log has a non-finite value");
      break;
    }
  }
  const auto width = static_cast<std::size_t>(loop.columns());
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t j = 0; j < nq; ++j) {
      if (std::fabs(log[r * width + 1 + nq + j]) > 40.0) fail("an arm motor exceeds its limit");
    }
  }
  return log;
}

}  // namespace

int main(int argc, char **argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s ABLE.xml ARM.xml URDF\n", argv[0]);
    return 2;
  }
  if (mj_version() != mjVERSION_HEADER) fail("MuJoCo's library is not the headers' version");
  mjModel *able = load(argv[1]);
  mjModel *arm = load(argv[2]);
  if (able == nullptr || arm == nullptr) return 1;
  mjData *able_data = mj_makeData(able);
  mjData *arm_data = mj_makeData(arm);
  const std::vector<double> first = able_block(able, able_data);
  if (able_block(able, able_data) != first) fail("the ABLE loop is not deterministic");
  const std::vector<double> held = arm_hold(arm, arm_data, argv[3]);
  if (arm_hold(arm, arm_data, argv[3]) != held) fail("the arm loop is not deterministic");
  mj_deleteData(able_data);
  mj_deleteData(arm_data);
  mj_deleteModel(able);
  mj_deleteModel(arm);
  std::printf("ABLE block %zu periods, arm hold %zu values; %d failures\n",
              first.size() / sim::kColumns, held.size(), failures);
  return failures == 0 ? 0 : 1;
}
