// The session host's real-time loop (armweight/host.hpp).
#include "armweight/host.hpp"
#include "monotonic.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace armweight::host {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::int64_t kNs = monotonic::kNs;
// IDLE commands sent after the loop ends, so that a device that loses one still sees zero.
constexpr int kFinalIdle = 5;
// Histogram bins: 1 us each, up to 50 ms.

using monotonic::now_ns;
using monotonic::sleep_until;

void require(bool condition, const char *message) {
  if (!condition) throw std::invalid_argument(message);
}

bool finite_state(const aw_device_state &s) noexcept {
  if (!std::isfinite(s.device_time_s)) return false;
  for (int j = 0; j < s.joints; ++j) {
    if (!std::isfinite(s.q[j]) || !std::isfinite(s.dq[j]) || !std::isfinite(s.tau[j])) {
      return false;
    }
  }
  for (int c = 0; c < s.forces; ++c) {
    if (!std::isfinite(s.force[c])) return false;
  }
  return true;
}

// V's minimum-jerk move (armweight.sim.synthetic.minimum_jerk, as simulate_calibration's moves
// sample it): s = (k + 1) / n for period k of n.
void minimum_jerk(double from, double to, double s, double duration_s, double &q,
                  double &dq) noexcept {
  const double s3 = s * s * s;
  q = from + (to - from) * (10.0 * s3 - 15.0 * s3 * s + 6.0 * s3 * s * s);
  dq = (to - from) * 30.0 * s * s * (1.0 - s) * (1.0 - s) / duration_s;
}

}  // namespace

const char *reason_name(Reason reason) noexcept {
  switch (reason) {
    case Reason::running: return "running";
    case Reason::completed: return "completed";
    case Reason::stop_requested: return "stop_requested";
    case Reason::watchdog: return "watchdog";
    case Reason::emergency_stop: return "emergency_stop";
    case Reason::device_fault: return "device_fault";
    case Reason::device_restarted: return "device_restarted";
    case Reason::joint_range: return "joint_range";
    case Reason::bad_torque: return "bad_torque";
    case Reason::driver_error: return "driver_error";
    case Reason::no_device: return "no_device";
    case Reason::device_mismatch: return "device_mismatch";
  }
  return "unknown";
}

Layout make_layout(int joints, int forces) noexcept {
  Layout l;
  int at = 0;
  auto take = [&at](Section &s, int size) {
    s.offset = at;
    s.size = size;
    at += size;
  };
  take(l.t, 1);
  take(l.host_time, 1);
  take(l.device_time, 1);
  take(l.state_sequence, 1);
  take(l.fresh, 1);
  take(l.status, 1);
  take(l.q, joints);
  take(l.dq, joints);
  take(l.force, forces);
  take(l.tau_motor, joints);
  take(l.tau, joints);
  take(l.q_ref, joints);
  take(l.law_mode, 1);
  take(l.saturated, 1);
  take(l.force_target, 1);
  take(l.segment, 1);
  take(l.pose, 1);
  take(l.movement, 1);
  take(l.target, 1);
  take(l.cue, 1);
  take(l.phase, 1);
  take(l.relaxed, 1);
  take(l.attempt, 1);
  take(l.ramp, 1);
  take(l.latency, 1);
  take(l.period, 1);
  take(l.work, 1);
  l.columns = at;
  return l;
}

// --- Host ------------------------------------------------------------------------------------

