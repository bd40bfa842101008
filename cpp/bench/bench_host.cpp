// Benchmarks of the session host (benchmarks/bench_session.py builds and runs this): prints one
// JSON object with, each as p50/p99.9/max in nanoseconds,
//   empty_wakeup   an empty loop of clock_nanosleep to absolute 1 kHz deadlines, at the host's
//                  priority: its wake-up latency (the machine's own jitter, the next row's
//                  baseline)
//   host_wakeup    the host's real-time thread, host-clocked over an in-process device, over
//                  as many periods: its wake-up latency
//   host_work      the host's work per period (read, controller, supervision, write, row)
//   step           the controller's step alone (the baseline of host_work)
//   udp_rtt        a command and a state through the UDP codec and loopback sockets to an
//                  echoing device thread and back
//   pipe_rtt       the same ping-pong of one byte through two pipes (the baseline of udp_rtt)
//
//   bench_host PERIODS
#include <arpa/inet.h>
#include <pthread.h>
#include <sched.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "armweight/controller.hpp"
#include "armweight/host.hpp"
#include "armweight/udp.hpp"

namespace {

std::int64_t now_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::string quantiles(std::vector<double> ns) {
  std::sort(ns.begin(), ns.end());
  auto at = [&](double q) {
    return ns[std::min(ns.size() - 1, static_cast<std::size_t>(q * static_cast<double>(ns.size())))];
  };
  char out[160];
  std::snprintf(out, sizeof out, "{\"median_ns\": %.1f, \"p999_ns\": %.1f, \"max_ns\": %.1f}",
                at(0.5), at(0.999), ns.back());
  return out;
}

std::string histogram(const armweight::host::Histogram &h) {
  char out[160];
  std::snprintf(out, sizeof out, "{\"median_ns\": %.1f, \"p999_ns\": %.1f, \"max_ns\": %.1f}",
                h.quantile(0.5) * 1e9, h.quantile(0.999) * 1e9, h.max() * 1e9);
  return out;
}

// The in-process device: a pendulum integrated once per read, host-clocked.
struct Device {
  double q = 0.2, dq = 0.0, tau = 0.0;
  std::uint64_t sequence = 0;
};

int read_device(void *handle, aw_device_state *s, std::int64_t) {
  auto *d = static_cast<Device *>(handle);
  const double ddq = (d->tau - 1.5 * 9.81 * 0.2 * std::cos(d->q)) / 0.08;
  d->dq += ddq * 1e-3;
  d->q += d->dq * 1e-3;
  *s = aw_device_state{};
  s->boot_id = 1;
  s->sequence = ++d->sequence;
  s->joints = 1;
  s->forces = 1;
  s->q[0] = d->q;
  s->dq[0] = d->dq;
  s->status = AW_STATUS_ENABLED;
  return AW_DRIVER_OK;
}

int write_device(void *handle, const aw_device_command *c) {
  static_cast<Device *>(handle)->tau = c->mode == AW_COMMAND_TORQUE ? c->tau[0] : 0.0;
  return AW_DRIVER_OK;
}

class Pd final : public armweight::Controller {
 public:
  int joints() const noexcept override { return 1; }
  void step(const double *q, const double *dq, const double *, double, double *tau) noexcept override {
    tau[0] = 1.5 * 9.81 * 0.2 * std::cos(q[0]) + 60.0 * (q_ref_ - q[0]) - 3.0 * dq[0];
  }
  bool set_reference(const double *q, const double *) noexcept override {
    q_ref_ = q[0];
    return true;
  }

