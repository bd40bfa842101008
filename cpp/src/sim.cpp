// The simulator's closed loop; see sim.hpp. The arithmetic follows the order of the operations
// of the Python loops it replaced (tests/data/loop_vectors/README.md), so that both agree to
// 1e-9.
#include "armweight/sim.hpp"

#include <mujoco/mujoco.h>

#include <cmath>
#include <csetjmp>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

// MuJoCo's thread-local log handler. libmujoco exports these two for MuJoCo's own Python
// bindings (python/mujoco/private.h in its repository); its public headers do not declare them.
// MuJoCo is pinned to one version (a mismatch is refused when a plant is made), so a change to
// them fails the build, not a run.
extern "C" {
MJAPI mjfLogHandler _mjPRIVATE_setTlsLogHandler(mjfLogHandler handler);
MJAPI mjfLogHandler _mjPRIVATE_getGlobalLogHandler(void);
}

namespace armweight::sim {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.141592653589793;

// Python's min and max: the first argument unless the second is strictly smaller (larger).
inline double py_min(double a, double b) noexcept { return b < a ? b : a; }
inline double py_max(double a, double b) noexcept { return b > a ? b : a; }

void require(bool ok, const std::string &message) {
  if (!ok) throw std::invalid_argument(message);
}

bool positive(double value) noexcept { return std::isfinite(value) && value > 0.0; }

std::size_t size_of(int n) noexcept { return static_cast<std::size_t>(n); }

}  // namespace


// --- Plants ----------------------------------------------------------------------------------

Plant::Plant(const mjModel_ *model, mjData_ *data, const PlantShape &shape,
             std::vector<double> torque_limits)
    : model_(model), data_(data), shape_(shape), limits_(std::move(torque_limits)) {
  require(model != nullptr && data != nullptr, "plant: no MuJoCo model and data");
  require(shape.joints >= 1 && shape.forces >= 0 && shape.human_position >= 0 &&
              shape.human_velocity >= 0 && shape.human_torques >= 0 && shape.human_drives >= 0 &&
              shape.record >= 0,
          "plant: at least one joint, and no negative size");
  require(limits_.size() == size_of(shape.joints), "plant: one torque limit per joint");
  for (double limit : limits_) {
    require(positive(limit), "plant: the torque limits must be finite and > 0");
  }
}

double Plant::time() const noexcept { return data_->time; }

namespace {

PlantShape able_shape() { return PlantShape{}; }

PlantShape arm_shape(const ArmAddresses &a) {
  PlantShape s;
  s.joints = static_cast<int>(a.robot_qpos.size());
  s.forces = 12;
  s.human_position = 6;
  s.human_velocity = 5;
  s.human_torques = 5;
  s.human_drives = 0;
  s.record = 9;
  return s;
}

}  // namespace

AblePlant::AblePlant(const mjModel_ *model, mjData_ *data, const AbleAddresses &addresses)
    : Plant(model, data, able_shape(), {addresses.torque_limit_Nm}), a_(addresses) {
  const mjModel *m = model;
  require(a_.q_qpos >= 0 && a_.q_qpos < m->nq && a_.q_dof >= 0 && a_.q_dof < m->nv,
          "ABLE plant: the robot joint's addresses are outside the model");
  require(a_.elbow_qpos < m->nq && a_.elbow_dof < m->nv &&
              (a_.elbow_qpos >= 0) == (a_.elbow_dof >= 0),
          "ABLE plant: the elbow's addresses are outside the model");
  require(a_.force_adr >= 0 && a_.force_adr + 2 < m->nsensordata,
          "ABLE plant: the force sensor's address is outside the model");
  require(a_.motor_ctrl >= 0 && a_.motor_ctrl < m->nu && a_.muscle_ctrl < m->nu,
          "ABLE plant: the actuators are outside the model");
}

void AblePlant::sense(double *q, double *dq, double *force) const noexcept {
  const mjData *d = data();
  q[0] = d->qpos[a_.q_qpos];
  dq[0] = d->qvel[a_.q_dof];
  force[0] = d->sensordata[a_.force_adr + 2];
}

void AblePlant::human_state(double *position, double *velocity) const noexcept {
  const mjData *d = data();
  const bool has_user = a_.elbow_qpos >= 0;
  position[0] = has_user ? d->qpos[a_.elbow_qpos] : kNaN;
  velocity[0] = has_user ? d->qvel[a_.elbow_dof] : kNaN;
}

void AblePlant::actuate(const double *tau, const double *human) noexcept {
  mjData *d = data();
  d->ctrl[a_.motor_ctrl] = tau[0];
  if (a_.muscle_ctrl >= 0) d->ctrl[a_.muscle_ctrl] = human[0];
}

ArmPlant::ArmPlant(const mjModel_ *model, mjData_ *data, const ArmAddresses &addresses)
    : Plant(model, data, arm_shape(addresses), addresses.torque_limits), a_(addresses) {
  const std::size_t n = a_.robot_qpos.size();
  require(a_.robot_dof.size() == n && a_.actuators.size() == n,
          "arm plant: one qpos, dof and actuator address per robot joint");
  const mjModel *m = model;
  for (std::size_t j = 0; j < n; ++j) {
    require(a_.robot_qpos[j] >= 0 && a_.robot_qpos[j] < m->nq && a_.robot_dof[j] >= 0 &&
                a_.robot_dof[j] < m->nv && a_.actuators[j] >= 0 && a_.actuators[j] < m->nu,
            "arm plant: a robot joint's addresses are outside the model");
  }
  require(a_.ball_qpos >= 0 && a_.ball_qpos + 4 <= m->nq,
          "arm plant: the shoulder's address is outside the model");
  for (int dof : a_.human_dof) {
    require(dof >= 0 && dof < m->nv, "arm plant: a human dof is outside the model");
  }
  for (int adr : a_.hinge_qpos) {
    require(adr >= 0 && adr < m->nq, "arm plant: a human hinge is outside the model");
  }
  for (int adr : a_.sensor_index) {
    require(adr >= 0 && adr < m->nsensordata, "arm plant: a cuff sensor is outside the model");
  }
  require(a_.upper_arm_body >= 0 && a_.upper_arm_body < m->nbody,
          "arm plant: the upper arm's body is outside the model");
}

