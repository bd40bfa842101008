// The supervisor every law runs on, against the defects a controller engineer met (issue 25):
// each check below failed on the laws before it. Built with the sanitizers and run by
// tests/test_native.py:
//   test_safety URDF DEVICE_CUFF_UA DEVICE_CUFF_FA
// Every torque is checked finite and within its limit; every step path is run with the
// counting allocator (malloc itself, every library) and Eigen's EIGEN_RUNTIME_NO_MALLOC.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "armweight/arm.hpp"
#include "armweight/law.hpp"

#include "counting_alloc.hpp"

namespace {

using armweight::ArmLaw;
using armweight::ArmLawSettings;
using armweight::ForceLaw;
using armweight::LawSettings;
using armweight::Mode;
using armweight::Reason;

int failures = 0;
int checks = 0;

void expect(bool ok, const std::string &what) {
  ++checks;
  if (!ok && ++failures <= 40) std::fprintf(stderr, "FAIL %s\n", what.c_str());
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

const std::string kParams =
    R"({"kind": "sagittal_weight", "schema_version": 1, "m_eq_kg": 1.93, "phi_rad": 0.21,
        "l_m": 0.18})";
const std::string kRobot = R"({"kind": "robot_dynamics", "schema_version": 1,
    "inertia_kgm2": 0.04, "gravity_cos_Nm": 2.0, "gravity_sin_Nm": -0.17, "coulomb_Nm": 0.05,
    "viscous_Nms_rad": 0.04})";
const std::string kFF = R"({"kind": "feedforward", "schema_version": 1,
    "fftf": {"slope": 0.2, "intercept_N": 0.4}, "ffcm": {"slope_N_rad": -1.7,
    "intercept_N": 0.8}, "ffdyn": {"intercept_N": 0.5, "slope_N_rad": -0.2,
    "accel_Ns2_rad": 0.05, "rate_s": 0.01, "cutoff_hz": 8.0, "kp": 0.3}})";

ForceLaw law_named(const std::string &name, const LawSettings &settings = LawSettings()) {
  const bool needs_ff = name == "fftf" || name == "ffcm" || name == "ffdyn";
  return armweight::make_law(name, name == "transparent" ? "" : kParams, kRobot,
                             needs_ff ? kFF : "", settings);
}

