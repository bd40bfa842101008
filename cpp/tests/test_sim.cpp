// The simulator's native loops (sim.hpp) on MuJoCo models written by armweight.sim, built with
// the sanitizers by tests/test_native.py:
//   test_sim ABLE.xml ARM.xml URDF
// ABLE.xml: the ABLE-like plant with a user (armweight.sim.able.able_mjcf); ARM.xml: the
// ARMin-like plant with a user (armweight.sim.armin.arm_mjcf) of the robot URDF; each with the
// plant's reset state as its first keyframe. Checks: the loop
// runs a block of V's task under BC and J's holding condition under an arm model without one
// allocation, every logged value is finite, the motor torques stay within their limits, and a
// rerun from the same state gives the same log (nothing in the loop depends on anything else);
// the pointing user's motor noise has the sd and autocorrelation of its process; a MuJoCo error
// inside the loop ends the stretch with MuJoCo's message instead of exiting, in two threads at
// once, a warning is counted and forwarded, and the thread's log handler is restored after.
#include <mujoco/mujoco.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "armweight/arm.hpp"
#include "armweight/law.hpp"
#include "armweight/sim.hpp"

#include "counting_alloc.hpp"

// MuJoCo's thread-local log handler (exported by libmujoco for its Python bindings), to check
// that the loop restores it.
extern "C" {
MJAPI mjfLogHandler _mjPRIVATE_setTlsLogHandler(mjfLogHandler handler);
}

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
  sim::AbleAddresses a;
  a.q_qpos = m->jnt_qposadr[id(m, mjOBJ_JOINT, "q")];
  a.q_dof = m->jnt_dofadr[id(m, mjOBJ_JOINT, "q")];
  a.elbow_qpos = m->jnt_qposadr[id(m, mjOBJ_JOINT, "elbow")];
  a.elbow_dof = m->jnt_dofadr[id(m, mjOBJ_JOINT, "elbow")];
  a.force_adr = m->sensor_adr[id(m, mjOBJ_SENSOR, "cuff_force")];
  a.motor_ctrl = id(m, mjOBJ_ACTUATOR, "motor");
  a.muscle_ctrl = id(m, mjOBJ_ACTUATOR, "muscle");
  a.torque_limit_Nm = 20.0;
  sim::AblePlant plant(m, d, a);
  const double dt = 1e-3;
  const int substeps = static_cast<int>(std::lround(dt / m->opt.timestep));
  sim::Measurement measurement;
  measurement.encoder_resolution_rad = 2 * 3.141592653589793 / (16384 * 70.7);
  measurement.velocity_cutoff_hz = 50.0;
  measurement.delay_samples = 1;
  measurement.forces = {sim::ForceSensorSpec{}};
  sim::Loop loop(plant, measurement, dt, substeps);
  const sim::Layout &L = loop.layout();
  const auto width = static_cast<std::size_t>(L.columns);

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
  sim::MotorParameters motor;  // with every source of variability on
  motor.noise_cv = 0.05;
  motor.fast_retention = 0.9;
  motor.slow_rate = 0.01;
  motor.correction_threshold_rad = 0.03;
  motor.endpoint_sd_rad = 0.01;
  sim::PointingUser user(motor, 1.8, 0.06, 0.0);
  if (user.draws_per_step() != 3) fail("the pointing user with noise should draw 3 per period");
  loop.check(law, user);
  user.prepare(dt);

  mj_resetDataKeyframe(m, d, 0);  // the plant's reset state, written by the test
  mj_forward(m, d);
  const double tare = 0.3;
  loop.start(law, user, &tare);
  const std::size_t per_trial = 3000;
  const std::vector<double> draws = normals(2 * per_trial * 7, 7);
  const std::vector<double> human_draws = normals(3 * per_trial * 7, 17);
  std::vector<double> log(per_trial * 7 * width);
  for (std::size_t trial = 0; trial < 7; ++trial) {
    const double target = trial % 2 == 0 ? -0.5 : 0.5;
    // Aimed 0.15 rad short: the user sees the miss and corrects it.
    const double aimed = target - (trial % 2 == 0 ? -0.15 : 0.15);
    user.set_target(target, aimed, d->time + 0.2, 0.6);  // reserves, off the path
    counting = true;
    const std::size_t rows =
        loop.run(law, user, per_trial, draws.data() + 2 * per_trial * trial,
                 human_draws.data() + 3 * per_trial * trial, nullptr,
                 log.data() + per_trial * trial * width);
    counting = false;
    if (rows != per_trial) fail("the ABLE loop stopped early");
  }
  if (allocations != 0) fail("the ABLE loop allocated " + std::to_string(allocations) + " times");
  std::size_t primaries = 0, corrections = 0;
  for (const sim::Movement &mv : user.history()) (mv.correction ? corrections : primaries) += 1;
  if (primaries != 7) fail("the pointing user did not make its 7 movements");
  if (corrections < 7) fail("the pointing user did not correct its 7 misses");
  const double end = log[(per_trial * 7 - 1) * width + L.human_position.offset];
  // The last trial (6) aims at -0.5 rad; the corrections stop within their threshold.
  if (std::fabs(end + 0.5) > 0.04) {
    fail("the corrections left the arm at " + std::to_string(end) + " rad, not -0.5");
  }
  for (std::size_t r = 0; r < log.size() / width; ++r) {
    const double *row = &log[r * width];
    for (std::size_t c = 0; c < width; ++c) {
      if (static_cast<int>(c) != L.force_target.offset && !std::isfinite(row[c])) {
        fail("the ABLE log has a non-finite value in column " + std::to_string(c));
        break;
      }
    }
    if (std::fabs(row[L.tau_motor.offset]) > 20.0) fail("the ABLE motor torque exceeds its limit");
  }
  return log;
}

