// armweight native core: the closed loop of the simulator, stepping MuJoCo through its C API.
//
// What runs per control period in armweight.sim lives here, once, for every device: one Loop
// over a small Plant interface (the ABLE-like 1-DoF elbow, the ARMin-like arm, or any MuJoCo
// device that implements it). Per period the loop measures (encoder, velocity estimate, force
// channels through their sensor chains), runs the law, delays and saturates its torques, steps
// the virtual user's motor control, drives the plant for one control period and logs the
// period into an array the caller owns. MuJoCo's mjModel and mjData are borrowed (Python's
// mujoco.MjModel/MjData own them).
//
// Random numbers are drawn by the caller (numpy's seeded generators, in the order the Python
// simulator drew them) and passed per stretch, so a seeded run is the same in either host.
//
// Structure (as the laws): parameters are validated at construction, which may throw
// std::invalid_argument; the per-period path (Loop::run and what it calls) allocates nothing,
// throws nothing and is noexcept.
//
// MuJoCo's errors and warnings (issue 25): while Loop::run steps MuJoCo, a MuJoCo error
// (mju_error: an arena overflow, an invalid option) ends the stretch instead of exiting the
// process; Loop::mujoco_error() then gives MuJoCo's message and mujoco_error_time() the
// simulated time. Every MuJoCo warning (mjData.warning) is counted, per kind, in
// Loop::mujoco_warnings(). How the error is caught, and why it is safe: sim.cpp.
#ifndef ARMWEIGHT_SIM_HPP
#define ARMWEIGHT_SIM_HPP

#include <array>
#include <cstddef>
#include <limits>
#include <vector>

#include "armweight/arm.hpp"
#include "armweight/controller.hpp"
#include "armweight/law.hpp"

struct mjModel_;
struct mjData_;

namespace armweight::sim {

using armweight::Controller;

// --- What the loop drives --------------------------------------------------------------------

//! Sizes of what a plant exchanges with the loop in one control period.
struct PlantShape {
  int joints = 1;          //!< robot joints: angles, rates and motor torques
  int forces = 1;          //!< force-sensor channels
  int human_position = 1;  //!< the user's joint positions its motor control sees
  int human_velocity = 1;  //!< the user's joint rates
  int human_torques = 1;   //!< the user's torques the plant applies
  int human_drives = 2;    //!< the user's neural drives (logged for the EMG; not applied)
  int record = 0;          //!< values the plant logs besides the loop's columns
};

//! A MuJoCo device with its user, as the loop sees it (model and data borrowed).
//!
//! The loop reads the true state (sense, human_state) at the start of a period, lets the plant
//! log what it wants besides (record, at the same instant), applies the torques (actuate) and
//! steps MuJoCo. A new device is a new Plant: its addresses into the model, nothing else.
class Plant {
 public:
  virtual ~Plant() = default;
  const PlantShape &shape() const noexcept { return shape_; }
  const mjModel_ *model() const noexcept { return model_; }
  mjData_ *data() const noexcept { return data_; }
  //! Simulated time [s].
  double time() const noexcept;
  //! Motor torque limits [N m], one per joint.
  const std::vector<double> &torque_limits() const noexcept { return limits_; }
  //! The robot's joint angles [rad] and rates [rad/s], and the true force channels.
  virtual void sense(double *q, double *dq, double *force) const noexcept = 0;
  //! The user's joint positions and rates (NaN when the plant has no user).
  virtual void human_state(double *position, double *velocity) const noexcept = 0;
  //! Hold the motor torques [N m] and the user's torques over the next period.
  virtual void actuate(const double *tau, const double *human) noexcept = 0;
  //! What the plant logs at the start of a period besides the loop's columns
  //! (shape().record values).
  virtual void record(double * /*out*/) const noexcept {}

 protected:
  //! Throws std::invalid_argument when the model or data is missing or a limit is not > 0.
  Plant(const mjModel_ *model, mjData_ *data, const PlantShape &shape,
        std::vector<double> torque_limits);