// The message of what `make` throws ("" when it throws nothing).
std::string refusal(const std::function<void()> &make) {
  try {
    make();
  } catch (const std::invalid_argument &e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string &text, const std::string &part) {
  return text.find(part) != std::string::npos;
}

// A steady hold at q: F equals the model's force plus a little noise, so the law is in normal
// mode with a steady, non-zero torque. Returns the last torque.
double settle(ForceLaw &law, double q, int periods) {
  double tau = 0.0;
  for (int k = 0; k < periods; ++k) {
    tau = law.step(q, 0.0, law.support().force(q) * 0.8 + 1e-3 * (k % 7), 1e-3);
  }
  return tau;
}

// Row "torque_limit = NaN or inf ... kp = NaN accepted": every field not finite or out of its
// range is refused in one line that names it.
void settings_checks() {
  struct Bad {
    const char *field;
    std::function<void(LawSettings &)> set;
  };
  const std::vector<Bad> bad = {
      {"torque_limit", [](LawSettings &s) { s.torque_limit = kNaN; }},
      {"torque_limit", [](LawSettings &s) { s.torque_limit = kInf; }},
      {"torque_limit", [](LawSettings &s) { s.torque_limit = 0.0; }},
      {"rate_limit", [](LawSettings &s) { s.rate_limit = kNaN; }},
      {"max_speed", [](LawSettings &s) { s.max_speed = kNaN; }},
      {"kp", [](LawSettings &s) { s.kp = kNaN; }},
      {"ki", [](LawSettings &s) { s.ki = -1.0; }},
      {"force_range", [](LawSettings &s) { s.force_range = kInf; }},
      {"alpha", [](LawSettings &s) { s.alpha = kNaN; }},
      {"lever_m", [](LawSettings &s) { s.lever_m = kInf; }},
      {"period_s", [](LawSettings &s) { s.period_s = 0.0; }},
      {"period_s", [](LawSettings &s) { s.period_s = kNaN; }},
      {"period_ratio", [](LawSettings &s) { s.period_ratio = 0.5; }},
      {"q_min_rad", [](LawSettings &s) { s.q_min_rad = kNaN; }},
      {"q_max_rad", [](LawSettings &s) { s.q_max_rad = s.q_min_rad; }},
      {"hold_samples", [](LawSettings &s) { s.hold_samples = -1; }},
      {"stuck_samples", [](LawSettings &s) { s.stuck_samples = -3; }},
      {"fallback", [](LawSettings &s) { s.fallback = static_cast<armweight::Fallback>(7); }},
      {"partial_floor",
       [](LawSettings &s) {
         s.partial = true;
         s.partial_floor = kNaN;
       }},
  };
  for (const Bad &b : bad) {
    LawSettings s;
    b.set(s);
    const std::string message = refusal([&] { law_named("ffcm", s); });
    expect(contains(message, std::string("settings.") + b.field + " = ") &&
               !contains(message, "\n"),
           std::string("settings.") + b.field + " refused in one line naming it: '" + message +
               "'");
  }
  // Run-time settings are checked the same way, and a refused change leaves the law as it was.
  ForceLaw law = law_named("bc");
  LawSettings lower = law.settings();
  lower.torque_limit = kNaN;
  expect(contains(refusal([&] { law.set_settings(lower); }), "settings.torque_limit"),
         "set_settings refuses a NaN limit");
  expect(law.settings().torque_limit == 20.0, "a refused set_settings leaves the law unchanged");
  // Arm settings.
  ArmLawSettings arm;
  arm.rate_limit = kNaN;
  expect(contains(refusal([&] { armweight::validate(arm); }), "arm settings.rate_limit = nan"),
         "the arm law's settings are checked");
}

// Rows "dt = 0, NaN or -1e-3 for 10 000 periods" and "dt = 1e300 once".
void period_checks() {
  for (const double bad : {0.0, kNaN, -1e-3, 1e300, 1.0}) {
    ForceLaw law = law_named("ffcm");
    const double held = settle(law, -0.3, 500);
    expect(std::fabs(held) > 1.0, "the settled law commands a torque");
    // Once: a fault; the last safe torque is held, the rate limit never opens.
    double tau = law.step(-0.3, 0.0, 15.0, bad);
    expect(law.mode() == Mode::holding && law.reason() == Reason::invalid_period && tau == held,
           "a period of " + armweight::shortest(bad) + " once is a fault holding the torque");
    // Sustained: hold for hold_samples, then ramp to zero on the nominal period, whatever dt
    // says: at zero within |tau| / (rate_limit * period_s) periods of the hold.
    const LawSettings &s = law.settings();
    const int ramp = static_cast<int>(std::ceil(std::fabs(held) / (s.rate_limit * s.period_s)));
    counting = true;
    for (int k = 1; k < 10000; ++k) {
      tau = law.step(-0.3, 0.0, 15.0, bad);
      if (k == s.hold_samples + ramp + 1) {
        expect(tau == 0.0 && law.mode() == Mode::fallback,
               "dt = " + armweight::shortest(bad) + ": zero torque " +
                   std::to_string(s.hold_samples + ramp) + " periods into the fault, got " +
                   std::to_string(tau));
      }
    }
    counting = false;
    expect(tau == 0.0 && law.mode() == Mode::fallback, "the fallback stays at zero");
  }
  // A 2 kHz device: dt = 0.5 ms with the nominal 1 ms is within the ratio, normal.
  ForceLaw law = law_named("bc");
  for (int k = 0; k < 100; ++k) law.step(-0.3, 0.0, 15.0, 5e-4);
  expect(law.mode() == Mode::normal, "a 2 kHz period is normal within the ratio");
}

// Row "q = 1e300, 3 rad or 10 rad held: accepted as normal after one angle jump period".
void joint_range_checks() {
  for (const double far : {1e300, 3.0, 10.0, -2.0}) {
    ForceLaw law = law_named("ffcm");
    settle(law, -0.3, 500);
    double tau = 0.0, worst = 0.0;
    for (int k = 0; k < 1000; ++k) {
      tau = law.step(far, 0.0, 15.0, 1e-3);
      worst = std::max(worst, std::fabs(tau));
      expect(law.mode() != Mode::normal, "q = " + armweight::shortest(far) + " is never normal");
    }
    expect(law.reason() == Reason::joint_range && law.mode() == Mode::fallback && tau == 0.0,
           "q = " + armweight::shortest(far) + " held: fallback at zero for the joint range");
    expect(worst <= 20.0, "never beyond the limit while q is out of range");
  }
  // The range is a setting: ABLE's own, with V's calibration poses inside it.
  LawSettings able;
  able.q_min_rad = -1.50;
  able.q_max_rad = 0.69;
  ForceLaw law = law_named("bc", able);
  settle(law, 0.6, 10);
  expect(law.mode() == Mode::normal, "0.6 rad is within ABLE's range");
  law.step(0.75, 0.0, 15.0, 1e-3);
  expect(law.reason() == Reason::joint_range, "0.75 rad is beyond ABLE's 0.69 rad");
}

// Rows "alpha or gains changed during a session" and "aw_law_reset restarts the rate limiter
// from 0".
void run_time_checks() {
  ForceLaw law = law_named("bc");
  const double held = settle(law, -0.3, 2000);
  law.reset_bumpless();
  const double after = law.step(-0.3, 0.0, law.support().force(-0.3) * 0.8, 1e-3);
  // The integral is cleared: the torque moves by k_i times it at most, never through zero.
  expect(std::fabs(after - held) < 0.1, "a bumpless reset starts from the current torque (" +
                                             std::to_string(held) + " -> " +
                                             std::to_string(after) + ")");
  law.reset();
  const double fresh = law.step(-0.3, 0.0, law.support().force(-0.3) * 0.8, 1e-3);
  expect(std::fabs(fresh) <= 2.0 + 1e-12, "a full reset starts the rate limiter from zero");

  // alpha from 1 to 0.5 over 0.2 s: the target force follows the ramp linearly, on normal
  // periods, exactly.
  ForceLaw ramp = law_named("bc");
  settle(ramp, -0.3, 100);
  ramp.set_alpha(0.5, 0.2);
  double worst = 0.0;
  counting = true;
  for (int k = 1; k <= 300; ++k) {
    ramp.step(-0.3, 0.0, 15.0, 1e-3);
    const double expected = std::max(0.5, 1.0 - 0.5 * k * 1e-3 / 0.2);
    worst = std::max(worst, std::fabs(ramp.alpha() - expected));
  }
  counting = false;
  expect(worst < 1e-12, "alpha ramps linearly, off by " + std::to_string(worst));
  expect(std::fabs(ramp.last_target() - 0.5 * ramp.support().force(-0.3)) < 1e-12,
         "the target is alpha V(7) at the ramp's end");
  expect(contains(refusal([&] { ramp.set_alpha(1.5, 0.0); }), "alpha"), "alpha 1.5 refused");
  expect(contains(refusal([&] { ramp.set_alpha(0.5, -1.0); }), "ramp_s"), "ramp -1 refused");

  // New settings between periods keep the state; a lower limit takes effect at once, the
  // magnitude winning over the rate.
  ForceLaw limited = law_named("ffcm");
  const double before = settle(limited, -0.3, 500);
  const double integral = limited.integral();
  LawSettings tighter = limited.settings();
  tighter.torque_limit = 0.5 * std::fabs(before);
  limited.set_settings(tighter);
  expect(limited.integral() == integral, "set_settings keeps the integral");
  const double tau = limited.step(-0.3, 0.0, 15.0, 1e-3);
  expect(std::fabs(tau) <= tighter.torque_limit, "a lowered torque limit holds at once");
  expect(limited.saturated(), "and says so (saturated)");
  // A torque held after a fault obeys a limit lowered meanwhile.
  for (int k = 0; k < 300; ++k) limited.step(-0.3, 0.0, 15.0, 1e-3);  // a frozen reading
  expect(limited.mode() != Mode::normal, "a frozen reading is a fault");
  LawSettings tiny = limited.settings();
  tiny.torque_limit = 0.1;
  limited.set_settings(tiny);
  expect(std::fabs(limited.step(-0.3, 0.0, 15.0, 1e-3)) <= 0.1,
         "a held torque obeys a lowered limit");
}

// Allocation: every 1-DoF law's step, counted (malloc) and with Eigen's run-time check.
void allocation_checks() {
  LawSettings partial;
  partial.partial = true;
  std::vector<ForceLaw> laws;
  for (const char *name : {"transparent", "bc", "fftf", "ffcm", "ffdyn"}) {
    laws.push_back(law_named(name));
  }
  laws.push_back(law_named("bc", partial));
  const long before = allocations;
  counting = true;
  Eigen::internal::set_is_malloc_allowed(false);
  bool bounded = true;
  for (ForceLaw &law : laws) {
    for (int k = 0; k < 3000; ++k) {
      const double q = -0.4 + 0.3 * std::sin(2e-3 * k), dq = 0.6 * std::cos(2e-3 * k);
      const double F = k % 997 == 0 ? kNaN : 15.0 + 0.01 * (k % 5);
      const double tau = law.step(q, k % 1499 == 0 ? 1e300 : dq, F, k % 1201 ? 1e-3 : 0.0);
      bounded = bounded && std::isfinite(tau) && std::fabs(tau) <= law.settings().torque_limit;
    }
    law.set_alpha(0.3, 0.05);
    law.step(-0.3, 0.0, 12.0, 1e-3);
    law.reset_bumpless();
    law.reset();
  }
  Eigen::internal::set_is_malloc_allowed(true);
  counting = false;
  expect(bounded, "every 1-DoF torque finite and within the limit");
  expect(allocations == before,
         "the 1-DoF laws allocated " + std::to_string(allocations - before) + " times");
}

std::string arm_file(const char *method) {
  const std::string m = method;
  if (m == "equilibrium") {
    return R"({"kind": "arm_weight", "method": "equilibrium", "support": {"forearm": 0.7},
               "support_N": {"upper_arm": 11.0, "forearm": 7.5}})";
  }
  return R"({"kind": "arm_weight", "method": ")" + m + R"(", "support": {"upper_arm": 0.8},
        "segments": {"upper_arm": {"mass_kg": 2.1, "com_cuff_m": [0.02, 0.01, -0.05]},
                     "forearm": {"mass_kg": 1.6, "com_cuff_m": [0.05, -0.006, -0.04]}}})";
}