// J's holding condition: the arm held at the strap pose, Equilibrium support blended in.
std::vector<double> arm_hold(const mjModel *m, mjData *d, const std::string &urdf) {
  sim::ArmAddresses a;
  for (int u = 0; u < m->nu; ++u) {
    const int joint = m->actuator_trnid[2 * u];
    a.robot_qpos.push_back(m->jnt_qposadr[joint]);
    a.robot_dof.push_back(m->jnt_dofadr[joint]);
    a.actuators.push_back(u);
    a.torque_limits.push_back(40.0);
  }
  const int shoulder = id(m, mjOBJ_JOINT, "h_shoulder");
  a.ball_qpos = m->jnt_qposadr[shoulder];
  const int elbow = id(m, mjOBJ_JOINT, "h_elbow"), pronation = id(m, mjOBJ_JOINT, "h_pronation");
  const int dof = m->jnt_dofadr[shoulder];
  a.human_dof = {dof, dof + 1, dof + 2, m->jnt_dofadr[elbow], m->jnt_dofadr[pronation]};
  a.hinge_qpos = {m->jnt_qposadr[elbow], m->jnt_qposadr[pronation]};
  int k = 0;
  for (const char *segment : {"upper_arm", "forearm"}) {
    const int force = m->sensor_adr[id(m, mjOBJ_SENSOR, (std::string("force_") + segment).c_str())];
    const int torque = m->sensor_adr[id(m, mjOBJ_SENSOR, (std::string("torque_") + segment).c_str())];
    for (int c = 0; c < 3; ++c) a.sensor_index[static_cast<std::size_t>(k++)] = force + c;
    for (int c = 0; c < 3; ++c) a.sensor_index[static_cast<std::size_t>(k++)] = torque + c;
  }
  a.upper_arm_body = id(m, mjOBJ_BODY, "h_upper_arm");
  sim::ArmPlant plant(m, d, a);
  armweight::RobotGravity gravity(urdf, {0.0, 0.0, -armweight::kStandardGravity});
  const auto nq = static_cast<std::size_t>(gravity.nq());
  if (nq != static_cast<std::size_t>(m->nu)) fail("one motor per URDF joint expected");
  sim::ArmController controller(std::move(gravity), std::vector<double>(nq, 400.0),
                                std::vector<double>(nq, 20.0), std::vector<double>(nq, 1600.0));
  sim::PostureGains gains;
  gains.kp = {40.0, 40.0, 40.0, 20.0, 4.0};
  gains.kd = {2.0, 2.0, 2.0, 0.8, 0.15};
  gains.ki = {120.0, 120.0, 120.0, 60.0, 10.0};
  gains.tone_scale = {0.06, 0.06, 0.06, 0.03, 0.012};
  sim::PostureUser user(gains);
  const double dt = 1e-3;
  const int substeps = static_cast<int>(std::lround(dt / m->opt.timestep));
  // The cuffs' wrench sensors as a law would see them (ATI-like noise, a tare residual).
  sim::Measurement measurement;
  sim::ForceSensorSpec channel;
  channel.cutoff_hz = 500.0;
  channel.noise_N = 0.08;
  channel.bias_drift_N_sqrt_s = 0.0;
  channel.tare_error_N = 0.05;
  channel.range_N = 290.0;
  measurement.forces.assign(12, channel);
  sim::Loop loop(plant, measurement, dt, substeps);
  loop.check(controller, user);
  user.prepare(dt);
  const sim::Layout &L = loop.layout();
  const auto width = static_cast<std::size_t>(L.columns);
  armweight::ArmModel model(urdf, {"ua_cuff", "fa_cuff"},
                            R"({"kind": "arm_weight", "method": "equilibrium",
                                "support_N": {"upper_arm": 20.0, "forearm": 12.0}})");
  armweight::ArmData data(model);
  sim::ArmSupport support(model, data);

  mj_resetDataKeyframe(m, d, 0);  // strapped on at the pose, written by the test
  mj_forward(m, d);
  const std::vector<double> tare = normals(12, 3);
  loop.start(controller, user, tare.data());
  std::vector<double> strap(nq);
  for (std::size_t j = 0; j < nq; ++j) strap[j] = d->qpos[a.robot_qpos[j]];
  controller.set_target(strap.data());
  const std::size_t n = 4000;
  const std::vector<double> draws = normals(5 * n, 11);
  const std::vector<double> sensor_draws = normals(24 * n, 13);
  std::vector<double> log(n * width);
  counting = true;
  std::size_t rows = loop.run(controller, user, 1000, sensor_draws.data(), draws.data(), nullptr,
                              log.data());
  const double hinges[2] = {d->qpos[a.hinge_qpos[0]], d->qpos[a.hinge_qpos[1]]};
  user.hold(d->qpos + a.ball_qpos, hinges);
  controller.set_support(&support);
  controller.set_blend(0.0);
  controller.hand_over(0.5);
  rows += loop.run(controller, user, n - 1000, sensor_draws.data() + 24 * 1000,
                   draws.data() + 5 * 1000, nullptr, log.data() + 1000 * width);
  counting = false;
  if (rows != n) fail("the arm loop stopped early");
  if (allocations != 0) fail("the arm loop allocated " + std::to_string(allocations) + " times");
  if (controller.blend() != 1.0) fail("the hand-over to the support did not complete");
  for (std::size_t r = 0; r < n; ++r) {
    for (std::size_t c = 0; c < width; ++c) {
      if (static_cast<int>(c) != L.force_target.offset && !std::isfinite(log[r * width + c])) {
        fail("the arm log has a non-finite value");
        r = n;
        break;
      }
    }
  }
  // What the loop's sensors read differs from the truth by their noise and tare, no more.
  double sum = 0.0, sum2 = 0.0;
  for (std::size_t r = 0; r < n; ++r) {
    const double error = log[r * width + static_cast<std::size_t>(L.force.offset)] -
                         log[r * width + static_cast<std::size_t>(L.force_true.offset)];
    sum += error;
    sum2 += error * error;
    for (std::size_t j = 0; j < nq; ++j) {
      if (std::fabs(log[r * width + static_cast<std::size_t>(L.tau_motor.offset) + j]) > 40.0) {
        fail("an arm motor exceeds its limit");
      }
    }
  }
  const double sd = std::sqrt(sum2 / n - (sum / n) * (sum / n));
  if (sd < 0.05 || sd > 0.2) {
    fail("the cuff sensor's noise is not what its spec says: sd " + std::to_string(sd));
  }
  return log;
}