 private:
  const mjModel_ *model_;
  mjData_ *data_;
  PlantShape shape_;
  std::vector<double> limits_;
};

//! Addresses of the ABLE-like 1-DoF plant (armweight.sim.able) in its MuJoCo model.
struct AbleAddresses {
  int q_qpos = 0, q_dof = 0;            //!< the robot joint
  int elbow_qpos = -1, elbow_dof = -1;  //!< the human elbow (-1: no user)
  int force_adr = 0;                    //!< cuff_force sensor's first address (normal: +2)
  int motor_ctrl = 0, muscle_ctrl = -1;
  double torque_limit_Nm = 20.0;
};

//! The ABLE-like plant: one joint, the cuff's normal force, the user's elbow (V).
class AblePlant final : public Plant {
 public:
  AblePlant(const mjModel_ *model, mjData_ *data, const AbleAddresses &addresses);
  void sense(double *q, double *dq, double *force) const noexcept override;
  void human_state(double *position, double *velocity) const noexcept override;
  void actuate(const double *tau, const double *human) noexcept override;

 private:
  AbleAddresses a_;
};

//! Addresses of the ARMin-like plant (armweight.sim.armin) in its MuJoCo model.
struct ArmAddresses {
  std::vector<int> robot_qpos, robot_dof, actuators;  //!< per robot joint, URDF order
  std::vector<double> torque_limits;                  //!< per robot joint [N m]
  int ball_qpos = 0;                   //!< the human shoulder's quaternion (4 values)
  std::array<int, 5> human_dof{};      //!< shoulder (3), elbow, pronation
  std::array<int, 2> hinge_qpos{};     //!< elbow, pronation
  std::array<int, 12> sensor_index{};  //!< force, torque of each cuff in SEGMENTS order
  int upper_arm_body = 0;              //!< the human upper arm's body (its xmat is logged)
};

//! The ARMin-like plant (J): nq joints, the two cuffs' wrenches (12 channels, by the user on
//! the robot, in the cuff frames), the user's shoulder (ball), elbow and pronation. It records
//! the upper arm's orientation (for the anatomical components of the user's torques).
class ArmPlant final : public Plant {
 public:
  ArmPlant(const mjModel_ *model, mjData_ *data, const ArmAddresses &addresses);
  void sense(double *q, double *dq, double *force) const noexcept override;
  //! Position: the shoulder's quaternion (w, x, y, z), elbow and pronation angles; velocity:
  //! the shoulder's angular velocity (3), elbow and pronation rates.
  void human_state(double *position, double *velocity) const noexcept override;
  void actuate(const double *tau, const double *human) noexcept override;
  //! The upper arm's rotation matrix in the base frame (9, row major).
  void record(double *out) const noexcept override;

 private:
  ArmAddresses a_;
};

// --- The measurement chain -------------------------------------------------------------------

//! One force channel of a sensor (armweight.sim.able.ForceSensor; a cuff's wrench channel).
struct ForceSensorSpec {
  double cutoff_hz = 150.0;            //!< first-order low-pass [Hz]; +inf: none
  double noise_N = 0.08;               //!< white noise, standard deviation [N]
  double bias_drift_N_sqrt_s = 0.004;  //!< random-walk intensity of the bias [N/sqrt(s)]
  double tare_error_N = 0.03;          //!< residual of the start-up tare, sd [N]
  double range_N = 130.0;              //!< the reading saturates here [N]; +inf: never
  double offset_N = 0.0;  //!< constant offset of an untared sensor [N] (0: tared)
};

//! The measurement chain of one force channel, once per control period.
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
  bool filtered_channel_;
  double filtered_ = 0.0, bias_ = 0.0;
};

//! How the loop measures the robot and when its torques act.
struct Measurement {
  double encoder_resolution_rad = 0.0;  //!< the encoder quantum at the joint [rad] (0: none)
  //! The velocity estimate's low-pass cutoff [Hz] on the encoder's backward difference;
  //! 0 takes the simulator's joint velocity instead (an ideal tachometer).
  double velocity_cutoff_hz = 0.0;
  int delay_samples = 0;  //!< periods between a measurement and the torque computed from it
  //! One spec per force channel of the plant.
  std::vector<ForceSensorSpec> forces;
};