// Rows "aw_arm_law_step with NULL wrenches writes nothing", "the Equilibrium arm torque
// heap-allocates", "the arm law's limits fixed at 30 N m, above the URDF's pronation effort".
void arm_checks(const std::string &urdf, const std::array<std::string, 2> &cuffs) {
  const int nq = armweight::ArmModel(urdf, cuffs, arm_file("full")).nq();
  const std::size_t n = static_cast<std::size_t>(nq);
  // The elbow (joint 3) in [0, 2.4] rad, the others in [-1.6, 1.6] (armin5.urdf).
  std::vector<double> q = {0.2, -0.3, 0.1, 1.2, 0.4}, dq(n, 0.0), w(12, 1.0), tau(n);

  for (const char *method : {"average", "full", "equilibrium"}) {
    const std::string file = arm_file(method);
    armweight::ArmModel model(urdf, cuffs, file);
    armweight::ArmData data(model);
    ArmLawSettings settings;
    settings.feedback = false;
    ArmLaw feedforward(urdf, cuffs, file, settings);
    settings.feedback = true;
    ArmLaw bc(urdf, cuffs, file, settings);
    // Per-joint limits default to the URDF's effort limits under the 30 N m cap.
    const double effort[5] = {30.0, 30.0, 30.0, 30.0, 10.0};
    for (int j = 0; j < nq; ++j) {
      expect(bc.supervisor().torque_limit(j) == effort[j],
             "joint " + std::to_string(j) + "'s limit is min(30, URDF effort)");
    }
    const long before = allocations;
    bool finite = true;
    counting = true;
    Eigen::internal::set_is_malloc_allowed(false);
    for (int k = 0; k < 500; ++k) {
      std::vector<double> &qk = q;
      qk[0] = 0.2 + 0.1 * std::sin(1e-2 * k);
      armweight::arm_torque(model, data, qk.data(), tau.data());
      feedforward.step(qk.data(), dq.data(), w.data(), 1e-3, tau.data());
      bc.step(qk.data(), dq.data(), w.data(), 1e-3, tau.data());
      for (double t : tau) finite = finite && std::isfinite(t);
    }
    bc.set_alpha(0.5, 0.1);
    bc.step(q.data(), dq.data(), w.data(), 1e-3, tau.data());
    bc.reset_bumpless();
    Eigen::internal::set_is_malloc_allowed(true);
    counting = false;
    expect(finite, std::string(method) + ": arm torques finite");
    expect(allocations == before, std::string(method) + ": arm torque and arm laws allocated " +
                                      std::to_string(allocations - before) + " times");
    expect(feedforward.mode() == Mode::normal && bc.mode() == Mode::normal,
           std::string(method) + ": the laws stay normal on plausible inputs");

    // NULL wrenches: bc faults and still writes every torque; feedforward needs none.
    std::fill(tau.begin(), tau.end(), 999.0);
    bc.step(q.data(), dq.data(), nullptr, 1e-3, tau.data());
    bool written = true;
    for (int j = 0; j < nq; ++j) written = written && tau[static_cast<std::size_t>(j)] ==
                                                          bc.supervisor().last(j);
    expect(written && bc.mode() == Mode::holding && bc.reason() == Reason::missing_input,
           "NULL wrenches: bc holds its last torques and writes them");
    std::fill(tau.begin(), tau.end(), 999.0);
    feedforward.step(q.data(), dq.data(), nullptr, 1e-3, tau.data());
    expect(feedforward.mode() == Mode::normal && tau[0] != 999.0,
           "NULL wrenches: feedforward runs on J's model alone");
    std::fill(tau.begin(), tau.end(), 999.0);
    bc.step(nullptr, dq.data(), w.data(), 1e-3, tau.data());
    expect(tau[0] == bc.supervisor().last(0) && bc.reason() == Reason::missing_input,
           "NULL q: written, a fault");
    // A joint outside its URDF range (the elbow below 0 rad) is a fault of its own.
    ArmLaw range(urdf, cuffs, file, settings);
    std::vector<double> bent = q;
    bent[3] = -0.5;
    range.step(bent.data(), dq.data(), w.data(), 1e-3, tau.data());
    expect(range.reason() == Reason::joint_range, "the elbow at -0.5 rad is out of range");
    // A bad period ramps the arm law to zero too, on the nominal period.
    ArmLaw ramp(urdf, cuffs, file, settings);
    for (int k = 0; k < 200; ++k) ramp.step(q.data(), dq.data(), w.data(), 1e-3, tau.data());
    for (int k = 0; k < 1000; ++k) ramp.step(q.data(), dq.data(), w.data(), kNaN, tau.data());
    bool zero = ramp.mode() == Mode::fallback;
    for (double t : tau) zero = zero && t == 0.0;
    expect(zero, std::string(method) + ": a NaN period held ends at zero torque");
  }
  // Run-time: a lowered torque limit per joint holds at the next period.
  ArmLaw law(urdf, cuffs, arm_file("full"), ArmLawSettings());
  for (int k = 0; k < 300; ++k) law.step(q.data(), dq.data(), w.data(), 1e-3, tau.data());
  std::vector<double> tiny(n, 0.05);
  law.set_joint_limits(tiny.data(), nullptr, nullptr);
  law.step(q.data(), dq.data(), w.data(), 1e-3, tau.data());
  bool within = true;
  for (double t : tau) within = within && std::fabs(t) <= 0.05;
  expect(within, "set_joint_limits holds at the next period");
}

