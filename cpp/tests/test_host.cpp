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
};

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
};

// Run the host over the pendulum; rows drained after the loop (the ring holds them all).
Run run(Pendulum &device, Pd &pd, std::vector<Segment> schedule, HostSettings s = settings(),
        bool stop_early = false) {
  Host host(pendulum_driver(), &device, s, {&pd}, std::move(schedule), {});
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
  test_settings_refused();
  std::printf("%d checks, %d failures\n", checks, failures);
  return failures == 0 ? 0 : 1;
}