// --- Laws ------------------------------------------------------------------------------------

//! What the loop runs each period: a law of the device's joints (armweight/controller.hpp).
using Law = Controller;

//! A native ForceLaw (V) driving a 1-DoF device (borrowed: the caller keeps it alive).
class ForceLawRef final : public Law {
 public:
  explicit ForceLawRef(ForceLaw &law) noexcept : law_(&law) {}
  int joints() const noexcept override { return 1; }
  int forces() const noexcept override { return 1; }
  void step(const double *q, const double *dq, const double *force, double dt,
            double *tau) noexcept override {
    tau[0] = law_->step(q[0], dq[0], force[0], dt);
  }
  void reset() noexcept override { law_->reset(); }
  int mode() const noexcept override { return static_cast<int>(law_->mode()); }
  bool saturated() const noexcept override { return law_->saturated(); }
  double force_target() const noexcept override { return law_->last_target(); }

 private:
  ForceLaw *law_;
};

//! A 1-DoF device's position mode: PID on the angle over the V(14) compensation.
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
  //! The reference of the next step only (the session host's, once per period); a following
  //! step without a new reference holds it with dq_ref = 0.
  bool set_reference(const double *q_ref, const double *dq_ref) noexcept override;
  int joints() const noexcept override { return 1; }
  void step(const double *q, const double *dq, const double *force, double dt,
            double *tau) noexcept override;
  void reset() noexcept override { integral_ = 0.0; }
  double integral() const noexcept { return integral_; }

 private:
  RobotCompensation compensation_;
  double kp_, kd_, ki_, integral_limit_;
  std::vector<double> q_ref_, dq_ref_;
  std::size_t index_ = 0;
  double integral_ = 0.0;
};

//! The torque a support condition adds to the gravity compensation, q -> tau.
class Support {
 public:
  virtual ~Support() = default;
  //! nq torques [N m] at q [rad].
  virtual void torque(const double *q, double *tau) noexcept = 0;
  //! One period with every measurement: a support that reads the cuff wrenches (force
  //! feedback) overrides it; the others are torque(q).
  virtual void step(const double *q, const double * /*dq*/, const double * /*force*/,
                    double /*dt*/, double *tau) noexcept {
    torque(q, tau);
  }
  //! Called when the support takes over (a law clears its state).
  virtual void restart() noexcept {}
  //! The host asked the loop to stop (a callback failed).
  virtual bool failed() const noexcept { return false; }
};

//! A multi-DoF law with V's force feedback (ArmLaw, borrowed): it reads the 12 cuff wrench
//! channels of the arm plant, in its sensor order.
class ArmLawSupport final : public Support {
 public:
  explicit ArmLawSupport(ArmLaw &law) noexcept : law_(&law) {}
  void torque(const double *, double *tau) noexcept override {
    for (int j = 0; j < law_->nq(); ++j) tau[j] = 0.0;
  }
  void step(const double *q, const double *dq, const double *force, double dt,
            double *tau) noexcept override {
    law_->step(q, dq, force, dt, tau);
  }
  void restart() noexcept override { law_->reset(); }

