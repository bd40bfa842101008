// armweight native core: the one safety supervisor every law uses (ForceLaw, ArmLaw).
//
// A law computes the torques it wants; the supervisor decides what reaches the motors. It
// checks the inputs a device sends (finite, a plausible period, the joint range, the joint's
// speed), counts faults, holds the last safe torques after a fault, falls back after a
// sustained one, limits every torque in magnitude and in rate, and says why it left its normal
// mode. One implementation, so that the 1-DoF and the multi-DoF laws cannot drift apart.
//
// Everything it needs is sized at configure(): no member of the real-time path allocates,
// throws or takes a lock.
#ifndef ARMWEIGHT_SUPERVISOR_HPP
#define ARMWEIGHT_SUPERVISOR_HPP

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

namespace armweight {

//! Most joints a law supervises (a bilateral upper-limb exoskeleton has 14).
constexpr int kMaxJoints = 32;

//! What a law does after a sustained fault. zero: no torque; transparent: the robot's own
//! compensation only (V(14) without inertia for the 1-DoF laws; for the arm law, whose torques
//! add to the robot's gravity compensation, the two are the same: zero added torque).
enum class Fallback { zero = 0, transparent = 1 };
//! The law's mode after a step.
enum class Mode { normal = 0, holding = 1, fallback = 2 };
//! Why the law left its normal mode (none in normal mode). The values are the C ABI's
//! AW_REASON_* codes: append only.
enum class Reason {
  none = 0,
  non_finite_input = 1,
  force_range = 2,
  angle_jump = 3,
  force_frozen = 4,
  non_finite_output = 5,
  invalid_period = 6,
  speed_range = 7,
  joint_range = 8,
  missing_input = 9,
};
//! A reason as the one line the APIs show ("" for Reason::none).
const char *reason_text(Reason reason) noexcept;
//! A mode as "normal", "holding" or "fallback".
const char *mode_text(Mode mode) noexcept;

//! The safety settings every law shares, per joint where it says so.
struct SafetySettings {
  double period_s = 1e-3;     //!< nominal control period [s]
  //! A period dt outside [period_s / period_ratio, period_s * period_ratio] is a fault [-].
  double period_ratio = 4.0;
  double rate_limit = 2000.0;  //!< |d tau_j / dt| limit [N m/s]
  double max_speed = 20.0;     //!< largest plausible |dq_j|, and |q_j jump| / dt [rad/s]
  int stuck_samples = 250;     //!< identical sensor readings meaning a frozen sensor (0: off)
  int hold_samples = 50;       //!< periods the last safe torques are held after a fault
  Fallback fallback = Fallback::zero;
};

//! Throws std::invalid_argument naming the field ("<where>.<field> = <value>: <rule>") unless
//! every setting is finite and in its range.
void validate(const SafetySettings &settings, const char *where);
//! The one-line refusal of a setting: throws "<where>.<name> = <value>: must be <rule>" unless
//! ok (a NaN fails every comparison, so `ok` must be written as a test that NaN fails).
void require(bool ok, const char *where, const char *name, double value, const char *rule);

//! The outcome of the input checks of one period (MotionCheck::ok() when all hold).
struct MotionCheck {
  bool finite = true;     //!< every q_j and dq_j finite (and present)
  bool period = true;     //!< dt finite and within the period ratio of the nominal period
  bool in_range = true;   //!< every q_j within [q_min_j, q_max_j]
  bool jump = false;      //!< some |q_j - q_j,prev| > max_speed dt
  bool fast = false;      //!< some |dq_j| > max_speed
};

//! The safety of one law over n joints (ForceLaw: 1, ArmLaw: the robot's).
class Supervisor {
 public:
  Supervisor() = default;
  //! joints in [1, kMaxJoints]; torque_limit, q_min and q_max hold one value per joint [N m,
  //! rad]. Throws std::invalid_argument (one line naming the field) for unusable values. Keeps
  //! the current torques (a run-time change of settings is bumpless).
  void configure(int joints, const SafetySettings &settings, const double *torque_limit,
                 const double *q_min, const double *q_max, const char *where);

