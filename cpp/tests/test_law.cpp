// The native core against the stored reference vectors (tests/data/law_vectors), against its
// invariants on random inputs, and for allocations on the real-time path. Built with the
// sanitizers by tests/test_native.py:
//   test_law VECTORS_DIR URDF CUFF_UA CUFF_FA
// (VECTORS_DIR holds <case>.json and <case>.csv pairs; URDF and its two cuff frames give the
// robot of the arm checks.)
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <dirent.h>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include "armweight/arm.hpp"
#include "armweight/law.hpp"

#include "counting_alloc.hpp"

namespace {

using nlohmann::json;
int failures = 0;

void fail(const std::string &what) {
  if (++failures <= 20) std::fprintf(stderr, "FAIL %s\n", what.c_str());
}

std::string read(const std::string &path) {
  std::ifstream file(path);
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

armweight::LawSettings settings_of(const json &c) {
  armweight::LawSettings s;
  s.alpha = c.value("alpha", 1.0);
  const json gains = c.value("gains", json::object());
  s.kp = gains.value("kp", s.kp);
  s.ki = gains.value("ki", s.ki);
  s.torque_limit = gains.value("torque_limit", s.torque_limit);
  s.rate_limit = gains.value("rate_limit", s.rate_limit);
  s.force_range = gains.value("force_range", s.force_range);
  s.max_speed = gains.value("max_speed", s.max_speed);
  s.stuck_samples = gains.value("stuck_samples", s.stuck_samples);
  s.hold_samples = gains.value("hold_samples", s.hold_samples);
  s.q_min_rad = gains.value("q_min_rad", s.q_min_rad);
  s.q_max_rad = gains.value("q_max_rad", s.q_max_rad);
  s.period_s = gains.value("period_s", s.period_s);
  s.period_ratio = gains.value("period_ratio", s.period_ratio);
  if (gains.contains("lever_m") && !gains["lever_m"].is_null()) s.lever_m = gains["lever_m"];
  s.fallback = gains.value("fallback", std::string("zero")) == "transparent"
                   ? armweight::Fallback::transparent
                   : armweight::Fallback::zero;
  return s;
}

std::string text_of(const json &c, const char *key) {
  return c.contains(key) && !c[key].is_null() ? c[key].dump() : std::string();
}

// The period a law's limiter runs on: dt within the accepted ratio of the nominal period,
// else the nominal period (an independent statement of Supervisor::ramp_period's rule).
double ramp_period(double nominal, double ratio, double dt) {
  return std::isfinite(dt) && dt >= nominal / ratio && dt <= nominal * ratio ? dt : nominal;
}

bool same(double a, double b) {
  if (std::isnan(a) || std::isnan(b)) return std::isnan(a) && std::isnan(b);
  return std::fabs(a - b) <= 1e-12 + 1e-12 * std::fabs(b);
}

// Replay one case; returns the number of steps compared.
long replay(const std::string &dir, const std::string &name) {
  const json c = json::parse(read(dir + "/" + name + ".json"));
  // The files the law reads: some cases carry one it ignored when they were frozen (ff for bc,
  // params for transparent), which the law now refuses.
  const std::string law_name = c["law"].get<std::string>();
  armweight::ForceLaw law = armweight::make_law(
      law_name, law_name == "transparent" ? "" : text_of(c, "params"), text_of(c, "robot"),
      law_name == "transparent" || law_name == "bc" ? "" : text_of(c, "ff"), settings_of(c));
  std::ifstream csv(dir + "/" + name + ".csv");
  std::string line;
  std::getline(csv, line);  // header: q,dq,F,dt,tau,mode,saturated,target,integral
  long row = 0;
  while (std::getline(csv, line)) {
    double v[9];
    const char *p = line.c_str();
    char *end = nullptr;
    for (double &x : v) {
      x = std::strtod(p, &end);
      p = end + 1;
    }
    const double tau = law.step(v[0], v[1], v[2], v[3]);
    const std::string at = name + " row " + std::to_string(row);
    if (!same(tau, v[4])) fail(at + ": tau " + std::to_string(tau) + " != " + std::to_string(v[4]));
    if (static_cast<int>(law.mode()) != static_cast<int>(v[5])) fail(at + ": mode");
    if (static_cast<int>(law.saturated()) != static_cast<int>(v[6])) fail(at + ": saturated");
    if (!same(law.last_target(), v[7])) fail(at + ": target");
    if (!same(law.integral(), v[8])) fail(at + ": integral");
    ++row;
  }
  return row;
}

// Invariants on random inputs: a finite torque within the limits, whatever comes in.
void random_inputs() {
  armweight::RobotCompensation robot;
  robot.inertia_kgm2 = 0.04;
  robot.gravity_cos_Nm = 2.0;
  robot.gravity_sin_Nm = -0.17;
  robot.coulomb_Nm = 0.05;
  robot.viscous_Nms_rad = 0.04;
  armweight::SupportModel support;
  support.m_eq_kg = 1.93;
  support.phi_poly_rad[0] = 0.21;
  support.phi_poly_rad[1] = 0.05;
  support.phi_terms = 2;
  armweight::Feedforward ff{0.2, 0.4, -1.7, 0.8};
  // FFDYN's terms on, with coefficients far larger than learned ones.
  armweight::Feedforward dyn{0.2, 0.4, -1.7, 0.8, 1.8, -0.4, 5.0, 2.0, 8.0, 0.3};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double specials[] = {std::nan(""), INFINITY, -INFINITY, 1e308, -1e308, 0.0};
  for (int variant = 0; variant < 6; ++variant) {
    const int fallback = variant % 2;
    const bool walk = variant >= 4;  // FFDYN on a plausible random walk with sparse glitches
    armweight::LawSettings s;
    s.torque_limit = 8.0;
    s.rate_limit = 500.0;
    s.q_min_rad = -3.1;  // the wild inputs' angles in [-3, 3] rad: keep them in range
    s.q_max_rad = 3.1;
    s.fallback = fallback ? armweight::Fallback::transparent : armweight::Fallback::zero;
    const armweight::Feedforward &terms = variant < 2 ? ff : dyn;
    double q_walk = -0.3;
    long normal = 0;
    armweight::ForceLaw law(robot, &support, &terms, s);
    double last = 0.0;
    counting = true;
    for (int k = 0; k < 20000; ++k) {
      double in[4] = {-3 + 6 * unit(rng), -30 + 60 * unit(rng), -200 + 400 * unit(rng),
                      1e-3 * (0.5 + unit(rng))};
      if (walk) {
        q_walk = std::max(-1.4, std::min(0.6, q_walk + 0.01 * (unit(rng) - 0.5)));
        in[0] = q_walk;
        in[1] = 4.0 * (unit(rng) - 0.5);
        in[2] = 15.0 + 5.0 * unit(rng);
      }
      for (double &x : in) {
        if (unit(rng) < (walk ? 0.0005 : 0.02)) x = specials[static_cast<int>(unit(rng) * 6) % 6];
      }
      if (walk && unit(rng) < 0.0005) in[1] = 1e300;  // a finite, absurd velocity
      if (unit(rng) < 0.001) law.reset(), last = 0.0;
      const double tau = law.step(in[0], in[1], in[2], in[3]);
      // A period the law refuses counts as the nominal one: it must neither open the rate
      // limit nor freeze the fallback's ramp.
      const double dt = ramp_period(s.period_s, s.period_ratio, in[3]);
      if (!std::isfinite(tau)) fail("random inputs: non-finite torque");
      if (std::fabs(tau) > s.torque_limit) fail("random inputs: torque beyond the limit");
      if (law.mode() != armweight::Mode::holding &&
          std::fabs(tau - last) > s.rate_limit * dt + 1e-9) {
        fail("random inputs: rate limit at step " + std::to_string(k));
      }
      last = tau;
      normal += walk && law.mode() == armweight::Mode::normal;
    }
    counting = false;
    // On the plausible walk the law spends nearly all its time in normal mode: it comes back
    // after each glitch (the 1e300 velocity included), rarely reaching the fallback.
    if (walk && normal < 15000) {
      fail("ForceLaw on a plausible walk was normal " + std::to_string(normal) + " of 20000");
    }
  }
  if (allocations != 0) fail("ForceLaw::step allocated " + std::to_string(allocations) + " times");
}

// The Full arm both arm checks carry: its masses, centres of mass and support levels.
const char *const kFullArm =
    R"({"kind": "arm_weight", "method": "full", "support": {"upper_arm": 0.8},
        "segments": {"upper_arm": {"mass_kg": 2.1, "com_cuff_m": [0.02, 0.01, -0.05]},
                     "forearm": {"mass_kg": 1.6, "com_cuff_m": [0.05, -0.006, -0.04]}}})";