 private:
  ArmLaw *law_;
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

//! A multi-DoF device's controller (J's protocols): its own gravity, plus a PID position mode
//! or a support condition.
//!
//! tau = g(q) + PID(q_ref - q), or, with a support, g(q) + b tau_s(q) + (1 - b) PID, where the
//! blend b rises linearly from 0 to 1 over the hand-over time set by hand_over() (at once when
//! 0). The PID's integral runs only while the position mode contributes.
class ArmController final : public Law {
 public:
  ArmController(RobotGravity gravity, std::vector<double> kp, std::vector<double> kd,
                std::vector<double> ki);
  int joints() const noexcept override { return nq_; }
  void step(const double *q, const double *dq, const double *force, double dt,
            double *tau) noexcept override;
  bool failed() const noexcept override { return support_ != nullptr && support_->failed(); }
  //! Clears the position mode's integral.
  void reset() noexcept override { clear_integral(); }
  //! Position mode (null) or a support (borrowed until replaced; restarted when set).
  void set_support(Support *support) noexcept {
    support_ = support;
    if (support_ != nullptr) support_->restart();
  }
  bool has_support() const noexcept { return support_ != nullptr; }
  double blend() const noexcept { return blend_; }
  void set_blend(double blend) noexcept { blend_ = blend; }
  //! The hand-over of the next stretch [s] (0: at once); its clock starts at the next step,
  //! from the position mode (blend 0) when blend_s > 0.
  void hand_over(double blend_s) noexcept;
  //! The position mode's target [rad] (nq values).
  void set_target(const double *q) noexcept;
  //! The session host's reference of the next step: the target q_ref (ends a follow()); the
  //! PID damps towards rest, so dq_ref is not used.
  bool set_reference(const double *q_ref, const double *dq_ref) noexcept override;
  const std::vector<double> &target() const noexcept { return target_; }
  //! Targets for the next periods, n x nq, one row per period (copied; not on the real-time
  //! path); the last row stays the target afterwards.
  void follow(const double *path, std::size_t n);
  void clear_integral() noexcept;

 private:
  RobotGravity gravity_;
  std::vector<double> kp_, kd_, ki_;
  int nq_;
  Support *support_ = nullptr;
  double blend_ = 1.0, blend_s_ = 0.0;
  std::size_t blend_step_ = 0;
  std::vector<double> target_, integral_, position_, support_tau_, path_;
  std::size_t path_rows_ = 0, path_index_ = 0;
};

// --- The virtual user ------------------------------------------------------------------------

//! The virtual user's motor control (armweight.sim.human, armweight.sim.arm_protocols).
class Human {
 public:
  virtual ~Human() = default;
  //! The plant shape this model fits (human_* sizes).
  virtual int positions() const noexcept { return 1; }
  virtual int velocities() const noexcept { return 1; }
  virtual int torques() const noexcept { return 1; }
  virtual int drives() const noexcept { return 2; }
  //! Get ready for periods of `dt` [s] (sizes the buffers; not on the real-time path).
  virtual void prepare(double dt) = 0;
  virtual void reset() noexcept = 0;
  //! One period at time t [s] from the user's joint state: its torques and neural drives.
  virtual void step(double t, const double *position, const double *velocity, double dt,
                    double *torque, double *drive) noexcept = 0;
  //! Standard normal draws it needs per period, supplied by the caller per stretch.
  virtual int draws_per_step() const noexcept { return 0; }
  //! The draws for the next stretch (borrowed until the stretch ends).
  void set_draws(const double *draws) noexcept { draws_ = draws; }

 protected:
  const double *draws_ = nullptr;
};

//! A relaxed elbow: a zero-mean involuntary torque, white noise through a first-order low-pass.
class RelaxedUser final : public Human {
 public:
  RelaxedUser(double sway_Nm, double sway_bandwidth_hz);
  void prepare(double dt) override;
  void reset() noexcept override { sway_ = 0.0; }
  void step(double t, const double *position, const double *velocity, double dt, double *torque,
            double *drive) noexcept override;
  int draws_per_step() const noexcept override { return sway_Nm_ == 0.0 ? 0 : 1; }

