// The simulator's closed loop; see sim.hpp. The arithmetic follows the order of the operations
// of the Python loop it replaced (tests/data/loop_vectors), so that both agree to 1e-9.
#include "armweight/sim.hpp"

#include <mujoco/mujoco.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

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

}  // namespace

double Law::target() const noexcept { return kNaN; }

// --- SensorChain -----------------------------------------------------------------------------

SensorChain::SensorChain(const ForceSensorSpec &spec, double rate_hz) : spec_(spec) {
  require(positive(rate_hz), "sensor: the sampling rate must be finite and > 0");
  require(positive(spec.cutoff_hz), "sensor: cutoff_hz must be finite and > 0");
  require(std::isfinite(spec.noise_N) && spec.noise_N >= 0.0, "sensor: noise_N must be >= 0");
  require(std::isfinite(spec.bias_drift_N_sqrt_s) && spec.bias_drift_N_sqrt_s >= 0.0,
          "sensor: bias_drift_N_sqrt_s must be >= 0");
  require(std::isfinite(spec.tare_error_N) && spec.tare_error_N >= 0.0,
          "sensor: tare_error_N must be >= 0");
  require(positive(spec.range_N), "sensor: range_N must be finite and > 0");
  const double dt = 1.0 / rate_hz;
  alpha_ = 1.0 - std::exp(-2.0 * kPi * spec.cutoff_hz * dt);
  drift_step_ = spec.bias_drift_N_sqrt_s * std::sqrt(dt);
}

void SensorChain::reset(double force, double tare_draw) noexcept {
  filtered_ = force;
  bias_ = spec_.tare_error_N * tare_draw;
}