 private:
  double q_ref_ = 0.2;
};

void host_rows(int periods, std::string &wakeup, std::string &work, bool &fifo) {
  Device device;
  aw_driver driver{};
  driver.struct_size = sizeof driver;
  driver.clock = AW_CLOCK_HOST;
  driver.read_state = &read_device;
  driver.write_command = &write_device;
  armweight::host::HostSettings s;
  s.torque_limit[0] = 10.0;
  s.q_min[0] = -1.5;
  s.q_max[0] = 1.5;
  s.ramp_in_s = s.ramp_out_s = 0.0;
  s.lock_memory = false;
  s.ring_rows = static_cast<std::size_t>(periods) + 64;
  armweight::host::Segment hold;
  hold.controller = 0;
  hold.periods = periods;
  hold.reference = armweight::host::Reference::hold;
  hold.to[0] = 0.2;
  Pd pd;
  armweight::host::Host host(driver, &device, s, {&pd}, {hold}, {});
  host.start();
  host.join();
  fifo = host.realtime_priority();
  wakeup = histogram(host.latency_histogram());
  work = histogram(host.work_histogram());
}

std::string step_row(int n) {
  Pd pd;
  std::vector<double> ns(static_cast<std::size_t>(n));
  double q = 0.1, dq = 0.0, tau = 0.0;
  for (int k = 0; k < n; ++k) {
    const std::int64_t t0 = now_ns();
    pd.step(&q, &dq, nullptr, 1e-3, &tau);
    ns[static_cast<std::size_t>(k)] = static_cast<double>(now_ns() - t0);
    q += 1e-7 * tau;
  }
  return quantiles(ns);
}

std::string empty_loop(int periods) {
  std::vector<double> ns(static_cast<std::size_t>(periods));
  std::int64_t deadline = now_ns();
  for (int k = 0; k < periods; ++k) {
    deadline += 1000000;
    timespec ts{static_cast<time_t>(deadline / 1000000000), static_cast<long>(deadline % 1000000000)};
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    ns[static_cast<std::size_t>(k)] = static_cast<double>(now_ns() - deadline);
  }
  return quantiles(ns);
}

// The empty loop runs in a thread of the host's priority (SCHED_FIFO 80 where granted), so
// that the two rows differ only by the host's own work.
std::string empty_row(int periods, bool &fifo) {
  std::string out;
  std::thread thread([&] { out = empty_loop(periods); });
  sched_param param{};
  param.sched_priority = 80;
  fifo = pthread_setschedparam(thread.native_handle(), SCHED_FIFO, &param) == 0;
  thread.join();
  return out;
}

std::string udp_row(int n) {
  const int device = socket(AF_INET, SOCK_DGRAM, 0), host = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  bind(device, reinterpret_cast<sockaddr *>(&address), sizeof address);
  socklen_t length = sizeof address;
  getsockname(device, reinterpret_cast<sockaddr *>(&address), &length);
  std::thread echo([&] {
    unsigned char in[1024], out[AW_STATE_PACKET_SIZE];
    for (int k = 0; k < n; ++k) {
      sockaddr_in from{};
      socklen_t size = sizeof from;
      const ssize_t got = recvfrom(device, in, sizeof in, 0, reinterpret_cast<sockaddr *>(&from), &size);
      aw_device_command c{};
      armweight::udp::decode_command(in, static_cast<std::size_t>(got), c);
      aw_device_state s{};
      s.boot_id = 1;
      s.sequence = c.sequence;
      s.joints = 1;
      s.forces = 1;
      s.tau[0] = c.tau[0];
      armweight::udp::encode_state(s, out);
      sendto(device, out, sizeof out, 0, reinterpret_cast<sockaddr *>(&from), size);
    }
  });
  std::vector<double> ns(static_cast<std::size_t>(n));
  unsigned char command[AW_COMMAND_PACKET_SIZE], in[1024];
  for (int k = 0; k < n; ++k) {
    aw_device_command c{};
    c.boot_id = 1;
    c.mode = AW_COMMAND_TORQUE;
    c.joints = 1;
    c.sequence = static_cast<std::uint64_t>(k + 1);
    c.tau[0] = 0.5;
    const std::int64_t t0 = now_ns();
    armweight::udp::encode_command(c, command);
    sendto(host, command, sizeof command, 0, reinterpret_cast<sockaddr *>(&address), sizeof address);
    const ssize_t got = recv(host, in, sizeof in, 0);
    aw_device_state s{};
    armweight::udp::decode_state(in, static_cast<std::size_t>(got), s);
    ns[static_cast<std::size_t>(k)] = static_cast<double>(now_ns() - t0);
  }
  echo.join();
  close(device);
  close(host);
  return quantiles(ns);
}

std::string pipe_row(int n) {
  int there[2], back[2];
  if (pipe(there) != 0 || pipe(back) != 0) std::abort();
  std::thread echo([&] {
    char byte;
    for (int k = 0; k < n; ++k) {
      if (read(there[0], &byte, 1) != 1 || write(back[1], &byte, 1) != 1) std::abort();
    }
  });
  std::vector<double> ns(static_cast<std::size_t>(n));
  char byte = 'x';
  for (int k = 0; k < n; ++k) {
    const std::int64_t t0 = now_ns();
    if (write(there[1], &byte, 1) != 1 || read(back[0], &byte, 1) != 1) std::abort();
    ns[static_cast<std::size_t>(k)] = static_cast<double>(now_ns() - t0);
  }
  echo.join();
  for (int fd : {there[0], there[1], back[0], back[1]}) close(fd);
  return quantiles(ns);
}

}  // namespace

int main(int argc, char **argv) {
  const int periods = argc > 1 ? std::atoi(argv[1]) : 5000;
  if (periods < 100) {
    std::fprintf(stderr, "usage: bench_host PERIODS (>= 100)\n");
    return 2;
  }
  bool empty_fifo = false, host_fifo = false;
  const std::string empty = empty_row(periods, empty_fifo);
  std::string wakeup, work;
  host_rows(periods, wakeup, work, host_fifo);
  const std::string step = step_row(periods);
  const std::string udp = udp_row(periods);
  const std::string pipes = pipe_row(periods);
  std::printf("{\"empty_wakeup\": %s, \"host_wakeup\": %s, \"host_work\": %s, \"step\": %s, "
              "\"udp_rtt\": %s, \"pipe_rtt\": %s, \"empty_fifo\": %s, \"host_fifo\": %s}\n",
              empty.c_str(), wakeup.c_str(), work.c_str(), step.c_str(), udp.c_str(),
              pipes.c_str(), empty_fifo ? "true" : "false", host_fifo ? "true" : "false");
  return 0;
}
