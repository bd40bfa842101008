// The session host (armweight/host.hpp) and the UDP codec (armweight/udp.hpp) against what a
// controller engineer relies on (issue 26). Built with the sanitizers and run by
// tests/test_native.py; every run of the real-time thread is counted by the counting
// allocator (malloc itself, every library): it must allocate nothing.
//
// The device is an in-process driver: a pendulum (m g c cos q under the commanded torque)
// integrated once per read, which can stop answering, raise its emergency stop, restart with
// another boot id, or drift out of its range. The host's own thread drives it in real time.
#include <time.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "armweight/controller.hpp"
#include "armweight/host.hpp"
#include "armweight/udp.hpp"

#include "counting_alloc.hpp"

namespace {

using armweight::host::Host;
using armweight::host::HostSettings;
using armweight::host::Reason;
using armweight::host::Reference;
using armweight::host::Segment;

int failures = 0;
int checks = 0;

void expect(bool ok, const std::string &what) {
  ++checks;
  if (!ok && ++failures <= 40) std::fprintf(stderr, "FAIL %s\n", what.c_str());
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// --- The in-process device ------------------------------------------------------------------

struct Pendulum {
  // What the test makes the device do.
  std::uint64_t silent_after = ~0ull;   // states after which it stops answering
  std::uint64_t estop_after = ~0ull;    // ... raises AW_STATUS_ESTOP
  std::uint64_t restart_after = ~0ull;  // ... reports another boot id
  double push = 0.0;                    // an extra torque on the joint [N m] (drift away)
  // State.
  double q = 0.2, dq = 0.0, tau = 0.0;
  std::uint64_t sequence = 0;
  std::uint32_t boot = 0x1234567u;
  // The commands the host sent, recorded after the loop ends (fixed storage: no allocation).
  static constexpr std::size_t kLog = 1 << 16;
  std::vector<aw_device_command> commands = std::vector<aw_device_command>(kLog);
  std::size_t n_commands = 0;
  // The sequence of the state when the estop was first raised.
  std::uint64_t estop_sequence = 0;
  // The relaxation gate, set by the device's participant as the state of period p (sequence
  // p + 1) is read, i.e. just before the loop reads the gate for that period: relaxed, but
  // within periods [gate_from, gate_to) the verdict `gate_off` (0 not relaxed, 2 relaxed but
  // stamped at host_time 0: stale, 3 relaxed but stamped 1 s ahead: from the future). With
  // gate_set false it is never set.
  Host *host = nullptr;
  bool gate_set = false;
  std::uint64_t gate_from = 0, gate_to = 0;
  int gate_off = 0;
};

double monotonic_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

constexpr double kMass = 1.5, kCom = 0.2, kInertia = 0.08, kG = 9.81;

void *open_pendulum(const char *, char *, std::size_t) { return nullptr; }  // unused

int read_pendulum(void *handle, aw_device_state *s, std::int64_t) {
  auto *p = static_cast<Pendulum *>(handle);
  if (p->sequence >= p->silent_after) return AW_DRIVER_NO_DATA;
  const double dt = 1e-3;
  for (int k = 0; k < 10; ++k) {  // semi-implicit Euler, 10 substeps per period
    const double ddq = (p->tau + p->push - kMass * kG * kCom * std::cos(p->q) - 0.05 * p->dq) /
                       kInertia;
    p->dq += ddq * dt / 10;
    p->q += p->dq * dt / 10;
  }
  ++p->sequence;
  if (p->host != nullptr && p->gate_set && p->host->start_ns() != 0) {
    const std::uint64_t period = p->sequence - 1;
    const double now = monotonic_s() - static_cast<double>(p->host->start_ns()) * 1e-9;
    if (period < p->gate_from || period >= p->gate_to) {
      p->host->set_relaxed(1, now);
    } else if (p->gate_off == 2) {
      p->host->set_relaxed(1, 0.0);
    } else if (p->gate_off == 3) {
      p->host->set_relaxed(1, now + 1.0);
    } else {
      p->host->set_relaxed(p->gate_off, now);
    }
  }
  *s = aw_device_state{};
  s->boot_id = p->sequence > p->restart_after ? p->boot + 1 : p->boot;
  s->sequence = p->sequence > p->restart_after ? p->sequence - p->restart_after : p->sequence;
  s->device_time_s = static_cast<double>(p->sequence) * 1e-3;
  s->joints = 1;
  s->forces = 1;
  s->q[0] = p->q;
  s->dq[0] = p->dq;
  s->tau[0] = p->tau;
  s->force[0] = 0.0;
  s->status = AW_STATUS_ENABLED;
  if (p->sequence > p->estop_after) {
    s->status |= AW_STATUS_ESTOP;
    if (p->estop_sequence == 0) p->estop_sequence = p->sequence;
  }
  return AW_DRIVER_OK;
}

int write_pendulum(void *handle, const aw_device_command *c) {
  auto *p = static_cast<Pendulum *>(handle);
  p->tau = c->mode == AW_COMMAND_TORQUE ? c->tau[0] : 0.0;
  if (p->n_commands < Pendulum::kLog) p->commands[p->n_commands++] = *c;
  return AW_DRIVER_OK;
}

void close_pendulum(void *) {}

aw_driver pendulum_driver() {
  aw_driver d{};
  d.struct_size = sizeof d;
  d.clock = AW_CLOCK_HOST;
  d.name = "pendulum";
  d.open = &open_pendulum;
  d.read_state = &read_pendulum;
  d.write_command = &write_pendulum;
  d.close = &close_pendulum;
  return d;
}

// A position mode: gravity compensation plus PD to the reference, or a fixed torque.
class Pd final : public armweight::Controller {
 public:
  int joints() const noexcept override { return 1; }
  void step(const double *q, const double *dq, const double *, double, double *tau) noexcept override {
    if (nan_after_ != 0 && ++steps_ > nan_after_) {
      tau[0] = kNaN;
      return;
    }
    tau[0] = kMass * kG * kCom * std::cos(q[0]) + 60.0 * (q_ref_ - q[0]) + 3.0 * (dq_ref_ - dq[0]);
  }
  bool set_reference(const double *q, const double *dq) noexcept override {
    q_ref_ = q[0];
    dq_ref_ = dq[0];
    return true;
  }
  void reset() noexcept override { steps_ = 0; }
  std::uint64_t nan_after_ = 0;

 private:
  double q_ref_ = 0.0, dq_ref_ = 0.0;
  std::uint64_t steps_ = 0;
};

HostSettings settings() {
  HostSettings s;
  s.period_s = 1e-3;
  s.joints = 1;
  s.forces = 1;
  s.torque_limit[0] = 10.0;
  s.q_min[0] = -1.5;
  s.q_max[0] = 1.2;
  s.watchdog_periods = 20;
  s.ramp_in_s = 0.05;
  s.ramp_out_s = 0.05;
  s.priority = 0;
  s.lock_memory = false;
  s.ring_rows = 1 << 14;
  return s;
}

std::vector<Segment> hold_then_move(std::int64_t hold, std::int64_t move) {
  Segment a;
  a.controller = 0;
  a.periods = hold;
  a.reference = Reference::hold;
  a.to[0] = 0.2;
  a.pose = 0;
  Segment b = a;
  b.periods = move;
  b.reference = Reference::move;
  b.from[0] = 0.2;
  b.to[0] = 0.6;
  b.pose = -1;
  b.phase = 1;
  return {a, b};
}

struct Run {
  Reason reason;
  std::vector<double> rows;
  int columns;
  armweight::host::Counters counters;
  long allocations;
  armweight::host::Layout layout;
  std::vector<armweight::host::AttemptRecord> attempts{};
  std::int64_t extended = 0, scheduled = 0, max_periods = 0;
};

// Run the host over the pendulum; rows drained after the loop (the ring holds them all).
Run run(Pendulum &device, Pd &pd, std::vector<Segment> schedule, HostSettings s = settings(),
        bool stop_early = false) {
  Host host(pendulum_driver(), &device, s, {&pd}, std::move(schedule), {});
  device.host = &host;
  host.start();
  // Count the loop's allocations while it runs (this thread only sleeps meanwhile).
  timespec pause{0, 5000000};
  nanosleep(&pause, nullptr);
  const long before = allocations;
  counting = true;
  int waited = 0;
  while (!host.finished() && waited < 4000) {
    nanosleep(&pause, nullptr);
    ++waited;
    if (stop_early && waited == 20) host.request_stop();
  }
  counting = false;
  const long allocated = allocations - before;
  host.join();
  Run out{host.reason(), {}, host.layout().columns, host.counters(), allocated, host.layout()};
  device.host = nullptr;
  for (std::size_t k = 0; k < host.attempt_count(); ++k) out.attempts.push_back(host.attempt_record(k));
  out.extended = host.extended_periods();
  out.scheduled = host.scheduled_periods();
  out.max_periods = host.max_periods();
  std::vector<double> block(static_cast<std::size_t>(out.columns) * 4096);
  for (std::size_t n; (n = host.drain(block.data(), 4096)) > 0;) {
    out.rows.insert(out.rows.end(), block.begin(),
                    block.begin() + static_cast<std::ptrdiff_t>(n * static_cast<std::size_t>(out.columns)));
  }
  return out;
}

double at(const Run &r, std::size_t row, const armweight::host::Section &s, int k = 0) {
  return r.rows[row * static_cast<std::size_t>(r.columns) + static_cast<std::size_t>(s.offset + k)];
}

std::size_t rows(const Run &r) { return r.rows.size() / static_cast<std::size_t>(r.columns); }

// --- Tests ----------------------------------------------------------------------------------

void test_codec() {
  // The CRC-32 check value of "123456789" (the catalogue of parametrised CRCs, CRC-32/ISO-HDLC).
  const unsigned char check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
  expect(armweight::udp::crc32(check, 9) == 0xCBF43926u, "crc32 check value");
  aw_device_state s{};
  s.boot_id = 7;
  s.sequence = 42;
  s.device_time_s = 1.25;
  s.joints = 2;
  s.forces = 3;
  s.q[0] = 0.5;
  s.q[1] = -0.25;
  s.dq[1] = 2.0;
  s.force[2] = -11.5;
  s.tau[0] = 3.0;
  s.status = AW_STATUS_ENABLED | AW_STATUS_ESTOP;
  unsigned char bytes[AW_STATE_PACKET_SIZE + 8] = {};
  armweight::udp::encode_state(s, bytes);
  aw_device_state back{};
  using armweight::udp::Decode;
  expect(armweight::udp::decode_state(bytes, AW_STATE_PACKET_SIZE, back) == Decode::ok, "state ok");
  expect(back.sequence == 42 && back.q[1] == -0.25 && back.dq[1] == 2.0 && back.force[2] == -11.5 &&
             back.tau[0] == 3.0 && back.status == s.status && back.joints == 2 && back.forces == 3,
         "state round trip");
  // Little-endian on the wire: the sequence's low byte at offset 16.
  expect(bytes[16] == 42 && bytes[17] == 0 && bytes[0] == 'A' && bytes[3] == 'T', "state bytes");
  expect(armweight::udp::decode_state(bytes, AW_STATE_PACKET_SIZE - 1, back) == Decode::short_packet,
         "short state");
  expect(armweight::udp::decode_state(bytes, AW_STATE_PACKET_SIZE + 8, back) == Decode::oversized,
         "oversized state");
  unsigned char other[sizeof bytes];
  std::memcpy(other, bytes, sizeof bytes);
  other[4] = 2;
  expect(armweight::udp::decode_state(other, AW_STATE_PACKET_SIZE, back) == Decode::version,
         "other version");
  for (std::size_t bit = 0; bit < 8 * 336; bit += 37) {
    std::memcpy(other, bytes, sizeof bytes);
    other[bit / 8] = static_cast<unsigned char>(other[bit / 8] ^ (1u << (bit % 8)));
    const Decode d = armweight::udp::decode_state(other, AW_STATE_PACKET_SIZE, back);
    expect(d != Decode::ok, "a flipped bit is never accepted (bit " + std::to_string(bit) + ")");
  }
  aw_device_command c{};
  c.boot_id = 7;
  c.mode = AW_COMMAND_TORQUE;
  c.joints = 1;
  c.sequence = 9;
  c.cue = AW_CUE_TARGET + 2;
  c.tau[0] = -4.5;
  unsigned char command[AW_COMMAND_PACKET_SIZE];
  armweight::udp::encode_command(c, command);
  aw_device_command cb{};
  expect(armweight::udp::decode_command(command, sizeof command, cb) == Decode::ok &&
             cb.tau[0] == -4.5 && cb.cue == AW_CUE_TARGET + 2 && cb.sequence == 9,
         "command round trip");
  // A NaN torque is refused even with a valid CRC.
  c.tau[0] = kNaN;
  armweight::udp::encode_command(c, command);
  expect(armweight::udp::decode_command(command, sizeof command, cb) == Decode::corrupt,
         "a NaN torque is refused");
}

void test_ring() {
  armweight::host::Ring ring(64, 3);
  std::atomic<bool> done{false};
  std::thread producer([&] {
    double row[3];
    for (std::uint64_t k = 0; k < 200000;) {
      row[0] = static_cast<double>(k);
      row[1] = -row[0];
      row[2] = 2 * row[0];
      if (ring.push(row)) ++k;
    }
    done = true;
  });
  std::vector<double> out(3 * 16);
  std::uint64_t expected = 0;
  bool ordered = true;
  while (!done || expected < 200000) {
    const std::size_t n = ring.pop(out.data(), 16);
    for (std::size_t k = 0; k < n; ++k) {
      ordered = ordered && out[3 * k] == static_cast<double>(expected) &&
                out[3 * k + 1] == -out[3 * k] && out[3 * k + 2] == 2 * out[3 * k];
      ++expected;
    }
  }
  producer.join();
  expect(ordered && expected == 200000, "ring: every row, in order, intact, across threads");
}

void test_completed() {
  Pendulum device;
  Pd pd;
  const Run r = run(device, pd, hold_then_move(300, 400));
  expect(r.reason == Reason::completed, "a protocol runs to completion");
  expect(r.allocations == 0, "the loop allocates nothing (" + std::to_string(r.allocations) + ")");
  expect(rows(r) == r.counters.periods, "one row per period");
  // 700 scheduled periods, then the ramp-out of 50.
  expect(r.counters.periods >= 700 + 49 && r.counters.periods <= 700 + 51,
         "periods = schedule + ramp-out (" + std::to_string(r.counters.periods) + ")");
  const auto &L = r.layout;
  // The move's reference is V's minimum jerk: at its middle (s = 0.5) the mean of both ends,
  // and its velocity 30 s^2 (1 - s)^2 / T (b - a) = 1.875 (0.4 / 0.4 s).
  const std::size_t middle = 300 + 199;  // period k = 199 of 400: s = 200 / 400
  expect(std::fabs(at(r, middle, L.q_ref) - 0.4) < 1e-12, "minimum jerk at s = 1/2");
  expect(at(r, 299, L.pose) == 0 && at(r, 300, L.pose) == -1 && at(r, 300, L.phase) == 1,
         "labels per segment");
  // The pendulum followed: it ends near 0.6 rad.
  expect(std::fabs(at(r, rows(r) - 60, L.q) - 0.6) < 0.05, "the device followed the move");
  // The last commands are IDLE with zero torque.
  const aw_device_command &last = device.commands[device.n_commands - 1];
  expect(last.mode == AW_COMMAND_IDLE && last.tau[0] == 0.0, "the session ends with IDLE");
  // The first command after the hello was ramped in: |tau| <= ramp * |controller|.
  expect(at(r, 0, L.ramp) > 0.0 && at(r, 0, L.ramp) <= 0.03, "ramp-in starts near zero");
  for (std::size_t k = 0; k < rows(r); ++k) {
    const double tau = at(r, k, L.tau);
    if (!(std::isfinite(tau) && std::fabs(tau) <= 10.0)) {
      expect(false, "every torque finite and within its limit");
      break;
    }
  }
}

void test_watchdog() {
  Pendulum device;
  device.silent_after = 200;
  Pd pd;
  const Run r = run(device, pd, hold_then_move(2000, 10));
  expect(r.reason == Reason::watchdog, "a device that stops answering: the watchdog");
  expect(r.allocations == 0, "no allocation under the watchdog");
  const auto &L = r.layout;
  // The last fresh row, then K periods holding the last torque, then the ramp to zero.
  std::size_t last_fresh = 0;
  for (std::size_t k = 0; k < rows(r); ++k) {
    if (at(r, k, L.fresh) == 1.0) last_fresh = k;
  }
  const double held = at(r, last_fresh, L.tau);
  bool holds = true;
  for (std::size_t k = last_fresh + 1; k < last_fresh + 20; ++k) {
    holds = holds && at(r, k, L.tau) == held;
  }
  expect(holds, "the last torque is held while the watchdog counts");
  bool ramps = true;
  for (std::size_t k = last_fresh + 21; k < rows(r); ++k) {
    ramps = ramps && std::fabs(at(r, k, L.tau)) <= std::fabs(at(r, k - 1, L.tau)) + 1e-12;
  }
  expect(ramps && std::fabs(at(r, rows(r) - 1, L.tau)) < 1e-9,
         "after K periods the torque ramps to zero");
  expect(rows(r) - 1 - last_fresh <= 20 + 51, "the watchdog fired within K periods");
}

void test_estop() {
  Pendulum device;
  device.estop_after = 150;
  Pd pd;
  const Run r = run(device, pd, hold_then_move(2000, 10));
  expect(r.reason == Reason::emergency_stop, "the emergency stop ends the session");
  // Every command after the state that carried the stop is IDLE with zero torque.
  bool idle = true;
  for (std::size_t k = 0; k < device.n_commands; ++k) {
    const aw_device_command &c = device.commands[k];
    if (c.state_sequence >= device.estop_sequence) {
      idle = idle && c.mode == AW_COMMAND_IDLE && c.tau[0] == 0.0;
    }
  }
  expect(idle && device.estop_sequence == 151, "the stop is honoured within one period");
}

void test_restart() {
  Pendulum device;
  device.restart_after = 120;
  Pd pd;
  const Run r = run(device, pd, hold_then_move(2000, 10));
  expect(r.reason == Reason::device_restarted, "a device with another boot id: refused");
  const aw_device_command &last = device.commands[device.n_commands - 1];
  expect(last.mode == AW_COMMAND_IDLE && last.boot_id == device.boot,
         "no torque for the restarted device (armed to the old boot id)");
}

void test_range_and_nan() {
  Pendulum device;
  device.push = 40.0;  // drives it past q_max = 1.2 against the PD
  Pd pd;
  const Run r = run(device, pd, hold_then_move(3000, 10));
  expect(r.reason == Reason::joint_range, "a joint beyond its range ramps out");
  Pendulum other;
  Pd bad;
  bad.nan_after_ = 100;
  const Run n = run(other, bad, hold_then_move(2000, 10));
  expect(n.reason == Reason::bad_torque, "a NaN torque ends the session");
  bool finite = true;
  for (std::size_t k = 0; k < other.n_commands; ++k) finite = finite && std::isfinite(other.commands[k].tau[0]);
  expect(finite, "no NaN is ever sent");
}

void test_stop_request() {
  Pendulum device;
  Pd pd;
  const Run r = run(device, pd, hold_then_move(20000, 10), settings(), /*stop_early=*/true);
  expect(r.reason == Reason::stop_requested, "request_stop ramps out and ends");
  expect(r.counters.periods < 2000, "it ends long before the protocol would");
  expect(r.allocations == 0, "no allocation on a stop");
}

// --- The relaxation check ---------------------------------------------------------------------

// 100 periods of an unchecked hold, the checked hold B (N = 200 periods, E = 100, 3 attempts)
// from period 100, then a 100-period move.
std::vector<Segment> checked_hold(std::int64_t n = 200, std::int64_t lead = 100) {
  std::vector<Segment> s = hold_then_move(lead, 100);
  Segment b = s[0];
  b.periods = n;
  b.pose = 7;
  b.phase = 2;
  b.checked = true;
  b.extend_periods = 100;
  b.attempts = 3;
  s.insert(s.begin() + 1, b);
  return s;
}

// Rows of segment 1 (B), and of those how many have the `relaxed` value v, the attempt a.
std::size_t count_rows(const Run &r, double relaxed, double attempt = -99) {
  std::size_t n = 0;
  for (std::size_t k = 0; k < rows(r); ++k) {
    if (at(r, k, r.layout.segment) != 1 || at(r, k, r.layout.phase) == -1) continue;
    if ((relaxed == -99 || at(r, k, r.layout.relaxed) == relaxed) &&
        (attempt == -99 || at(r, k, r.layout.attempt) == attempt)) {
      ++n;
    }
  }
  return n;
}

bool record_is(const armweight::host::AttemptRecord &a, int attempt, std::uint64_t first,
               std::uint64_t last, armweight::host::Outcome outcome, std::int64_t uncounted) {
  return a.segment == 1 && a.pose == 7 && a.attempt == attempt && a.first_period == first &&
         a.last_period == last && a.outcome == outcome && a.uncounted_periods == uncounted;
}

void expect_periods(const Run &r, std::uint64_t protocol, const std::string &what) {
  // The protocol's periods, then the ramp-out of 50.
  expect(r.counters.periods >= protocol + 49 && r.counters.periods <= protocol + 51,
         what + ": periods " + std::to_string(r.counters.periods) + " = " +
             std::to_string(protocol) + " + the ramp-out");
}

// The checked schedule run with the gate set every period, `off` within periods [from, to).
Run run_gated(std::uint64_t from, std::uint64_t to, int off = 0, HostSettings s = settings()) {
  Pendulum device;
  device.gate_set = true;
  device.gate_from = from;
  device.gate_to = to;
  device.gate_off = off;
  Pd pd;
  return run(device, pd, checked_hold(), s);
}

void test_check_extended() {
  using armweight::host::Outcome;
  // Not relaxed for B's periods 50..79: the run restarts at 80, 200 relaxed periods end the
  // hold at B's period 279; 80 periods did not count (<= E = 100): one attempt, extended 80.
  const Run r = run_gated(150, 180);
  expect(r.reason == Reason::completed, "extended: completed");
  expect(r.allocations == 0, "extended: the loop allocates nothing (" +
                                 std::to_string(r.allocations) + ")");
  expect(count_rows(r, -99) == 280 && count_rows(r, -99, 1) == 280,
         "extended: B ran 280 periods, all attempt 1 (" + std::to_string(count_rows(r, -99)) + ")");
  expect(count_rows(r, 0) == 30 && count_rows(r, 1) == 250, "extended: 30 rows not relaxed");
  expect(r.attempts.size() == 1 && record_is(r.attempts[0], 1, 100, 379, Outcome::relaxed, 80),
         "extended: one record, relaxed, periods 100..379, 80 uncounted");
  expect(r.extended == 80 && r.scheduled == 400, "extended: 80 periods beyond the schedule");
  expect(r.max_periods == 100 + 3 * 300 + 100, "extended: the most periods, 1100");
  expect_periods(r, 480, "extended");
  // The rows of the unchecked segments carry no attempt; B's the pose label throughout.
  expect(at(r, 50, r.layout.attempt) == 0 && at(r, 50, r.layout.relaxed) == 1,
         "extended: an unchecked row: attempt 0, the gate seen");
  expect(at(r, 379, r.layout.pose) == 7 && at(r, 380, r.layout.segment) == 2,
         "extended: B ends at period 379, the move follows");
}

void test_check_repeated() {
  using armweight::host::Outcome;
  // Not relaxed for B's periods 50..159: more than E = 100 periods do not count from B's period
  // 100 on, and the attempt fails once it lasted N = 200 (B's 199), its run then 40; attempt 2
  // starts in place at B's 200, relaxed: it ends at B's 399.
  const Run r = run_gated(150, 260);
  expect(r.reason == Reason::completed, "repeated: completed");
  expect(r.allocations == 0, "repeated: the loop allocates nothing");
  expect(count_rows(r, -99, 1) == 200 && count_rows(r, -99, 2) == 200,
         "repeated: 200 rows of attempt 1, 200 of attempt 2");
  expect(r.attempts.size() == 2 &&
             record_is(r.attempts[0], 1, 100, 299, Outcome::not_relaxed, 160) &&
             record_is(r.attempts[1], 2, 300, 499, Outcome::relaxed, 0),
         "repeated: attempt 1 not relaxed (160 uncounted), attempt 2 relaxed");
  expect(r.extended == 200, "repeated: 200 periods beyond the schedule");
  expect_periods(r, 600, "repeated");
  // In place: the reference never left the pose.
  bool held = true;
  for (std::size_t k = 100; k < 500; ++k) held = held && at(r, k, r.layout.q_ref) == 0.2;
  expect(held, "repeated: the hold's reference stays at the pose");
}

void test_check_gives_up() {
  using armweight::host::Outcome;
  // No verdict ever: unknown, not relaxed. Each attempt fails once it lasted N = 200 periods;
  // after the third the loop moves on, and the protocol completes.
  Pendulum device;
  Pd pd;
  const Run r = run(device, pd, checked_hold());
  expect(r.reason == Reason::completed, "gives up: the protocol goes on and completes");
  expect(r.allocations == 0, "gives up: the loop allocates nothing");
  expect(r.attempts.size() == 3 &&
             record_is(r.attempts[0], 1, 100, 299, Outcome::not_relaxed, 200) &&
             record_is(r.attempts[1], 2, 300, 499, Outcome::not_relaxed, 200) &&
             record_is(r.attempts[2], 3, 500, 699, Outcome::not_relaxed, 200),
         "gives up: three attempts, not relaxed");
  expect(count_rows(r, -1) == 600 && count_rows(r, -99) == 600,
         "gives up: 600 rows, the gate unknown in each");
  expect(r.extended == 400, "gives up: 400 periods beyond the schedule");
  expect_periods(r, 800, "gives up");
}

void test_check_stale() {
  using armweight::host::Outcome;
  // A verdict "relaxed" stamped at host_time 0 (stale: >= 0.15 s old with a 0.05 s bound) or
  // 1 s ahead (from the future) is unknown: as not relaxed for B's 50..79 above.
  for (int off : {2, 3}) {
    HostSettings s = settings();
    s.gate_stale_s = 0.05;
    const Run r = run_gated(150, 180, off, s);
    const std::string what = off == 2 ? "stale" : "from the future";
    expect(r.allocations == 0, what + ": the loop allocates nothing");
    expect(count_rows(r, -1) == 30 && count_rows(r, 1) == 250, what + ": 30 rows unknown");
    expect(r.attempts.size() == 1 && record_is(r.attempts[0], 1, 100, 379, Outcome::relaxed, 80),
           what + ": one attempt, relaxed once the run restarted, 80 uncounted");
  }
}

void test_check_interrupted() {
  using armweight::host::Outcome;
  // A stop request during a long checked hold: the attempt is closed as interrupted at the
  // last row before the ramp-out, whose rows carry no attempt.
  Pendulum device;
  Pd pd;
  const Run r = run(device, pd, checked_hold(20000, 10), settings(), /*stop_early=*/true);
  expect(r.reason == Reason::stop_requested, "interrupted: stop requested");
  expect(r.allocations == 0, "interrupted: the loop allocates nothing");
  std::uint64_t last_labelled = 0;
  for (std::size_t k = 0; k < rows(r); ++k) {
    if (at(r, k, r.layout.phase) != -1) last_labelled = k;
    if (at(r, k, r.layout.phase) == -1 && at(r, k, r.layout.attempt) != 0) {
      expect(false, "interrupted: ramp-out rows carry no attempt");
      break;
    }
  }
  expect(r.attempts.size() == 1 && r.attempts[0].outcome == Outcome::interrupted &&
             r.attempts[0].first_period == 10 && r.attempts[0].last_period == last_labelled,
         "interrupted: one record, its rows up to the ramp-out");
}

void test_settings_refused() {
  Pendulum device;
  Pd pd;
  HostSettings s = settings();
  s.torque_limit[0] = 0.0;
  bool refused = false;
  try {
    Host host(pendulum_driver(), &device, s, {&pd}, hold_then_move(10, 10), {});
  } catch (const std::invalid_argument &) {
    refused = true;
  }
  expect(refused, "a zero torque limit is refused");
  std::vector<Segment> table = hold_then_move(10, 10);
  table[1].reference = Reference::table;
  table[1].table_row = 0;
  refused = false;
  try {
    Host host(pendulum_driver(), &device, settings(), {&pd}, table, std::vector<double>(10, 0.0));
  } catch (const std::invalid_argument &) {
    refused = true;
  }
  expect(refused, "a table reference past the table is refused");
  std::vector<Segment> move = hold_then_move(10, 10);
  move[1].checked = true;
  refused = false;
  try {
    Host host(pendulum_driver(), &device, settings(), {&pd}, move, {});
  } catch (const std::invalid_argument &) {
    refused = true;
  }
  expect(refused, "a checked move is refused (only a hold can be checked)");
  HostSettings stale = settings();
  stale.gate_stale_s = 0.0;
  refused = false;
  try {
    Host host(pendulum_driver(), &device, stale, {&pd}, hold_then_move(10, 10), {});
  } catch (const std::invalid_argument &) {
    refused = true;
  }
  expect(refused, "a zero staleness bound is refused");
}

}  // namespace

int main() {
  {
    // The allocator counts what it should: a malloc in a counted window is seen.
    const long before = allocations;
    counting = true;
    void *volatile p = std::malloc(64);
    counting = false;
    std::free(p);
    expect(allocations == before + 1, "the counting allocator sees malloc");
  }
  test_codec();
  test_ring();
  test_completed();
  test_watchdog();
  test_estop();
  test_restart();
  test_range_and_nan();
  test_stop_request();
  test_check_extended();
  test_check_repeated();
  test_check_gives_up();
  test_check_stale();
  test_check_interrupted();
  test_settings_refused();
  std::printf("%d checks, %d failures\n", checks, failures);
  return failures == 0 ? 0 : 1;
}
