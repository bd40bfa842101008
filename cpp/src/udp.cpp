// The UDP device protocol: codec and the host's driver (armweight/udp.hpp).
#include "armweight/udp.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <new>
#include <string>

namespace armweight::udp {

namespace {

// Field offsets of docs/device-protocol.md.
constexpr std::size_t kStateQ = 48, kStateDq = 112, kStateForce = 176, kStateTau = 272,
                      kStateCrc = 336;
constexpr std::size_t kCommandTau = 48, kCommandCrc = 112;
// A receive buffer larger than any valid datagram, so that an oversized one is recognised.
constexpr std::size_t kReceive = 1024;

std::array<std::uint32_t, 256> crc_table() noexcept {
  std::array<std::uint32_t, 256> table{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[n] = c;
  }
  return table;
}

void put_u16(unsigned char *p, std::uint16_t v) noexcept {
  p[0] = static_cast<unsigned char>(v);
  p[1] = static_cast<unsigned char>(v >> 8);
}
void put_u32(unsigned char *p, std::uint32_t v) noexcept {
  for (int k = 0; k < 4; ++k) p[k] = static_cast<unsigned char>(v >> (8 * k));
}
void put_u64(unsigned char *p, std::uint64_t v) noexcept {
  for (int k = 0; k < 8; ++k) p[k] = static_cast<unsigned char>(v >> (8 * k));
}
void put_f64(unsigned char *p, double v) noexcept {
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  put_u64(p, bits);
}
std::uint16_t get_u16(const unsigned char *p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
std::uint32_t get_u32(const unsigned char *p) noexcept {
  std::uint32_t v = 0;
  for (int k = 0; k < 4; ++k) v |= static_cast<std::uint32_t>(p[k]) << (8 * k);
  return v;
}
std::uint64_t get_u64(const unsigned char *p) noexcept {
  std::uint64_t v = 0;
  for (int k = 0; k < 8; ++k) v |= static_cast<std::uint64_t>(p[k]) << (8 * k);
  return v;
}
double get_f64(const unsigned char *p) noexcept {
  const std::uint64_t bits = get_u64(p);
  double v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

// The header every packet starts with: magic, version, size; n the datagram's length.
Decode check_header(const unsigned char *in, std::size_t n, std::uint32_t magic,
                    std::size_t size, std::size_t crc_at) noexcept {
  if (n < size) return Decode::short_packet;
  if (n > size) return Decode::oversized;
  if (get_u32(in) != magic || get_u16(in + 4) != AW_DEVICE_PROTOCOL_VERSION ||
      get_u16(in + 6) != size) {
    return Decode::version;
  }
  // reserved2, after the CRC, must be 0: no flipped bit anywhere goes unnoticed.
  if (get_u32(in + crc_at) != crc32(in, crc_at) || get_u32(in + crc_at + 4) != 0) {
    return Decode::corrupt;
  }
  return Decode::ok;
}

}  // namespace

std::uint32_t crc32(const unsigned char *bytes, std::size_t n) noexcept {
  static const std::array<std::uint32_t, 256> table = crc_table();
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t k = 0; k < n; ++k) c = table[(c ^ bytes[k]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void encode_state(const aw_device_state &s, unsigned char *out) noexcept {
  std::memset(out, 0, AW_STATE_PACKET_SIZE);
  put_u32(out, AW_STATE_MAGIC);
  put_u16(out + 4, AW_DEVICE_PROTOCOL_VERSION);
  put_u16(out + 6, AW_STATE_PACKET_SIZE);
  put_u32(out + 8, s.boot_id);
  put_u32(out + 12, s.status);
  put_u64(out + 16, s.sequence);
  put_f64(out + 24, s.device_time_s);
  put_u64(out + 32, s.command_sequence);
  put_u16(out + 40, static_cast<std::uint16_t>(s.joints));
  put_u16(out + 42, static_cast<std::uint16_t>(s.forces));
  for (int j = 0; j < s.joints && j < AW_DEVICE_MAX_JOINTS; ++j) {
    put_f64(out + kStateQ + 8 * j, s.q[j]);
    put_f64(out + kStateDq + 8 * j, s.dq[j]);
    put_f64(out + kStateTau + 8 * j, s.tau[j]);
  }
  for (int c = 0; c < s.forces && c < AW_DEVICE_MAX_FORCES; ++c) {
    put_f64(out + kStateForce + 8 * c, s.force[c]);
  }
  put_u32(out + kStateCrc, crc32(out, kStateCrc));
}

void encode_command(const aw_device_command &c, unsigned char *out) noexcept {
  std::memset(out, 0, AW_COMMAND_PACKET_SIZE);
  put_u32(out, AW_COMMAND_MAGIC);
  put_u16(out + 4, AW_DEVICE_PROTOCOL_VERSION);
  put_u16(out + 6, AW_COMMAND_PACKET_SIZE);
  put_u32(out + 8, c.boot_id);
  put_u16(out + 12, static_cast<std::uint16_t>(c.mode));
  put_u16(out + 14, static_cast<std::uint16_t>(c.joints));
  put_u64(out + 16, c.sequence);
  put_u64(out + 24, c.state_sequence);
  put_f64(out + 32, c.host_time_s);
  put_u32(out + 40, static_cast<std::uint32_t>(c.cue));
  for (int j = 0; j < c.joints && j < AW_DEVICE_MAX_JOINTS; ++j) {
    put_f64(out + kCommandTau + 8 * j, c.tau[j]);
  }
  put_u32(out + kCommandCrc, crc32(out, kCommandCrc));
}

Decode decode_state(const unsigned char *in, std::size_t n, aw_device_state &s) noexcept {
  const Decode header = check_header(in, n, AW_STATE_MAGIC, AW_STATE_PACKET_SIZE, kStateCrc);
  if (header != Decode::ok) return header;
  const int joints = get_u16(in + 40), forces = get_u16(in + 42);
  if (joints < 1 || joints > AW_DEVICE_MAX_JOINTS || forces > AW_DEVICE_MAX_FORCES) {
    return Decode::corrupt;
  }
  aw_device_state out{};
  out.boot_id = get_u32(in + 8);
  out.status = get_u32(in + 12);
  out.sequence = get_u64(in + 16);
  out.device_time_s = get_f64(in + 24);
  out.command_sequence = get_u64(in + 32);
  out.joints = joints;
  out.forces = forces;
  for (int j = 0; j < joints; ++j) {
    out.q[j] = get_f64(in + kStateQ + 8 * j);
    out.dq[j] = get_f64(in + kStateDq + 8 * j);
    out.tau[j] = get_f64(in + kStateTau + 8 * j);
    if (!std::isfinite(out.q[j]) || !std::isfinite(out.dq[j]) || !std::isfinite(out.tau[j])) {
      return Decode::corrupt;
    }
  }
  for (int c = 0; c < forces; ++c) {
    out.force[c] = get_f64(in + kStateForce + 8 * c);
    if (!std::isfinite(out.force[c])) return Decode::corrupt;
  }
  if (!std::isfinite(out.device_time_s) || out.boot_id == 0) return Decode::corrupt;
  s = out;
  return Decode::ok;
}

Decode decode_command(const unsigned char *in, std::size_t n, aw_device_command &c) noexcept {
  const Decode header =
      check_header(in, n, AW_COMMAND_MAGIC, AW_COMMAND_PACKET_SIZE, kCommandCrc);
  if (header != Decode::ok) return header;
  aw_device_command out{};
  out.boot_id = get_u32(in + 8);
  out.mode = get_u16(in + 12);
  out.joints = get_u16(in + 14);
  out.sequence = get_u64(in + 16);
  out.state_sequence = get_u64(in + 24);
  out.host_time_s = get_f64(in + 32);
  out.cue = static_cast<std::int32_t>(get_u32(in + 40));
  if (out.joints > AW_DEVICE_MAX_JOINTS ||
      (out.mode != AW_COMMAND_IDLE && out.mode != AW_COMMAND_TORQUE)) {
    return Decode::corrupt;
  }
  for (int j = 0; j < out.joints; ++j) {
    out.tau[j] = get_f64(in + kCommandTau + 8 * j);
    if (!std::isfinite(out.tau[j])) return Decode::corrupt;
  }
  c = out;
  return Decode::ok;
}

// --- The host's driver -----------------------------------------------------------------------

namespace {

struct Device {
  int fd = -1;
  sockaddr_storage peer{};
  socklen_t peer_length = 0;
  aw_driver_counters counters{};
  std::uint64_t last_sequence = 0;
  std::uint32_t last_boot = 0;
  bool have_sequence = false;
  unsigned char buffer[kReceive];
  unsigned char command[AW_COMMAND_PACKET_SIZE];
};

bool same_peer(const Device &d, const sockaddr_storage &from) noexcept {
  if (from.ss_family != d.peer.ss_family) return false;
  if (from.ss_family == AF_INET) {
    const auto &a = reinterpret_cast<const sockaddr_in &>(from);
    const auto &b = reinterpret_cast<const sockaddr_in &>(d.peer);
    return a.sin_port == b.sin_port && a.sin_addr.s_addr == b.sin_addr.s_addr;
  }
  if (from.ss_family == AF_INET6) {
    const auto &a = reinterpret_cast<const sockaddr_in6 &>(from);
    const auto &b = reinterpret_cast<const sockaddr_in6 &>(d.peer);
    return a.sin6_port == b.sin6_port &&
           std::memcmp(&a.sin6_addr, &b.sin6_addr, sizeof a.sin6_addr) == 0;
  }
  return false;
}

void *open_device(const char *uri, char *error, std::size_t error_size) {
  auto fail = [&](const std::string &message) -> void * {
    if (error != nullptr && error_size > 0) std::snprintf(error, error_size, "%s", message.c_str());
    return nullptr;
  };
  const std::string text = uri != nullptr ? uri : "";
  const std::string scheme = "udp://";
  if (text.rfind(scheme, 0) != 0) {
    return fail("device '" + text + "': give it as udp://HOST:PORT");
  }
  std::string rest = text.substr(scheme.size());
  std::string host, port;
  if (!rest.empty() && rest[0] == '[') {  // [IPv6]:port
    const std::size_t close = rest.find(']');
    if (close == std::string::npos || close + 1 >= rest.size() || rest[close + 1] != ':') {
      return fail("device '" + text + "': give an IPv6 device as udp://[ADDRESS]:PORT");
    }
    host = rest.substr(1, close - 1);
    port = rest.substr(close + 2);
  } else {
    const std::size_t colon = rest.rfind(':');
    if (colon == std::string::npos) return fail("device '" + text + "': the port is missing (udp://HOST:PORT)");
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  }
  char *end = nullptr;
  const long number = std::strtol(port.c_str(), &end, 10);
  if (port.empty() || *end != '\0' || number < 1 || number > 65535) {
    return fail("device '" + text + "': the port must be a number within 1-65535");
  }
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo *found = nullptr;
  const int rc = getaddrinfo(host.c_str(), port.c_str(), &hints, &found);
  if (rc != 0 || found == nullptr) {
    return fail("device '" + text + "': cannot resolve '" + host + "' (" + gai_strerror(rc) + ")");
  }
  auto *device = new (std::nothrow) Device();
  if (device == nullptr) {
    freeaddrinfo(found);
    return fail("device: out of memory");
  }
  std::memcpy(&device->peer, found->ai_addr, found->ai_addrlen);
  device->peer_length = found->ai_addrlen;
  device->fd = socket(found->ai_family, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  freeaddrinfo(found);
  if (device->fd < 0) {
    const std::string why = std::strerror(errno);
    delete device;
    return fail("device '" + text + "': cannot open a UDP socket (" + why + ")");
  }
  return device;
}

int read_state(void *handle, aw_device_state *state, std::int64_t timeout_ns) {
  auto *d = static_cast<Device *>(handle);
  timespec start{};
  clock_gettime(CLOCK_MONOTONIC, &start);
  const std::int64_t begin = static_cast<std::int64_t>(start.tv_sec) * 1000000000 + start.tv_nsec;
  bool got = false;
  for (;;) {
    for (;;) {
      sockaddr_storage from{};
      socklen_t length = sizeof from;
      const ssize_t n = recvfrom(d->fd, d->buffer, sizeof d->buffer, MSG_DONTWAIT | MSG_TRUNC,
                                 reinterpret_cast<sockaddr *>(&from), &length);
      if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) break;
        if (errno == ECONNREFUSED) continue;  // an ICMP error of an earlier send
        return AW_DRIVER_ERROR;
      }
      ++d->counters.received;
      if (!same_peer(*d, from)) {
        ++d->counters.dropped_foreign;
        continue;
      }
      aw_device_state decoded;
      switch (decode_state(d->buffer, static_cast<std::size_t>(n), decoded)) {
        case Decode::ok:
          // A new boot_id (a restarted device) starts its sequence again: hand it over, so that
          // the host sees the restart.
          if (d->have_sequence && decoded.boot_id == d->last_boot &&
              decoded.sequence <= d->last_sequence) {
            ++d->counters.dropped_stale;
          } else {
            if (got) ++d->counters.superseded;  // a newer state came in the same read
            *state = decoded;
            d->last_sequence = decoded.sequence;
            d->last_boot = decoded.boot_id;
            d->have_sequence = true;
            got = true;
          }
          break;
        case Decode::short_packet: ++d->counters.dropped_short; break;
        case Decode::oversized: ++d->counters.dropped_oversized; break;
        case Decode::version: ++d->counters.dropped_version; break;
        case Decode::corrupt: ++d->counters.dropped_corrupt; break;
      }
    }
    if (got) {
      ++d->counters.accepted;
      return AW_DRIVER_OK;
    }
    timespec now{};
    clock_gettime(CLOCK_MONOTONIC, &now);
    const std::int64_t left =
        timeout_ns - (static_cast<std::int64_t>(now.tv_sec) * 1000000000 + now.tv_nsec - begin);
    if (left <= 0) return AW_DRIVER_NO_DATA;
    pollfd p{d->fd, POLLIN, 0};
    timespec wait{static_cast<time_t>(left / 1000000000), static_cast<long>(left % 1000000000)};
    if (ppoll(&p, 1, &wait, nullptr) < 0 && errno != EINTR) return AW_DRIVER_ERROR;
  }
}

int write_command(void *handle, const aw_device_command *command) {
  auto *d = static_cast<Device *>(handle);
  encode_command(*command, d->command);
  const ssize_t n = sendto(d->fd, d->command, sizeof d->command, MSG_DONTWAIT,
                           reinterpret_cast<const sockaddr *>(&d->peer), d->peer_length);
  if (n != static_cast<ssize_t>(sizeof d->command)) {
    ++d->counters.send_errors;
  } else {
    ++d->counters.sent;
  }
  return AW_DRIVER_OK;
}

void counters(void *handle, aw_driver_counters *out) {
  *out = static_cast<Device *>(handle)->counters;
}

void close_device(void *handle) {
  auto *d = static_cast<Device *>(handle);
  if (d == nullptr) return;
  if (d->fd >= 0) ::close(d->fd);
  delete d;
}

}  // namespace

aw_driver driver() noexcept {
  aw_driver d{};
  d.struct_size = sizeof(aw_driver);
  d.clock = AW_CLOCK_DEVICE;
  d.name = "udp";
  d.open = &open_device;
  d.read_state = &read_state;
  d.write_command = &write_command;
  d.counters = &counters;
  d.close = &close_device;
  return d;
}

}  // namespace armweight::udp