 private:
  double sway_Nm_, bandwidth_hz_;
  double a_ = 0.0, b_ = 0.0;
  double sway_ = 0.0;
};

//! Parameters of PointingUser (armweight.sim.human.MotorParameters, without the draws of
//! the primary movements, which the caller makes at each target). The defaults are the user
//! without noise or corrections and with one adaptation rate, as the closed-loop test vectors
//! froze it; armweight.sim.human.MotorParameters holds the study's values and their sources.
struct MotorParameters {
  double feedback_delay_s = 0.03;
  double stiffness_Nm_rad = 6.0;
  double damping_Nms_rad = 0.4;
  double integral_Nm_rad_s = 8.0;
  double intrinsic_stiffness_Nm_rad = 5.0;
  double intrinsic_damping_Nms_rad = 0.5;
  //! Two-state adaptation of the load belief, once per movement (Smith et al. 2006):
  //! x_f <- A_f x_f + B_f e, x_s <- A_s x_s + B_s e, g^ = 1 + x_f + x_s.
  double fast_retention = 1.0, fast_rate = 0.35;
  double slow_retention = 1.0, slow_rate = 0.0;
  //! The states at reset (deviations of g^ from 1, the everyday belief).
  double initial_fast = 0.0, initial_slow = 0.0;
  double max_flexor_Nm = 60.0;
  double max_extensor_Nm = 40.0;
  double cocontraction = 0.02;
  double cocontraction_gain = 0.15;
  double activation_s = 0.035;
  //! Signal-dependent noise: each group's force times (1 + noise_cv e), e a unit-variance
  //! first-order Gauss-Markov process of bandwidth noise_bandwidth_hz. 0: none.
  double noise_cv = 0.0;
  double noise_bandwidth_hz = 5.0;
  //! Corrective sub-movements: correction_latency_s after a (sub-)movement's planned end,
  //! if the arm (seen with the feedback delay) is more than correction_threshold_rad from
  //! the target, a minimum-jerk sub-movement to it of correction_duration_s, aimed with an
  //! error of sd endpoint_sd_rad + endpoint_sd_per_speed_s |amplitude| / duration; at most
  //! max_corrections per target. An infinite threshold: never.
  double correction_threshold_rad = std::numeric_limits<double>::infinity();
  double correction_latency_s = 0.2;
  double correction_duration_s = 0.3;
  int max_corrections = 2;
  double endpoint_sd_rad = 0.0;
  double endpoint_sd_per_speed_s = 0.0;
};

//! One movement of PointingUser: when it started, where to (aimed), its planned duration, the
//! load belief and the adaptation's two states at its start, whether it corrects the previous.
struct Movement {
  double t = 0.0, target = 0.0, duration = 0.0, load = 0.0, fast = 0.0, slow = 0.0;
  bool correction = false;
};

//! An elbow that holds postures and points at targets (armweight.sim.human.PointingUser).
//!
//! Plan: minimum-jerk to the aimed target after the reaction time, then corrective
//! sub-movements while the arm is seen off the target. Feedforward from the internal model,
//! I^ theta''_plan + g^ m g x_g cos theta_plan, with the load belief g^ adapted after each
//! hold towards what the feedback added (two states, fast and slow). Feedback delayed by
//! feedback_delay_s (PID on the error to the plan), plus the muscles' intrinsic stiffness and
//! damping without delay. Muscles: flexor and extensor torques raised by a common
//! co-contraction, each through first-order activation dynamics, each force with its
//! signal-dependent noise. Draws: three per period when noise or corrections are on (the two
//! noises, the aim of a correction), else none.
class PointingUser final : public Human {
 public:
  //! `gravity_Nm` = m g x_g of the forearm, `inertia_kgm2` the internal model's I^.
  PointingUser(const MotorParameters &motor, double gravity_Nm, double inertia_kgm2,
               double theta_start);
  void prepare(double dt) override;
  void reset() noexcept override;
  void step(double t, const double *position, const double *velocity, double dt, double *torque,
            double *drive) noexcept override;
  int draws_per_step() const noexcept override { return draws_per_step_; }
  //! The LED of `target` turns on: the user will move to `aimed` [rad] at `start_time` [s] for
  //! `duration` [s] (the caller drew the end-point error, reaction time and duration).
  void set_target(double target, double aimed, double start_time, double duration);
  double load_belief() const noexcept { return 1.0 + fast_ + slow_; }
  double fast_state() const noexcept { return fast_; }
  double slow_state() const noexcept { return slow_; }
  const std::vector<Movement> &history() const noexcept { return history_; }

