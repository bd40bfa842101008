// armweight native core: the compensation torque of J's three methods on a URDF robot.
//
// Pinocchio's habit: an immutable ArmModel (the robot, its cuff frames and the fitted arm,
// from files, at construction) and a per-loop ArmData (all scratch memory, allocated once);
// arm_torque(model, data, q, tau) allocates nothing and throws nothing.
#ifndef ARMWEIGHT_ARM_HPP
#define ARMWEIGHT_ARM_HPP

#include <array>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "armweight/law.hpp"

namespace armweight {

//! The arm segments, in the order of every per-segment array.
constexpr const char *kSegments[2] = {"upper_arm", "forearm"};

//! J's methods: point masses carried by the cuffs (Average, Full; J(1)-J(4)) or one vertical
//! support force per cuff (Equilibrium; J(5)).
enum class ArmMethod { average = 0, full = 1, equilibrium = 2 };

//! What an arm_weight file says of one segment.
struct SegmentLoad {
  double mass_kg = 0.0;                    //!< Average, Full: mass [kg]
  std::array<double, 3> com_cuff_m{};      //!< Average, Full: CoM in the cuff frame [m]
  double support_N = 0.0;                  //!< Equilibrium: vertical support force [N]
  double support = 1.0;                    //!< support level in [0, 1]
};

//! An error of one of the files an arm model is built from, saying which: the arm_weight file,
//! the URDF (whose path the message starts with) or the device file (its [cuffs] frames), so
//! that a caller who knows the paths can name the file at fault.
class ArmFileError : public std::invalid_argument {
 public:
  enum class File { arm = 0, urdf = 1, device = 2 };
  ArmFileError(File file, const std::string &message)
      : std::invalid_argument(message), file_(file) {}
  File file() const noexcept { return file_; }

 private:
  File file_;
};

struct ArmModelImpl;
struct ArmDataImpl;

//! The robot (URDF), its two cuff frames and the fitted arm. Immutable after construction.
class ArmModel {
 public:
  //! urdf_path: the robot; cuff_frames: the URDF frames of the upper-arm and forearm cuffs;
  //! arm_json: the text of an arm_weight file. Throws std::invalid_argument (one line).
  ArmModel(const std::string &urdf_path, const std::array<std::string, 2> &cuff_frames,
           const std::string &arm_json);
  ~ArmModel();
  ArmModel(ArmModel &&) noexcept;
  ArmModel &operator=(ArmModel &&) noexcept;

  int nq() const noexcept;
  //! The URDF's limits of joint j: effort [N m], lower and upper position [rad] (as Pinocchio
  //! reads them: a joint without a <limit> has an unbounded range and effort).
  double effort_limit(int j) const noexcept;
  double lower_limit(int j) const noexcept;
  double upper_limit(int j) const noexcept;
  ArmMethod method() const noexcept;
  const SegmentLoad &load(int segment) const noexcept;
  const ArmModelImpl &impl() const noexcept { return *impl_; }

 private:
  std::unique_ptr<ArmModelImpl> impl_;
};

//! Scratch memory for arm_torque: one per control loop (never shared between threads).
class ArmData {
 public:
  explicit ArmData(const ArmModel &model);
  ~ArmData();
  ArmData(ArmData &&) noexcept;
  ArmData &operator=(ArmData &&) noexcept;
  ArmDataImpl &impl() noexcept { return *impl_; }

 private:
  std::unique_ptr<ArmDataImpl> impl_;
};

//! Joint torques [N m] that carry the arm at q [rad] (model.nq() values each), J(2)/J(4)/J(5):
//! Average and Full: tau = -sum_c s_c J_c^T [f_c; r_c x f_c] with f_c = R_c^T m_c g;
//! Equilibrium: tau = sum_c s_c F_c (e_z^T R_c J_c,lin). A non-finite q gives zero torques.
void arm_torque(const ArmModel &model, ArmData &data, const double *q, double *tau) noexcept;

struct RobotGravityImpl;

//! The gravity torque of the robot's own links, tau = g(q) (Pinocchio's
//! computeGeneralizedGravity on the URDF): what a device's gravity compensation adds.
class RobotGravity {
 public:
  //! Throws std::invalid_argument (one line) for a URDF that cannot be read.
  RobotGravity(const std::string &urdf_path, const std::array<double, 3> &gravity);
  ~RobotGravity();
  RobotGravity(RobotGravity &&) noexcept;
  RobotGravity &operator=(RobotGravity &&) noexcept;
  int nq() const noexcept;
  //! nq joint torques [N m] at q [rad]; allocates nothing (its scratch memory is its own: one
  //! object per loop).
  void torque(const double *q, double *tau) noexcept;