// The arm's compensation torque: the gradient of the carried masses' potential energy
// (J(2): the torque that holds them), computed from Pinocchio's forward kinematics by central
// differences; zero torques for a non-finite q; no allocation.
void arm_checks(const std::string &urdf, const std::array<std::string, 2> &cuffs) {
  const std::string arm_json = kFullArm;
  armweight::ArmModel model(urdf, cuffs, arm_json);
  armweight::ArmData data(model);
  pinocchio::Model robot;
  pinocchio::urdf::buildModel(urdf, robot);
  pinocchio::Data kin(robot);
  const double mass[2] = {2.1, 1.6}, level[2] = {0.8, 1.0};
  const Eigen::Vector3d com[2] = {{0.02, 0.01, -0.05}, {0.05, -0.006, -0.04}};
  auto potential = [&](const Eigen::VectorXd &q) {
    pinocchio::framesForwardKinematics(robot, kin, q);
    double energy = 0.0;
    for (int s = 0; s < 2; ++s) {
      const auto &oMc = kin.oMf[robot.getFrameId(cuffs[static_cast<std::size_t>(s)])];
      const Eigen::Vector3d point = oMc.translation() + oMc.rotation() * com[s];
      energy += level[s] * mass[s] * armweight::kStandardGravity * point.z();
    }
    return energy;
  };
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> angle(-1.5, 1.5);
  const int nq = model.nq();
  std::vector<double> q(static_cast<std::size_t>(nq)), tau(q.size());
  double worst = 0.0;
  for (int k = 0; k < 200; ++k) {
    for (double &x : q) x = angle(rng);
    counting = true;
    armweight::arm_torque(model, data, q.data(), tau.data());
    counting = false;
    Eigen::VectorXd qv = Eigen::Map<Eigen::VectorXd>(q.data(), nq);
    for (int j = 0; j < nq; ++j) {
      const double h = 1e-6;
      Eigen::VectorXd up = qv, down = qv;
      up[j] += h;
      down[j] -= h;
      const double gradient = (potential(up) - potential(down)) / (2 * h);
      worst = std::max(worst, std::fabs(gradient - tau[static_cast<std::size_t>(j)]));
    }
  }
  if (worst > 1e-6) fail("arm torque differs from the potential's gradient by " + std::to_string(worst));
  q[1] = std::nan("");
  counting = true;
  armweight::arm_torque(model, data, q.data(), tau.data());
  counting = false;
  for (double t : tau) {
    if (t != 0.0) fail("arm torque of a non-finite q is not zero");
  }
  if (allocations != 0) fail("arm_torque allocated " + std::to_string(allocations) + " times");
}

