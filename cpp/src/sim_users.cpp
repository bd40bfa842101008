// The simulator's users (the human side of the loop); see sim.hpp. The arithmetic follows the
// order of the operations of the Python users they replaced (tests/data/loop_vectors/README.md).
#include <mujoco/mujoco.h>

#include <cmath>
#include <string>

#include "armweight/sim.hpp"
#include "sim_detail.hpp"

namespace armweight::sim {
using namespace detail;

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

}  // namespace armweight::sim
