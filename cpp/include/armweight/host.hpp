// armweight native core: the session host, which drives a device through a protocol in real time.
//
// A Host owns one real-time thread. Per period it reads the device's newest state through a
// driver (armweight/device.h), runs the segment's controller (the position mode for holds and
// moves, a law for blocks, no torque when idle), applies the supervision (ramp, torque limits,
// joint range, watchdog, emergency stop), writes the command and pushes one row into a
// lock-free single-producer, single-consumer ring that a non-real-time thread drains
// (Host::drain) into the recording.
//
// The protocol is compiled before the thread starts (armweight.session.schedule): the thread
// only walks its segments. Everything on the thread's path after start() is noexcept, takes no
// lock, does no I/O but the driver's, and allocates nothing (cpp/tests/test_host.cpp counts
// malloc on it); construction validates and may throw std::invalid_argument.
//
// Pacing: with a host-clocked driver (AW_CLOCK_HOST) the thread sleeps with clock_nanosleep to
// absolute deadlines on CLOCK_MONOTONIC, then polls the driver; with a device-clocked one
// (AW_CLOCK_DEVICE) it waits in read_state for each of the device's states, at most
// wait_ratio periods. It asks for SCHED_FIFO and locks the process's memory where the system
// allows it; Host::notes() says in one line each what it could not get.
//
// A row's t is its period's index times the nominal period (the recording's uniform sample
// clock); host_time is when the host woke for it, device_time the device's own clock.
//
// Rows of a ramp-out carry no labels: pose and movement -1, target NaN, phase -1.
//
// The relaxation check (docs/session.md, "The relaxation check"): a *checked* segment, a
// position hold, counts only once the gate has said "relaxed" for its whole nominal duration
// (`periods`) without a break. The gate is one atomic that another thread sets
// (set_relaxed: 1 relaxed, 0 not, anything else unknown, with the host_time of the verdict);
// the loop reads it every period, and a verdict older or newer than gate_stale_s is unknown,
// which is not relaxed. Every period of an attempt that is not part of the current relaxed run
// extends the hold; once more than `extend_periods` did not count (the attempt can no longer
// succeed within periods + extend_periods) and the attempt has lasted its nominal `periods`,
// it fails and the hold is repeated in place (the reference does not move: a new attempt
// restarts the count), up to `attempts`; then the loop moves on, the hold's verdict "not
// relaxed". Each attempt's outcome is kept in preallocated records (Host::attempt_record).
//
// Safe torques (docs/session.md): the ramp-out, from the torque of the moment to zero over
// ramp_out_s, then IDLE commands, ends a completed protocol, a stop request (Ctrl-C,
// SIGTERM), the watchdog (no fresh state for watchdog_periods: the last command is held until
// then), a joint outside its range and a non-finite torque; an emergency stop, a device fault,
// a device that restarted (a new boot_id) and a driver error end at once with IDLE (zero
// torque) commands.
#ifndef ARMWEIGHT_HOST_HPP
#define ARMWEIGHT_HOST_HPP

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "armweight/controller.hpp"
#include "armweight/device.h"