void ArmPlant::sense(double *q, double *dq, double *force) const noexcept {
  const mjData *d = data();
  for (std::size_t j = 0; j < a_.robot_qpos.size(); ++j) {
    q[j] = d->qpos[a_.robot_qpos[j]];
    dq[j] = d->qvel[a_.robot_dof[j]];
  }
  // The sensors give what the robot's link exerts on the (massless) cuff body: the user's
  // wrench on the robot is its opposite.
  for (std::size_t c = 0; c < a_.sensor_index.size(); ++c) {
    force[c] = -d->sensordata[a_.sensor_index[c]];
  }
}

void ArmPlant::human_state(double *position, double *velocity) const noexcept {
  const mjData *d = data();
  for (int k = 0; k < 4; ++k) position[k] = d->qpos[a_.ball_qpos + k];
  position[4] = d->qpos[a_.hinge_qpos[0]];
  position[5] = d->qpos[a_.hinge_qpos[1]];
  for (std::size_t k = 0; k < 5; ++k) velocity[k] = d->qvel[a_.human_dof[k]];
}

void ArmPlant::actuate(const double *tau, const double *human) noexcept {
  mjData *d = data();
  for (std::size_t j = 0; j < a_.actuators.size(); ++j) d->ctrl[a_.actuators[j]] = tau[j];
  for (std::size_t c = 0; c < 5; ++c) d->qfrc_applied[a_.human_dof[c]] = human[c];
}

void ArmPlant::record(double *out) const noexcept {
  const mjtNum *R = data()->xmat + 9 * a_.upper_arm_body;
  for (int c = 0; c < 9; ++c) out[c] = R[c];
}

// --- SensorChain -----------------------------------------------------------------------------

SensorChain::SensorChain(const ForceSensorSpec &spec, double rate_hz) : spec_(spec) {
  require(positive(rate_hz), "sensor: the sampling rate must be finite and > 0");
  require(spec.cutoff_hz > 0.0, "sensor: cutoff_hz must be > 0 (inf: no filter)");
  require(std::isfinite(spec.noise_N) && spec.noise_N >= 0.0, "sensor: noise_N must be >= 0");
  require(std::isfinite(spec.bias_drift_N_sqrt_s) && spec.bias_drift_N_sqrt_s >= 0.0,
          "sensor: bias_drift_N_sqrt_s must be >= 0");
  require(std::isfinite(spec.tare_error_N) && spec.tare_error_N >= 0.0,
          "sensor: tare_error_N must be >= 0");
  require(spec.range_N > 0.0, "sensor: range_N must be > 0 (inf: no saturation)");
  require(std::isfinite(spec.offset_N), "sensor: offset_N must be finite");
  const double dt = 1.0 / rate_hz;
  filtered_channel_ = std::isfinite(spec.cutoff_hz);
  alpha_ = filtered_channel_ ? 1.0 - std::exp(-2.0 * kPi * spec.cutoff_hz * dt) : 1.0;
  drift_step_ = spec.bias_drift_N_sqrt_s * std::sqrt(dt);
}

void SensorChain::reset(double force, double tare_draw) noexcept {
  filtered_ = force;
  // An untared sensor starts off by its offset; a tared one by what the tare left.
  bias_ = spec_.offset_N + spec_.tare_error_N * tare_draw;
}

double SensorChain::measure(double force, double drift_draw, double noise_draw) noexcept {
  if (filtered_channel_) {
    filtered_ += alpha_ * (force - filtered_);
  } else {
    filtered_ = force;
  }
  bias_ += drift_step_ * drift_draw;
  const double value = filtered_ + bias_ + spec_.noise_N * noise_draw;
  return py_min(py_max(value, -spec_.range_N), spec_.range_N);
}

// --- PositionLaw -----------------------------------------------------------------------------

PositionLaw::PositionLaw(const RobotCompensation &compensation, double kp, double kd, double ki,
                         double integral_limit)
    : compensation_(compensation), kp_(kp), kd_(kd), ki_(ki), integral_limit_(integral_limit) {
  require(std::isfinite(kp) && std::isfinite(kd) && std::isfinite(ki),
          "position law: kp, kd and ki must be finite");
  require(std::isfinite(integral_limit) && integral_limit >= 0.0,
          "position law: the integral limit must be finite and >= 0");
  q_ref_.reserve(2);
  dq_ref_.reserve(2);
  hold(0.0);
}

void PositionLaw::hold(double target) { follow(&target, nullptr, 1); }

void PositionLaw::follow(const double *q_ref, const double *dq_ref, std::size_t n) {
  require(n >= 1, "position law: a reference needs at least one sample");
  q_ref_.assign(q_ref, q_ref + n);
  if (dq_ref != nullptr) {
    dq_ref_.assign(dq_ref, dq_ref + n);
  } else {
    dq_ref_.assign(n, 0.0);
  }
  index_ = 0;
}

bool PositionLaw::set_reference(const double *q_ref, const double *dq_ref) noexcept {
  // Two samples, as a follow() of one step and its end: this step tracks (q_ref, dq_ref), a
  // following step without a new reference holds q_ref at rest. The constructor reserved
  // them: this allocates nothing.
  q_ref_.resize(2);
  dq_ref_.resize(2);
  q_ref_[0] = q_ref_[1] = q_ref[0];
  dq_ref_[0] = dq_ref != nullptr ? dq_ref[0] : 0.0;
  dq_ref_[1] = 0.0;
  index_ = 0;
  return true;
}