// The pointing user's signal-dependent noise, its arm held on the plan (no feedback, no
// intrinsic torque): the torque is F (1 + cv e_f) - E (1 + cv e_e) with e_f, e_e independent
// unit-variance first-order Gauss-Markov processes, so its sd is cv sqrt(F^2 + E^2) and its
// autocorrelation at lag k is exp(-2 pi B k dt).
void pointing_noise() {
  sim::MotorParameters motor;
  motor.noise_cv = 0.05;
  motor.noise_bandwidth_hz = 4.0;
  const double gravity = 3.0, dt = 1e-3;
  sim::PointingUser user(motor, gravity, 0.08, 0.0);
  user.prepare(dt);
  const std::size_t n = 400000, settle = 2000;
  const std::vector<double> draws = normals(3 * n, 23);
  user.set_draws(draws.data());
  std::vector<double> torque(n);
  const double theta = 0.0, dtheta = 0.0;
  double drive[2];
  for (std::size_t k = 0; k < n; ++k) {
    user.step(static_cast<double>(k) * dt, &theta, &dtheta, dt, &torque[k], drive);
  }
  // At rest: the flexors hold the weight, both groups add the co-contraction.
  const double co = (motor.cocontraction + motor.cocontraction_gain * gravity /
                     motor.max_flexor_Nm) * motor.max_extensor_Nm;
  const double flexor = gravity + co, extensor = co;
  double mean = 0.0;
  for (std::size_t k = settle; k < n; ++k) mean += torque[k];
  mean /= static_cast<double>(n - settle);
  double var = 0.0, lag = 0.0;
  const std::size_t shift = 40;  // 40 ms, about one correlation time at 4 Hz
  for (std::size_t k = settle; k < n; ++k) {
    var += (torque[k] - mean) * (torque[k] - mean);
    if (k + shift < n) lag += (torque[k] - mean) * (torque[k + shift] - mean);
  }
  var /= static_cast<double>(n - settle);
  lag /= static_cast<double>(n - settle - shift);
  const double expected_sd = motor.noise_cv * std::sqrt(flexor * flexor + extensor * extensor);
  const double expected_rho = std::exp(-2.0 * 3.14159265358979323846 * 4.0 * shift * dt);
  if (std::fabs(mean - (flexor - extensor)) > 0.01 * gravity) {
    fail("the noisy pointing user's mean torque is not the weight it holds");
  }
  if (std::fabs(std::sqrt(var) / expected_sd - 1.0) > 0.05) {
    fail("the torque's sd " + std::to_string(std::sqrt(var)) + " is not cv sqrt(F^2 + E^2) = " +
         std::to_string(expected_sd));
  }
  if (std::fabs(lag / var - expected_rho) > 0.05) {
    fail("the torque noise's autocorrelation " + std::to_string(lag / var) + " is not " +
         std::to_string(expected_rho));
  }
}