Host::Host(const aw_driver &driver, void *device, const HostSettings &settings,
           std::vector<Controller *> controllers, std::vector<Segment> schedule,
           std::vector<double> table)
    : driver_(driver),
      device_(device),
      settings_(settings),
      controllers_(std::move(controllers)),
      schedule_(std::move(schedule)),
      table_(std::move(table)),
      layout_(make_layout(settings.joints, settings.forces)),
      ring_(settings.ring_rows, static_cast<std::size_t>(layout_.columns)) {
  const HostSettings &s = settings_;
  require(driver_.struct_size >= sizeof(aw_driver) && driver_.read_state != nullptr &&
              driver_.write_command != nullptr,
          "host: the driver must fill struct_size, read_state and write_command");
  require(device_ != nullptr, "host: the driver did not open a device");
  require(driver_.clock == AW_CLOCK_HOST || driver_.clock == AW_CLOCK_DEVICE,
          "host: the driver's clock must be AW_CLOCK_HOST or AW_CLOCK_DEVICE");
  require(std::isfinite(s.period_s) && s.period_s >= 1e-4 && s.period_s <= 0.1,
          "host: period_s must be within [0.1 ms, 100 ms]");
  require(s.joints >= 1 && s.joints <= kMaxJoints, "host: joints must be within [1, 8]");
  require(s.forces >= 0 && s.forces <= kMaxForces, "host: forces must be within [0, 12]");
  for (int j = 0; j < s.joints; ++j) {
    require(std::isfinite(s.torque_limit[j]) && s.torque_limit[j] > 0.0,
            "host: each torque_limit must be finite and > 0 N m");
    require(std::isfinite(s.q_min[j]) && std::isfinite(s.q_max[j]) && s.q_min[j] < s.q_max[j],
            "host: each joint needs a finite range with q_min < q_max");
  }
  require(std::isfinite(s.range_margin_rad) && s.range_margin_rad >= 0.0,
          "host: range_margin_rad must be finite and >= 0");
  require(s.watchdog_periods >= 1, "host: watchdog_periods must be >= 1");
  require(std::isfinite(s.ramp_in_s) && s.ramp_in_s >= 0.0 && std::isfinite(s.ramp_out_s) &&
              s.ramp_out_s >= 0.0,
          "host: ramp_in_s and ramp_out_s must be finite and >= 0");
  require(std::isfinite(s.wait_ratio) && s.wait_ratio >= 1.0, "host: wait_ratio must be >= 1");
  require(std::isfinite(s.connect_timeout_s) && s.connect_timeout_s > 0.0,
          "host: connect_timeout_s must be > 0");
  require(s.priority >= 0 && s.priority <= 99, "host: priority must be within [0, 99]");
  require(std::isfinite(s.gate_stale_s) && s.gate_stale_s > 0.0,
          "host: gate_stale_s must be finite and > 0 s");
  require(!schedule_.empty(), "host: the schedule has no segment");
  for (Controller *c : controllers_) {
    require(c != nullptr, "host: a controller is missing");
    require(c->joints() == s.joints, "host: a controller is for another number of joints");
    require(c->forces() <= s.forces, "host: a controller reads more force channels than the "
                                     "device has");
  }
  const std::size_t width = 2 * static_cast<std::size_t>(s.joints);
  std::size_t n_records = 0;
  for (const Segment &g : schedule_) {
    require(g.periods >= 1, "host: a segment must last at least one period");
    require(g.controller >= -1 && g.controller < static_cast<int>(controllers_.size()),
            "host: a segment names a controller the host does not have");
    require(std::isfinite(g.hand_over_s) && g.hand_over_s >= 0.0,
            "host: hand_over_s must be finite and >= 0");
    if (g.reference == Reference::table) {
      require(g.table_row >= 0 && static_cast<std::size_t>(g.table_row + g.periods) * width <=
                                      table_.size(),
              "host: a table reference runs past the table");
    }
    for (int j = 0; j < s.joints; ++j) {
      if (g.reference == Reference::hold || g.reference == Reference::move) {
        require(std::isfinite(g.to[j]) && (g.from_current || std::isfinite(g.from[j])),
                "host: a reference's angles must be finite");
      }
    }
    total_periods_ += g.periods;
    if (g.checked) {
      require(g.reference == Reference::hold, "host: only a position hold can be checked");
      require(g.extend_periods >= 0, "host: a check's extend_periods must be >= 0");
      require(g.attempts >= 1 && g.attempts <= 1000, "host: a check's attempts must be 1..1000");
      n_records += static_cast<std::size_t>(g.attempts);
      max_periods_ += g.attempts * (g.periods + g.extend_periods);
    } else {
      max_periods_ += g.periods;
    }
  }
  records_.assign(n_records, AttemptRecord{});
  for (double v : table_) require(std::isfinite(v), "host: the reference table must be finite");
  row_.assign(static_cast<std::size_t>(layout_.columns), 0.0);
}

