// The laws of V section 2.2 and their safety; see law.hpp. The arithmetic follows the order of
// the operations of the Python reference (tests/data/law_vectors) so that both agree to 1e-12.
#include "armweight/law.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace armweight {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kPi = 3.14159265358979323846;

void require_finite(const char *what, const char *name, double value) {
  if (!std::isfinite(value)) {
    throw std::invalid_argument(std::string(what) + ": " + name + " = " + shortest(value) +
                                " is not a finite number");
  }
}

}  // namespace

double SupportModel::phi(double q) const noexcept {
  double value = 0.0;
  for (std::size_t k = phi_terms; k-- > 0;) value = value * q + phi_poly_rad[k];
  return value;
}

double SupportModel::force(double q) const noexcept {
  // V(7) written as m_eq g (cos q - tan phi sin q): no division by cos phi at the poles.
  return m_eq_kg * g * (std::cos(q) - std::tan(phi(q)) * std::sin(q));
}

double RobotCompensation::torque(double q, double dq, double ddq) const noexcept {
  // V(14); tanh is a smooth sign: sign(dq) would chatter on a noisy velocity.
  return inertia_kgm2 * ddq + gravity_cos_Nm * std::cos(q) + gravity_sin_Nm * std::sin(q) +
         coulomb_Nm * std::tanh(dq / coulomb_velocity_rad_s) + viscous_Nms_rad * dq;
}

SmoothDerivative::SmoothDerivative(double cutoff_hz) noexcept
    : tau_s_(cutoff_hz > 0 ? 1.0 / (2.0 * kPi * cutoff_hz) : 0.0) {}

double SmoothDerivative::step(double x, double dt) noexcept {
  const double difference = has_previous_ ? (x - previous_) / dt : 0.0;
  previous_ = x;
  has_previous_ = true;
  const double gain = dt / (tau_s_ + dt);
  first_ += gain * (difference - first_);
  second_ += gain * (first_ - second_);
  return second_;
}

void SmoothDerivative::reset() noexcept {
  first_ = 0.0;
  second_ = 0.0;
  restart();
}

void SmoothDerivative::restart() noexcept { has_previous_ = false; }

SafetySettings LawSettings::safety() const noexcept {
  SafetySettings s;
  s.period_s = period_s;
  s.period_ratio = period_ratio;
  s.rate_limit = rate_limit;
  s.max_speed = max_speed;
  s.stuck_samples = stuck_samples;
  s.hold_samples = hold_samples;
  s.fallback = fallback;
  return s;
}

void validate(const LawSettings &s) {
  const char *w = "settings";
  require(0.0 <= s.alpha && s.alpha <= 1.0, w, "alpha", s.alpha,
          "in [0, 1] (the support level of V(12); 1 = full weight support)");
  require(std::isfinite(s.lever_m) && s.lever_m <= 2.0, w, "lever_m", s.lever_m,
          "a lever arm in [0, 2] m, or < 0 for the weight model's l_m");
  require(std::isfinite(s.kp) && s.kp >= 0, w, "kp", s.kp, "a finite gain >= 0 [N m/N]");
  require(std::isfinite(s.ki) && s.ki >= 0, w, "ki", s.ki, "a finite gain >= 0 [N m/(N s)]");
  require(std::isfinite(s.torque_limit) && s.torque_limit > 0, w, "torque_limit",
          s.torque_limit, "a finite number > 0 [N m]");
  require(std::isfinite(s.force_range) && s.force_range > 0, w, "force_range", s.force_range,
          "a finite number > 0 [N]");
  validate(s.safety(), w);
  require(std::isfinite(s.q_min_rad) && s.q_min_rad >= -kPi, w, "q_min_rad", s.q_min_rad,
          "a finite angle >= -pi [rad]");
  require(std::isfinite(s.q_max_rad) && s.q_max_rad <= kPi && s.q_max_rad > s.q_min_rad, w,
          "q_max_rad", s.q_max_rad, "a finite angle <= pi, above q_min_rad [rad]");
  if (s.partial) {
    require(std::isfinite(s.partial_speed_rad_s) && s.partial_speed_rad_s > 0, w,
            "partial_speed_rad_s", s.partial_speed_rad_s, "a finite speed > 0 [rad/s]");
    require(0.0 <= s.partial_floor && s.partial_floor <= 1.0, w, "partial_floor",
            s.partial_floor, "a share in [0, 1]");
    require(std::isfinite(s.partial_time_s) && s.partial_time_s >= 0, w, "partial_time_s",
            s.partial_time_s, "a finite time >= 0 [s]");
  }
}