void PositionLaw::step(const double *q_in, const double *dq_in, const double *, double dt,
                       double *tau) noexcept {
  const double q = q_in[0], dq = dq_in[0];
  double target, target_velocity;
  const std::size_t k = index_;
  if (k + 1 < q_ref_.size()) {
    ++index_;
    target = q_ref_[k];
    target_velocity = dq_ref_[k];
  } else {
    target = q_ref_.back();
    target_velocity = 0.0;
  }
  const double error = target - q;
  integral_ = py_min(py_max(integral_ + error * dt, -integral_limit_), integral_limit_);
  tau[0] = compensation_.torque(q, dq) + kp_ * error + kd_ * (target_velocity - dq) +
           ki_ * integral_;
}

// --- ArmController ---------------------------------------------------------------------------

ArmController::ArmController(RobotGravity gravity, std::vector<double> kp, std::vector<double> kd,
                             std::vector<double> ki)
    : gravity_(std::move(gravity)), kp_(std::move(kp)), kd_(std::move(kd)), ki_(std::move(ki)) {
  nq_ = gravity_.nq();
  const std::size_t n = size_of(nq_);
  require(kp_.size() == n && kd_.size() == n && ki_.size() == n,
          "arm controller: one kp, kd and ki per robot joint");
  for (std::size_t j = 0; j < n; ++j) {
    require(std::isfinite(kp_[j]) && std::isfinite(kd_[j]) && std::isfinite(ki_[j]),
            "arm controller: the gains must be finite");
  }
  target_.assign(n, 0.0);
  integral_.assign(n, 0.0);
  position_.assign(n, 0.0);
  support_tau_.assign(n, 0.0);
}

void ArmController::hand_over(double blend_s) noexcept {
  blend_s_ = blend_s;
  blend_step_ = 0;
  // A hand-over starts from the position mode: its PID runs in the first period too.
  if (blend_s > 0) blend_ = 0.0;
}

void ArmController::set_target(const double *q) noexcept {
  for (std::size_t j = 0; j < size_of(nq_); ++j) target_[j] = q[j];
}

bool ArmController::set_reference(const double *q_ref, const double *) noexcept {
  path_rows_ = path_index_ = 0;
  set_target(q_ref);
  return true;
}

void ArmController::follow(const double *path, std::size_t n) {
  path_.assign(path, path + n * size_of(nq_));
  path_rows_ = n;
  path_index_ = 0;
}

void ArmController::clear_integral() noexcept {
  for (double &v : integral_) v = 0.0;
}

void ArmController::step(const double *q, const double *dq, const double *force, double dt,
                         double *tau) noexcept {
  const std::size_t nq = size_of(nq_);
  if (path_index_ < path_rows_) set_target(path_.data() + nq * path_index_++);
  gravity_.torque(q, tau);
  for (double &v : position_) v = 0.0;
  if (support_ == nullptr || blend_ < 1.0) {
    for (std::size_t j = 0; j < nq; ++j) {
      const double error = target_[j] - q[j];
      integral_[j] += error * dt;
      position_[j] = kp_[j] * error - kd_[j] * dq[j] + ki_[j] * integral_[j];
    }
  }
  const double step = static_cast<double>(++blend_step_);
  if (support_ != nullptr) {
    blend_ = blend_s_ > 0 ? py_min(1.0, step * dt / blend_s_) : 1.0;
    support_->step(q, dq, force, dt, support_tau_.data());
    if (support_->failed()) return;
    for (std::size_t j = 0; j < nq; ++j) {
      tau[j] = tau[j] + blend_ * support_tau_[j] + (1.0 - blend_) * position_[j];
    }
  } else {
    for (std::size_t j = 0; j < nq; ++j) tau[j] = tau[j] + position_[j];
  }
}

// --- RelaxedUser -----------------------------------------------------------------------------

RelaxedUser::RelaxedUser(double sway_Nm, double sway_bandwidth_hz)
    : sway_Nm_(sway_Nm), bandwidth_hz_(sway_bandwidth_hz) {
  require(std::isfinite(sway_Nm) && sway_Nm >= 0.0, "relaxed user: sway_Nm must be >= 0");
  require(positive(sway_bandwidth_hz), "relaxed user: the sway bandwidth must be > 0");
}

void RelaxedUser::prepare(double dt) {
  require(positive(dt), "relaxed user: the period must be finite and > 0");
  a_ = std::exp(-2.0 * kPi * bandwidth_hz_ * dt);
  b_ = sway_Nm_ * std::sqrt(1.0 - a_ * a_);
}

void RelaxedUser::step(double, const double *, const double *, double, double *torque,
                       double *drive) noexcept {
  drive[0] = drive[1] = 0.0;
  if (sway_Nm_ == 0.0 || draws_ == nullptr) {
    torque[0] = 0.0;
    return;
  }
  sway_ = a_ * sway_ + b_ * *draws_++;
  torque[0] = sway_;
}

// --- PointingUser ----------------------------------------------------------------------------