Host::~Host() {
  if (thread_.joinable()) {
    request_stop();
    thread_.join();
  }
}

void Host::start() {
  if (started_) throw std::logic_error("host: start() was already called");
  started_ = true;
  if (settings_.lock_memory) {
    locked_ = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
    if (!locked_) lock_error_ = errno;
  }
  thread_ = std::thread([this] { run(); });
  if (settings_.priority > 0) {
    sched_param param{};
    param.sched_priority = settings_.priority;
    fifo_error_ = pthread_setschedparam(thread_.native_handle(), SCHED_FIFO, &param);
    fifo_ = fifo_error_ == 0;
  }
}

void Host::join() {
  if (thread_.joinable()) thread_.join();
}

std::string Host::notes() const {
  std::string out;
  if (settings_.priority > 0 && !fifo_) {
    out += std::string("SCHED_FIFO refused (") + std::strerror(fifo_error_) +
           "): the loop runs at normal priority; grant rtprio (limits.conf) or CAP_SYS_NICE "
           "for real-time scheduling\n";
  }
  if (settings_.lock_memory && !locked_) {
    out += std::string("mlockall refused (") + std::strerror(lock_error_) +
           "): memory may page; raise RLIMIT_MEMLOCK (ulimit -l) to lock it\n";
  }
  return out;
}

void Host::fault(Reason reason) noexcept {
  if (ramping_out_) return;
  ramping_out_ = true;
  pending_reason_ = reason;
  ramp_step_ = settings_.ramp_out_s > 0.0 ? -settings_.period_s / settings_.ramp_out_s : -1.0;
}

bool Host::set_relaxed(int verdict, double host_time_s) noexcept {
  // 1e12 s keeps (us + 1) << 2 within int64; a negative or non-finite time is refused.
  if (!(host_time_s >= 0.0 && host_time_s < 1e12)) return false;
  const std::int64_t us = std::llround(host_time_s * 1e6);
  const std::int64_t code = verdict == 1 ? 2 : verdict == 0 ? 1 : 0;
  gate_.store(((us + 1) << 2) | code, std::memory_order_release);
  return true;
}

Gate Host::gate(double now_s) const noexcept {
  const std::int64_t g = gate_.load(std::memory_order_acquire);
  if (g == 0) return Gate::unknown;  // never set
  const double at_s = static_cast<double>((g >> 2) - 1) * 1e-6;
  // Stale (the feeder stopped) or from the future (a clock mapped wrongly): unknown.
  if (!(std::fabs(now_s - at_s) <= settings_.gate_stale_s)) return Gate::unknown;
  switch (g & 3) {
    case 2: return Gate::relaxed;
    case 1: return Gate::not_relaxed;
    default: return Gate::unknown;
  }
}

void Host::close_attempt(std::size_t index, Outcome outcome) noexcept {
  const std::size_t n = n_records_.load(std::memory_order_relaxed);
  if (elapsed_ > 0 && n < records_.size()) {  // an attempt without rows leaves no record
    AttemptRecord &r = records_[n];
    r.segment = static_cast<std::int64_t>(index);
    r.pose = schedule_[index].pose;
    r.attempt = attempt_;
    r.first_period = attempt_first_;
    r.last_period = attempt_first_ + static_cast<std::uint64_t>(elapsed_) - 1;
    r.outcome = outcome;
    r.uncounted_periods = elapsed_ - run_;
    n_records_.store(n + 1, std::memory_order_release);
  }
}