namespace armweight::host {

static_assert(std::atomic<std::int64_t>::is_always_lock_free,
              "the relaxation gate is one lock-free 64-bit atomic");

constexpr int kMaxJoints = AW_DEVICE_MAX_JOINTS;
constexpr int kMaxForces = AW_DEVICE_MAX_FORCES;
using Joints = std::array<double, kMaxJoints>;

//! How the host runs and supervises the loop.
struct HostSettings {
  double period_s = 1e-3;          //!< the device's period [s] (1 or 2 kHz)
  int joints = 1;                  //!< joints the device must report
  int forces = 1;                  //!< force channels it must report
  Joints torque_limit{};           //!< |tau| <= this per joint [N m] (the device file's)
  Joints q_min{}, q_max{};         //!< the joints' range [rad]
  double range_margin_rad = 0.05;  //!< a joint beyond its range by more is a fault [rad]
  int watchdog_periods = 20;       //!< K: no fresh state for K periods is a fault
  double ramp_in_s = 1.0;          //!< the torque ramps in over this at the start [s]
  double ramp_out_s = 0.5;         //!< ... and out over this at the end or on a fault [s]
  double wait_ratio = 1.5;         //!< device-clocked: wait at most this many periods
  double connect_timeout_s = 2.0;  //!< the first state must arrive within this [s]
  int priority = 80;               //!< SCHED_FIFO priority; 0: do not ask
  bool lock_memory = true;         //!< mlockall(MCL_CURRENT | MCL_FUTURE)
  std::size_t ring_rows = 1u << 16;  //!< rows the ring holds (65 s at 1 kHz)
  //! A gate verdict whose host_time is further than this from the period's is unknown [s]
  //! (armweight.session.schedule.STALE_S: 0.25 s, a choice, 50 of the feeder's 5 ms polls).
  double gate_stale_s = 0.25;
};

//! The position mode's reference in a segment.
enum class Reference : int { none = 0, hold = 1, move = 2, table = 3 };

//! One stretch of the compiled protocol (armweight.session.schedule.Segment).
struct Segment {
  int controller = -1;            //!< index into the host's controllers; -1: idle
  std::int64_t periods = 1;
  Reference reference = Reference::none;
  bool from_current = false;      //!< a move starts where the device is
  Joints from{}, to{};            //!< [rad]
  std::int64_t table_row = 0;     //!< first row of the table (Reference::table)
  int cue = AW_CUE_NONE;
  int pose = -1, movement = -1;   //!< labels
  double target = 0.0;            //!< label [rad] (NaN: none)
  int phase = 0;                  //!< label: index of the phase's name
  double hand_over_s = 0.0;       //!< blend from the previous controller [s]
  //! The relaxation check: a hold that counts once the gate said relaxed for `periods` in a
  //! row; an attempt fails once more than extend_periods of it did not count (and it lasted
  //! `periods`); `attempts` attempts, then the verdict is "not relaxed".
  bool checked = false;
  std::int64_t extend_periods = 0;
  int attempts = 1;
};

//! A gate verdict as the loop reads it (the `relaxed` column).
enum class Gate : int { unknown = -1, not_relaxed = 0, relaxed = 1 };

//! How an attempt at a checked hold ended.
enum class Outcome : int { interrupted = -1, not_relaxed = 0, relaxed = 1 };

//! One attempt at a checked hold (Host::attempt_record). Periods are the rows' indices: the
//! recording's t is index * period_s.
struct AttemptRecord {
  std::int64_t segment = 0;
  int pose = -1;
  int attempt = 0;                   //!< 1, 2, ...
  std::uint64_t first_period = 0;    //!< its first row
  std::uint64_t last_period = 0;     //!< its last row (relaxed: the accepted window's last)
  Outcome outcome = Outcome::interrupted;
  std::int64_t uncounted_periods = 0;  //!< its periods outside the final relaxed run
};

//! Why the loop ended (Host::reason()).
enum class Reason : int {
  running = 0,
  completed = 1,         //!< the protocol's last segment ended (ramp-out)
  stop_requested = 2,    //!< request_stop(): Ctrl-C, SIGTERM (ramp-out)
  watchdog = 3,          //!< no fresh state for watchdog_periods (ramp-out)
  emergency_stop = 4,    //!< the device's AW_STATUS_ESTOP (zero torque at once)
  device_fault = 5,      //!< the device's AW_STATUS_FAULT (zero torque at once)
  device_restarted = 6,  //!< another boot_id: the host does not go on without re-arming
  joint_range = 7,       //!< a joint beyond its range (ramp-out)
  bad_torque = 8,        //!< a controller's torque was not finite (ramp-out)
  driver_error = 9,      //!< the driver failed (zero torque at once)
  no_device = 10,        //!< no state within connect_timeout_s
  device_mismatch = 11,  //!< the device reports other joint or force counts
};
//! "completed", "watchdog", ...
const char *reason_name(Reason reason) noexcept;

//! Where each quantity sits in a row: [offset, offset + size).
struct Section {
  int offset = 0, size = 0;
};

//! The columns of one row, in order; sizes from the settings' joints and forces.
struct Layout {
  Section t, host_time, device_time, state_sequence, fresh, status, q, dq, force, tau_motor, tau, q_ref, law_mode,
      saturated, force_target, segment, pose, movement, target, cue, phase, relaxed, attempt,
      ramp, latency, period, work;
  int columns = 0;
};
Layout make_layout(int joints, int forces) noexcept;

//! A fixed-size single-producer, single-consumer ring of rows (acquire/release atomics).
class Ring {
 public:
  Ring(std::size_t rows, std::size_t width);
  //! Producer: copy one row in; false (and nothing written) when the ring is full.
  bool push(const double *row) noexcept;
  //! Consumer: copy up to max_rows rows out; returns how many.
  std::size_t pop(double *out, std::size_t max_rows) noexcept;
  std::size_t width() const noexcept { return width_; }
  std::size_t capacity() const noexcept { return rows_; }