PointingUser::PointingUser(const MotorParameters &motor, double gravity_Nm, double inertia_kgm2,
                           double theta_start)
    : m_(motor), gravity_(gravity_Nm), inertia_(inertia_kgm2), theta_start_(theta_start) {
  require(std::isfinite(gravity_Nm) && std::isfinite(inertia_kgm2) && std::isfinite(theta_start),
          "pointing user: gravity, inertia and the start posture must be finite");
  require(positive(motor.activation_s), "pointing user: activation_s must be > 0");
  require(positive(motor.max_flexor_Nm) && positive(motor.max_extensor_Nm),
          "pointing user: the maximum torques must be > 0");
  require(positive(motor.integral_Nm_rad_s), "pointing user: the integral gain must be > 0");
  require(std::isfinite(motor.feedback_delay_s) && motor.feedback_delay_s >= 0.0,
          "pointing user: the feedback delay must be >= 0");
  for (const double value : {motor.fast_retention, motor.fast_rate, motor.slow_retention,
                             motor.slow_rate}) {
    require(std::isfinite(value) && value >= 0.0 && value <= 1.0,
            "pointing user: the adaptation's retentions and rates must be in [0, 1]");
  }
  require(std::isfinite(motor.initial_fast) && std::isfinite(motor.initial_slow),
          "pointing user: the adaptation's initial states must be finite");
  require(std::isfinite(motor.noise_cv) && motor.noise_cv >= 0.0 && motor.noise_cv < 0.5,
          "pointing user: noise_cv must be in [0, 0.5)");
  require(positive(motor.noise_bandwidth_hz), "pointing user: the noise bandwidth must be > 0");
  require(!std::isnan(motor.correction_threshold_rad) && motor.correction_threshold_rad > 0.0,
          "pointing user: the correction threshold must be > 0 (inf: never correct)");
  require(std::isfinite(motor.correction_latency_s) && motor.correction_latency_s >= 0.0 &&
              positive(motor.correction_duration_s) && motor.max_corrections >= 0,
          "pointing user: the correction latency must be >= 0, its duration > 0 and "
          "max_corrections >= 0");
  require(std::isfinite(motor.endpoint_sd_rad) && motor.endpoint_sd_rad >= 0.0 &&
              std::isfinite(motor.endpoint_sd_per_speed_s) && motor.endpoint_sd_per_speed_s >= 0.0,
          "pointing user: the end-point spreads must be >= 0");
  const bool corrects = std::isfinite(motor.correction_threshold_rad) && motor.max_corrections > 0;
  draws_per_step_ = (motor.noise_cv > 0.0 || corrects) ? 3 : 0;
  reset();
}

void PointingUser::prepare(double dt) {
  require(positive(dt), "pointing user: the period must be finite and > 0");
  // Python's round(): half to even, as nearbyint in the default rounding mode.
  const double lag = std::nearbyint(m_.feedback_delay_s / dt);
  const std::size_t wanted = static_cast<std::size_t>(lag);
  if (delay_.size() != 4 * (wanted + 1)) {
    lag_ = wanted;
    delay_.assign(4 * (lag_ + 1), 0.0);
    delay_head_ = delay_size_ = 0;
  }
  activation_gain_ = 1.0 - std::exp(-dt / m_.activation_s);
  noise_a_ = std::exp(-2.0 * kPi * m_.noise_bandwidth_hz * dt);
  noise_b_ = std::sqrt(1.0 - noise_a_ * noise_a_);
}

void PointingUser::reset() noexcept {
  fast_ = m_.initial_fast;
  slow_ = m_.initial_slow;
  from_ = to_ = target_ = theta_start_;
  move_start_ = -kInf;
  duration_ = 1.0;
  corrections_left_ = 0;
  checked_ = true;
  pending_ = false;
  pending_time_ = kInf;
  integral_ = 0.0;
  // At rest in the initial posture, holding the weight the user believes they carry.
  const double hold = load_belief() * gravity_ * std::cos(theta_start_);
  const double co = m_.cocontraction * m_.max_extensor_Nm;
  flexor_ = py_max(hold, 0.0) + co;
  extensor_ = py_max(-hold, 0.0) + co;
  noise_flexor_ = noise_extensor_ = 0.0;
  effort_sum_ = 0.0;
  effort_n_ = 0;
  delay_head_ = delay_size_ = 0;
  history_.clear();
}

void PointingUser::set_target(double target, double aimed, double start_time, double duration) {
  require(std::isfinite(target) && std::isfinite(aimed) && std::isfinite(start_time) &&
              positive(duration),
          "pointing user: the target, aim, start time and duration must be finite (duration > "
          "0)");
  pending_ = true;
  pending_target_ = target;
  pending_aimed_ = aimed;
  pending_time_ = start_time;
  pending_duration_ = duration;
  // The movement and its corrections are logged in step(): make room now, off the path.
  history_.reserve(history_.size() + 1 + static_cast<std::size_t>(m_.max_corrections));
}

void PointingUser::plan(double t, double &pos, double &vel, double &acc) const noexcept {
  vel = acc = 0.0;
  if (t < move_start_) {
    pos = from_;
    return;
  }
  const double tau = (t - move_start_) / duration_;
  if (tau >= 1.0) {
    pos = to_;
    return;
  }
  const double amp = to_ - from_, d = duration_;
  pos = from_ + amp * std::pow(tau, 3.0) * (10 - 15 * tau + 6 * std::pow(tau, 2.0));
  vel = amp / d * 30 * std::pow(tau, 2.0) * std::pow(1 - tau, 2.0);
  acc = amp / std::pow(d, 2.0) * 60 * tau * (1 - 3 * tau + 2 * std::pow(tau, 2.0));
}

void PointingUser::adapt() noexcept {
  // The load fraction the hold just ended showed: the belief plus what the feedback added;
  // none without a hold, or near the vertical where the weight barely shows.
  const double expected = gravity_ * std::cos(to_);
  const bool observed = effort_n_ > 0 && std::fabs(expected) > 0.2 * gravity_;
  const double error = observed ? effort_sum_ / static_cast<double>(effort_n_) / expected : 0.0;
  const double old = load_belief();
  // Smith et al. 2006, two states: x(n+1) = A x(n) + B e(n) for each, every movement.
  fast_ = m_.fast_retention * fast_ + m_.fast_rate * error;
  slow_ = m_.slow_retention * slow_ + m_.slow_rate * error;
  const double belief = load_belief();
  const double bounded = py_min(py_max(belief, -0.5), 1.5);
  fast_ += bounded - belief;  // the fast state absorbs the bound
  // What the internal model now predicts, the integral no longer has to hold.
  if (observed) integral_ -= (load_belief() - old) * expected / m_.integral_Nm_rad_s;
}

