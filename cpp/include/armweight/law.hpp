// armweight native core: the weight-support laws of V section 2.2 with their safety.
//
// One implementation, used by devices (through the C ABI of armweight.h), by Python (the
// nanobind module armweight._core) and by the simulator. SI units and radians throughout.
//
// Structure (as Pinocchio's Model/Data): the parameters are immutable value types validated at
// construction (which may throw std::invalid_argument); ForceLaw::step and everything it calls
// allocate nothing, throw nothing and take bounded time.
#ifndef ARMWEIGHT_LAW_HPP
#define ARMWEIGHT_LAW_HPP

#include <array>
#include <cstddef>
#include <string>

#include "armweight/supervisor.hpp"

namespace armweight {

//! Standard gravity [m/s^2], as armweight.models.sagittal.STANDARD_GRAVITY.
constexpr double kStandardGravity = 9.80665;
//! Highest order + 1 of the phi_h(q) polynomial a weight model may carry.
constexpr std::size_t kMaxPhiCoefficients = 8;

//! The identified weight model a law tracks, V(7) and V(12).
struct SupportModel {
  double m_eq_kg = 0.0;  //!< equivalent mass [kg]
  //! phi_h(q) polynomial coefficients, low order first [rad, rad/rad, ...]
  std::array<double, kMaxPhiCoefficients> phi_poly_rad{};
  std::size_t phi_terms = 1;  //!< number of coefficients used (1: constant phi_h)
  double lever_m = 0.18;      //!< l of V(8): robot axis to slider [m]
  double g = kStandardGravity;  //!< gravity [m/s^2]
  //! Constant offset of the force sensor [N]: an untared sensor reads V(7) + offset_N. The law
  //! subtracts it from every reading (`armweight identify --offset`; 0 for a tared sensor).
  double offset_N = 0.0;

  //! phi_h(q) [rad], Horner's scheme.
  double phi(double q) const noexcept;
  //! V(7): m_eq g cos(q + phi_h) / cos phi_h = m_eq g (cos q - tan phi_h sin q) [N].
  double force(double q) const noexcept;
};

//! The robot-dynamics compensation of V(14) for one joint.
struct RobotCompensation {
  double inertia_kgm2 = 0.0;     //!< M, link plus reflected rotor inertia [kg m^2]
  double gravity_cos_Nm = 0.0;   //!< a of a cos q [N m]
  double gravity_sin_Nm = 0.0;   //!< b of b sin q [N m]
  double coulomb_Nm = 0.0;       //!< tau_C [N m]
  double viscous_Nms_rad = 0.0;  //!< nu [N m s/rad]
  double coulomb_velocity_rad_s = 0.02;  //!< omega_C of the smooth Coulomb zero crossing [rad/s]

  //! V(14): M ddq + a cos q + b sin q + tau_C tanh(dq / omega_C) + nu dq [N m].
  double torque(double q, double dq, double ddq = 0.0) const noexcept;
};

//! Learned feedforward terms in force units (the torque is l times them), V(15)-V(16).
struct Feedforward {
  double fftf_slope = 0.0;        //!< K_FF,tau of V(15) [N/N]
  double fftf_intercept_N = 0.0;  //!< F_FF,tau0 of V(15) [N]
  double ffcm_slope_N_rad = 0.0;  //!< K_FF,q of V(16) [N/rad]
  double ffcm_intercept_N = 0.0;  //!< F_FF,q0 of V(16) [N]
  //! FFDYN (beyond V, docs/control.md): the force deficit e = F^ - F that FFCM leaves, learned
  //! from FFCM blocks as c_0 + c_q q + K_a a + K_d dF^/dt, with a and dF^/dt smoothed by
  //! SmoothDerivative at ffdyn_cutoff_hz. The law adds l (1 + ffdyn_kp / l) times it: a
  //! proportional force loop leaves only 1 / (1 + k_p / l) of a force deficit as error.
  double ffdyn_intercept_N = 0.0;    //!< c_0 [N]
  double ffdyn_slope_N_rad = 0.0;    //!< c_q [N/rad]
  double ffdyn_accel_Ns2_rad = 0.0;  //!< K_a, on the smoothed acceleration [N s^2/rad]
  double ffdyn_rate_s = 0.0;         //!< K_d, on the smoothed rate of F^ [s]
  double ffdyn_cutoff_hz = 0.0;      //!< corner of the smoothing [Hz]; 0: no FFDYN term
  double ffdyn_kp = 0.0;  //!< k_p of the loop the deficit was observed under [N m/N]

