// The virtual device's end of the UDP device protocol (armweight/device_link.hpp).
#include "armweight/device_link.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "armweight/udp.hpp"
#include "monotonic.hpp"

namespace armweight::sim {

namespace {

constexpr std::int64_t kNs = monotonic::kNs;

using monotonic::now_ns;
using monotonic::sleep_until;

[[noreturn]] void fail(const std::string &message) { throw std::runtime_error(message); }

}  // namespace

DeviceLink::DeviceLink(const LinkSettings &settings) : settings_(settings), queue_(kQueue) {
  const LinkSettings &s = settings_;
  if (s.joints < 1 || s.joints > AW_DEVICE_MAX_JOINTS || s.forces < 0 ||
      s.forces > AW_DEVICE_MAX_FORCES) {
    fail("device: 1-8 joints and 0-12 force channels");
  }
  if (s.torque_limit.size() != static_cast<std::size_t>(s.joints)) {
    fail("device: one torque limit per joint");
  }
  for (double limit : s.torque_limit) {
    if (!(std::isfinite(limit) && limit > 0.0)) fail("device: torque limits must be > 0 N m");
  }
  if (!(s.period_s >= 1e-4 && s.period_s <= 0.1)) fail("device: the period must be 0.1-100 ms");
  if (!(s.watchdog_s > 0.0 && std::isfinite(s.watchdog_s))) fail("device: watchdog_s must be > 0");
  if (!(s.brake_stiffness >= 0.0 && s.brake_damping >= 0.0 && std::isfinite(s.brake_stiffness) &&
        std::isfinite(s.brake_damping))) {
    fail("device: the brake's stiffness and damping must be finite and >= 0");
  }
  if (!(s.loss >= 0.0 && s.loss < 1.0)) fail("device: --loss must be a fraction in [0, 1)");
  if (!(s.bad_packets >= 0.0 && s.bad_packets <= 1.0)) fail("device: bad_packets must be in [0, 1]");
  if (!(s.delay_s >= 0.0 && s.delay_s <= 0.25) || !(s.spike_s >= 0.0 && s.spike_s <= 0.25) ||
      !(s.spike_every_s >= 0.0 && std::isfinite(s.spike_every_s))) {
    fail("device: delays must be within [0, 250 ms]");
  }
  if (!(s.port >= 0 && s.port <= 65535)) fail("device: the port must be within 0-65535");
  rng_ = s.seed * 0x9E3779B97F4A7C15ull + 0xD1B54A32D192ED03ull;
  in_addr address{};
  if (inet_pton(AF_INET, s.bind.c_str(), &address) != 1) {
    fail("device: bind address '" + s.bind + "' is not an IPv4 address");
  }
  fd_ = socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) fail(std::string("device: cannot open a UDP socket (") + std::strerror(errno) + ")");
  sockaddr_in local{};
  local.sin_family = AF_INET;
  local.sin_addr = address;
  local.sin_port = htons(static_cast<std::uint16_t>(s.port));
  if (bind(fd_, reinterpret_cast<sockaddr *>(&local), sizeof local) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd_);
    fail("device: cannot listen on " + s.bind + ":" + std::to_string(s.port) + " (" + why +
         "); choose another --port");
  }
  socklen_t length = sizeof local;
  getsockname(fd_, reinterpret_cast<sockaddr *>(&local), &length);
  port_ = ntohs(local.sin_port);
  // The boot id: any non-zero number that differs between two starts (not a secret).
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  std::uint64_t mix = static_cast<std::uint64_t>(ts.tv_nsec) ^
                      (static_cast<std::uint64_t>(ts.tv_sec) << 20) ^
                      (static_cast<std::uint64_t>(getpid()) << 40) ^ rng_;
  mix ^= mix >> 33;
  mix *= 0xff51afd7ed558ccdull;
  mix ^= mix >> 33;
  boot_id_ = static_cast<std::uint32_t>(mix) | 1u;
}

DeviceLink::~DeviceLink() {
  if (fd_ >= 0) ::close(fd_);
}