 private:
  std::unique_ptr<RobotGravityImpl> impl_;
};

//! J(6): the joint torques the measured cuff wrenches exert on the robot, sum_c cJ_c^T cw_c
//! [N m] (nq values); wrenches: 12 values, the force [N] then the moment [N m] of each cuff in
//! kSegments order, by the user on the robot, at the cuff frame's origin, in the cuff frame.
//! Allocates nothing; a non-finite q gives zero torques.
void cuff_torque(const ArmModel &model, ArmData &data, const double *q, const double *wrenches,
                 double *tau) noexcept;

//! arm_torque and cuff_torque at once, from one pass of the kinematics: tau_arm or tau_cuff may
//! be null (then not computed). Allocates nothing.
void arm_and_cuff_torque(const ArmModel &model, ArmData &data, const double *q,
                         const double *wrenches, double *tau_arm, double *tau_cuff) noexcept;

//! Gains, limits and safety of an ArmLaw: V's, per joint. The gains are on a torque error, in
//! N m per N m: V's k_p = 0.3 N m/N and k_i = 0.005 N m/(N s) over its 0.15 m lever. Every
//! field is checked by validate(ArmLawSettings).
struct ArmLawSettings {
  double alpha = 1.0;         //!< support level in [0, 1], times the arm file's own
  bool feedback = true;       //!< false: J's compensation alone ("feedforward"); true: "bc"
  double kp = 2.0;            //!< proportional gain on the torque error [N m/N m]
  double ki = 0.033;          //!< integral gain [1/s]
  //! |tau_j| limit [N m]: a cap over every joint; joint j's limit is the lower of it and the
  //! URDF's effort limit of that joint.
  double torque_limit = 30.0;
  double rate_limit = 2000.0;  //!< |d tau_j / dt| limit [N m/s]
  double force_range = 150.0;  //!< largest plausible |force| component at a cuff [N]
  double max_speed = 20.0;     //!< largest plausible |dq_j| between samples [rad/s]
  int stuck_samples = 250;     //!< identical wrench readings meaning a frozen sensor (0: off)
  int hold_samples = 50;       //!< periods the last safe torques are held after a fault
  double period_s = 1e-3;      //!< nominal control period [s]
  //! dt outside [period_s / period_ratio, period_s * period_ratio] is a fault [-]
  double period_ratio = 4.0;
  //! Joint j's range is the URDF's [lower_j - margin, upper_j + margin] [rad]: an encoder at a
  //! hard stop reads a little beyond it.
  double range_margin_rad = 0.05;

  //! The part the supervisor enforces (the fallback: zero added torque, which leaves the
  //! robot's own gravity compensation: the arm law's "transparent").
  SafetySettings safety() const noexcept;
};

//! Throws std::invalid_argument ("arm settings.<field> = <value>: must be ...") unless every
//! field is finite and in its range.
void validate(const ArmLawSettings &settings);

//! V's laws on a multi-DoF robot (issue 16): J's compensation as the target, with V(13)'s PI
//! per joint toward it. With tau^ = alpha tau_arm(q) (J(2), J(4), J(5)) and tau_c =
//! -sum_c cJ_c^T cw_c the torques the cuffs carry now (J(6)), the error e = tau^ - tau_c and
//!   feedforward: tau = tau^,    bc: tau = tau^ + k_p e + k_i int e dt  (J's feedforward plus
//!   V(13)'s PI on the torque error; the wrench checks below apply to bc only).
//! tau is what the robot adds to its own gravity compensation. The safety is the Supervisor's,
//! per joint, as ForceLaw's: anti-windup, magnitude and rate limits, a hold then zero torque
//! after a sustained fault (non-finite or missing input, a bad period, a force at the sensor's
//! range, a joint outside its range, an angle jump, a velocity beyond the joint's speed, frozen
//! wrenches), kept until reset(). step() allocates nothing and throws nothing.
class ArmLaw {
 public:
  //! Throws std::invalid_argument (one line) for files or settings that cannot work.
  ArmLaw(const std::string &urdf_path, const std::array<std::string, 2> &cuff_frames,
         const std::string &arm_json, const ArmLawSettings &settings);
  ArmLaw(ArmLaw &&) noexcept = default;

  //! One period: q [rad], dq [rad/s] (nq each), the 12 cuff wrench values (cuff_torque's
  //! order; bc only, may be null for feedforward), the period dt [s]; writes nq torques [N m]
  //! to tau (when tau is not null). A null q or dq, or null wrenches for bc, is a fault.
  void step(const double *q, const double *dq, const double *wrenches, double dt,
            double *tau) noexcept;
  //! Clear the integrals, the fault state and the input history; the rate limiter starts from
  //! zero (reset) or from the torques commanded last (reset_bumpless).
  void reset() noexcept;
  void reset_bumpless() noexcept;
  //! alpha to a new level in [0, 1], linearly over ramp_s [s] of normal periods.
  void set_alpha(double alpha, double ramp_s);
  //! New settings, validated (the law unchanged on error), the state kept; feedback cannot
  //! change. Per-joint limits set by set_joint_limits are recomputed from the URDF.
  void set_settings(const ArmLawSettings &settings);
  //! Per-joint torque limits [N m] and ranges [rad] (nq values each; null keeps that kind).
  void set_joint_limits(const double *torque_limit, const double *q_min, const double *q_max);

  int nq() const noexcept { return nq_; }
  const ArmModel &model() const noexcept { return model_; }
  const ArmLawSettings &settings() const noexcept { return settings_; }
  double alpha() const noexcept { return alpha_.now(); }
  const Supervisor &supervisor() const noexcept { return supervisor_; }
  Mode mode() const noexcept { return supervisor_.mode(); }
  Reason reason() const noexcept { return supervisor_.reason(); }
  bool saturated() const noexcept { return supervisor_.saturated(); }
  //! tau^ and tau_c of the last normal step [N m].
  const std::vector<double> &target() const noexcept { return target_; }
  const std::vector<double> &carried() const noexcept { return carried_; }
  const std::vector<double> &integral() const noexcept { return integral_; }

 private:
  void fault(Reason why, double dt, double *tau) noexcept;

  ArmModel model_;
  ArmData data_;
  ArmLawSettings settings_;
  Supervisor supervisor_;
  int nq_ = 0;
  AlphaRamp alpha_;  // applied now, towards settings_.alpha
  std::vector<double> target_, carried_, integral_, wanted_, scratch_;
};

//! The cuff frames of a device file (the TOML subset armweight's device files use: a [cuffs]
//! table of segment = "frame" lines). Throws std::invalid_argument (one line).
std::array<std::string, 2> read_device_cuffs(const std::string &toml_text);

}  // namespace armweight

#endif  // ARMWEIGHT_ARM_HPP