 private:
  std::size_t rows_, width_;
  std::vector<double> data_;
  alignas(64) std::atomic<std::uint64_t> head_{0};  // rows pushed
  alignas(64) std::atomic<std::uint64_t> tail_{0};  // rows popped
};

//! A histogram of durations in 1 us bins up to 50 ms (beyond: the last bin), with the max.
class Histogram {
 public:
  Histogram();
  void add(double seconds) noexcept;
  //! The q-quantile [s] (bin upper edge); NaN when empty.
  double quantile(double q) const noexcept;
  double max() const noexcept { return max_; }
  std::uint64_t count() const noexcept { return count_; }

 private:
  std::vector<std::uint32_t> bins_;
  std::uint64_t count_ = 0;
  double max_ = 0.0;
};

//! What the loop counted (Host::counters(), after join()).
struct Counters {
  std::uint64_t periods = 0;         //!< periods run
  std::uint64_t fresh = 0;           //!< periods with a fresh state
  std::uint64_t missed = 0;          //!< periods without one
  //! Gaps in the states' sequence numbers (a driver's superseded states included: the Python
  //! binding reports lost = gaps - aw_driver_counters.superseded).
  std::uint64_t lost = 0;
  std::uint64_t invalid = 0;         //!< states with non-finite values (dropped)
  std::uint64_t overruns = 0;        //!< periods whose work ended after the next deadline
  std::uint64_t clamped = 0;         //!< periods with a torque clamped to its limit
  std::uint64_t ring_overflows = 0;  //!< rows lost because the ring was full
  std::uint64_t torque_off = 0;      //!< states with the device's AW_STATUS_TORQUE_OFF
  std::uint64_t longest_gap = 0;     //!< most consecutive periods without a fresh state
};

//! The session host. The driver's device is opened by the caller (and closed by it after
//! join()); the controllers are borrowed and must outlive the host.
class Host {
 public:
  Host(const aw_driver &driver, void *device, const HostSettings &settings,
       std::vector<Controller *> controllers, std::vector<Segment> schedule,
       std::vector<double> table);
  ~Host();
  Host(const Host &) = delete;
  Host &operator=(const Host &) = delete;

  //! Start the real-time thread (once).
  void start();
  //! Ask the loop to ramp out and stop (async-signal-safe: one atomic store).
  void request_stop() noexcept { stop_requested_.store(true, std::memory_order_relaxed); }
  bool finished() const noexcept { return finished_.load(std::memory_order_acquire); }
  //! Wait for the thread to end.
  void join();
  //! Copy up to max_rows recorded rows into out (max_rows x layout().columns).
  std::size_t drain(double *out, std::size_t max_rows) noexcept { return ring_.pop(out, max_rows); }