ForceLaw::ForceLaw(const RobotCompensation &robot, const SupportModel *support,
                   const Feedforward *feedforward, const LawSettings &settings)
    : robot_(robot) {
  validate(settings);
  if (feedforward != nullptr && support == nullptr) {
    throw std::invalid_argument("feedforward terms need a weight model (PARAMS.json)");
  }
  const char *r = "robot compensation";
  require_finite(r, "inertia_kgm2", robot.inertia_kgm2);
  require_finite(r, "gravity_cos_Nm", robot.gravity_cos_Nm);
  require_finite(r, "gravity_sin_Nm", robot.gravity_sin_Nm);
  require_finite(r, "coulomb_Nm", robot.coulomb_Nm);
  require_finite(r, "viscous_Nms_rad", robot.viscous_Nms_rad);
  require_finite(r, "coulomb_velocity_rad_s", robot.coulomb_velocity_rad_s);
  if (!(robot.coulomb_velocity_rad_s > 0)) {
    throw std::invalid_argument(
        "coulomb_velocity_rad_s must be > 0 (the smooth Coulomb scale)");
  }
  if (support != nullptr) {
    const char *w = "weight model";
    if (support->phi_terms < 1 || support->phi_terms > kMaxPhiCoefficients) {
      throw std::invalid_argument("weight model: phi_poly_rad needs 1 to 8 coefficients");
    }
    require_finite(w, "m_eq_kg", support->m_eq_kg);
    for (std::size_t k = 0; k < support->phi_terms; ++k) {
      require_finite(w, "phi_poly_rad", support->phi_poly_rad[k]);
    }
    require_finite(w, "lever_m", support->lever_m);
    require_finite(w, "g", support->g);
    require_finite(w, "offset_N", support->offset_N);
    if (!(support->m_eq_kg > 0) || !(support->lever_m > 0)) {
      throw std::invalid_argument("the weight model needs m_eq_kg > 0 and lever_m > 0");
    }
    support_ = *support;
    has_support_ = true;
  }
  if (feedforward != nullptr) {
    const char *f = "feedforward terms";
    require_finite(f, "fftf_slope", feedforward->fftf_slope);
    require_finite(f, "fftf_intercept_N", feedforward->fftf_intercept_N);
    require_finite(f, "ffcm_slope_N_rad", feedforward->ffcm_slope_N_rad);
    require_finite(f, "ffcm_intercept_N", feedforward->ffcm_intercept_N);
    require_finite(f, "ffdyn_intercept_N", feedforward->ffdyn_intercept_N);
    require_finite(f, "ffdyn_slope_N_rad", feedforward->ffdyn_slope_N_rad);
    require_finite(f, "ffdyn_accel_Ns2_rad", feedforward->ffdyn_accel_Ns2_rad);
    require_finite(f, "ffdyn_rate_s", feedforward->ffdyn_rate_s);
    require_finite(f, "ffdyn_cutoff_hz", feedforward->ffdyn_cutoff_hz);
    require_finite(f, "ffdyn_kp", feedforward->ffdyn_kp);
    if (feedforward->ffdyn_cutoff_hz < 0 || feedforward->ffdyn_kp < 0) {
      throw std::invalid_argument("feedforward terms: ffdyn cutoff_hz and kp must be >= 0");
    }
    feedforward_ = *feedforward;
    has_feedforward_ = true;
  }
  apply(settings);
  if (has_feedforward_ && feedforward_.has_ffdyn()) {
    acceleration_ = SmoothDerivative(feedforward_.ffdyn_cutoff_hz);
    target_rate_ = SmoothDerivative(feedforward_.ffdyn_cutoff_hz);
  }
  alpha_ = AlphaRamp(settings.alpha);
  reset();
}

// The settings and what derives from them (the lever, FFDYN's gain, the supervisor's limits);
// validated before.
void ForceLaw::apply(const LawSettings &s) {
  const double lever = s.lever_m >= 0 ? s.lever_m : (has_support_ ? support_.lever_m : 0.0);
  const bool ffdyn = has_feedforward_ && feedforward_.has_ffdyn();
  if (ffdyn && !(lever > 0)) throw std::invalid_argument("FFDYN needs a lever arm lever_m > 0");
  supervisor_.configure(1, s.safety(), &s.torque_limit, &s.q_min_rad, &s.q_max_rad, "settings");
  settings_ = s;
  lever_ = lever;
  if (ffdyn) ffdyn_gain_ = 1.0 + feedforward_.ffdyn_kp / lever_;
}

void ForceLaw::set_settings(const LawSettings &settings) {
  validate(settings);
  const bool new_alpha = settings.alpha != settings_.alpha;
  apply(settings);
  if (new_alpha) {
    alpha_.set(settings.alpha, 0.0);
  }
}

void ForceLaw::set_alpha(double alpha, double ramp_s) {
  require(0.0 <= alpha && alpha <= 1.0, "set_alpha", "alpha", alpha,
          "in [0, 1] (the support level of V(12))");
  require(std::isfinite(ramp_s) && ramp_s >= 0, "set_alpha", "ramp_s", ramp_s,
          "a finite duration >= 0 [s]");
  settings_.alpha = alpha;
  alpha_.set(alpha, ramp_s);
}