  //! The checks of the joints' inputs for this period; updates the references of the jump
  //! test with every finite q_j, whatever else failed. q or dq may be null (then not finite).
  MotionCheck inspect(const double *q, const double *dq, double dt) noexcept;
  //! True once the readings (count values) have equalled the previous checked readings for
  //! stuck_samples periods in a row; call it only once the other checks passed.
  bool frozen(const double *readings, int count) noexcept;

  //! A normal period: the fault count leaks away, the mode is normal and wanted (n torques,
  //! finite) is limited into out. Returns whether a torque was clipped.
  bool pass(const double *wanted, double dt, double *out) noexcept;
  //! A fault: hold the last torques for hold_samples (counted, with the leak of pass), then
  //! fall back, ramping towards fallback_target (n torques; null: zero) at the rate limit.
  void fault(Reason why, const double *fallback_target, double dt, double *out) noexcept;
  //! A period in fallback (kept until reset): ramp towards fallback_target (null: zero).
  void fall_back(const double *fallback_target, double dt, double *out) noexcept;
  //! Clear the fault state and the input history. bumpless: the rate limiter starts from the
  //! torques commanded last; otherwise from zero.
  void reset(bool bumpless) noexcept;

  //! Anti-windup: keep an integral's increment only if the output followed the wanted torque,
  //! or if the increment pulls the output back from the limit it is pressed against.
  static bool keep_increment(double wanted, double output, double increment) noexcept {
    return output == wanted || (wanted - output) * increment < 0;
  }
  //! The period a ramp runs on: dt when it passes the period check, else the nominal period
  //! (a bad dt must neither freeze the fallback's ramp nor open the rate limit).
  double ramp_period(double dt) const noexcept;
  //! Whether dt passes the period check.
  bool valid_period(double dt) const noexcept;

  int joints() const noexcept { return joints_; }
  Mode mode() const noexcept { return mode_; }
  Reason reason() const noexcept { return reason_; }
  bool saturated() const noexcept { return saturated_; }
  const SafetySettings &settings() const noexcept { return settings_; }
  double last(int j) const noexcept { return last_[static_cast<std::size_t>(j)]; }
  const double *last_torques() const noexcept { return last_.data(); }
  double torque_limit(int j) const noexcept { return limit_[static_cast<std::size_t>(j)]; }
  double q_min(int j) const noexcept { return q_min_[static_cast<std::size_t>(j)]; }
  double q_max(int j) const noexcept { return q_max_[static_cast<std::size_t>(j)]; }

 private:
  void limit(const double *wanted, double period, double *out) noexcept;

  using Joints = std::array<double, kMaxJoints>;
  SafetySettings settings_;
  int joints_ = 0;
  Joints limit_{}, q_min_{}, q_max_{};
  // State.
  Joints last_{}, q_prev_{};
  std::array<double, 12> readings_prev_{};
  long same_ = 0;
  double faulty_ = 0.0;
  Mode mode_ = Mode::normal;
  Reason reason_ = Reason::none;
  bool saturated_ = false;
};

//! A support level alpha that moves linearly to its goal on normal periods: set_alpha's ramp,
//! one implementation for every law. Allocates nothing, throws nothing.
class AlphaRamp {
 public:
  explicit AlphaRamp(double alpha = 1.0) noexcept : now_(alpha), goal_(alpha) {}
  //! Aim at goal, reached after ramp_s [s] of advance() (0: at once).
  void set(double goal, double ramp_s) noexcept {
    goal_ = goal;
    rate_ = ramp_s > 0 ? std::fabs(goal - now_) / ramp_s : 0.0;
    if (ramp_s == 0) now_ = goal;
  }
  //! One normal period of dt [s] along the ramp.
  void advance(double dt) noexcept {
    if (now_ == goal_) return;
    const double move = rate_ * dt;
    now_ = goal_ > now_ ? std::min(goal_, now_ + move) : std::max(goal_, now_ - move);
  }
  double now() const noexcept { return now_; }

 private:
  double now_, goal_, rate_ = 0.0;  // [-], [-], [1/s]
};

//! The shortest text that reads back as value ("nan", "inf" for those).
std::string shortest(double value);

}  // namespace armweight

#endif  // ARMWEIGHT_SUPERVISOR_HPP