bool Host::check_period(const Segment &s, std::size_t index, Gate seen,
                        std::uint64_t period) noexcept {
  ++elapsed_;
  run_ = seen == Gate::relaxed ? run_ + 1 : 0;
  // Periods of this attempt outside the current relaxed run: they never count, and they only
  // grow, so once more than extend_periods the attempt cannot succeed within its bound.
  const std::int64_t uncounted = elapsed_ - run_;
  bool ended = false;
  if (run_ >= s.periods) {
    close_attempt(index, Outcome::relaxed);
    ended = true;
  } else if (uncounted > s.extend_periods && elapsed_ >= s.periods) {
    close_attempt(index, Outcome::not_relaxed);
    if (attempt_ < s.attempts) {
      // The hold is repeated in place: the reference stays, a new attempt starts next period.
      prior_ += elapsed_;
      ++attempt_;
      elapsed_ = run_ = 0;
      attempt_first_ = period + 1;
    } else {
      ended = true;
    }
  }
  const std::int64_t beyond = std::max<std::int64_t>(0, prior_ + elapsed_ - s.periods);
  extended_.store(extended_done_ + beyond, std::memory_order_relaxed);
  if (ended) {
    extended_done_ += beyond;
    attempt_ = 0;
    check_done_ = true;
  }
  return ended;
}

void Host::send(int mode, const double *tau, std::uint64_t state_sequence,
                double now_s) noexcept {
  command_.boot_id = boot_id_;
  command_.mode = mode;
  command_.joints = settings_.joints;
  command_.sequence = ++command_sequence_;
  command_.state_sequence = state_sequence;
  command_.host_time_s = now_s;
  for (int j = 0; j < kMaxJoints; ++j) {
    command_.tau[j] = (mode == AW_COMMAND_TORQUE && j < settings_.joints) ? tau[j] : 0.0;
  }
  driver_.write_command(device_, &command_);
}

void Host::finish_idle(std::uint64_t state_sequence, double now_s) noexcept {
  const Joints zero{};
  command_.cue = AW_CUE_NONE;
  for (int k = 0; k < kFinalIdle; ++k) {
    send(AW_COMMAND_IDLE, zero.data(), state_sequence, now_s);
    if (k + 1 < kFinalIdle) {
      sleep_until(now_ns() + static_cast<std::int64_t>(settings_.period_s * 1e9));
    }
  }
}

bool Host::connect(std::int64_t start_ns) noexcept {
  const Joints zero{};
  const auto period_ns = static_cast<std::int64_t>(settings_.period_s * 1e9);
  const std::int64_t give_up = start_ns + static_cast<std::int64_t>(settings_.connect_timeout_s * 1e9);
  command_.cue = AW_CUE_NONE;
  while (now_ns() < give_up) {
    if (stop_requested_.load(std::memory_order_relaxed)) {
      reason_.store(static_cast<int>(Reason::stop_requested));
      return false;
    }
    send(AW_COMMAND_IDLE, zero.data(), 0, 0.0);  // hello: boot_id 0, no torque
    const int rc = driver_.read_state(device_, &state_, period_ns);
    if (rc == AW_DRIVER_ERROR) {
      reason_.store(static_cast<int>(Reason::driver_error));
      return false;
    }
    if (rc != AW_DRIVER_OK || !finite_state(state_) || state_.boot_id == 0) continue;
    if (state_.joints != settings_.joints || state_.forces != settings_.forces) {
      reason_.store(static_cast<int>(Reason::device_mismatch));
      return false;
    }
    boot_id_ = state_.boot_id;
    return true;
  }
  reason_.store(static_cast<int>(Reason::no_device));
  return false;
}

void Host::reference(const Segment &s, std::int64_t k, double *q_ref,
                     double *dq_ref) const noexcept {
  const int J = settings_.joints;
  switch (s.reference) {
    case Reference::hold:
      for (int j = 0; j < J; ++j) {
        q_ref[j] = s.to[j];
        dq_ref[j] = 0.0;
      }
      break;
    case Reference::move: {
      const double n = static_cast<double>(s.periods);
      const double progress = static_cast<double>(k + 1) / n;
      for (int j = 0; j < J; ++j) {
        minimum_jerk(from_[j], s.to[j], progress, n * settings_.period_s, q_ref[j], dq_ref[j]);
      }
      break;
    }
    case Reference::table: {
      const double *r = &table_[static_cast<std::size_t>(s.table_row + k) * 2 * J];
      for (int j = 0; j < J; ++j) {
        q_ref[j] = r[j];
        dq_ref[j] = r[J + j];
      }
      break;
    }
    case Reference::none:
      for (int j = 0; j < J; ++j) q_ref[j] = dq_ref[j] = kNaN;
      break;
  }
}