 private:
  void plan(double t, double &pos, double &vel, double &acc) const noexcept;
  void adapt() noexcept;
  void start_movement(double t, double theta, double aimed, double duration,
                      bool correction) noexcept;

  MotorParameters m_;
  double gravity_, inertia_, theta_start_;
  // State.
  double fast_ = 0.0, slow_ = 0.0;
  double from_ = 0.0, to_ = 0.0, move_start_ = 0.0, duration_ = 1.0;
  double target_ = 0.0;
  int corrections_left_ = 0;
  bool checked_ = true;
  bool pending_ = false;
  double pending_target_ = 0.0, pending_aimed_ = 0.0, pending_time_ = 0.0;
  double pending_duration_ = 0.0;
  double integral_ = 0.0, flexor_ = 0.0, extensor_ = 0.0;
  double noise_flexor_ = 0.0, noise_extensor_ = 0.0;
  double activation_gain_ = 0.0, noise_a_ = 0.0, noise_b_ = 0.0;
  int draws_per_step_ = 0;  // fixed by the parameters: computed once, read every period
  double effort_sum_ = 0.0;
  std::size_t effort_n_ = 0;
  // The feedback delay line: (theta, dtheta, pos, vel) per period, a ring of lag + 1 entries.
  std::vector<double> delay_;
  std::size_t lag_ = 0, delay_head_ = 0, delay_size_ = 0;
  std::vector<Movement> history_;
};

//! Gains of PostureUser, per human joint (shoulder x, y, z, elbow, pronation).
struct PostureGains {
  std::array<double, 5> kp{}, kd{}, ki{};
  std::array<double, 5> tone_scale{};  //!< sd of the involuntary torque [N m]
  double tone_time_constant_s = 0.5;
};

//! A whole arm that relaxes or holds a posture (J's protocols, armweight.sim.arm_protocols).
//!
//! Always an Ornstein-Uhlenbeck involuntary tone (five draws per period); when holding, a PID
//! on the posture: the shoulder's quaternion error (mju_subQuat) and the hinge errors.
class PostureUser final : public Human {
 public:
  explicit PostureUser(const PostureGains &gains);
  int positions() const noexcept override { return 6; }
  int velocities() const noexcept override { return 5; }
  int torques() const noexcept override { return 5; }
  int drives() const noexcept override { return 0; }
  void prepare(double dt) override;
  void reset() noexcept override;
  void step(double t, const double *position, const double *velocity, double dt, double *torque,
            double *drive) noexcept override;
  int draws_per_step() const noexcept override { return 5; }
  //! Relax (tone only), or hold the shoulder quaternion and the two hinge angles.
  void relax() noexcept;
  void hold(const double *quat, const double *hinges) noexcept;
  bool holding() const noexcept { return holding_; }