std::uint64_t DeviceLink::draw() noexcept {
  // splitmix64: a seeded sequence, the same for the same seed.
  std::uint64_t z = (rng_ += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

bool DeviceLink::chance(double p) noexcept {
  if (p <= 0.0) return false;
  return static_cast<double>(draw() >> 11) * 0x1.0p-53 < p;
}

void DeviceLink::receive(std::int64_t now) noexcept {
  for (;;) {
    sockaddr_storage from{};
    socklen_t length = sizeof from;
    const ssize_t n = recvfrom(fd_, buffer_.data(), buffer_.size(), MSG_DONTWAIT | MSG_TRUNC,
                               reinterpret_cast<sockaddr *>(&from), &length);
    if (n < 0) {
      if (errno == EINTR || errno == ECONNREFUSED) continue;
      return;
    }
    if (chance(settings_.loss)) {
      ++counters_.commands_lost;
      continue;
    }
    aw_device_command c;
    switch (udp::decode_command(buffer_.data(), static_cast<std::size_t>(n), c)) {
      case udp::Decode::short_packet: ++counters_.dropped_short; continue;
      case udp::Decode::oversized: ++counters_.dropped_oversized; continue;
      case udp::Decode::version: ++counters_.dropped_version; continue;
      case udp::Decode::corrupt: ++counters_.dropped_corrupt; continue;
      case udp::Decode::ok: break;
    }
    ++counters_.commands;
    const bool new_peer = !has_peer_ || peer_length_ != length ||
                          std::memcmp(&peer_, &from, length) != 0;
    std::memcpy(&peer_, &from, sizeof from);
    peer_length_ = length;
    has_peer_ = true;
    if (c.boot_id == 0 || new_peer) {
      // A hello, or a host at another address: a new session, whose commands count from 1.
      last_command_ = 0;
    }
    if (c.boot_id == 0) continue;  // a hello: the host wants our states
    if (c.boot_id != boot_id_) {
      ++counters_.wrong_boot;  // armed to another start of this device
      continue;
    }
    if (c.sequence <= last_command_) {
      ++counters_.dropped_stale;
      continue;
    }
    last_command_ = c.sequence;
    command_ = c;
    last_valid_ = now;
    if (c.cue != cue_) {
      cue_ = c.cue;
      cue_time_ = time_;
      ++cue_changes_;
    }
  }
}

void DeviceLink::flush(std::int64_t now) noexcept {
  while (queue_size_ > 0 && queue_[queue_head_].release <= now) {
    const Pending &p = queue_[queue_head_];
    if (has_peer_) {
      sendto(fd_, p.bytes.data(), p.size, MSG_DONTWAIT, reinterpret_cast<sockaddr *>(&peer_),
             peer_length_);
    }
    queue_head_ = (queue_head_ + 1) % kQueue;
    --queue_size_;
  }
}

void DeviceLink::send_state(const double *q, const double *dq, const double *force,
                            std::int64_t now) noexcept {
  const LinkSettings &s = settings_;
  if (!has_peer_ || time_ >= s.silent_after_s) return;
  aw_device_state state{};
  state.boot_id = boot_id_;
  state.sequence = ++sequence_;
  state.device_time_s = time_;
  state.command_sequence = last_command_;
  state.joints = s.joints;
  state.forces = s.forces;
  state.status = commanded_ ? AW_STATUS_ENABLED : AW_STATUS_TORQUE_OFF;
  if (time_ >= s.estop_at_s) state.status |= AW_STATUS_ESTOP;
  for (int j = 0; j < s.joints; ++j) {
    state.q[j] = q[j];
    state.dq[j] = dq[j];
    state.tau[j] = tau_[j];
  }
  for (int c = 0; c < s.forces; ++c) state.force[c] = force[c];
  if (chance(s.loss)) {
    ++counters_.states_lost;
    return;
  }
  std::int64_t release = now + static_cast<std::int64_t>(s.delay_s * 1e9);
  if (s.spike_s > 0.0 && s.spike_every_s > 0.0) {
    // Every spike_every_s, a stall of spike_s: the states of the window leave at its end.
    const double phase = std::fmod(time_, s.spike_every_s);
    if (phase < s.spike_s) {
      release = std::max(release, now + static_cast<std::int64_t>((s.spike_s - phase) * 1e9));
    }
  }
  auto enqueue = [&](std::size_t size, const unsigned char *bytes) {
    if (queue_size_ == kQueue) {
      ++counters_.queue_full;
      return;
    }
    Pending &p = queue_[(queue_head_ + queue_size_) % kQueue];
    p.release = release;
    p.size = size;
    std::memcpy(p.bytes.data(), bytes, size);
    ++queue_size_;
  };
  unsigned char packet[AW_STATE_PACKET_SIZE + 16] = {};
  udp::encode_state(state, packet);
  enqueue(AW_STATE_PACKET_SIZE, packet);
  ++counters_.states_sent;
  if (chance(s.bad_packets)) {
    // One malformed datagram, by turns: short, oversized, another version, a flipped bit.
    unsigned char bad[AW_STATE_PACKET_SIZE + 16];
    std::memcpy(bad, packet, sizeof bad);
    std::size_t size = AW_STATE_PACKET_SIZE;
    switch (counters_.bad_sent % 4) {
      case 0: size = AW_STATE_PACKET_SIZE / 2; break;
      case 1: size = AW_STATE_PACKET_SIZE + 16; break;
      case 2: bad[4] = static_cast<unsigned char>(AW_DEVICE_PROTOCOL_VERSION + 1); break;
      default: bad[48 + (draw() % 64)] ^= 0x10; break;  // in q or dq: the CRC must catch it
    }
    // A bad copy of a newer state: acted on, it would be taken for the freshest.
    if (counters_.bad_sent % 4 >= 2) bad[16] = static_cast<unsigned char>(bad[16] + 1);
    enqueue(size, bad);
    ++counters_.bad_sent;
  }
}

void DeviceLink::step(const double *q, const double *dq, const double *force, double,
                      double *tau) noexcept {
  const auto period = static_cast<std::int64_t>(settings_.period_s * 1e9);
  if (!anchored_) {
    deadline_ = now_ns();
    anchored_ = true;
  } else {
    deadline_ += period;
    sleep_until(deadline_);
  }
  std::int64_t now = now_ns();
  if (now > deadline_ + period) {
    ++counters_.overruns;
    deadline_ = now;
  }
  ++counters_.periods;
  receive(now);
  const bool commanded = last_valid_ != 0 && command_.mode == AW_COMMAND_TORQUE &&
                         static_cast<double>(now - last_valid_) * 1e-9 <= settings_.watchdog_s;
  const bool was_commanded = commanded_;
  commanded_ = commanded;
  if (was_commanded && !commanded_ && command_.mode == AW_COMMAND_TORQUE) {
    ++counters_.watchdog_trips;
    counters_.longest_trip_s =
        std::max(counters_.longest_trip_s, static_cast<double>(now - last_valid_) * 1e-9);
  }
  if (!commanded_ && !braked_) {
    for (int j = 0; j < settings_.joints; ++j) brake_at_[j] = q[j];
  }
  braked_ = !commanded_;
  for (int j = 0; j < settings_.joints; ++j) {
    const double limit = settings_.torque_limit[static_cast<std::size_t>(j)];
    if (commanded_) {
      tau_[j] = j < command_.joints ? std::min(limit, std::max(-limit, command_.tau[j])) : 0.0;
      tau[j] = tau_[j];
    } else {
      tau_[j] = 0.0;  // the motor's torque; the brake's acts on the joint
      const double brake = settings_.brake_stiffness * (brake_at_[j] - q[j]) -
                           settings_.brake_damping * dq[j];
      tau[j] = std::min(limit, std::max(-limit, brake));
    }
  }
  if (!commanded_ && last_valid_ != 0) ++counters_.torque_off;
  send_state(q, dq, force, now);
  flush(now);
  time_ += settings_.period_s;
}

}  // namespace armweight::sim