  //! Whether the terms carry FFDYN's (ffdyn_cutoff_hz > 0).
  bool has_ffdyn() const noexcept { return ffdyn_cutoff_hz > 0; }
};

//! A derivative robust to sensor noise: the backward difference of x, low-passed by two
//! first-order stages of corner cutoff_hz (each y += dt / (tau + dt) (u - y), tau = 1 / (2 pi
//! f_c)). Used by FFDYN on dq (the acceleration V found too noisy to use raw) and on F^, and
//! by its learning on the logged dq and F^ (one implementation: armweight._core).
class SmoothDerivative {
 public:
  explicit SmoothDerivative(double cutoff_hz = 0.0) noexcept;
  //! The smoothed derivative after the sample x at period dt [units of x per s]. The first
  //! sample after construction, reset() or restart() has no difference: it counts as 0.
  double step(double x, double dt) noexcept;
  //! Zero the filter and forget the previous sample.
  void reset() noexcept;
  //! Forget the previous sample only (after a gap in the input), keeping the filter's state.
  void restart() noexcept;

 private:
  double tau_s_ = 0.0;
  double first_ = 0.0;
  double second_ = 0.0;
  double previous_ = 0.0;
  bool has_previous_ = false;
};

//! Gains, limits and safety settings of a law (defaults: armweight.control's). Every field is
//! checked by validate(LawSettings) at construction and by ForceLaw::set_settings.
struct LawSettings {
  double alpha = 1.0;            //!< support level of V(12) in [0, 1]
  double lever_m = -1.0;         //!< lever of the feedforward torque [m]; < 0: the model's
  double kp = 0.3;               //!< proportional gain [N m per N of force error]
  double ki = 0.005;             //!< integral gain [N m per N s]
  double torque_limit = 20.0;    //!< |tau| limit [N m]
  double rate_limit = 2000.0;    //!< |d tau / dt| limit [N m/s]
  double force_range = 130.0;    //!< largest plausible |F| [N]
  double max_speed = 20.0;  //!< largest plausible |dq|, and |q jump| / dt [rad/s]
  int stuck_samples = 250;       //!< identical F readings meaning a frozen sensor (0: off)
  int hold_samples = 50;         //!< periods the last safe torque is held after a fault
  Fallback fallback = Fallback::zero;
  //! Partial support (V's conclusion): full support helps the user accelerate upward but
  //! hinders moving down, so while the elbow moves down faster than partial_speed_rad_s the
  //! target keeps only partial_floor of itself. The share switches with hysteresis (back to
  //! full above half that speed) and follows a first-order lag of partial_time_s, so that the
  //! torque changes smoothly, within the rate limit.
  bool partial = false;
  double partial_speed_rad_s = 0.3;  //!< downward speed that reduces the support [rad/s]
  double partial_floor = 0.25;       //!< share of the support kept while moving down, [0, 1]
  double partial_time_s = 0.08;      //!< time constant of the switch [s], >= 0
  double period_s = 1e-3;        //!< nominal control period [s] (1 kHz, V's loop)
  //! dt outside [period_s / period_ratio, period_s * period_ratio] is a fault [-]
  double period_ratio = 4.0;
  //! The joint's range [rad]: an angle outside it is a fault. The default is the sagittal
  //! elbow's whole half-plane, q from the horizontal (V(2)): the forearm hanging straight down
  //! (-pi/2) to pointing straight up (+pi/2); ABLE's own range is [-1.50, 0.69] rad.
  double q_min_rad = -1.5707963267948966;
  double q_max_rad = 1.5707963267948966;

  //! The part the supervisor enforces.
  SafetySettings safety() const noexcept;
};

//! Throws std::invalid_argument ("settings.<field> = <value>: must be ...", one line) unless
//! every field is finite and in its range.
void validate(const LawSettings &settings);

//! V(17) with the weight model, the feedforward terms and the safety of armweight.control.laws.
//!
//! tau = k_p (F^ - F) + k_i int (F^ - F) dt + tau_comp(q, dq) + l (K_tau F^ + F_tau0)
//!       + l (K_q q + F_q0) [+ l (1 + k_p,FFCM / l) (c_0 + c_q q + K_a a + K_d dF^/dt), FFDYN],
//! with F^ = alpha V(7) (0 in transparent mode, without a model) and F the sensor's reading
//! minus the weight model's offset_N.
class ForceLaw {
 public:
  //! Throws std::invalid_argument (one line) for parameters that would give NaN.
  ForceLaw(const RobotCompensation &robot, const SupportModel *support,
           const Feedforward *feedforward, const LawSettings &settings);