void PointingUser::start_movement(double t, double theta, double aimed, double duration,
                                  bool correction) noexcept {
  if (!correction) adapt();
  effort_sum_ = 0.0;
  effort_n_ = 0;
  from_ = theta;
  to_ = aimed;
  move_start_ = t;
  duration_ = duration;
  checked_ = false;
  if (history_.size() < history_.capacity()) {
    history_.push_back({t, to_, duration_, load_belief(), fast_, slow_, correction});
  }
}

void PointingUser::step(double t, const double *position, const double *velocity, double dt,
                        double *torque, double *drive) noexcept {
  const double theta = position[0], dtheta = velocity[0];
  const double *draws = draws_;
  if (draws_ != nullptr) draws_ += draws_per_step_;
  if (pending_ && t >= pending_time_) {
    target_ = pending_target_;
    corrections_left_ = m_.max_corrections;
    pending_ = false;
    pending_time_ = kInf;
    start_movement(t, theta, pending_aimed_, pending_duration_, false);
  }
  const std::size_t capacity = lag_ + 1;
  std::size_t slot;
  if (delay_size_ < capacity) {
    slot = (delay_head_ + delay_size_) % capacity;
    ++delay_size_;
  } else {  // the oldest entry leaves the line
    slot = delay_head_;
    delay_head_ = (delay_head_ + 1) % capacity;
  }
  // The arm as the user sees it, the entry the feedback reads (the line's oldest, not yet
  // overwritten; the current angle without delay or before the line fills): off the target
  // after the (sub-)movement's planned end and the latency, a corrective sub-movement.
  if (!checked_ && !pending_ && t >= move_start_ + duration_ + m_.correction_latency_s) {
    checked_ = true;
    const bool filled = lag_ > 0 && delay_size_ > 1;
    const double seen_theta = filled ? delay_[4 * delay_head_] : theta;
    const double miss = target_ - seen_theta;
    if (corrections_left_ > 0 && std::fabs(miss) > m_.correction_threshold_rad) {
      --corrections_left_;
      const double d = m_.correction_duration_s;
      const double sd = m_.endpoint_sd_rad + m_.endpoint_sd_per_speed_s * std::fabs(miss) / d;
      const double aim_error = draws != nullptr ? sd * draws[2] : 0.0;
      start_movement(t, theta, target_ + aim_error, d, true);
    }
  }
  double pos, vel, acc;
  plan(t, pos, vel, acc);
  double *entry = &delay_[4 * slot];
  entry[0] = theta;
  entry[1] = dtheta;
  entry[2] = pos;
  entry[3] = vel;
  const double *seen = &delay_[4 * delay_head_];
  const double error = seen[2] - seen[0];
  const bool holding = t >= move_start_ + duration_;
  if (holding) integral_ += error * dt;
  const double feedback = m_.stiffness_Nm_rad * error + m_.damping_Nms_rad * (seen[3] - seen[1]) +
                          m_.integral_Nm_rad_s * integral_;
  const double feedforward = inertia_ * acc + load_belief() * gravity_ * std::cos(pos);
  if (holding) {
    effort_sum_ += feedback;
    ++effort_n_;
  }
  const double desired = feedforward + feedback;
  // Both groups add the same co-contraction torque, so it cancels in the net torque.
  const double co =
      (m_.cocontraction + m_.cocontraction_gain * std::fabs(desired) / m_.max_flexor_Nm) *
      (m_.max_extensor_Nm);
  const double flexor_cmd = py_min(py_max(desired, 0.0) + co, m_.max_flexor_Nm);
  const double extensor_cmd = py_min(py_max(-desired, 0.0) + co, m_.max_extensor_Nm);
  flexor_ += activation_gain_ * (flexor_cmd - flexor_);
  extensor_ += activation_gain_ * (extensor_cmd - extensor_);
  double flexor = flexor_, extensor = extensor_;
  if (m_.noise_cv > 0.0 && draws != nullptr) {
    // Signal-dependent noise: its sd grows with the force (Harris & Wolpert 1998).
    noise_flexor_ = noise_a_ * noise_flexor_ + noise_b_ * draws[0];
    noise_extensor_ = noise_a_ * noise_extensor_ + noise_b_ * draws[1];
    flexor = py_max(flexor * (1.0 + m_.noise_cv * noise_flexor_), 0.0);
    extensor = py_max(extensor * (1.0 + m_.noise_cv * noise_extensor_), 0.0);
  }
  // The muscles' own viscoelasticity acts without the reflex delay.
  const double intrinsic = m_.intrinsic_stiffness_Nm_rad * (pos - theta) +
                           m_.intrinsic_damping_Nms_rad * (vel - dtheta);
  torque[0] = flexor - extensor + intrinsic;
  drive[0] = flexor_cmd / m_.max_flexor_Nm;
  drive[1] = extensor_cmd / m_.max_extensor_Nm;
}


// --- PostureUser -----------------------------------------------------------------------------

PostureUser::PostureUser(const PostureGains &gains) : g_(gains) {
  require(positive(gains.tone_time_constant_s),
          "posture user: the tone's time constant must be finite and > 0");
  for (std::size_t k = 0; k < 5; ++k) {
    require(std::isfinite(gains.kp[k]) && std::isfinite(gains.kd[k]) &&
                std::isfinite(gains.ki[k]) && std::isfinite(gains.tone_scale[k]) &&
                gains.tone_scale[k] >= 0.0,
            "posture user: the gains must be finite and the tone's scales >= 0");
  }
}

void PostureUser::prepare(double dt) {
  require(positive(dt), "posture user: the period must be finite and > 0");
}

void PostureUser::reset() noexcept {
  holding_ = false;
  integral_.fill(0.0);
  tone_.fill(0.0);
}