// An untared sensor reads F + b: a law told b must give the torques of the same law fed F,
// period for period, through the parameter file (offset_N) as through the struct.
void offset_checks() {
  const std::string params =
      R"({"kind": "sagittal_weight", "m_eq_kg": 1.93, "phi_rad": 0.21, "l_m": 0.18})";
  const std::string untared =
      R"({"kind": "sagittal_weight", "m_eq_kg": 1.93, "phi_rad": 0.21, "l_m": 0.18,
          "offset_N": 2.5})";
  const std::string robot = R"({"kind": "robot_dynamics", "inertia_kgm2": 0.04,
      "gravity_cos_Nm": 2.0, "gravity_sin_Nm": -0.17, "coulomb_Nm": 0.05,
      "viscous_Nms_rad": 0.04})";
  armweight::LawSettings settings;
  armweight::ForceLaw tared = armweight::make_law("bc", params, robot, "", settings);
  armweight::ForceLaw offset = armweight::make_law("bc", untared, robot, "", settings);
  if (offset.support().offset_N != 2.5) fail("offset_N not read from the parameter file");
  if (tared.support().offset_N != 0.0) fail("a file without offset_N must mean 0");
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.4);
  double q = -0.3, worst = 0.0;
  counting = true;
  for (int k = 0; k < 2000; ++k) {
    q += 0.001 * noise(rng);
    const double F = offset.support().force(q) + noise(rng);
    worst = std::max(worst, std::fabs(tared.step(q, 0.0, F, 1e-3) -
                                      offset.step(q, 0.0, F + 2.5, 1e-3)));
  }
  counting = false;
  if (worst > 1e-12) fail("the offset law differs from the tared one by " + std::to_string(worst));
  if (allocations != 0) fail("the offset law allocated");
}

