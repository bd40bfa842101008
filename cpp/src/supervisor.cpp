// The one safety supervisor of every law; see supervisor.hpp. Its arithmetic follows the order
// of the operations of the Python reference laws (tests/data/law_vectors) so that the laws
// built on it agree with them to 1e-12.
#include "armweight/supervisor.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace armweight {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// How much of the fault count one good period removes: faults more frequent than about one in
// eleven periods, sustained, lead to the fallback; a rare glitch does not.
constexpr double kFaultLeak = 0.1;

// Python's min and max: the first argument unless the second is strictly smaller (larger).
inline double py_min(double a, double b) noexcept { return b < a ? b : a; }
inline double py_max(double a, double b) noexcept { return b > a ? b : a; }

}  // namespace

std::string shortest(double value) {
  if (std::isnan(value)) return "nan";
  if (std::isinf(value)) return value > 0 ? "inf" : "-inf";
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

void require(bool ok, const char *where, const char *name, double value, const char *rule) {
  if (!ok) {
    throw std::invalid_argument(std::string(where) + "." + name + " = " + shortest(value) +
                                ": must be " + rule);
  }
}

void validate(const SafetySettings &s, const char *where) {
  require(std::isfinite(s.period_s) && s.period_s > 0 && s.period_s <= 1.0, where, "period_s",
          s.period_s, "the nominal control period, in (0, 1] s");
  require(std::isfinite(s.period_ratio) && s.period_ratio >= 1.0, where, "period_ratio",
          s.period_ratio, "a finite ratio >= 1 (the accepted spread of dt around period_s)");
  require(std::isfinite(s.rate_limit) && s.rate_limit > 0, where, "rate_limit", s.rate_limit,
          "a finite number > 0 [N m/s]");
  require(std::isfinite(s.max_speed) && s.max_speed > 0, where, "max_speed", s.max_speed,
          "a finite number > 0 [rad/s]");
  require(s.stuck_samples >= 0, where, "stuck_samples", s.stuck_samples, ">= 0 (0: no check)");
  require(s.hold_samples >= 0, where, "hold_samples", s.hold_samples, ">= 0 periods");
  require(s.fallback == Fallback::zero || s.fallback == Fallback::transparent, where,
          "fallback", static_cast<double>(s.fallback), "0 (zero) or 1 (transparent)");
}

const char *reason_text(Reason reason) noexcept {
  switch (reason) {
    case Reason::none: return "";
    case Reason::non_finite_input: return "non-finite input";
    case Reason::force_range: return "force at or beyond the sensor range";
    case Reason::angle_jump: return "angle jump beyond the joint's speed";
    case Reason::force_frozen: return "force reading frozen";
    case Reason::non_finite_output: return "non-finite output";
    case Reason::invalid_period: return "control period not finite or far from the nominal period";
    case Reason::speed_range: return "velocity beyond the joint's speed";
    case Reason::joint_range: return "joint angle outside the joint's range";
    case Reason::missing_input: return "an input buffer is missing (NULL)";
  }
  return "";
}

const char *mode_text(Mode mode) noexcept {
  switch (mode) {
    case Mode::normal: return "normal";
    case Mode::holding: return "holding";
    case Mode::fallback: return "fallback";
  }
  return "normal";
}

void Supervisor::configure(int joints, const SafetySettings &settings,
                           const double *torque_limit, const double *q_min, const double *q_max,
                           const char *where) {
  if (joints < 1 || joints > kMaxJoints) {
    throw std::invalid_argument(std::string(where) + ": " + std::to_string(joints) +
                                " joints; a law supervises 1 to " + std::to_string(kMaxJoints));
  }
  validate(settings, where);
  for (int j = 0; j < joints; ++j) {
    require(std::isfinite(torque_limit[j]) && torque_limit[j] > 0, where, "torque_limit",
            torque_limit[j], "a finite number > 0 [N m]");
    require(std::isfinite(q_min[j]) && std::isfinite(q_max[j]) && q_min[j] < q_max[j], where,
            "q_min_rad", q_min[j], "finite and below a finite q_max_rad [rad]");
  }
  const bool first = joints_ == 0;
  if (!first && joints != joints_) {
    throw std::invalid_argument(std::string(where) + ": the number of joints cannot change");
  }
  settings_ = settings;
  joints_ = joints;
  for (std::size_t j = 0; j < static_cast<std::size_t>(joints); ++j) {
    limit_[j] = torque_limit[j];
    q_min_[j] = q_min[j];
    q_max_[j] = q_max[j];
    // A limit lowered at run time holds at once, for a held torque too.
    last_[j] = py_min(py_max(last_[j], -limit_[j]), limit_[j]);
  }
  if (first) reset(false);
}

bool Supervisor::valid_period(double dt) const noexcept {
  const double nominal = settings_.period_s, ratio = settings_.period_ratio;
  return std::isfinite(dt) && dt >= nominal / ratio && dt <= nominal * ratio;
}

double Supervisor::ramp_period(double dt) const noexcept {
  return valid_period(dt) ? dt : settings_.period_s;
}

MotionCheck Supervisor::inspect(const double *q, const double *dq, double dt) noexcept {
  MotionCheck check;
  check.period = valid_period(dt);
  if (q == nullptr || dq == nullptr) {
    check.finite = false;
    return check;
  }
  for (std::size_t j = 0; j < static_cast<std::size_t>(joints_); ++j) {
    const bool q_ok = std::isfinite(q[j]);
    check.finite = check.finite && q_ok && std::isfinite(dq[j]);
    if (!q_ok) continue;
    // The previous angle is NaN after a reset: no jump test on the first angle.
    if (check.period && q_prev_[j] == q_prev_[j] &&
        std::fabs(q[j] - q_prev_[j]) > settings_.max_speed * dt) {
      check.jump = true;
    }
    q_prev_[j] = q[j];  // the reference for the next jump test, whatever else failed
    check.in_range = check.in_range && q_min_[j] <= q[j] && q[j] <= q_max_[j];
    check.fast = check.fast || std::fabs(dq[j]) > settings_.max_speed;
  }
  return check;
}

bool Supervisor::frozen(const double *readings, int count) noexcept {
  const std::size_t n = count < 0 ? 0 : (count > 12 ? 12 : static_cast<std::size_t>(count));
  bool same = n > 0;
  for (std::size_t k = 0; k < n; ++k) {
    same = same && readings[k] == readings_prev_[k];
    readings_prev_[k] = readings[k];
  }
  same_ = same ? same_ + 1 : 0;
  return settings_.stuck_samples != 0 && same_ >= settings_.stuck_samples;
}

void Supervisor::limit(const double *wanted, double period, double *out) noexcept {
  const double step = settings_.rate_limit * period;
  saturated_ = false;
  for (std::size_t j = 0; j < static_cast<std::size_t>(joints_); ++j) {
    const double bound = limit_[j];
    double value = py_min(py_max(wanted[j], -bound), bound);
    value = py_min(py_max(value, last_[j] - step), last_[j] + step);
    // A limit lowered at run time: the magnitude wins over the rate.
    value = py_min(py_max(value, -bound), bound);
    saturated_ = saturated_ || value != wanted[j];
    last_[j] = value;
    out[j] = value;
  }
}

bool Supervisor::pass(const double *wanted, double dt, double *out) noexcept {
  faulty_ = py_max(0.0, faulty_ - kFaultLeak);
  mode_ = Mode::normal;
  reason_ = Reason::none;
  limit(wanted, ramp_period(dt), out);
  return saturated_;
}

void Supervisor::fault(Reason why, const double *fallback_target, double dt,
                       double *out) noexcept {
  faulty_ += 1.0;
  saturated_ = false;
  reason_ = why;
  if (faulty_ <= settings_.hold_samples) {
    mode_ = Mode::holding;
    for (std::size_t j = 0; j < static_cast<std::size_t>(joints_); ++j) out[j] = last_[j];
    return;
  }
  mode_ = Mode::fallback;
  fall_back(fallback_target, dt, out);
}

void Supervisor::fall_back(const double *fallback_target, double dt, double *out) noexcept {
  static constexpr Joints kZero{};
  limit(fallback_target != nullptr ? fallback_target : kZero.data(), ramp_period(dt), out);
}

void Supervisor::reset(bool bumpless) noexcept {
  if (!bumpless) last_.fill(0.0);
  q_prev_.fill(kNaN);
  readings_prev_.fill(kNaN);
  same_ = 0;
  faulty_ = 0.0;
  mode_ = Mode::normal;
  reason_ = Reason::none;
  saturated_ = false;
}

}  // namespace armweight