void PostureUser::relax() noexcept {
  holding_ = false;
  integral_.fill(0.0);
}

void PostureUser::hold(const double *quat, const double *hinges) noexcept {
  holding_ = true;
  for (std::size_t k = 0; k < 4; ++k) target_quat_[k] = quat[k];
  target_hinges_ = {hinges[0], hinges[1]};
  integral_.fill(0.0);
}

void PostureUser::step(double, const double *position, const double *velocity, double dt,
                       double *torque, double *) noexcept {
  // Involuntary tone: Ornstein-Uhlenbeck with its time constant.
  const double tau_c = g_.tone_time_constant_s;
  const double spread = std::sqrt(2 * dt / tau_c);
  const double *draws = draws_;
  if (draws_ != nullptr) draws_ += 5;
  for (std::size_t k = 0; k < 5; ++k) {
    const double draw = draws != nullptr ? draws[k] : 0.0;
    tone_[k] += -tone_[k] * dt / tau_c + g_.tone_scale[k] * spread * draw;
  }
  if (!holding_) {
    for (std::size_t k = 0; k < 5; ++k) torque[k] = tone_[k];
    return;
  }
  double error[5];
  mju_subQuat(error, target_quat_.data(), position);
  error[3] = target_hinges_[0] - position[4];
  error[4] = target_hinges_[1] - position[5];
  for (std::size_t k = 0; k < 5; ++k) {
    integral_[k] += error[k] * dt;
    torque[k] = g_.kp[k] * error[k] - g_.kd[k] * velocity[k] + g_.ki[k] * integral_[k] + tone_[k];
  }
}

// --- MuJoCo's errors and warnings ------------------------------------------------------------
//
// How MuJoCo reports (4.0.1): mju_error and mju_warning build an mjLogMessage and give it to
// the active log handler: the calling thread's own when one is set (_mjPRIVATE_setTlsLogHandler),
// else the process's (mju_setLogHandler). The process's default prints the message, appends it
// to MUJOCO_LOG.TXT, calls the legacy mju_user_error / mju_user_warning pointers when they are
// set, and after an error calls exit(): an error handler must not return. mj_warning counts
// every warning in mjData.warning[kind].number and prints only the first of each kind.
//
// What the loop does: for the length of run() it sets a thread-local handler, as MuJoCo's own
// Python bindings do around each call into MuJoCo (python/mujoco/errors.h), and restores the
// previous one before run() returns.
// - An error: the handler copies MuJoCo's message and the simulated time into the loop and
//   longjmps back to run(), which ends the stretch; the caller reads mujoco_error().
// - Any other message (a warning): forwarded to the handler that would have had it without us
//   (the thread's previous one, else the process's), so printing and a user's
//   mujoco.set_mju_user_warning callback behave as before. The counts come from mjData.warning,
//   read after every MuJoCo step.
//
// Why thread-local, not the global mju_user_error or mju_setLogHandler: the study runs loops in
// worker threads (a native stretch releases the GIL) and processes. A process-wide handler that
// two threads swap at once races (MuJoCo's global is a plain pointer), and one restored by the
// wrong thread stays installed after its run has ended. A thread-local handler is seen only by
// MuJoCo calls on its own thread; it nests (Python's mujoco functions, called from a Python law
// inside the loop, set and restore their own handler around the call, and ours is back after);
// and it leaves the process's handler and the legacy pointers alone. Python's mujoco module
// sets no process-wide handler on import (its modules only set the thread-local one around each
// call): without this, an error inside the loop reached MuJoCo's default and exited the process.
//
// Why longjmp, not a C++ exception: MuJoCo's engine is C, and unwinding a C++ exception through
// its frames is undefined unless it was built to allow it (-fexceptions), which its own
// bindings do not assume: they longjmp from the handler to a setjmp before the call, and throw
// only there, in C++. We do the same. The jump skips MuJoCo's frames, our handler and
// run_periods(), which hold no object with a destructor (the C++ rule for longjmp); what run()
// reads after the jump is in the loop's members or was set before setjmp. MuJoCo leaves its
// own state in mjData (its stack marks) as it was at the error: run() runs nothing more until
// the caller resets the data and calls start(). In the normal case this costs one setjmp and
// two thread-local stores per stretch and seven integer reads per MuJoCo step; nothing is
// allocated or thrown.

static_assert(mjNWARNING == kMujocoWarnings, "MuJoCo's warning kinds changed");
static_assert(mjWARN_INERTIA == 0 && mjWARN_CONTACTFULL == 1 && mjWARN_CNSTRFULL == 2 &&
                  mjWARN_BADQPOS == 3 && mjWARN_BADQVEL == 4 && mjWARN_BADQACC == 5 &&
                  mjWARN_BADCTRL == 6,
              "MuJoCo's warning kinds changed order");

const char *mujoco_warning_name(int kind) noexcept {
  static const char *const names[kMujocoWarnings] = {
      "mjWARN_INERTIA", "mjWARN_CONTACTFULL", "mjWARN_CNSTRFULL", "mjWARN_BADQPOS",
      "mjWARN_BADQVEL", "mjWARN_BADQACC",     "mjWARN_BADCTRL"};
  return kind >= 0 && kind < kMujocoWarnings ? names[kind] : "";
}