void Host::begin_segment(std::size_t index, const aw_device_state &state,
                         std::uint64_t first_period) noexcept {
  const Segment &s = schedule_[index];
  attempt_ = s.checked ? 1 : 0;
  elapsed_ = run_ = prior_ = 0;
  attempt_first_ = first_period;
  check_done_ = false;
  const int J = settings_.joints;
  for (int j = 0; j < J; ++j) from_[j] = s.from_current ? state.q[j] : s.from[j];
  const int previous = index == 0 ? -1 : schedule_[index - 1].controller;
  if (s.controller != previous && s.controller >= 0) controllers_[s.controller]->reset();
  previous_controller_ = previous;
  blend_periods_ = (s.controller != previous && previous >= 0 && s.hand_over_s > 0.0)
                       ? std::max<std::int64_t>(1, std::llround(s.hand_over_s / settings_.period_s))
                       : 0;
  segment_.store(static_cast<std::int64_t>(index), std::memory_order_relaxed);
}

void Host::run() noexcept {
  // Touch the stack the loop will use, so that it is resident before the first period.
  {
    volatile char stack[64 * 1024];
    for (std::size_t k = 0; k < sizeof stack; k += 4096) stack[k] = 0;
  }
  const HostSettings &S = settings_;
  const int J = S.joints, F = S.forces;
  const auto period_ns = static_cast<std::int64_t>(S.period_s * 1e9);
  const auto wait_ns = static_cast<std::int64_t>(S.wait_ratio * S.period_s * 1e9);
  const bool device_clocked = driver_.clock == AW_CLOCK_DEVICE;
  const Layout &L = layout_;

  std::int64_t start = now_ns();
  if (!connect(start)) {
    finish_idle(0, 0.0);
    finished_.store(true, std::memory_order_release);
    return;
  }
  start = now_ns();
  start_ns_.store(start, std::memory_order_release);
  aw_device_state last = state_;
  std::uint64_t last_sequence = state_.sequence;
  ramp_ = 0.0;
  ramp_step_ = S.ramp_in_s > 0.0 ? S.period_s / S.ramp_in_s : 1.0;
  std::size_t index = 0;
  std::int64_t k_in_segment = 0;
  begin_segment(0, last, 0);
  std::int64_t deadline = start;
  std::int64_t previous_wake = start;
  std::uint64_t gap = 0;
  bool fresh = true;  // the connecting state is the first period's
  bool first = true;
  double latency = kNaN;

  for (;;) {
    std::int64_t wake;
    if (!first) {
      int rc;
      if (device_clocked) {
        // Wait for the device's next state, due one period after the last; when it does not
        // come within wait_ratio periods the period is missed, and the next is due one
        // period later still: missed periods keep the nominal rate.
        deadline += period_ns;
        const std::int64_t left = deadline + wait_ns - period_ns - now_ns();
        rc = driver_.read_state(device_, &state_, std::max<std::int64_t>(0, left));
        wake = now_ns();
        latency = kNaN;
        if (rc == AW_DRIVER_OK) deadline = wake;
      } else {
        deadline += period_ns;
        sleep_until(deadline);
        wake = now_ns();
        latency = static_cast<double>(wake - deadline) * 1e-9;
        rc = driver_.read_state(device_, &state_, 0);
      }
      if (rc == AW_DRIVER_ERROR) {
        reason_.store(static_cast<int>(Reason::driver_error));
        break;
      }
      fresh = false;
      if (rc == AW_DRIVER_OK) {
        if (state_.boot_id != boot_id_) {
          reason_.store(static_cast<int>(Reason::device_restarted));
          break;
        }
        if (state_.joints != J || state_.forces != F || !finite_state(state_)) {
          ++counters_.invalid;
        } else if (state_.sequence > last_sequence) {
          counters_.lost += state_.sequence - last_sequence - 1;
          last_sequence = state_.sequence;
          last = state_;
          fresh = true;
        }
      }
    } else {
      wake = start;
      first = false;
    }
    const double now_s = static_cast<double>(wake - start) * 1e-9;
    const double dt = static_cast<double>(wake - previous_wake) * 1e-9;
    previous_wake = wake;
    ++counters_.periods;

    if (fresh) {
      ++counters_.fresh;
      gap = 0;
      if (last.status & AW_STATUS_ESTOP) {
        reason_.store(static_cast<int>(Reason::emergency_stop));
        break;
      }
      if (last.status & AW_STATUS_FAULT) {
        reason_.store(static_cast<int>(Reason::device_fault));
        break;
      }
      if (last.status & AW_STATUS_TORQUE_OFF) ++counters_.torque_off;
      for (int j = 0; j < J; ++j) {
        if (last.q[j] < S.q_min[j] - S.range_margin_rad ||
            last.q[j] > S.q_max[j] + S.range_margin_rad) {
          fault(Reason::joint_range);
        }
      }
    } else {
      ++counters_.missed;
      ++gap;
      counters_.longest_gap = std::max(counters_.longest_gap, gap);
      if (gap >= static_cast<std::uint64_t>(S.watchdog_periods)) fault(Reason::watchdog);
    }
    if (stop_requested_.load(std::memory_order_relaxed)) fault(Reason::stop_requested);

    // The protocol: advance to the segment of this period (the last one runs on in a ramp-out).
    // A checked segment ends when its check says so, the others after their periods.
    const std::uint64_t period = counters_.periods - 1;
    if (schedule_[index].checked ? check_done_ : k_in_segment >= schedule_[index].periods) {
      if (index + 1 < schedule_.size()) {
        ++index;
        k_in_segment = 0;
        begin_segment(index, last, period);
      } else {
        fault(Reason::completed);
        k_in_segment = schedule_[index].periods - 1;
      }
    }
    const Segment &seg = schedule_[index];
    // The gate as the loop sees it this period; a checked hold's attempt counts it, unless the
    // ramp-out began (the attempt is interrupted: its rows end before the ramp-out's).
    const Gate seen = gate(now_s);
    const int row_attempt = ramping_out_ ? 0 : attempt_;
    if (attempt_ > 0) {
      if (ramping_out_) {
        close_attempt(index, Outcome::interrupted);
        extended_done_ += std::max<std::int64_t>(0, prior_ + elapsed_ - seg.periods);
        attempt_ = 0;
      } else {
        check_period(seg, index, seen, period);
      }
    }
    Controller *active = seg.controller >= 0 ? controllers_[seg.controller] : nullptr;

    // The controller runs on fresh states; without one, the last torque is held (watchdog).
    if (fresh) {
      reference(seg, k_in_segment, q_ref_.data(), dq_ref_.data());
      if (active != nullptr) {
        if (seg.reference != Reference::none) active->set_reference(q_ref_.data(), dq_ref_.data());
        active->step(last.q, last.dq, last.force, dt, tau_.data());
      } else {
        for (int j = 0; j < J; ++j) tau_[j] = 0.0;
      }
      if (k_in_segment < blend_periods_ && previous_controller_ >= 0) {
        controllers_[previous_controller_]->step(last.q, last.dq, last.force, dt,
                                                 tau_blend_.data());
        const double b = static_cast<double>(k_in_segment + 1) /
                         static_cast<double>(blend_periods_);
        for (int j = 0; j < J; ++j) tau_[j] = b * tau_[j] + (1.0 - b) * tau_blend_[j];
      }
      bool finite = true;
      for (int j = 0; j < J; ++j) finite = finite && std::isfinite(tau_[j]);
      if (!finite) {
        fault(Reason::bad_torque);
        for (int j = 0; j < J; ++j) tau_[j] = held_[j];
      }
      for (int j = 0; j < J; ++j) held_[j] = tau_[j];
    }
    ++k_in_segment;

    ramp_ = std::min(1.0, std::max(0.0, ramp_ + ramp_step_));
    bool clamped = false;
    Joints out{};
    for (int j = 0; j < J; ++j) {
      const double v = held_[j] * ramp_;
      out[j] = std::min(S.torque_limit[j], std::max(-S.torque_limit[j], v));
      clamped = clamped || out[j] != v;
    }
    if (clamped) ++counters_.clamped;
    command_.cue = seg.cue;
    send(AW_COMMAND_TORQUE, out.data(), last.sequence, now_s);

    // The row: what the host saw and sent this period.
    double *r = row_.data();
    // The sample clock is the period's index: uniform, as analyses expect; when the host woke
    // is host_time, and period and latency say how far it was from the schedule.
    r[L.t.offset] = static_cast<double>(counters_.periods - 1) * S.period_s;
    r[L.host_time.offset] = now_s;
    r[L.device_time.offset] = last.device_time_s;
    r[L.state_sequence.offset] = static_cast<double>(last.sequence);
    r[L.fresh.offset] = fresh ? 1.0 : 0.0;
    r[L.status.offset] = static_cast<double>(last.status);
    for (int j = 0; j < J; ++j) {
      r[L.q.offset + j] = last.q[j];
      r[L.dq.offset + j] = last.dq[j];
      r[L.tau_motor.offset + j] = last.tau[j];
      r[L.tau.offset + j] = out[j];
      r[L.q_ref.offset + j] = q_ref_[j];
    }
    for (int c = 0; c < F; ++c) r[L.force.offset + c] = last.force[c];
    r[L.law_mode.offset] = active != nullptr ? active->mode() : 0;
    r[L.saturated.offset] = (clamped || (active != nullptr && active->saturated())) ? 1.0 : 0.0;
    r[L.force_target.offset] = active != nullptr ? active->force_target() : kNaN;
    r[L.segment.offset] = static_cast<double>(index);
    // The ramp-out belongs to no step of the protocol: its rows carry no labels (phase -1), so
    // that a falling arm never counts as a held pose.
    r[L.pose.offset] = ramping_out_ ? -1 : seg.pose;
    r[L.movement.offset] = ramping_out_ ? -1 : seg.movement;
    r[L.target.offset] = ramping_out_ ? kNaN : seg.target;
    r[L.cue.offset] = seg.cue;
    r[L.phase.offset] = ramping_out_ ? -1 : seg.phase;
    r[L.relaxed.offset] = static_cast<double>(static_cast<int>(seen));
    r[L.attempt.offset] = static_cast<double>(row_attempt);
    r[L.ramp.offset] = ramp_;
    r[L.latency.offset] = latency;
    r[L.period.offset] = dt;
    const std::int64_t done = now_ns();
    const double work = static_cast<double>(done - wake) * 1e-9;
    r[L.work.offset] = work;
    if (!ring_.push(r)) ++counters_.ring_overflows;
    if (counters_.periods > 1) period_.add(dt);
    if (latency == latency) latency_.add(latency);
    work_.add(work);
    periods_.store(counters_.periods, std::memory_order_relaxed);

    if (device_clocked) {
      if (done - wake > period_ns) ++counters_.overruns;
    } else if (done > deadline + period_ns) {
      // Late past the next deadline: count it and skip the periods missed, rather than run a
      // burst to catch up.
      ++counters_.overruns;
      deadline += ((done - deadline) / period_ns) * period_ns;
    }
    if (ramping_out_ && ramp_ <= 0.0) {
      reason_.store(static_cast<int>(pending_reason_));
      break;
    }
  }
  // A fault that ends at once (emergency stop, ...) leaves the attempt open: interrupted.
  if (attempt_ > 0) {
    close_attempt(index, Outcome::interrupted);
    attempt_ = 0;
  }
  finish_idle(last.sequence, static_cast<double>(now_ns() - start) * 1e-9);
  segment_.store(static_cast<std::int64_t>(schedule_.size()), std::memory_order_relaxed);
  finished_.store(true, std::memory_order_release);
}

}  // namespace armweight::host