// Partial support: while moving down the share follows floor + (1 - floor)(1 - a)^n with
// a = dt / (T + dt), exactly; no allocation on the way.
void partial_checks() {
  const std::string params =
      R"({"kind": "sagittal_weight", "m_eq_kg": 1.93, "phi_rad": 0.21, "l_m": 0.18})";
  const std::string robot = R"({"kind": "robot_dynamics", "inertia_kgm2": 0.04,
      "gravity_cos_Nm": 2.0, "gravity_sin_Nm": -0.17, "coulomb_Nm": 0.05,
      "viscous_Nms_rad": 0.04})";
  armweight::LawSettings settings;
  settings.partial = true;
  armweight::ForceLaw law = armweight::make_law("bc", params, robot, "", settings);
  const double a = 1e-3 / (settings.partial_time_s + 1e-3), floor = settings.partial_floor;
  double worst = 0.0, decay = 1.0;
  counting = true;
  for (int n = 1; n <= 300; ++n) {
    law.step(0.1, -1.0, 10.0 + 1e-3 * (n % 7), 1e-3);
    decay *= 1.0 - a;
    worst = std::max(worst, std::fabs(law.share() - (floor + (1.0 - floor) * decay)));
  }
  counting = false;
  if (worst > 1e-12) fail("partial share differs from its first-order lag by " +
                          std::to_string(worst));
  if (allocations != 0) fail("the partial law allocated");
}

// FFDYN: SmoothDerivative follows a ramp's slope exactly once its two stages settle; the law
// with only FFDYN's static terms equals FFCM's with (1 + k_p / l) of them added to its line;
// no allocation.
void ffdyn_checks() {
  armweight::SmoothDerivative derivative(8.0);
  double value = 0.0;
  for (int k = 0; k < 5000; ++k) value = derivative.step(0.7 * k * 1e-3 + 0.3, 1e-3);
  if (std::fabs(value - 0.7) > 1e-9) fail("SmoothDerivative of a ramp: " + std::to_string(value));
  armweight::SmoothDerivative first(8.0);
  if (first.step(5.0, 1e-3) != 0.0) fail("SmoothDerivative: the first sample must count as 0");

  const std::string params =
      R"({"kind": "sagittal_weight", "m_eq_kg": 1.93, "phi_rad": 0.21, "l_m": 0.16})";
  const std::string robot = R"({"kind": "robot_dynamics", "inertia_kgm2": 0.04,
      "gravity_cos_Nm": 2.0, "gravity_sin_Nm": -0.17, "coulomb_Nm": 0.05,
      "viscous_Nms_rad": 0.04})";
  const double gain = 1.0 + 0.3 / 0.16;
  const std::string ffcm = R"({"kind": "feedforward", "fftf": {"slope": 0.3, "intercept_N": -1.5},
      "ffcm": {"slope_N_rad": )" + std::to_string(-1.1 + gain * -0.36) +
                           R"(, "intercept_N": )" + std::to_string(2.4 + gain * 1.8) + "}}";
  const std::string ffdyn = R"({"kind": "feedforward", "fftf": {"slope": 0.3, "intercept_N": -1.5},
      "ffcm": {"slope_N_rad": -1.1, "intercept_N": 2.4},
      "ffdyn": {"intercept_N": 1.8, "slope_N_rad": -0.36, "accel_Ns2_rad": 0.0, "rate_s": 0.0,
                "cutoff_hz": 8.0, "kp": 0.3}})";
  armweight::LawSettings settings;
  armweight::ForceLaw reference = armweight::make_law("ffcm", params, robot, ffcm, settings);
  armweight::ForceLaw law = armweight::make_law("ffdyn", params, robot, ffdyn, settings);
  if (!law.feedforward().has_ffdyn()) fail("ffdyn terms not read from the file");
  std::mt19937_64 rng(11);
  std::normal_distribution<double> noise(0.0, 0.4);
  double q = -0.4, worst = 0.0;
  counting = true;
  for (int k = 0; k < 3000; ++k) {
    q += 0.002 * noise(rng);
    const double F = 0.9 * law.support().force(q) + noise(rng);
    // std::to_string keeps 6 decimals of the reference's line: compare to that precision.
    worst = std::max(worst, std::fabs(reference.step(q, 0.5, F, 1e-3) - law.step(q, 0.5, F, 1e-3)));
  }
  counting = false;
  if (worst > 1e-6) fail("ffdyn's static terms differ from FFCM's line by " + std::to_string(worst));
  if (allocations != 0) fail("the ffdyn law allocated");
  // A glitch of dq (finite, absurd) is a fault that leaves nothing in the derivatives: the
  // torques rejoin those of the same law without the glitch, in normal mode.
  const std::string dynamic = R"({"kind": "feedforward", "fftf": {"slope": 0.3, "intercept_N": -1.5},
      "ffcm": {"slope_N_rad": -1.1, "intercept_N": 2.4},
      "ffdyn": {"intercept_N": 1.8, "slope_N_rad": -0.36, "accel_Ns2_rad": 0.09, "rate_s": 0.02,
                "cutoff_hz": 8.0, "kp": 0.3}})";
  for (const double glitch : {1e300, 1e308, 25.0}) {
    armweight::ForceLaw clean = armweight::make_law("ffdyn", params, robot, dynamic, settings);
    armweight::ForceLaw hit = armweight::make_law("ffdyn", params, robot, dynamic, settings);
    double late = 0.0;
    for (int k = 0; k < 2000; ++k) {
      const double t = k * 1e-3, qk = -0.4 + 0.3 * std::sin(2.0 * t), dqk = 0.6 * std::cos(2.0 * t);
      const double F = 0.9 * clean.support().force(qk) + 0.01 * (k % 5);
      const double a = clean.step(qk, dqk, F, 1e-3);
      const double b = hit.step(qk, k == 1000 ? glitch : dqk, F, 1e-3);
      if (k == 1000 && hit.mode() != armweight::Mode::holding) fail("a dq glitch is not a fault");
      if (k >= 1300) late = std::max(late, std::fabs(a - b));
    }
    if (hit.mode() != armweight::Mode::normal || late > 1e-3) {
      fail("ffdyn after a dq glitch of " + std::to_string(glitch) + ": still off by " +
           std::to_string(late) + " N m");
    }
  }
  bool refused = false;
  try {
    armweight::make_law("ffdyn", params, robot, ffcm, settings);
  } catch (const std::invalid_argument &) {
    refused = true;
  }
  if (!refused) fail("ffdyn without FFDYN terms must be refused");
}