namespace {

// Where a MuJoCo error inside run() goes: the jump back and the loop's members to fill.
struct Trap {
  std::jmp_buf jump;
  mjfLogHandler forward;  // the handler this thread would use without us (null: the process's)
  const mjData *data;
  char *message;
  std::size_t size;
  double *time;
};

// The trap of the run() in progress on this thread (null outside one).
thread_local Trap *active_trap = nullptr;

// "func: subject" on one line: MuJoCo's line breaks and their indentation become "; ".
void one_line(const mjLogMessage *msg, char *out, std::size_t size) noexcept {
  char text[kMujocoMessage];
  if (msg->func != nullptr) {
    std::snprintf(text, sizeof text, "%s: %s", msg->func, msg->subject);
  } else {
    std::snprintf(text, sizeof text, "%s", msg->subject);
  }
  std::size_t at = 0;
  for (const char *c = text; *c != '\0' && at + 3 < size; ++c) {
    if (*c == '\n' || *c == '\r') {
      while (c[1] == ' ' || c[1] == '\t' || c[1] == '\n' || c[1] == '\r') ++c;
      if (c[1] == '\0') break;
      out[at++] = ';';
      out[at++] = ' ';
    } else {
      out[at++] = *c;
    }
  }
  out[at] = '\0';
}

void on_mujoco_message(const mjLogMessage *msg) {
  Trap *trap = active_trap;
  if (trap == nullptr || msg->level != mjLOG_ERROR) {
    const mjfLogHandler next = trap != nullptr && trap->forward != nullptr
                                   ? trap->forward
                                   : _mjPRIVATE_getGlobalLogHandler();
    if (next != nullptr && next != &on_mujoco_message) next(msg);
    return;
  }
  one_line(msg, trap->message, trap->size);
  *trap->time = trap->data->time;
  std::longjmp(trap->jump, 1);
}

}  // namespace

// --- Loop ------------------------------------------------------------------------------------

namespace {

Layout layout_of(const PlantShape &s) {
  Layout l;
  int at = 0;
  auto next = [&at](int size) {
    Section section{at, size};
    at += size;
    return section;
  };
  l.t = next(1);
  l.q = next(s.joints);
  l.dq = next(s.joints);
  l.force = next(s.forces);
  l.tau_cmd = next(s.joints);
  l.tau_motor = next(s.joints);
  l.human_position = next(s.human_position);
  l.human_torque = next(s.human_torques);
  l.human_drive = next(s.human_drives);
  l.law_mode = next(1);
  l.saturated = next(1);
  l.force_target = next(1);
  l.force_true = next(s.forces);
  l.record = next(s.record);
  l.columns = at;
  return l;
}

void copy(const std::vector<double> &from, double *to) noexcept {
  for (double v : from) *to++ = v;
}

}  // namespace

Loop::Loop(Plant &plant, const Measurement &measurement, double dt, int substeps)
    : plant_(&plant), measurement_(measurement), dt_(dt), substeps_(substeps) {
  const PlantShape &s = plant.shape();
  require(positive(dt), "loop: the control period must be finite and > 0");
  require(substeps >= 1, "loop: at least one MuJoCo step per control period");
  require(measurement.delay_samples >= 0, "loop: delay_samples must be >= 0");
  require(std::isfinite(measurement.encoder_resolution_rad) &&
              measurement.encoder_resolution_rad >= 0.0,
          "loop: the encoder resolution must be finite and >= 0");
  require(std::isfinite(measurement.velocity_cutoff_hz) && measurement.velocity_cutoff_hz >= 0.0,
          "loop: the velocity cutoff must be finite and >= 0 (0: the simulator's velocity)");
  require(measurement.forces.size() == size_of(s.forces),
          "loop: one sensor spec per force channel of the plant");
  for (const ForceSensorSpec &spec : measurement.forces) sensors_.emplace_back(spec, 1.0 / dt);
  if (measurement.velocity_cutoff_hz > 0.0) {
    velocity_alpha_ = 1.0 - std::exp(-2.0 * kPi * measurement.velocity_cutoff_hz * dt);
  }
  layout_ = layout_of(s);
  const std::size_t J = size_of(s.joints), F = size_of(s.forces);
  for (std::vector<double> *v : {&q_raw_, &dq_raw_, &q_, &q_prev_, &dq_, &tau_cmd_, &tau_,
                                 &tau_motor_}) {
    v->assign(J, 0.0);
  }
  force_true_.assign(F, 0.0);
  force_.assign(F, 0.0);
  human_position_.assign(size_of(s.human_position), 0.0);
  human_velocity_.assign(size_of(s.human_velocity), 0.0);
  human_torque_.assign(size_of(s.human_torques), 0.0);
  human_drive_.assign(size_of(s.human_drives), 0.0);
  pending_.assign(size_of(measurement.delay_samples) * J, 0.0);
}

void Loop::check(const Law &law, const Human &human) const {
  const PlantShape &s = plant_->shape();
  require(law.joints() == s.joints,
          "loop: the law drives " + std::to_string(law.joints()) + " joints, the plant has " +
              std::to_string(s.joints));
  require(law.forces() <= s.forces,
          "loop: the law reads " + std::to_string(law.forces()) +
              " force channels, the plant has " + std::to_string(s.forces));
  require(human.positions() == s.human_position && human.velocities() == s.human_velocity &&
              human.torques() == s.human_torques && human.drives() == s.human_drives,
          "loop: the user's model is for another plant (its joints differ)");
}

double Loop::encoder(double q) const noexcept {
  const double resolution = measurement_.encoder_resolution_rad;
  return resolution > 0 ? std::nearbyint(q / resolution) * resolution : q;
}

void Loop::start(Law &law, Human &human, const double *tare_draws) noexcept {
  plant_->sense(q_raw_.data(), dq_raw_.data(), force_true_.data());
  for (std::size_t c = 0; c < sensors_.size(); ++c) {
    sensors_[c].reset(force_true_[c], tare_draws != nullptr ? tare_draws[c] : 0.0);
  }
  law.reset();
  human.reset();
  for (std::size_t j = 0; j < q_raw_.size(); ++j) {
    q_prev_[j] = encoder(q_raw_[j]);
    dq_[j] = 0.0;
  }
  for (double &tau : pending_) tau = 0.0;
  pending_head_ = 0;
  mujoco_failed_ = false;
  error_[0] = '\0';
  error_time_ = kNaN;
}