// FFDYN's inertia term runs on the derivative smoothed at the file's cutoff (8 Hz), not on a
// raw difference: against FFCM with the same lines, the law adds l (1 + k_p / l) K_a a, with a
// from SmoothDerivative(8 Hz) of dq (itself checked against a ramp's slope in test_law.cpp).
void ffdyn_smoothing_checks() {
  const std::string lines = R"("fftf": {"slope": 0.2, "intercept_N": 0.4},
                               "ffcm": {"slope_N_rad": -1.7, "intercept_N": 0.8})";
  const std::string ffcm_file = R"({"kind": "feedforward", )" + lines + "}";
  const std::string ffdyn_file = R"({"kind": "feedforward", )" + lines + R"(,
      "ffdyn": {"intercept_N": 0.0, "slope_N_rad": 0.0, "accel_Ns2_rad": 0.05, "rate_s": 0.0,
                "cutoff_hz": 8.0, "kp": 0.3}})";
  LawSettings open;
  open.rate_limit = 1e6;
  ForceLaw ffcm = armweight::make_law("ffcm", kParams, kRobot, ffcm_file, open);
  ForceLaw ffdyn = armweight::make_law("ffdyn", kParams, kRobot, ffdyn_file, open);
  armweight::SmoothDerivative smooth(8.0);
  const double gain = 0.18 * (1.0 + 0.3 / 0.18);
  double worst = 0.0;
  for (int k = 0; k < 3000; ++k) {
    const double t = k * 1e-3, q = -0.4 + 0.3 * std::sin(3.0 * t), dq = 0.9 * std::cos(3.0 * t);
    const double F = 0.9 * ffcm.support().force(q) + 0.05 * ((k * 7) % 11);
    const double added = ffdyn.step(q, dq, F, 1e-3) - ffcm.step(q, dq, F, 1e-3);
    worst = std::max(worst, std::fabs(added - gain * 0.05 * smooth.step(dq, 1e-3)));
  }
  expect(worst < 1e-9, "FFDYN's term on the 8 Hz smoothed acceleration, off by " +
                           std::to_string(worst) + " N m");
}

