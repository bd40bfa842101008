// armweight native core: the closed loop of the simulator, stepping MuJoCo through its C API.
//
// What runs per control period in armweight.sim lives here, once: the device's measurement
// chain (encoder, velocity estimate, force sensor), the law (a native ForceLaw, the device's
// position mode, or a host callback), the transport delay and the motor's saturation, the
// virtual user's motor control, and the log, written into arrays the caller owns. MuJoCo's
// mjModel and mjData are borrowed (Python's mujoco.MjModel/MjData own them).
//
// Random numbers are drawn by the caller (numpy's seeded generators, in the order the Python
// simulator drew them) and passed per stretch, so a seeded run is the same in either host.
//
// Structure (as the laws): parameters are validated at construction, which may throw
// std::invalid_argument; the per-period path (Loop::run and what it calls) allocates nothing,
// throws nothing and is noexcept.
#ifndef ARMWEIGHT_SIM_HPP
#define ARMWEIGHT_SIM_HPP

#include <array>
#include <cstddef>
#include <vector>

#include "armweight/arm.hpp"
#include "armweight/law.hpp"

struct mjModel_;
struct mjData_;

namespace armweight::sim {

//! The normal-force channel of the cuff's F/T sensor (armweight.sim.able.ForceSensor).
struct ForceSensorSpec {
  double cutoff_hz = 150.0;            //!< first-order low-pass of the sensor's filter [Hz]
  double noise_N = 0.08;               //!< white noise, standard deviation [N]
  double bias_drift_N_sqrt_s = 0.004;  //!< random-walk intensity of the bias [N/sqrt(s)]
  double tare_error_N = 0.03;          //!< residual of the start-up tare, sd [N]
  double range_N = 130.0;              //!< the reading saturates here [N]
};

//! The measurement chain of the normal force, once per control period.
class SensorChain {
 public:
  SensorChain(const ForceSensorSpec &spec, double rate_hz);
  //! Start at rest on `force` [N]; `tare_draw` is a standard normal draw.
  void reset(double force, double tare_draw) noexcept;
  //! One reading of the true force [N]; `drift_draw`, `noise_draw` standard normal draws.
  double measure(double force, double drift_draw, double noise_draw) noexcept;
  const ForceSensorSpec &spec() const noexcept { return spec_; }

 private:
  ForceSensorSpec spec_;
  double alpha_, drift_step_;
  double filtered_ = 0.0, bias_ = 0.0;
};

//! What a law of the loop answers to, besides its torque.
class Law {
 public:
  virtual ~Law() = default;
  //! Motor torque [N m] from the measured q [rad], dq [rad/s], F [N], period dt [s].
  virtual double step(double q, double dq, double F, double dt) noexcept = 0;
  virtual void reset() noexcept {}
  //! 0 normal, 1 holding, 2 fallback (ForceLaw's modes); 0 for laws without modes.
  virtual int mode() const noexcept { return 0; }
  //! The law clipped its torque in the last step.
  virtual bool saturated() const noexcept { return false; }
  //! The law's target force F^ of the last step [N]; NaN for laws without one.
  virtual double target() const noexcept;
  //! The host asked the loop to stop (a callback failed); the loop ends the stretch.
  virtual bool failed() const noexcept { return false; }
};

//! A native ForceLaw driving the loop (borrowed: the caller keeps it alive).
class ForceLawRef final : public Law {
 public:
  explicit ForceLawRef(ForceLaw &law) noexcept : law_(&law) {}
  double step(double q, double dq, double F, double dt) noexcept override {
    return law_->step(q, dq, F, dt);
  }
  void reset() noexcept override { law_->reset(); }
  int mode() const noexcept override { return static_cast<int>(law_->mode()); }
  bool saturated() const noexcept override { return law_->saturated(); }
  double target() const noexcept override { return law_->last_target(); }

 private:
  ForceLaw *law_;
};

//! The device's position mode: PID on the angle over the V(14) compensation.
//!
//! tau = tau_comp(q, dq) + kp (q_ref - q) + kd (dq_ref - dq) + ki int (q_ref - q) dt, the
//! integral clipped to +-integral_limit [rad s]. follow() sets a reference, one sample per
//! period, after which its last sample is held with dq_ref = 0.
class PositionLaw final : public Law {
 public:
  PositionLaw(const RobotCompensation &compensation, double kp, double kd, double ki,
              double integral_limit = 0.05);
  //! Hold `target` [rad].
  void hold(double target);
  //! Track q_ref [rad] and dq_ref [rad/s] (copied; not on the real-time path).
  void follow(const double *q_ref, const double *dq_ref, std::size_t n);
  double step(double q, double dq, double F, double dt) noexcept override;
  void reset() noexcept override { integral_ = 0.0; }
  double integral() const noexcept { return integral_; }