void Loop::count_warnings() noexcept {
  // mjData.warning[k].number only grows, except when MuJoCo resets the data after a bad
  // state (mj_checkPos/Vel/Acc): the count starts again from the warning that caused it.
  const mjData *d = plant_->data();
  for (std::size_t k = 0; k < size_of(kMujocoWarnings); ++k) {
    const int now = d->warning[k].number;
    if (now == seen_[k]) continue;
    warnings_[k] += now > seen_[k] ? now - seen_[k] : now;
    seen_[k] = now;
  }
}

std::size_t Loop::run(Law &law, Human &human, std::size_t n, const double *sensor_draws,
                      const double *human_draws, const double *force_override,
                      double *log) noexcept {
  if (mujoco_failed_) return 0;  // MuJoCo's data is as the error left it: start() again
  periods_ = 0;
  const mjData *d = plant_->data();
  for (std::size_t k = 0; k < size_of(kMujocoWarnings); ++k) seen_[k] = d->warning[k].number;
  // The design and why it is safe: "MuJoCo's errors and warnings" above.
  Trap trap;
  trap.data = d;
  trap.message = error_.data();
  trap.size = error_.size();
  trap.time = &error_time_;
  Trap *const outer = active_trap;
  const mjfLogHandler previous = _mjPRIVATE_setTlsLogHandler(&on_mujoco_message);
  // A loop run from inside another's stretch (a Python law's callback) forwards where the
  // outer one does.
  trap.forward = previous == &on_mujoco_message && outer != nullptr ? outer->forward : previous;
  active_trap = &trap;
  if (setjmp(trap.jump) == 0) {
    periods_ = run_periods(law, human, n, sensor_draws, human_draws, force_override, log);
  } else {
    mujoco_failed_ = true;
  }
  active_trap = outer;
  _mjPRIVATE_setTlsLogHandler(previous);
  count_warnings();
  return periods_;
}

std::size_t Loop::run_periods(Law &law, Human &human, std::size_t n, const double *sensor_draws,
                              const double *human_draws, const double *force_override,
                              double *log) noexcept {
  const mjModel *m = plant_->model();
  mjData *d = plant_->data();
  const std::size_t J = q_.size(), F = force_.size();
  const std::size_t delay = size_of(measurement_.delay_samples);
  const bool differenced = measurement_.velocity_cutoff_hz > 0.0;
  const std::vector<double> &limits = plant_->torque_limits();
  const Layout &L = layout_;
  human.set_draws(human_draws);
  for (std::size_t k = 0; k < n; ++k) {
    periods_ = k;  // what run() returns if MuJoCo raises an error in this period
    const double t = d->time;
    plant_->sense(q_raw_.data(), dq_raw_.data(), force_true_.data());
    for (std::size_t j = 0; j < J; ++j) {
      q_[j] = encoder(q_raw_[j]);
      if (differenced) {
        dq_[j] += velocity_alpha_ * ((q_[j] - q_prev_[j]) / dt_ - dq_[j]);
        q_prev_[j] = q_[j];
      } else {
        dq_[j] = dq_raw_[j];
      }
    }
    for (std::size_t c = 0; c < F; ++c) {
      const double *draw = sensor_draws != nullptr ? sensor_draws + 2 * (k * F + c) : nullptr;
      force_[c] = sensors_[c].measure(force_true_[c], draw ? draw[0] : 0.0, draw ? draw[1] : 0.0);
      if (force_override != nullptr) {
        const double reading = force_override[k * F + c];
        if (reading == reading) force_[c] = reading;
      }
    }
    law.step(q_.data(), dq_.data(), force_.data(), dt_, tau_cmd_.data());
    if (law.failed()) return k;
    if (delay > 0) {
      double *slot = &pending_[pending_head_ * J];
      for (std::size_t j = 0; j < J; ++j) {
        tau_[j] = slot[j];
        slot[j] = tau_cmd_[j];
      }
      pending_head_ = (pending_head_ + 1) % delay;
    } else {
      for (std::size_t j = 0; j < J; ++j) tau_[j] = tau_cmd_[j];
    }
    bool saturated = law.saturated();
    for (std::size_t j = 0; j < J; ++j) {
      const double tau = tau_[j];
      tau_motor_[j] = tau == tau ? py_min(py_max(tau, -limits[j]), limits[j]) : 0.0;
      if (tau_motor_[j] != tau) saturated = true;
    }
    plant_->human_state(human_position_.data(), human_velocity_.data());
    human.step(t, human_position_.data(), human_velocity_.data(), dt_, human_torque_.data(),
               human_drive_.data());
    double *row = log != nullptr ? log + k * size_of(L.columns) : nullptr;
    if (row != nullptr) {
      row[L.t.offset] = t;
      copy(q_, row + L.q.offset);
      copy(dq_, row + L.dq.offset);
      copy(force_, row + L.force.offset);
      copy(tau_cmd_, row + L.tau_cmd.offset);
      copy(tau_motor_, row + L.tau_motor.offset);
      copy(human_position_, row + L.human_position.offset);
      copy(human_torque_, row + L.human_torque.offset);
      copy(human_drive_, row + L.human_drive.offset);
      row[L.law_mode.offset] = law.mode();
      row[L.saturated.offset] = saturated ? 1.0 : 0.0;
      row[L.force_target.offset] = law.force_target();
      copy(force_true_, row + L.force_true.offset);
      plant_->record(row + L.record.offset);
    }
    plant_->actuate(tau_motor_.data(), human_torque_.data());
    for (int s = 0; s < substeps_; ++s) {
      mj_step(m, d);
      count_warnings();
    }
  }
  return n;
}

int mujoco_header_version() noexcept { return mjVERSION_HEADER; }
int mujoco_library_version() noexcept { return mj_version(); }

}  // namespace armweight::sim