// Rows "schema_version 99, l_m 300 (mm), bc given a feedforward file: accepted".
void file_checks() {
  const LawSettings s;
  const std::string v99 = R"({"kind": "sagittal_weight", "schema_version": 99, "m_eq_kg": 1.9,
                              "phi_rad": 0.2, "l_m": 0.18})";
  expect(contains(refusal([&] { armweight::make_law("bc", v99, kRobot, "", s); }),
                  "schema_version 99"),
         "schema_version 99 refused");
  const std::string mm = R"({"kind": "sagittal_weight", "schema_version": 1, "m_eq_kg": 1.9,
                             "phi_rad": 0.2, "l_m": 300})";
  expect(contains(refusal([&] { armweight::make_law("bc", mm, kRobot, "", s); }), "metres"),
         "l_m = 300 refused as not metres");
  expect(contains(refusal([&] { armweight::make_law("bc", kParams, kRobot, kFF, s); }),
                  "takes no feedforward"),
         "bc given a feedforward file refused");
  expect(contains(refusal([&] { armweight::make_law("transparent", kParams, kRobot, "", s); }),
                  "takes no weight parameters"),
         "transparent given a weight file refused");
  const std::string negative = R"({"kind": "arm_weight", "method": "full",
        "segments": {"upper_arm": {"mass_kg": -2.1, "com_cuff_m": [0.02, 0.01, -0.05]},
                     "forearm": {"mass_kg": 1.6, "com_cuff_m": [0.05, -0.006, -0.04]}}})";
  expect(contains(refusal([&] { armweight::ArmModel("x.urdf", {"a", "b"}, negative); }),
                  "mass_kg = -2.1"),
         "a negative mass refused, naming it");
}

}  // namespace

int main(int argc, char **argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s URDF CUFF_UA CUFF_FA\n", argv[0]);
    return 2;
  }
  // The counting allocator sees a malloc (Eigen's way) and an operator new: the checks below
  // that find none are not vacuous.
  const long before = allocations;
  counting = true;
  void *block = std::malloc(64);
  std::vector<double> *vector = new std::vector<double>(8, 1.0);
  counting = false;
  expect(allocations - before >= 3, "the counting allocator counts malloc and new");
  delete vector;
  std::free(block);
  settings_checks();
  period_checks();
  joint_range_checks();
  run_time_checks();
  allocation_checks();
  arm_checks(argv[1], {argv[2], argv[3]});
  file_checks();
  ffdyn_smoothing_checks();
  std::printf("%d safety checks; %d failures\n", checks, failures);
  return failures == 0 ? 0 : 1;
}