 private:
  RobotCompensation compensation_;
  double kp_, kd_, ki_, integral_limit_;
  std::vector<double> q_ref_, dq_ref_;
  std::size_t index_ = 0;
  double integral_ = 0.0;
};

//! The user's muscle torque and neural drives of one control period.
struct HumanOutput {
  double torque = 0.0;    //!< net elbow muscle torque [N m], flexion positive
  double flexor = 0.0;    //!< flexor drive in [0, 1]
  double extensor = 0.0;  //!< extensor drive in [0, 1]
};

//! The virtual user's motor control (armweight.sim.human).
class Human {
 public:
  virtual ~Human() = default;
  //! Get ready for periods of `dt` [s] (sizes the buffers; not on the real-time path).
  virtual void prepare(double dt) = 0;
  virtual void reset() noexcept = 0;
  //! One period at time t [s], forearm angle theta [rad] and rate dtheta [rad/s].
  virtual HumanOutput step(double t, double theta, double dtheta, double dt) noexcept = 0;
  //! Standard normal draws it needs per period (0 or 1), supplied by the caller per stretch.
  virtual int draws_per_step() const noexcept { return 0; }
  //! The draws for the next stretch (borrowed until the stretch ends).
  void set_draws(const double *draws) noexcept { draws_ = draws; }

 protected:
  const double *draws_ = nullptr;
};

//! A relaxed user: a zero-mean involuntary torque, white noise through a first-order low-pass.
class RelaxedUser final : public Human {
 public:
  RelaxedUser(double sway_Nm, double sway_bandwidth_hz);
  void prepare(double dt) override;
  void reset() noexcept override { sway_ = 0.0; }
  HumanOutput step(double t, double theta, double dtheta, double dt) noexcept override;
  int draws_per_step() const noexcept override { return sway_Nm_ == 0.0 ? 0 : 1; }

 private:
  double sway_Nm_, bandwidth_hz_;
  double a_ = 0.0, b_ = 0.0;
  double sway_ = 0.0;
};

//! Parameters of PointingUser (armweight.sim.human.MotorParameters, without the draws).
struct MotorParameters {
  double feedback_delay_s = 0.03;
  double stiffness_Nm_rad = 6.0;
  double damping_Nms_rad = 0.4;
  double integral_Nm_rad_s = 8.0;
  double intrinsic_stiffness_Nm_rad = 5.0;
  double intrinsic_damping_Nms_rad = 0.5;
  double adaptation_rate = 0.35;
  double initial_load_belief = 1.0;
  double max_flexor_Nm = 60.0;
  double max_extensor_Nm = 40.0;
  double cocontraction = 0.02;
  double cocontraction_gain = 0.15;
  double activation_s = 0.035;
};

//! One movement of PointingUser: when it started, where to, its planned duration, the load
//! belief at its start.
struct Movement {
  double t = 0.0, target = 0.0, duration = 0.0, load = 0.0;
};

//! A user who holds postures and points at targets (armweight.sim.human.PointingUser).
//!
//! Plan: minimum-jerk to the aimed target after the reaction time. Feedforward from the
//! internal model, I^ theta''_plan + g^ m g x_g cos theta_plan, with the load belief g^
//! adapted after each hold towards what the feedback added. Feedback delayed by
//! feedback_delay_s (PID on the error to the plan), plus the muscles' intrinsic stiffness and
//! damping without delay. Muscles: flexor and extensor torques raised by a common
//! co-contraction, each through first-order activation dynamics.
class PointingUser final : public Human {
 public:
  //! `gravity_Nm` = m g x_g of the forearm, `inertia_kgm2` the internal model's I^.
  PointingUser(const MotorParameters &motor, double gravity_Nm, double inertia_kgm2,
               double theta_start);
  void prepare(double dt) override;
  void reset() noexcept override;
  HumanOutput step(double t, double theta, double dtheta, double dt) noexcept override;
  //! The LED turns on: the user will move to `aimed` [rad] at `start_time` [s] for
  //! `duration` [s] (the caller drew the end-point error, reaction time and duration).
  void set_target(double aimed, double start_time, double duration);
  double load_belief() const noexcept { return load_belief_; }
  const std::vector<Movement> &history() const noexcept { return history_; }

