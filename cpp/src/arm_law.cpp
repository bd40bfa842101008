// V's force feedback per joint toward J's compensation; see ArmLaw in arm.hpp. Its safety is
// the Supervisor's (supervisor.hpp), the one every law uses.
#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "armweight/arm.hpp"

namespace armweight {

SafetySettings ArmLawSettings::safety() const noexcept {
  SafetySettings s;
  s.period_s = period_s;
  s.period_ratio = period_ratio;
  s.rate_limit = rate_limit;
  s.max_speed = max_speed;
  s.stuck_samples = stuck_samples;
  s.hold_samples = hold_samples;
  s.fallback = Fallback::zero;
  return s;
}

void validate(const ArmLawSettings &s) {
  const char *w = "arm settings";
  require(0.0 <= s.alpha && s.alpha <= 1.0, w, "alpha", s.alpha,
          "in [0, 1] (1 = full weight support)");
  require(std::isfinite(s.kp) && s.kp >= 0, w, "kp", s.kp, "a finite gain >= 0 [N m/N m]");
  require(std::isfinite(s.ki) && s.ki >= 0, w, "ki", s.ki, "a finite gain >= 0 [1/s]");
  require(std::isfinite(s.torque_limit) && s.torque_limit > 0, w, "torque_limit",
          s.torque_limit, "a finite number > 0 [N m]");
  require(std::isfinite(s.force_range) && s.force_range > 0, w, "force_range", s.force_range,
          "a finite number > 0 [N]");
  require(std::isfinite(s.range_margin_rad) && s.range_margin_rad >= 0, w, "range_margin_rad",
          s.range_margin_rad, "a finite angle >= 0 [rad]");
  validate(s.safety(), w);
}

namespace {

// Joint j's limits from the URDF and the settings: the lower of the cap and the URDF's effort
// (when it gives one), and the URDF's range widened by the margin.
void urdf_limits(const ArmModel &model, const ArmLawSettings &s, double *torque, double *low,
                 double *high) {
  for (int j = 0; j < model.nq(); ++j) {
    const double effort = model.effort_limit(j);
    torque[j] = std::isfinite(effort) && effort > 0 ? std::min(s.torque_limit, effort)
                                                    : s.torque_limit;
    low[j] = model.lower_limit(j) - s.range_margin_rad;
    high[j] = model.upper_limit(j) + s.range_margin_rad;
    if (!(std::isfinite(low[j]) && std::isfinite(high[j]) && low[j] < high[j])) {
      throw std::invalid_argument("joint " + std::to_string(j) +
                                  " of the URDF has no finite <limit lower upper>: give its "
                                  "range with set_joint_limits");
    }
  }
}

}  // namespace

ArmLaw::ArmLaw(const std::string &urdf_path, const std::array<std::string, 2> &cuff_frames,
               const std::string &arm_json, const ArmLawSettings &settings)
    : model_(urdf_path, cuff_frames, arm_json), data_(model_), settings_(settings) {
  validate(settings);
  nq_ = model_.nq();
  const std::size_t n = static_cast<std::size_t>(nq_);
  target_.assign(n, 0.0);
  carried_.assign(n, 0.0);
  integral_.assign(n, 0.0);
  wanted_.assign(n, 0.0);
  scratch_.assign(n, 0.0);
  if (nq_ > kMaxJoints) {
    throw std::invalid_argument(urdf_path + ": " + std::to_string(nq_) +
                                " joints; the arm law supervises at most " +
                                std::to_string(kMaxJoints));
  }
  std::array<double, kMaxJoints> torque{}, low{}, high{};
  try {
    urdf_limits(model_, settings, torque.data(), low.data(), high.data());
  } catch (const std::invalid_argument &e) {
    throw std::invalid_argument(urdf_path + ": " + e.what());
  }
  supervisor_.configure(nq_, settings.safety(), torque.data(), low.data(), high.data(),
                        "arm settings");
  alpha_ = AlphaRamp(settings.alpha);
  reset();
}

void ArmLaw::reset() noexcept {
  supervisor_.reset(false);
  for (double &v : integral_) v = 0.0;
}

void ArmLaw::reset_bumpless() noexcept {
  supervisor_.reset(true);
  for (double &v : integral_) v = 0.0;
}

void ArmLaw::set_alpha(double alpha, double ramp_s) {
  require(0.0 <= alpha && alpha <= 1.0, "set_alpha", "alpha", alpha, "in [0, 1]");
  require(std::isfinite(ramp_s) && ramp_s >= 0, "set_alpha", "ramp_s", ramp_s,
          "a finite duration >= 0 [s]");
  settings_.alpha = alpha;
  alpha_.set(alpha, ramp_s);
}

void ArmLaw::set_settings(const ArmLawSettings &settings) {
  validate(settings);
  if (settings.feedback != settings_.feedback) {
    throw std::invalid_argument("arm settings.feedback cannot change: build another law");
  }
  // Fixed arrays: a change of settings between periods allocates nothing.
  std::array<double, kMaxJoints> torque{}, low{}, high{};
  urdf_limits(model_, settings, torque.data(), low.data(), high.data());
  supervisor_.configure(nq_, settings.safety(), torque.data(), low.data(), high.data(),
                        "arm settings");
  if (settings.alpha != settings_.alpha) {
    alpha_.set(settings.alpha, 0.0);
  }
  settings_ = settings;
}

void ArmLaw::set_joint_limits(const double *torque_limit, const double *q_min,
                              const double *q_max) {
  std::array<double, kMaxJoints> torque{}, low{}, high{};
  for (int j = 0; j < nq_; ++j) {
    torque[static_cast<std::size_t>(j)] = torque_limit ? torque_limit[j] : supervisor_.torque_limit(j);
    low[static_cast<std::size_t>(j)] = q_min ? q_min[j] : supervisor_.q_min(j);
    high[static_cast<std::size_t>(j)] = q_max ? q_max[j] : supervisor_.q_max(j);
  }
  supervisor_.configure(nq_, settings_.safety(), torque.data(), low.data(), high.data(),
                        "joint limits");
}

void ArmLaw::fault(Reason why, double dt, double *tau) noexcept {
  supervisor_.fault(why, nullptr, dt, tau);
}

void ArmLaw::step(const double *q, const double *dq, const double *wrenches, double dt,
                  double *tau) noexcept {
  double *out = tau != nullptr ? tau : scratch_.data();
  if (supervisor_.mode() == Mode::fallback) return supervisor_.fall_back(nullptr, dt, out);
  const MotionCheck check = supervisor_.inspect(q, dq, dt);
  // The wrenches matter to bc only: J's feedforward runs without live cuff sensors.
  const bool feedback = settings_.feedback;
  if (q == nullptr || dq == nullptr || (feedback && wrenches == nullptr)) {
    return fault(Reason::missing_input, dt, out);
  }
  bool finite = check.finite, in_range = true;
  if (feedback) {
    for (std::size_t c = 0; c < 12; ++c) {
      finite = finite && std::isfinite(wrenches[c]);
      const bool force = (c % 6) < 3;
      in_range = in_range && !(force && std::fabs(wrenches[c]) >= settings_.force_range);
    }
  }
  if (!finite) return fault(Reason::non_finite_input, dt, out);
  if (!check.period) return fault(Reason::invalid_period, dt, out);
  if (!in_range) return fault(Reason::force_range, dt, out);
  if (!check.in_range) return fault(Reason::joint_range, dt, out);
  if (check.jump) return fault(Reason::angle_jump, dt, out);
  if (check.fast) return fault(Reason::speed_range, dt, out);
  if (feedback && supervisor_.frozen(wrenches, 12)) return fault(Reason::force_frozen, dt, out);

  alpha_.advance(dt);  // a set_alpha ramp, on normal periods
  // J's torque and, for bc, J(6) of the wrenches, from one pass of the kinematics.
  arm_and_cuff_torque(model_, data_, q, wrenches, target_.data(),
                      feedback ? carried_.data() : nullptr);
  for (double &v : target_) v *= alpha_.now();
  bool wanted_finite = true;
  if (feedback) {
    for (double &v : carried_) v = -v;  // the torques that carry the measured load
  }
  for (std::size_t k = 0; k < static_cast<std::size_t>(nq_); ++k) {
    double wanted = target_[k];
    if (feedback) {
      const double error = target_[k] - carried_[k];
      wanted += settings_.kp * error + settings_.ki * (integral_[k] + error * dt);
    }
    wanted_[k] = wanted;
    wanted_finite = wanted_finite && std::isfinite(wanted);
  }
  if (!wanted_finite) return fault(Reason::non_finite_output, dt, out);
  supervisor_.pass(wanted_.data(), dt, out);
  if (feedback) {
    for (std::size_t k = 0; k < static_cast<std::size_t>(nq_); ++k) {
      const double increment = (target_[k] - carried_[k]) * dt;
      if (Supervisor::keep_increment(wanted_[k], out[k], increment)) integral_[k] += increment;
    }
  }
}

}  // namespace armweight
