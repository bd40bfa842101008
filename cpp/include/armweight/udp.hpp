// armweight native core: the UDP device protocol (armweight/device.h, docs/device-protocol.md),
// its codec and the host's driver for it.
//
// The codec writes and reads the packets byte by byte, little-endian, whatever the machine's
// order; decode_* validate everything a datagram can get wrong and never act on a bad one.
// None of these allocate or throw; open_udp (not on the real-time path) may fail with a line.
#ifndef ARMWEIGHT_UDP_HPP
#define ARMWEIGHT_UDP_HPP

#include <cstddef>
#include <cstdint>

#include "armweight/device.h"

namespace armweight::udp {

//! CRC-32 (IEEE 802.3, reflected 0xEDB88320, as zlib's crc32) of n bytes.
std::uint32_t crc32(const unsigned char *bytes, std::size_t n) noexcept;

//! Why a datagram was dropped (Decode::ok when it was not).
enum class Decode : int { ok = 0, short_packet, oversized, version, corrupt };

//! Fill AW_STATE_PACKET_SIZE bytes.
void encode_state(const aw_device_state &state, unsigned char *out) noexcept;
//! Fill AW_COMMAND_PACKET_SIZE bytes.
void encode_command(const aw_device_command &command, unsigned char *out) noexcept;
//! Read a datagram of n bytes as a state (joints, forces and values checked).
Decode decode_state(const unsigned char *in, std::size_t n, aw_device_state &state) noexcept;
//! Read a datagram of n bytes as a command (joints, mode and torques checked).
Decode decode_command(const unsigned char *in, std::size_t n,
                      aw_device_command &command) noexcept;

//! The host's driver for udp://HOST:PORT (device-clocked: the device sends its states each
//! period and the host answers each).
aw_driver driver() noexcept;

}  // namespace armweight::udp

#endif  // ARMWEIGHT_UDP_HPP