 private:
  PostureGains g_;
  bool holding_ = false;
  std::array<double, 4> target_quat_{};
  std::array<double, 2> target_hinges_{};
  std::array<double, 5> integral_{}, tone_{};
};

// --- The loop --------------------------------------------------------------------------------

//! MuJoCo's warning kinds (mjtWarning: mjWARN_INERTIA ... mjWARN_BADCTRL).
constexpr int kMujocoWarnings = 7;
//! The name of warning kind `kind` in MuJoCo's mjtWarning ("mjWARN_BADQACC"); "" outside.
const char *mujoco_warning_name(int kind) noexcept;
//! Longest MuJoCo error message kept, with its terminating zero.
constexpr std::size_t kMujocoMessage = 1100;

//! Where each quantity sits in a logged row: [offset, offset + size).
struct Section {
  int offset = 0, size = 0;
};

//! The columns of one logged row, in order; sizes from the plant's shape.
struct Layout {
  Section t, q, dq, force, tau_cmd, tau_motor, human_position, human_torque, human_drive,
      law_mode, saturated, force_target, force_true, record;
  int columns = 0;
};

//! The closed loop: law, plant, measurement chain and user, period by period; resumable.
//!
//! Per period, at time t: measure q (encoder), dq (filtered backward difference, or the
//! plant's), the force channels (sensor chains, or an injected reading); the law's torques;
//! the transport delay; saturation at the plant's limits (a NaN torque becomes 0, flagged);
//! the user's torques from its joint state; log the period; actuate and step MuJoCo
//! `substeps` times. A logged row is what held at the period's start and what was applied
//! over the period.
class Loop {
 public:
  Loop(Plant &plant, const Measurement &measurement, double dt, int substeps);
  const Layout &layout() const noexcept { return layout_; }
  double dt() const noexcept { return dt_; }
  const Plant &plant() const noexcept { return *plant_; }
  //! Throws std::invalid_argument when the law or the user does not fit the plant.
  void check(const Law &law, const Human &human) const;
  //! Reset the sensors on the plant's forces, the law and the user (the plant is already
  //! reset); `tare_draws` one standard normal draw per force channel (null: none).
  void start(Law &law, Human &human, const double *tare_draws) noexcept;
  //! Run `n` periods; `sensor_draws` n x 2 forces standard normal draws (drift, noise per
  //! channel and period; null: none), `human_draws` n x human.draws_per_step();
  //! `force_override`, when not null, n x forces readings that replace the sensors' where
  //! they are not NaN (an injected sensor fault). Writes n rows of layout().columns into
  //! `log` (row major) when it is not null. Returns the periods run: fewer than n only when
  //! the law failed or MuJoCo raised an error (mujoco_failed()). After a MuJoCo error the
  //! plant's mjData is left as MuJoCo left it: run() runs nothing until the caller resets
  //! the data (mj_resetData) and calls start() again.
  std::size_t run(Law &law, Human &human, std::size_t n, const double *sensor_draws,
                  const double *human_draws, const double *force_override,
                  double *log) noexcept;
  double encoder(double q) const noexcept;
  //! MuJoCo raised an error in the last run() (cleared by start()).
  bool mujoco_failed() const noexcept { return mujoco_failed_; }
  //! MuJoCo's message, on one line ("" when none).
  const char *mujoco_error() const noexcept { return error_.data(); }
  //! The simulated time of the error [s] (NaN when none).
  double mujoco_error_time() const noexcept { return error_time_; }
  //! MuJoCo's warnings raised while this loop stepped, per kind (mjtWarning order), since
  //! the loop was made.
  const std::array<long long, kMujocoWarnings> &mujoco_warnings() const noexcept {
    return warnings_;
  }

 private:
  std::size_t run_periods(Law &law, Human &human, std::size_t n, const double *sensor_draws,
                          const double *human_draws, const double *force_override,
                          double *log) noexcept;
  void count_warnings() noexcept;

  Plant *plant_;
  Measurement measurement_;
  std::vector<SensorChain> sensors_;
  Layout layout_;
  double dt_;
  int substeps_;
  double velocity_alpha_ = 0.0;
  // Per-period scratch, sized at construction.
  std::vector<double> q_raw_, dq_raw_, q_, q_prev_, dq_, force_true_, force_, tau_cmd_, tau_,
      tau_motor_, human_position_, human_velocity_, human_torque_, human_drive_;
  std::vector<double> pending_;  // ring of the delayed torques, delay_samples x joints
  std::size_t pending_head_ = 0;
  // MuJoCo's errors and warnings (members, not locals: run() reads them after a longjmp).
  std::size_t periods_ = 0;                                  // periods done in this run()
  bool mujoco_failed_ = false;
  std::array<char, kMujocoMessage> error_{};                 // the last error's message
  double error_time_ = std::numeric_limits<double>::quiet_NaN();
  std::array<long long, kMujocoWarnings> warnings_{};        // counted per kind
  std::array<int, kMujocoWarnings> seen_{};                  // mjData.warning[k].number seen
};

//! MuJoCo's library version this core was compiled against (mjVERSION_HEADER).
int mujoco_header_version() noexcept;
//! The version of the MuJoCo library loaded at run time (mj_version()).
int mujoco_library_version() noexcept;

}  // namespace armweight::sim

#endif  // ARMWEIGHT_SIM_HPP
