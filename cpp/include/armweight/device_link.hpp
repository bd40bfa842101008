// armweight native core: the virtual device's end of the UDP device protocol.
//
// `armweight device serve` runs the simulator's plant and virtual participant (sim::Loop) in
// wall-clock real time behind the protocol of armweight/device.h. To the loop, the wire is
// the law: DeviceLink::step, called once per period with the device's measured state, paces
// the period to its absolute deadline, takes the newest valid command the host sent, sends
// the state, and returns the torque to apply, as a real drive does:
// - a torque command applies only with the device's own boot_id (drawn at construction);
// - no valid command for watchdog_s zeroes the torque (AW_STATUS_TORQUE_OFF), as a drive's
//   own watchdog;
// - bad datagrams are counted and dropped (udp::decode_command).
// - while the torque is off (before the first command, after the watchdog, on IDLE) a holding
//   brake keeps the joints where they were; the state reports the motor torque, 0.
// Fault injection for the tests, all seeded: a fraction of datagrams lost each way, a constant
// delay and periodic delay spikes of the states sent, malformed datagrams among them, a device
// that goes silent, an emergency stop at a given time.
//
// step() is noexcept and allocates nothing; the constructor opens the socket and may throw
// std::runtime_error (one line).
#ifndef ARMWEIGHT_DEVICE_LINK_HPP
#define ARMWEIGHT_DEVICE_LINK_HPP

#include <sys/socket.h>

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "armweight/controller.hpp"
#include "armweight/device.h"

namespace armweight::sim {

struct LinkSettings {
  std::string bind = "127.0.0.1";  //!< the address to listen on
  int port = 0;                    //!< 0: any free port (DeviceLink::port())
  int joints = 1, forces = 1;
  std::vector<double> torque_limit;  //!< per joint [N m]: the drive's own limit
  double period_s = 1e-3;
  double watchdog_s = 0.02;        //!< no valid command for this long: zero torque [s]
  //! The holding brake that engages while the motor torque is off, as a rehabilitation robot's
  //! joints are braked when disabled: a stiff spring-damper about the angle where it engaged
  //! [N m/rad, N m s/rad], within the torque limit; 0: no brake (the arm falls).
  double brake_stiffness = 300.0, brake_damping = 6.0;
  double loss = 0.0;               //!< fraction of datagrams lost, each direction
  double delay_s = 0.0;            //!< added to every state sent [s]
  double spike_s = 0.0;            //!< every spike_every_s, the states are held this long [s]
  double spike_every_s = 0.0;
  double bad_packets = 0.0;        //!< fraction of periods that also send a malformed datagram
  double silent_after_s = std::numeric_limits<double>::infinity();  //!< stop sending states
  double estop_at_s = std::numeric_limits<double>::infinity();      //!< raise AW_STATUS_ESTOP
  std::uint64_t seed = 0;
};

//! What the device counted.
struct LinkCounters {
  std::uint64_t periods = 0, states_sent = 0, states_lost = 0, commands = 0, commands_lost = 0,
                dropped_short = 0, dropped_oversized = 0, dropped_version = 0,
                dropped_corrupt = 0, dropped_stale = 0, wrong_boot = 0, torque_off = 0,
                overruns = 0, bad_sent = 0, queue_full = 0;
  //! Times the drive's watchdog zeroed the torque, and the longest delay from the last valid
  //! command to the first period without torque [s].
  std::uint64_t watchdog_trips = 0;
  double longest_trip_s = 0.0;
};

class DeviceLink final : public Controller {
 public:
  explicit DeviceLink(const LinkSettings &settings);
  ~DeviceLink() override;
  DeviceLink(const DeviceLink &) = delete;
  DeviceLink &operator=(const DeviceLink &) = delete;

  int port() const noexcept { return port_; }
  std::uint32_t boot_id() const noexcept { return boot_id_; }
  int joints() const noexcept override { return settings_.joints; }
  int forces() const noexcept override { return settings_.forces; }
  void step(const double *q, const double *dq, const double *force, double dt,
            double *tau) noexcept override;
  //! Stop pacing (the next step anchors its deadline anew), e.g. after a pause of the loop.
  void reset() noexcept override { anchored_ = false; }
  //! The latest command's cue, the device time [s] it first arrived, and how many changes.
  int cue() const noexcept { return cue_; }
  double cue_time() const noexcept { return cue_time_; }
  std::uint64_t cue_changes() const noexcept { return cue_changes_; }
  //! A host's command is in force (armed to this device, within the watchdog).
  bool commanded() const noexcept { return commanded_; }
  double time() const noexcept { return time_; }
  const LinkCounters &counters() const noexcept { return counters_; }

 private:
  std::uint64_t draw() noexcept;
  bool chance(double p) noexcept;
  void receive(std::int64_t now) noexcept;
  void send_state(const double *q, const double *dq, const double *force, std::int64_t now) noexcept;
  void flush(std::int64_t now) noexcept;

  LinkSettings settings_;
  int fd_ = -1, port_ = 0;
  std::uint32_t boot_id_ = 0;
  std::uint64_t rng_ = 0, sequence_ = 0, last_command_ = 0;
  bool anchored_ = false, has_peer_ = false, commanded_ = false;
  std::int64_t deadline_ = 0, last_valid_ = 0;
  double time_ = 0.0, cue_time_ = 0.0;
  int cue_ = 0;
  std::uint64_t cue_changes_ = 0;
  std::array<double, AW_DEVICE_MAX_JOINTS> tau_{}, brake_at_{};
  bool braked_ = false;
  aw_device_command command_{};
  sockaddr_storage peer_{};  // the host: the sender of the last valid command
  socklen_t peer_length_ = 0;
  // States waiting for their release time (delay, spikes): a ring of fixed slots.
  static constexpr std::size_t kQueue = 512;
  struct Pending {
    std::int64_t release = 0;
    std::size_t size = 0;
    std::array<unsigned char, AW_STATE_PACKET_SIZE + 16> bytes{};
  };
  std::vector<Pending> queue_;
  std::size_t queue_head_ = 0, queue_size_ = 0;
  std::array<unsigned char, 1024> buffer_{};
  LinkCounters counters_;
};

}  // namespace armweight::sim

#endif  // ARMWEIGHT_DEVICE_LINK_HPP