void ForceLaw::reset() noexcept {
  reset_bumpless();
  supervisor_.reset(false);
}

void ForceLaw::reset_bumpless() noexcept {
  supervisor_.reset(true);
  integral_ = 0.0;
  last_target_ = kNaN;
  share_ = 1.0;
  moving_down_ = false;
  acceleration_.reset();
  target_rate_.reset();
}

double ForceLaw::target_force(double q) const noexcept {
  return has_support_ ? alpha_.now() * support_.force(q) : 0.0;
}

double ForceLaw::fallback_target(double q, double dq) const noexcept {
  // The transparent fallback keeps the robot's own gravity compensation (V(14) at rest): it
  // neither drops nor pushes. Bounded by |a| + |b| at any finite angle; zero without one.
  if (settings_.fallback == Fallback::zero || !(std::isfinite(q) && std::isfinite(dq))) {
    return 0.0;
  }
  return robot_.torque(q, 0.0);
}

double ForceLaw::fault(Reason why, double q, double dq, double dt) noexcept {
  // FFDYN's derivatives start afresh after a fault: a faulty sample must leave nothing in
  // their state (a glitch of dq would otherwise drive the torque for seconds).
  acceleration_.reset();
  target_rate_.reset();
  const double target = fallback_target(q, dq);
  double tau = 0.0;
  supervisor_.fault(why, &target, dt, &tau);
  return tau;
}

double ForceLaw::step(double q, double dq, double F, double dt) noexcept {
  double tau = 0.0;
  if (supervisor_.mode() == Mode::fallback) {
    const double target = fallback_target(q, dq);
    supervisor_.fall_back(&target, dt, &tau);
    return tau;
  }
  const MotionCheck check = supervisor_.inspect(&q, &dq, dt);
  if (!(check.finite && std::isfinite(F))) return fault(Reason::non_finite_input, q, dq, dt);
  if (!check.period) return fault(Reason::invalid_period, q, dq, dt);
  if (std::fabs(F) >= settings_.force_range) {  // a saturated sensor reads exactly its range
    return fault(Reason::force_range, q, dq, dt);
  }
  if (!check.in_range) return fault(Reason::joint_range, q, dq, dt);
  if (check.jump) return fault(Reason::angle_jump, q, dq, dt);
  if (check.fast) return fault(Reason::speed_range, q, dq, dt);
  if (supervisor_.frozen(&F, 1)) return fault(Reason::force_frozen, q, dq, dt);

  alpha_.advance(dt);  // a set_alpha ramp, on normal periods
  if (settings_.partial) {
    // Hysteresis on the measured speed (the acceleration is too noisy to use, V): down below
    // -v, back up above -v/2; then a first-order lag towards the wanted share.
    if (dq < -settings_.partial_speed_rad_s) {
      moving_down_ = true;
    } else if (dq > -0.5 * settings_.partial_speed_rad_s) {
      moving_down_ = false;
    }
    const double wanted = moving_down_ ? settings_.partial_floor : 1.0;
    share_ += dt / (settings_.partial_time_s + dt) * (wanted - share_);
  }
  const double F_model = target_force(q);
  const double F_hat = share_ * F_model;
  // The user's force: the reading without the sensor's identified offset (0 when tared). The
  // range and frozen-sensor tests above stay on the raw reading, which is what saturates.
  const double F_user = has_support_ ? F - support_.offset_N : F;
  const double error = F_hat - F_user;
  double torque = robot_.torque(q, dq) + settings_.kp * error;
  if (has_feedforward_) {
    const Feedforward &ff = feedforward_;
    torque += lever_ * (ff.fftf_slope * F_hat + ff.fftf_intercept_N +
                        ff.ffcm_slope_N_rad * q + ff.ffcm_intercept_N);
    if (ff.has_ffdyn()) {
      // The derivatives run on every normal period; F^ without the partial share, whose
      // switch is no movement of the arm.
      const double acceleration = acceleration_.step(dq, dt);
      const double target_rate = target_rate_.step(F_model, dt);
      torque += lever_ * ffdyn_gain_ *
                (ff.ffdyn_intercept_N + ff.ffdyn_slope_N_rad * q +
                 ff.ffdyn_accel_Ns2_rad * acceleration + ff.ffdyn_rate_s * target_rate);
    }
  }
  const double increment = error * dt;
  const double wanted = torque + settings_.ki * (integral_ + increment);
  if (!std::isfinite(wanted)) return fault(Reason::non_finite_output, q, dq, dt);
  last_target_ = F_hat;
  supervisor_.pass(&wanted, dt, &tau);
  if (Supervisor::keep_increment(wanted, tau, increment)) integral_ += increment;
  return tau;
}

bool is_law_name(const std::string &name) noexcept {
  return name == "transparent" || name == "bc" || name == "fftf" || name == "ffcm" ||
         name == "ffdyn";
}

const char *version() noexcept { return ARMWEIGHT_VERSION; }

}  // namespace armweight