 private:
  void plan(double t, double &pos, double &vel, double &acc) const noexcept;
  void start_movement(double t, double theta) noexcept;

  MotorParameters m_;
  double gravity_, inertia_, theta_start_;
  // State.
  double load_belief_ = 1.0;
  double from_ = 0.0, to_ = 0.0, move_start_ = 0.0, duration_ = 1.0;
  bool pending_ = false;
  double pending_target_ = 0.0, pending_time_ = 0.0, pending_duration_ = 0.0;
  double integral_ = 0.0, flexor_ = 0.0, extensor_ = 0.0;
  double activation_gain_ = 0.0;
  double effort_sum_ = 0.0;
  std::size_t effort_n_ = 0;
  // The feedback delay line: (theta, dtheta, pos, vel) per period, a ring of lag + 1 entries.
  std::vector<double> delay_;
  std::size_t lag_ = 0, delay_head_ = 0, delay_size_ = 0;
  std::vector<Movement> history_;
};

//! The ABLE-like 1-DoF plant: addresses into a borrowed MuJoCo model and data.
struct AblePlant {
  const mjModel_ *model = nullptr;
  mjData_ *data = nullptr;
  int q_qpos = 0, q_dof = 0;        //!< the robot joint
  int elbow_qpos = -1, elbow_dof = -1;  //!< the human elbow (-1: no user)
  int force_adr = 0;                //!< cuff_force sensor's first address (normal: +2)
  int motor_ctrl = 0, muscle_ctrl = -1;
  double torque_limit_Nm = 20.0;
};

//! Columns of one logged row, in Loop's order (armweight.sim.loop).
enum Column : int {
  kT = 0, kQ, kDq, kF, kTauCmd, kTauMotor, kThetaH, kFTrue, kTauMuscle, kFlexor, kExtensor,
  kLawMode, kSaturated, kFTarget, kColumns
};

//! The closed loop: law, plant, sensor chain and user, period by period; resumable.
class Loop {
 public:
  //! `substeps` MuJoCo steps per control period of `dt` [s]; the law's output is applied
  //! `delay_samples` periods later; the encoder quantum [rad] (0: none); the velocity
  //! estimate's low-pass cutoff [Hz].
  Loop(const AblePlant &plant, const ForceSensorSpec &sensor, double dt, int substeps,
       int delay_samples, double encoder_resolution_rad, double velocity_cutoff_hz);
  //! Reset the sensor on the plant's force, the law and the user (the plant is already reset).
  void start(Law &law, Human &human, double tare_draw) noexcept;
  //! Run `n` periods; `sensor_draws` holds 2 n standard normal draws (drift, noise per row),
  //! `human_draws` n x human.draws_per_step(); `force_override`, when not null, n forces [N]
  //! that replace the sensor's reading where they are not NaN (an injected sensor fault).
  //! Writes n rows of kColumns into `log` (row major). Returns the rows written (fewer than n
  //! only when the law failed).
  std::size_t run(Law &law, Human &human, std::size_t n, const double *sensor_draws,
                  const double *human_draws, const double *force_override,
                  double *log) noexcept;
  double encoder(double q) const noexcept;
  double dt() const noexcept { return dt_; }

 private:
  AblePlant plant_;
  SensorChain sensor_;
  double dt_;
  int substeps_;
  double resolution_, velocity_alpha_;
  double q_prev_ = 0.0, dq_ = 0.0;
  std::vector<double> pending_;  // ring of the delayed torques
  std::size_t pending_head_ = 0;
};

// --- The ARMin-like plant (J) ----------------------------------------------------------------

//! The torque a support condition adds to the gravity compensation, q -> tau.
class Support {
 public:
  virtual ~Support() = default;
  //! nq torques [N m] at q [rad].
  virtual void torque(const double *q, double *tau) noexcept = 0;
  //! The host asked the loop to stop (a callback failed).
  virtual bool failed() const noexcept { return false; }
};

//! A native arm model (J(2), J(4), J(5)) with its own scratch memory (borrowed).
class ArmSupport final : public Support {
 public:
  ArmSupport(const ArmModel &model, ArmData &data) noexcept : model_(&model), data_(&data) {}
  void torque(const double *q, double *tau) noexcept override {
    arm_torque(*model_, *data_, q, tau);
  }