  const Layout &layout() const noexcept { return layout_; }
  Reason reason() const noexcept { return static_cast<Reason>(reason_.load()); }
  //! The segment running now (the schedule's size when done).
  std::int64_t segment() const noexcept { return segment_.load(std::memory_order_relaxed); }
  //! Periods run so far.
  std::uint64_t periods() const noexcept { return periods_.load(std::memory_order_relaxed); }
  //! The schedule's periods with every checked hold relaxed at once: the minimum.
  std::int64_t scheduled_periods() const noexcept { return total_periods_; }
  //! Periods the checked holds have run beyond their nominal ones so far: the session lasts
  //! at least scheduled_periods() + extended_periods().
  std::int64_t extended_periods() const noexcept {
    return extended_.load(std::memory_order_relaxed);
  }
  //! The most periods the schedule can take: every checked hold at its last attempt's end.
  std::int64_t max_periods() const noexcept { return max_periods_; }
  //! The relaxation gate (any thread; one atomic store, async-signal-safe): verdict 1 relaxed,
  //! 0 not, anything else unknown, decided at host_time_s [s]. False (and nothing stored)
  //! when host_time_s is negative or not finite.
  bool set_relaxed(int verdict, double host_time_s) noexcept;
  //! The attempts closed so far (any thread: each record is published once, complete).
  std::size_t attempt_count() const noexcept { return n_records_.load(std::memory_order_acquire); }
  //! Attempt k < attempt_count().
  const AttemptRecord &attempt_record(std::size_t k) const noexcept { return records_[k]; }
  Counters counters() const noexcept { return counters_; }
  //! The loop's period, wake-up latency (host-clocked: wake - deadline) and work per period.
  const Histogram &period_histogram() const noexcept { return period_; }
  const Histogram &latency_histogram() const noexcept { return latency_; }
  const Histogram &work_histogram() const noexcept { return work_; }
  //! What the system refused (SCHED_FIFO, mlockall), one line each; "" when none.
  std::string notes() const;
  std::uint32_t boot_id() const noexcept { return boot_id_; }
  //! CLOCK_MONOTONIC [ns] at the loop's first period (host_time 0); 0 until it starts. Other
  //! clocks on CLOCK_MONOTONIC (LSL's local_clock, Python's time.monotonic) map onto
  //! host_time by subtracting it.
  std::int64_t start_ns() const noexcept { return start_ns_.load(std::memory_order_acquire); }
  bool realtime_priority() const noexcept { return fifo_; }

 private:
  void run() noexcept;
  bool connect(std::int64_t start_ns) noexcept;
  void begin_segment(std::size_t index, const aw_device_state &state,
                     std::uint64_t first_period) noexcept;
  void reference(const Segment &s, std::int64_t k, double *q_ref, double *dq_ref) const noexcept;
  void send(int mode, const double *tau, std::uint64_t state_sequence, double now_s) noexcept;
  void finish_idle(std::uint64_t state_sequence, double now_s) noexcept;
  void fault(Reason reason) noexcept;
  Gate gate(double now_s) const noexcept;
  bool check_period(const Segment &s, std::size_t index, Gate seen, std::uint64_t period) noexcept;
  void close_attempt(std::size_t index, Outcome outcome) noexcept;

  aw_driver driver_;
  void *device_;
  HostSettings settings_;
  std::vector<Controller *> controllers_;
  std::vector<Segment> schedule_;
  std::vector<double> table_;
  Layout layout_;
  Ring ring_;
  std::int64_t total_periods_ = 0;
  std::thread thread_;
  bool started_ = false;

  // Shared with other threads (atomics only).
  std::atomic<bool> stop_requested_{false}, finished_{false};
  std::atomic<int> reason_{0};
  std::atomic<std::int64_t> segment_{0};
  std::atomic<std::uint64_t> periods_{0};
  std::atomic<std::int64_t> start_ns_{0};
  //! The gate: 0 never set; else ((host_time in us + 1) << 2) | (verdict + 1).
  std::atomic<std::int64_t> gate_{0};
  std::atomic<std::int64_t> extended_{0};
  std::atomic<std::size_t> n_records_{0};
  std::vector<AttemptRecord> records_;  // preallocated: every checked segment's attempts
  std::int64_t max_periods_ = 0;

  // The real-time thread's own state, preallocated.
  Counters counters_;
  Histogram period_, latency_, work_;
  std::vector<double> row_;
  aw_device_state state_{};
  aw_device_command command_{};
  std::uint32_t boot_id_ = 0;
  std::uint64_t command_sequence_ = 0;
  bool fifo_ = false, locked_ = false;
  int fifo_error_ = 0, lock_error_ = 0;
  Joints tau_{}, tau_prev_{}, tau_blend_{}, held_{}, q_ref_{}, dq_ref_{}, from_{};
  int previous_controller_ = -1;
  std::int64_t blend_periods_ = 0;
  // The ramp: its factor now, and its rate per period (+ in, - out).
  double ramp_ = 0.0, ramp_step_ = 0.0;
  bool ramping_out_ = false;
  Reason pending_reason_ = Reason::running;
  // The check of the segment running now: its attempt (0: none open), periods in the attempt,
  // the relaxed run, periods of its earlier attempts, and the extension of the ended segments.
  int attempt_ = 0;
  std::int64_t elapsed_ = 0, run_ = 0, prior_ = 0, extended_done_ = 0;
  std::uint64_t attempt_first_ = 0;
  bool check_done_ = false;
};

}  // namespace armweight::host

#endif  // ARMWEIGHT_HOST_HPP