// A random walk of joint j's angle kept within the shipped robot's range (armin5.urdf: every
// joint in [-1.6, 1.6] rad but the elbow, joint 3, in [0, 2.4]) [rad].
double clamp_walk(double q, std::size_t j) {
  const double low = j == 3 ? 0.1 : -1.2, high = j == 3 ? 2.2 : 1.2;
  return q < low ? low : (q > high ? high : q);
}

// J(6) by virtual work: cuff_torque equals the cuffs' wrenches times their velocities by
// central differences of Pinocchio's forward kinematics (translation and rotation, in the cuff
// frame); ArmLaw's feedforward is J's torque, its bc adds k_p e + k_i e dt for a user who
// carries a known share of the model's wrenches; random inputs give finite, bounded,
// rate-limited torques; no allocation.
void arm_law_checks(const std::string &urdf, const std::array<std::string, 2> &cuffs) {
  const std::string arm_json = kFullArm;
  armweight::ArmModel model(urdf, cuffs, arm_json);
  armweight::ArmData data(model);
  pinocchio::Model robot;
  pinocchio::urdf::buildModel(urdf, robot);
  pinocchio::Data kin(robot);
  const int nq = model.nq();
  const std::size_t n = static_cast<std::size_t>(nq);
  std::mt19937_64 rng(13);
  std::uniform_real_distribution<double> angle(-1.5, 1.5), load(-20.0, 20.0);
  std::vector<double> q(n), tau(n), w(12);
  double worst = 0.0;
  for (int k = 0; k < 100; ++k) {
    for (double &x : q) x = angle(rng);
    for (double &x : w) x = load(rng);
    counting = true;
    armweight::cuff_torque(model, data, q.data(), w.data(), tau.data());
    counting = false;
    Eigen::VectorXd qv = Eigen::Map<Eigen::VectorXd>(q.data(), nq);
    for (int j = 0; j < nq; ++j) {
      const double h = 1e-6;
      Eigen::VectorXd up = qv, down = qv;
      up[j] += h;
      down[j] -= h;
      double power = 0.0;
      for (std::size_t c = 0; c < 2; ++c) {
        const pinocchio::FrameIndex f = robot.getFrameId(cuffs[c]);
        pinocchio::framesForwardKinematics(robot, kin, qv);
        const Eigen::Matrix3d R = kin.oMf[f].rotation();
        pinocchio::framesForwardKinematics(robot, kin, up);
        const Eigen::Vector3d p_up = kin.oMf[f].translation();
        const Eigen::Matrix3d R_up = kin.oMf[f].rotation();
        pinocchio::framesForwardKinematics(robot, kin, down);
        const Eigen::Vector3d p_down = kin.oMf[f].translation();
        const Eigen::Matrix3d R_down = kin.oMf[f].rotation();
        const Eigen::Vector3d v = R.transpose() * (p_up - p_down) / (2 * h);
        const Eigen::Matrix3d W = R.transpose() * (R_up - R_down) / (2 * h);
        const Eigen::Vector3d omega(W(2, 1), W(0, 2), W(1, 0));
        const Eigen::Map<const Eigen::Vector3d> force(w.data() + 6 * c);
        const Eigen::Map<const Eigen::Vector3d> moment(w.data() + 6 * c + 3);
        power += force.dot(v) + moment.dot(omega);
      }
      worst = std::max(worst, std::fabs(power - tau[static_cast<std::size_t>(j)]));
    }
  }
  if (worst > 1e-5) fail("cuff_torque differs from virtual work by " + std::to_string(worst));

  armweight::ArmLawSettings settings;
  settings.rate_limit = 1e9;
  settings.torque_limit = 1e3;
  settings.feedback = false;
  armweight::ArmLaw feedforward(urdf, cuffs, arm_json, settings);
  settings.feedback = true;
  armweight::ArmLaw bc(urdf, cuffs, arm_json, settings);
  const double mass[2] = {2.1, 1.6}, level[2] = {0.8, 1.0}, share = 0.6, dt = 1e-3;
  const Eigen::Vector3d com[2] = {{0.02, 0.01, -0.05}, {0.05, -0.006, -0.04}};
  std::vector<double> target(n), out(n), zero(n, 0.0);
  double worst_ff = 0.0, worst_bc = 0.0;
  for (int k = 0; k < 50; ++k) {
    for (double &x : q) x = angle(rng);
    q[3] = std::fabs(q[3]) + 0.05;  // the elbow (joint 3) within its URDF range [0, 2.4] rad
    armweight::arm_torque(model, data, q.data(), target.data());
    Eigen::VectorXd qv = Eigen::Map<Eigen::VectorXd>(q.data(), nq);
    pinocchio::framesForwardKinematics(robot, kin, qv);
    for (std::size_t c = 0; c < 2; ++c) {  // the user's arm carried at `share` of the model
      const Eigen::Matrix3d R = kin.oMf[robot.getFrameId(cuffs[c])].rotation();
      const Eigen::Vector3d f = R.transpose() * Eigen::Vector3d(0, 0, -armweight::kStandardGravity) *
                                (mass[c] * level[c] * share);
      const Eigen::Vector3d m = com[c].cross(f);
      for (int i = 0; i < 3; ++i) {
        w[6 * c + static_cast<std::size_t>(i)] = f[i];
        w[6 * c + 3 + static_cast<std::size_t>(i)] = m[i];
      }
    }
    feedforward.reset();
    bc.reset();
    counting = true;
    feedforward.step(q.data(), zero.data(), w.data(), dt, out.data());
    for (std::size_t j = 0; j < n; ++j) worst_ff = std::max(worst_ff, std::fabs(out[j] - target[j]));
    bc.step(q.data(), zero.data(), w.data(), dt, out.data());
    counting = false;
    for (std::size_t j = 0; j < n; ++j) {
      const double error = (1.0 - share) * target[j];
      const double expected = target[j] + settings.kp * error + settings.ki * error * dt;
      worst_bc = std::max(worst_bc, std::fabs(out[j] - expected));
    }
  }
  if (worst_ff > 1e-12) fail("ArmLaw feedforward differs from J's torque by " + std::to_string(worst_ff));
  if (worst_bc > 1e-9) fail("ArmLaw bc differs from V(13) per joint by " + std::to_string(worst_bc));

  armweight::ArmLawSettings tight;
  tight.torque_limit = 8.0;
  tight.rate_limit = 500.0;
  armweight::ArmLaw law(urdf, cuffs, arm_json, tight);
  const double specials[] = {std::nan(""), INFINITY, -INFINITY, 1e308, -1e308, 0.0};
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::vector<double> last(n, 0.0), dq(n);
  bool fell_back = false;
  long normal = 0;
  std::vector<double> walk(n, 0.0);
  walk[3] = 1.0;
  counting = true;
  for (int k = 0; k < 20000; ++k) {
    // Half the time wild inputs, half a plausible random walk with sparse glitches (then the
    // law must come back to its normal mode after a reset).
    const bool wild = (k / 2000) % 2 == 0;
    for (std::size_t j = 0; j < n; ++j) {
      walk[j] = clamp_walk(walk[j] + 0.01 * (unit(rng) - 0.5), j);
      q[j] = wild ? -3 + 6 * unit(rng) : walk[j];
      dq[j] = wild ? -30 + 60 * unit(rng) : 2.0 * (unit(rng) - 0.5);
    }
    for (double &x : w) x = wild ? -200 + 400 * unit(rng) : -20 + 40 * unit(rng);
    double period = 1e-3 * (0.5 + unit(rng));
    const double p_glitch = wild ? 0.02 : 0.0005;
    if (unit(rng) < p_glitch) q[0] = specials[static_cast<int>(unit(rng) * 6) % 6];
    if (unit(rng) < p_glitch) w[3] = specials[static_cast<int>(unit(rng) * 6) % 6];
    if (unit(rng) < p_glitch) dq[1] = 1e300;
    if (unit(rng) < p_glitch / 2) period = specials[static_cast<int>(unit(rng) * 6) % 6];
    if (k % 2000 == 0) law.reset(), std::fill(last.begin(), last.end(), 0.0);
    law.step(q.data(), dq.data(), w.data(), period, out.data());
    normal += !wild && law.mode() == armweight::Mode::normal;
    const double allowed = tight.rate_limit * ramp_period(tight.period_s, tight.period_ratio, period);
    for (std::size_t j = 0; j < n; ++j) {
      if (!std::isfinite(out[j]) || std::fabs(out[j]) > tight.torque_limit) {
        fail("ArmLaw random inputs: a torque not finite or beyond the limit");
      }
      if (law.mode() != armweight::Mode::holding && std::fabs(out[j] - last[j]) > allowed + 1e-9) {
        fail("ArmLaw random inputs: rate limit at step " + std::to_string(k));
      }
      last[j] = out[j];
    }
    fell_back = fell_back || law.mode() == armweight::Mode::fallback;
  }
  counting = false;
  if (!fell_back) fail("ArmLaw random inputs never reached the fallback");
  if (normal < 9000) fail("ArmLaw on plausible inputs was normal " + std::to_string(normal) +
                          " of 10000 periods");
  if (allocations != 0) fail("ArmLaw::step allocated " + std::to_string(allocations) + " times");
}

}  // namespace

int main(int argc, char **argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s VECTORS_DIR URDF CUFF_UA CUFF_FA\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  std::vector<std::string> cases;
  if (DIR *d = opendir(dir.c_str())) {
    while (dirent *e = readdir(d)) {
      const std::string file = e->d_name;
      if (file.size() > 5 && file.compare(file.size() - 5, 5, ".json") == 0) {
        cases.push_back(file.substr(0, file.size() - 5));
      }
    }
    closedir(d);
  }
  long steps = 0;
  for (const std::string &name : cases) steps += replay(dir, name);
  random_inputs();
  offset_checks();
  partial_checks();
  ffdyn_checks();
  arm_checks(argv[2], {argv[3], argv[4]});
  arm_law_checks(argv[2], {argv[3], argv[4]});
  std::printf("%zu cases, %ld steps replayed, 100000 random steps, offset, partial, ffdyn, arm, arm law checked; "
              "%d failures\n",
              cases.size(), steps, failures);
  return failures == 0 && !cases.empty() ? 0 : 1;
}