// The warnings a handler of this thread received (the loop forwards them).
thread_local int forwarded_warnings = 0;
void count_forwarded(const mjLogMessage *msg) {
  if (msg->level == mjLOG_WARNING) ++forwarded_warnings;
}

// A held robot (ABLE-like model, the user relaxed) on its own copy of the model: a bad
// velocity (a warning), then an invalid integrator (a MuJoCo error, mj_step's own check), then
// a reset and a clean run. Returns what failed, "" when nothing did (threads cannot call fail).
std::string mujoco_errors(const mjModel *model) {
  mjModel *m = mj_copyModel(nullptr, model);
  mjData *d = mj_makeData(m);
  std::string failed;
  auto check = [&failed](bool ok, const char *what) {
    if (!ok && failed.empty()) failed = what;
  };
  sim::AbleAddresses a;
  a.q_qpos = m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "q")];
  a.q_dof = m->jnt_dofadr[mj_name2id(m, mjOBJ_JOINT, "q")];
  a.elbow_qpos = m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "elbow")];
  a.elbow_dof = m->jnt_dofadr[mj_name2id(m, mjOBJ_JOINT, "elbow")];
  a.force_adr = m->sensor_adr[mj_name2id(m, mjOBJ_SENSOR, "cuff_force")];
  a.motor_ctrl = mj_name2id(m, mjOBJ_ACTUATOR, "motor");
  a.muscle_ctrl = mj_name2id(m, mjOBJ_ACTUATOR, "muscle");
  sim::AblePlant plant(m, d, a);
  sim::Measurement measurement;
  measurement.forces = {sim::ForceSensorSpec{}};
  const double dt = 1e-3;
  sim::Loop loop(plant, measurement, dt, static_cast<int>(std::lround(dt / m->opt.timestep)));
  armweight::RobotCompensation robot;
  robot.gravity_cos_Nm = 1.8;
  sim::PositionLaw law(robot, 300.0, 6.0, 600.0);
  sim::RelaxedUser user(0.0, 1.0);
  user.prepare(dt);
  const std::size_t n = 20;
  std::vector<double> log(n * static_cast<std::size_t>(loop.layout().columns));

  // The thread's own handler before the loop: the loop forwards warnings to it, restores it.
  const mjfLogHandler before = _mjPRIVATE_setTlsLogHandler(&count_forwarded);
  mj_resetDataKeyframe(m, d, 0);
  mj_forward(m, d);
  loop.start(law, user, nullptr);
  check(loop.run(law, user, n, nullptr, nullptr, nullptr, log.data()) == n, "a clean run");
  d->qvel[a.q_dof] = 1e11;  // beyond mjMAXVAL: MuJoCo warns mjWARN_BADQVEL and resets its data
  check(loop.run(law, user, n, nullptr, nullptr, nullptr, log.data()) == n,
        "a warning stopped the run");
  check(loop.mujoco_warnings()[mjWARN_BADQVEL] == 1, "the bad velocity was not counted once");
  check(forwarded_warnings == 1, "the warning was not forwarded to the thread's handler");
  check(!loop.mujoco_failed() && loop.mujoco_error()[0] == '\0', "a warning made an error");

  m->opt.integrator = 7;  // not an integrator: mj_step raises mju_error
  mj_resetDataKeyframe(m, d, 0);
  mj_forward(m, d);
  loop.start(law, user, nullptr);
  check(loop.run(law, user, n, nullptr, nullptr, nullptr, log.data()) == 0,
        "the run went on after MuJoCo's error");
  check(loop.mujoco_failed(), "MuJoCo's error was not reported");
  check(std::strcmp(loop.mujoco_error(), "mj_step: invalid integrator") == 0,
        "the error is not MuJoCo's message");
  check(loop.mujoco_error_time() == d->time, "the error's time is not MuJoCo's");
  check(loop.run(law, user, n, nullptr, nullptr, nullptr, log.data()) == 0,
        "the loop ran on MuJoCo's data after an error, without start()");

  m->opt.integrator = model->opt.integrator;
  mj_resetDataKeyframe(m, d, 0);
  mj_forward(m, d);
  loop.start(law, user, nullptr);
  check(!loop.mujoco_failed(), "start() did not clear the error");
  check(loop.run(law, user, n, nullptr, nullptr, nullptr, log.data()) == n,
        "the loop did not run again after a reset");
  check(_mjPRIVATE_setTlsLogHandler(before) == &count_forwarded,
        "the loop did not restore the thread's log handler");
  mj_deleteData(d);
  mj_deleteModel(m);
  return failed;
}

