// The simulator's closed loop; see sim.hpp. The arithmetic follows the order of the operations
// of the Python loops it replaced (tests/data/loop_vectors/README.md), so that both agree to
// 1e-9.
#include "armweight/sim.hpp"

#include <mujoco/mujoco.h>

#include <cmath>
#include <csetjmp>
#include <string>
#include <utility>

#include "sim_detail.hpp"
#include "sim_mujoco.hpp"

namespace armweight::sim {
using namespace detail;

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