 private:
  const ArmModel *model_;
  ArmData *data_;
};

//! Addresses of the ARMin-like plant in a borrowed MuJoCo model and data (armweight.sim.armin).
struct ArmPlantSpec {
  const mjModel_ *model = nullptr;
  mjData_ *data = nullptr;
  std::vector<int> robot_qpos, robot_dof, actuators;  //!< per robot joint, URDF order
  int ball_qpos = 0;                 //!< the human shoulder's quaternion (4 values)
  std::array<int, 5> human_dof{};    //!< shoulder (3), elbow, pronation
  std::array<int, 2> hinge_qpos{};   //!< elbow, pronation
  std::array<int, 12> sensor_index{};  //!< force, torque of each cuff in SEGMENTS order
  int upper_arm_body = 0;            //!< the human upper arm's body (its xmat is logged)
};

//! Gains of the robot's position mode and of the user's posture control (armweight.sim).
struct ArmGains {
  std::vector<double> kp, kd, ki;       //!< robot, per joint
  std::vector<double> limits;           //!< robot torque limits [N m], per joint
  std::array<double, 5> human_kp{}, human_kd{}, human_ki{};
  std::array<double, 5> tone_scale{};   //!< sd of the involuntary torque [N m]
  double tone_time_constant_s = 0.5;
};

//! The robot controller, the user and the log around one ARMin-like plant, period by period.
//!
//! Per period: tau = g(q) + position mode (PID to the target) or, with a support, the support's
//! torque blended in from the position mode over blend_s; clipped to the limits. The user adds
//! an Ornstein-Uhlenbeck tone and, when holding, a PID on its posture (quaternion error of the
//! shoulder, hinge errors). Logged after the MuJoCo steps: t, q, tau, the cuff wrenches (by the
//! user on the robot), the upper arm's orientation, the user's torques.
class ArmLoop {
 public:
  ArmLoop(const ArmPlantSpec &plant, RobotGravity gravity, const ArmGains &gains, double dt,
          int substeps);
  int nq() const noexcept { return nq_; }
  //! Columns of one logged row: 1 + 2 nq + 12 + 9 + 5.
  int columns() const noexcept { return 1 + 2 * nq_ + 12 + 9 + 5; }
  //! Position mode (null) or a support (borrowed until replaced).
  void set_support(Support *support) noexcept { support_ = support; }
  bool has_support() const noexcept { return support_ != nullptr; }
  double blend() const noexcept { return blend_; }
  void set_blend(double blend) noexcept { blend_ = blend; }
  //! The position mode's target [rad] (nq values) and its integral.
  void set_target(const double *q) noexcept;
  const std::vector<double> &target() const noexcept { return target_; }
  void clear_integral() noexcept;
  //! The user relaxes (tone only) or holds the posture (shoulder quaternion, hinge angles).
  void relax() noexcept;
  void hold(const double *quat, const double *hinges) noexcept;
  //! Run n periods. `path`, when not null, gives the target of each period (n x nq); blend_s
  //! the support's hand-over [s] (0: at once); tone_draws n x 5 standard normal draws; `log`
  //! (n x columns(), row major) may be null. Returns the periods run (fewer only on failure).
  std::size_t run(std::size_t n, const double *path, double blend_s, const double *tone_draws,
                  double *log) noexcept;

 private:
  void human_torque(const double *draws, double *out) noexcept;

  ArmPlantSpec plant_;
  RobotGravity gravity_;
  ArmGains gains_;
  double dt_;
  int substeps_, nq_;
  Support *support_ = nullptr;
  double blend_ = 1.0;
  std::vector<double> target_, integral_, q_, dq_, tau_, position_, support_tau_;
  // The user.
  bool holding_ = false;
  std::array<double, 4> target_quat_{};
  std::array<double, 2> target_hinges_{};
  std::array<double, 5> human_integral_{}, tone_{}, human_{};
};

//! MuJoCo's library version this core was compiled against (mjVERSION_HEADER).
int mujoco_header_version() noexcept;
//! The version of the MuJoCo library loaded at run time (mj_version()).
int mujoco_library_version() noexcept;

}  // namespace armweight::sim

#endif  // ARMWEIGHT_SIM_HPP