double SensorChain::measure(double force, double drift_draw, double noise_draw) noexcept {
  filtered_ += alpha_ * (force - filtered_);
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

double PositionLaw::step(double q, double dq, double /*F*/, double dt) noexcept {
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
  return compensation_.torque(q, dq) + kp_ * error + kd_ * (target_velocity - dq) +
         ki_ * integral_;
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

HumanOutput RelaxedUser::step(double, double, double, double) noexcept {
  if (sway_Nm_ == 0.0 || draws_ == nullptr) return {};
  sway_ = a_ * sway_ + b_ * *draws_++;
  return {sway_, 0.0, 0.0};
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
}

void PointingUser::reset() noexcept {
  load_belief_ = m_.initial_load_belief;
  from_ = to_ = theta_start_;
  move_start_ = -kInf;
  duration_ = 1.0;
  pending_ = false;
  pending_time_ = kInf;
  integral_ = 0.0;
  // At rest in the initial posture, holding the weight the user believes they carry.
  const double hold = load_belief_ * gravity_ * std::cos(theta_start_);
  const double co = m_.cocontraction * m_.max_extensor_Nm;
  flexor_ = py_max(hold, 0.0) + co;
  extensor_ = py_max(-hold, 0.0) + co;
  effort_sum_ = 0.0;
  effort_n_ = 0;
  delay_head_ = delay_size_ = 0;
  history_.clear();
}

void PointingUser::set_target(double aimed, double start_time, double duration) {
  require(std::isfinite(aimed) && std::isfinite(start_time) && positive(duration),
          "pointing user: the target, start time and duration must be finite (duration > 0)");
  pending_ = true;
  pending_target_ = aimed;
  pending_time_ = start_time;
  pending_duration_ = duration;
  // The movement is logged in step(): make room now, off the real-time path.
  history_.reserve(history_.size() + 1);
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

void PointingUser::start_movement(double t, double theta) noexcept {
  // Adapt the load belief to what the feedback added during the hold just ended.
  if (effort_n_ > 0) {
    const double mean_effort = effort_sum_ / static_cast<double>(effort_n_);
    const double expected = gravity_ * std::cos(to_);
    if (std::fabs(expected) > 0.2 * gravity_) {
      const double observed = load_belief_ + mean_effort / expected;
      const double old = load_belief_;
      load_belief_ += m_.adaptation_rate * (observed - load_belief_);
      load_belief_ = py_min(py_max(load_belief_, -0.5), 1.5);
      // What the internal model now predicts, the integral no longer has to hold.
      integral_ -= (load_belief_ - old) * expected / m_.integral_Nm_rad_s;
    }
  }
  effort_sum_ = 0.0;
  effort_n_ = 0;
  from_ = theta;
  to_ = pending_target_;
  move_start_ = t;
  duration_ = pending_duration_;
  if (history_.size() < history_.capacity()) history_.push_back({t, to_, duration_, load_belief_});
  pending_ = false;
  pending_time_ = kInf;
}

HumanOutput PointingUser::step(double t, double theta, double dtheta, double dt) noexcept {
  if (pending_ && t >= pending_time_) start_movement(t, theta);
  double pos, vel, acc;
  plan(t, pos, vel, acc);
  const std::size_t capacity = lag_ + 1;
  std::size_t slot;
  if (delay_size_ < capacity) {
    slot = (delay_head_ + delay_size_) % capacity;
    ++delay_size_;
  } else {  // the oldest entry leaves the line
    slot = delay_head_;
    delay_head_ = (delay_head_ + 1) % capacity;
  }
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
  const double feedforward = inertia_ * acc + load_belief_ * gravity_ * std::cos(pos);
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
  // The muscles' own viscoelasticity acts without the reflex delay.
  const double intrinsic = m_.intrinsic_stiffness_Nm_rad * (pos - theta) +
                           m_.intrinsic_damping_Nms_rad * (vel - dtheta);
  return {flexor_ - extensor_ + intrinsic, flexor_cmd / m_.max_flexor_Nm,
          extensor_cmd / m_.max_extensor_Nm};
}

// --- Loop ------------------------------------------------------------------------------------

Loop::Loop(const AblePlant &plant, const ForceSensorSpec &sensor, double dt, int substeps,
           int delay_samples, double encoder_resolution_rad, double velocity_cutoff_hz)
    : plant_(plant),
      sensor_(sensor, positive(dt) ? 1.0 / dt : kNaN),
      dt_(dt),
      substeps_(substeps),
      resolution_(encoder_resolution_rad) {
  require(plant.model != nullptr && plant.data != nullptr, "loop: no MuJoCo model and data");
  require(substeps >= 1, "loop: at least one MuJoCo step per control period");
  require(delay_samples >= 0, "loop: delay_samples must be >= 0");
  require(std::isfinite(encoder_resolution_rad) && encoder_resolution_rad >= 0.0,
          "loop: the encoder resolution must be finite and >= 0");
  require(positive(velocity_cutoff_hz), "loop: the velocity cutoff must be finite and > 0");
  require(positive(plant.torque_limit_Nm), "loop: the torque limit must be finite and > 0");
  const mjModel *m = plant.model;
  require(plant.q_qpos >= 0 && plant.q_qpos < m->nq && plant.q_dof >= 0 && plant.q_dof < m->nv,
          "loop: the robot joint's addresses are outside the model");
  require(plant.elbow_qpos < m->nq && plant.elbow_dof < m->nv,
          "loop: the elbow's addresses are outside the model");
  require(plant.force_adr >= 0 && plant.force_adr + 2 < m->nsensordata,
          "loop: the force sensor's address is outside the model");
  require(plant.motor_ctrl >= 0 && plant.motor_ctrl < m->nu && plant.muscle_ctrl < m->nu,
          "loop: the actuators are outside the model");
  velocity_alpha_ = 1.0 - std::exp(-2.0 * kPi * velocity_cutoff_hz * dt);
  pending_.assign(static_cast<std::size_t>(delay_samples), 0.0);
}

double Loop::encoder(double q) const noexcept {
  return resolution_ > 0 ? std::nearbyint(q / resolution_) * resolution_ : q;
}

void Loop::start(Law &law, Human &human, double tare_draw) noexcept {
  sensor_.reset(plant_.data->sensordata[plant_.force_adr + 2], tare_draw);
  law.reset();
  human.reset();
  q_prev_ = encoder(plant_.data->qpos[plant_.q_qpos]);
  dq_ = 0.0;
  for (double &tau : pending_) tau = 0.0;
  pending_head_ = 0;
}

std::size_t Loop::run(Law &law, Human &human, std::size_t n, const double *sensor_draws,
                      const double *human_draws, const double *force_override,
                      double *log) noexcept {
  const mjModel *m = plant_.model;
  mjData *d = plant_.data;
  const double limit = plant_.torque_limit_Nm;
  const bool has_user = plant_.elbow_qpos >= 0;
  human.set_draws(human_draws);
  for (std::size_t k = 0; k < n; ++k) {
    const double t = d->time;
    const double q = encoder(d->qpos[plant_.q_qpos]);
    dq_ += velocity_alpha_ * ((q - q_prev_) / dt_ - dq_);
    q_prev_ = q;
    const double F_true = d->sensordata[plant_.force_adr + 2];
    double F = sensor_.measure(F_true, sensor_draws[2 * k], sensor_draws[2 * k + 1]);
    if (force_override != nullptr && force_override[k] == force_override[k]) {
      F = force_override[k];
    }
    const double tau_cmd = law.step(q, dq_, F, dt_);
    if (law.failed()) return k;
    double tau = tau_cmd;
    if (!pending_.empty()) {
      tau = pending_[pending_head_];
      pending_[pending_head_] = tau_cmd;
      pending_head_ = (pending_head_ + 1) % pending_.size();
    }
    const double tau_motor = tau == tau ? py_min(py_max(tau, -limit), limit) : 0.0;
    const bool saturated = tau_motor != tau || law.saturated();
    const double theta = has_user ? d->qpos[plant_.elbow_qpos] : kNaN;
    const double dtheta = has_user ? d->qvel[plant_.elbow_dof] : kNaN;
    const HumanOutput h = human.step(t, theta, dtheta, dt_);
    double *row = log + k * kColumns;
    row[kT] = t;
    row[kQ] = q;
    row[kDq] = dq_;
    row[kF] = F;
    row[kTauCmd] = tau_cmd;
    row[kTauMotor] = tau_motor;
    row[kThetaH] = theta;
    row[kFTrue] = F_true;
    row[kTauMuscle] = h.torque;
    row[kFlexor] = h.flexor;
    row[kExtensor] = h.extensor;
    row[kLawMode] = law.mode();
    row[kSaturated] = saturated ? 1.0 : 0.0;
    row[kFTarget] = law.target();
    d->ctrl[plant_.motor_ctrl] = tau_motor;
    if (plant_.muscle_ctrl >= 0) d->ctrl[plant_.muscle_ctrl] = h.torque;
    for (int s = 0; s < substeps_; ++s) mj_step(m, d);
  }
  return n;
}

// --- ArmLoop ---------------------------------------------------------------------------------

ArmLoop::ArmLoop(const ArmPlantSpec &plant, RobotGravity gravity, const ArmGains &gains, double dt,
                 int substeps)
    : plant_(plant), gravity_(std::move(gravity)), gains_(gains), dt_(dt), substeps_(substeps) {
  nq_ = gravity_.nq();
  const auto n = static_cast<std::size_t>(nq_);
  require(plant.model != nullptr && plant.data != nullptr, "arm loop: no MuJoCo model and data");
  require(positive(dt), "arm loop: the control period must be finite and > 0");
  require(substeps >= 1, "arm loop: at least one MuJoCo step per control period");
  require(plant.robot_qpos.size() == n && plant.robot_dof.size() == n &&
              plant.actuators.size() == n,
          "arm loop: one qpos, dof and actuator address per robot joint");
  require(gains.kp.size() == n && gains.kd.size() == n && gains.ki.size() == n &&
              gains.limits.size() == n,
          "arm loop: one gain and one limit per robot joint");
  const mjModel *m = plant.model;
  for (std::size_t j = 0; j < n; ++j) {
    require(plant.robot_qpos[j] >= 0 && plant.robot_qpos[j] < m->nq && plant.robot_dof[j] >= 0 &&
                plant.robot_dof[j] < m->nv && plant.actuators[j] >= 0 && plant.actuators[j] < m->nu,
            "arm loop: a robot joint's addresses are outside the model");
  }
  require(plant.ball_qpos >= 0 && plant.ball_qpos + 4 <= m->nq,
          "arm loop: the shoulder's address is outside the model");
  for (int dof : plant.human_dof) require(dof >= 0 && dof < m->nv, "arm loop: a human dof is outside the model");
  for (int adr : plant.hinge_qpos) require(adr >= 0 && adr < m->nq, "arm loop: a human hinge is outside the model");
  for (int adr : plant.sensor_index) {
    require(adr >= 0 && adr < m->nsensordata, "arm loop: a cuff sensor is outside the model");
  }
  require(plant.upper_arm_body >= 0 && plant.upper_arm_body < m->nbody,
          "arm loop: the upper arm's body is outside the model");
  require(positive(gains.tone_time_constant_s), "arm loop: the tone's time constant must be > 0");
  target_.assign(n, 0.0);
  integral_.assign(n, 0.0);
  q_.assign(n, 0.0);
  dq_.assign(n, 0.0);
  tau_.assign(n, 0.0);
  position_.assign(n, 0.0);
  support_tau_.assign(n, 0.0);
}

void ArmLoop::set_target(const double *q) noexcept {
  for (int j = 0; j < nq_; ++j) target_[static_cast<std::size_t>(j)] = q[j];
}

void ArmLoop::clear_integral() noexcept {
  for (double &v : integral_) v = 0.0;
}

void ArmLoop::relax() noexcept {
  holding_ = false;
  human_integral_.fill(0.0);
}

void ArmLoop::hold(const double *quat, const double *hinges) noexcept {
  holding_ = true;
  for (int k = 0; k < 4; ++k) target_quat_[static_cast<std::size_t>(k)] = quat[k];
  target_hinges_ = {hinges[0], hinges[1]};
  human_integral_.fill(0.0);
}

void ArmLoop::human_torque(const double *draws, double *out) noexcept {
  const mjData *d = plant_.data;
  // Involuntary tone: Ornstein-Uhlenbeck with its time constant.
  const double tau_c = gains_.tone_time_constant_s;
  const double spread = std::sqrt(2 * dt_ / tau_c);
  for (std::size_t k = 0; k < 5; ++k) {
    tone_[k] += -tone_[k] * dt_ / tau_c + gains_.tone_scale[k] * spread * draws[k];
  }
  if (!holding_) {
    for (std::size_t k = 0; k < 5; ++k) out[k] = tone_[k];
    return;
  }
  double quat[4];
  for (int k = 0; k < 4; ++k) quat[k] = d->qpos[plant_.ball_qpos + k];
  double error[5];
  mju_subQuat(error, target_quat_.data(), quat);
  error[3] = target_hinges_[0] - d->qpos[plant_.hinge_qpos[0]];
  error[4] = target_hinges_[1] - d->qpos[plant_.hinge_qpos[1]];
  for (std::size_t k = 0; k < 5; ++k) {
    human_integral_[k] += error[k] * dt_;
    const double velocity = d->qvel[plant_.human_dof[k]];
    out[k] = gains_.human_kp[k] * error[k] - gains_.human_kd[k] * velocity +
             gains_.human_ki[k] * human_integral_[k] + tone_[k];
  }
}

std::size_t ArmLoop::run(std::size_t n, const double *path, double blend_s,
                         const double *tone_draws, double *log) noexcept {
  const mjModel *m = plant_.model;
  mjData *d = plant_.data;
  const auto nq = static_cast<std::size_t>(nq_);
  const int width = columns();
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t j = 0; j < nq; ++j) {
      q_[j] = d->qpos[plant_.robot_qpos[j]];
      dq_[j] = d->qvel[plant_.robot_dof[j]];
    }
    if (path != nullptr) set_target(path + k * nq);
    gravity_.torque(q_.data(), tau_.data());
    for (double &v : position_) v = 0.0;
    if (support_ == nullptr || blend_ < 1.0) {
      for (std::size_t j = 0; j < nq; ++j) {
        const double error = target_[j] - q_[j];
        integral_[j] += error * dt_;
        position_[j] = gains_.kp[j] * error - gains_.kd[j] * dq_[j] + gains_.ki[j] * integral_[j];
      }
    }
    if (support_ != nullptr) {
      blend_ = blend_s > 0 ? py_min(1.0, static_cast<double>(k + 1) * dt_ / blend_s) : 1.0;
      support_->torque(q_.data(), support_tau_.data());
      if (support_->failed()) return k;
      for (std::size_t j = 0; j < nq; ++j) {
        tau_[j] = tau_[j] + blend_ * support_tau_[j] + (1.0 - blend_) * position_[j];
      }
    } else {
      for (std::size_t j = 0; j < nq; ++j) tau_[j] = tau_[j] + position_[j];
    }
    for (std::size_t j = 0; j < nq; ++j) {  // numpy.clip: NaN stays NaN
      const double limit = gains_.limits[j];
      if (tau_[j] == tau_[j]) tau_[j] = std::fmin(std::fmax(tau_[j], -limit), limit);
    }
    human_torque(tone_draws + 5 * k, human_.data());
    for (std::size_t j = 0; j < nq; ++j) d->ctrl[plant_.actuators[j]] = tau_[j];
    for (std::size_t c = 0; c < 5; ++c) d->qfrc_applied[plant_.human_dof[c]] = human_[c];
    for (int s = 0; s < substeps_; ++s) mj_step(m, d);
    if (log == nullptr) continue;
    double *row = log + k * static_cast<std::size_t>(width);
    *row++ = d->time;
    for (std::size_t j = 0; j < nq; ++j) *row++ = d->qpos[plant_.robot_qpos[j]];
    for (std::size_t j = 0; j < nq; ++j) *row++ = tau_[j];
    // The sensors give what the robot's link exerts on the (massless) cuff body: the user's
    // wrench on the robot is its opposite.
    for (int adr : plant_.sensor_index) *row++ = -d->sensordata[adr];
    const mjtNum *R = d->xmat + 9 * plant_.upper_arm_body;
    for (int c = 0; c < 9; ++c) *row++ = R[c];
    for (std::size_t c = 0; c < 5; ++c) *row++ = human_[c];
  }
  return n;
}

int mujoco_header_version() noexcept { return mjVERSION_HEADER; }
int mujoco_library_version() noexcept { return mj_version(); }

}  // namespace armweight::sim