  //! One control period: motor torque [N m] from q [rad], dq [rad/s], F [N], period dt [s].
  double step(double q, double dq, double F, double dt) noexcept;
  //! Clear the integral, the fault state, the input history and the partial share. The rate
  //! limiter starts from zero (a fresh block); reset_bumpless() from the torque commanded last.
  void reset() noexcept;
  void reset_bumpless() noexcept;
  //! Move alpha to a new support level in [0, 1], linearly over ramp_s [s] of normal periods
  //! (0: at the next period; the torque stays rate-limited). Throws std::invalid_argument.
  void set_alpha(double alpha, double ramp_s);
  //! New gains, limits and safety, validated (std::invalid_argument, the law unchanged), taking
  //! effect at the next period with the state kept (integral, torque, mode). A changed alpha
  //! applies at once; use set_alpha for a ramp.
  void set_settings(const LawSettings &settings);
  //! F^(q) = alpha V(7) [N] at the current alpha; 0 in transparent mode (without the partial
  //! share).
  double target_force(double q) const noexcept;
  //! The support level applied now (moving during a set_alpha ramp).
  double alpha() const noexcept { return alpha_.now(); }
  //! The share of the target the partial support applies now (1 without partial support).
  double share() const noexcept { return share_; }

  Mode mode() const noexcept { return supervisor_.mode(); }
  Reason reason() const noexcept { return supervisor_.reason(); }
  bool saturated() const noexcept { return supervisor_.saturated(); }
  double integral() const noexcept { return integral_; }
  double last_torque() const noexcept { return supervisor_.last(0); }
  double last_target() const noexcept { return last_target_; }
  bool has_support() const noexcept { return has_support_; }
  bool has_feedforward() const noexcept { return has_feedforward_; }
  const RobotCompensation &robot() const noexcept { return robot_; }
  const SupportModel &support() const noexcept { return support_; }
  const Feedforward &feedforward() const noexcept { return feedforward_; }
  const LawSettings &settings() const noexcept { return settings_; }
  double lever_m() const noexcept { return lever_; }

 private:
  void apply(const LawSettings &settings);
  double fault(Reason why, double q, double dq, double dt) noexcept;
  double fallback_target(double q, double dq) const noexcept;

  RobotCompensation robot_;
  SupportModel support_;
  Feedforward feedforward_;
  LawSettings settings_;
  bool has_support_ = false;
  bool has_feedforward_ = false;
  double lever_ = 0.0;
  Supervisor supervisor_;
  // State.
  double integral_ = 0.0;
  double last_target_ = 0.0;
  AlphaRamp alpha_;  // applied now, towards settings_.alpha
  double share_ = 1.0;
  bool moving_down_ = false;
  SmoothDerivative acceleration_;  // of dq (FFDYN)
  SmoothDerivative target_rate_;   // of F^ (FFDYN)
  double ffdyn_gain_ = 0.0;        // 1 + k_p,FFCM / l
};

//! The five law names make_law accepts: transparent, bc, fftf, ffcm, ffdyn.
bool is_law_name(const std::string &name) noexcept;

//! Build a law from the texts of the parameter files `armweight identify` (params),
//! `identify-robot` (robot) and `learn-ff` (ff) write, as armweight.control.make_law does.
//! params_json may be empty for "transparent"; ff_json empty when the law needs none.
//! Throws std::invalid_argument with one line naming the problem.
ForceLaw make_law(const std::string &name, const std::string &params_json,
                  const std::string &robot_json, const std::string &ff_json,
                  const LawSettings &settings);

//! The parameter-file readers make_law uses (JSON texts in, validated values out).
SupportModel read_support(const std::string &params_json, double lever_m = -1.0);
RobotCompensation read_robot(const std::string &robot_json);
Feedforward read_feedforward(const std::string &ff_json, const std::string &law);

//! The core's version string.
const char *version() noexcept;

}  // namespace armweight

#endif  // ARMWEIGHT_LAW_HPP