// The same in two threads at once: each thread's handler and trap are its own.
void mujoco_errors_in_threads(const mjModel *model) {
  std::string first, second;
  std::thread one([&] { first = mujoco_errors(model); });
  std::thread two([&] { second = mujoco_errors(model); });
  one.join();
  two.join();
  if (!first.empty()) fail("MuJoCo errors (thread 1): " + first);
  if (!second.empty()) fail("MuJoCo errors (thread 2): " + second);
}

// Two logs hold the same values (NaN where the other has NaN: a law without a force target).
bool same(const std::vector<double> &a, const std::vector<double> &b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k) {
    if (a[k] != b[k] && !(std::isnan(a[k]) && std::isnan(b[k]))) return false;
  }
  return true;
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
  pointing_noise();
  const std::string errors = mujoco_errors(able);
  if (!errors.empty()) fail("MuJoCo errors: " + errors);
  mujoco_errors_in_threads(able);
  const std::vector<double> first = able_block(able, able_data);
  if (!same(able_block(able, able_data), first)) fail("the ABLE loop is not deterministic");
  const std::vector<double> held = arm_hold(arm, arm_data, argv[3]);
  if (!same(arm_hold(arm, arm_data, argv[3]), held)) fail("the arm loop is not deterministic");
  mj_deleteData(able_data);
  mj_deleteData(arm_data);
  mj_deleteModel(able);
  mj_deleteModel(arm);
  std::printf("ABLE block %zu values, arm hold %zu values; %d failures\n", first.size(),
              held.size(), failures);
  return failures == 0 ? 0 : 1;
}
