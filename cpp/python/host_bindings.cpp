// armweight._core's session classes (armweight.session): the host with its driver, and the
// virtual device's end of the wire.
#include <dlfcn.h>

#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "armweight/device_link.hpp"
#include "armweight/host.hpp"
#include "armweight/udp.hpp"
#include "controllers.hpp"

namespace nb = nanobind;
using namespace nb::literals;
namespace host = armweight::host;

namespace {

using Table = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Vector = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

// A driver with its device: the built-in UDP driver for udp://..., or a lab's shared library
// (dlopen by path, its aw_driver_entry) opening `uri`.
struct Driver {
  Driver(const std::string &uri, const std::optional<std::string> &library) {
    if (library) {
      handle = dlopen(library->c_str(), RTLD_NOW | RTLD_LOCAL);
      if (handle == nullptr) {
        throw std::invalid_argument("driver " + *library + ": cannot load it (" + dlerror() + ")");
      }
      auto entry = reinterpret_cast<aw_driver_entry_fn>(dlsym(handle, "aw_driver_entry"));
      if (entry == nullptr) {
        throw std::invalid_argument("driver " + *library +
                                    ": it exports no aw_driver_entry (armweight/device.h)");
      }
      driver.struct_size = sizeof(aw_driver);
      if (entry(&driver) != AW_DRIVER_OK || driver.open == nullptr ||
          driver.read_state == nullptr || driver.write_command == nullptr ||
          driver.close == nullptr) {
        throw std::invalid_argument("driver " + *library +
                                    ": aw_driver_entry failed or left a function missing");
      }
    } else {
      driver = armweight::udp::driver();
    }
    char error[512] = "";
    device = driver.open(uri.c_str(), error, sizeof error);
    if (device == nullptr) {
      throw std::invalid_argument(error[0] != '\0' ? error : "the driver cannot open " + uri);
    }
  }
  ~Driver() {
    if (device != nullptr) driver.close(device);
    if (handle != nullptr) dlclose(handle);
  }
  Driver(const Driver &) = delete;
  Driver &operator=(const Driver &) = delete;
  aw_driver driver{};
  void *handle = nullptr;
  void *device = nullptr;
};

using SegmentTuple = std::tuple<int, std::int64_t, int, bool, std::vector<double>,
                                std::vector<double>, std::int64_t, int, int, int, double, int,
                                double, bool, std::int64_t, int>;

host::Joints joints_of(const std::vector<double> &values, int joints, const char *what) {
  host::Joints out{};
  if (values.empty()) return out;
  if (values.size() != static_cast<std::size_t>(joints)) {
    throw std::invalid_argument(std::string("host: ") + what + " needs one value per joint");
  }
  for (int j = 0; j < joints; ++j) out[j] = values[static_cast<std::size_t>(j)];
  return out;
}

nb::dict timing(const host::Histogram &h) {
  nb::dict out;
  out["count"] = h.count();
  out["p50_s"] = h.quantile(0.5);
  out["p99_s"] = h.quantile(0.99);
  out["p999_s"] = h.quantile(0.999);
  out["max_s"] = h.count() ? h.max() : std::nan("");
  return out;
}

// The host with what it borrows kept alive: its driver, the controllers' adapters and owners.
struct PyHost {
  PyHost(const std::string &uri, const std::optional<std::string> &library, nb::list controllers,
         const std::vector<SegmentTuple> &segments, Table table, double period_s, int joints,
         int forces, const std::vector<double> &torque_limit, const std::vector<double> &q_min,
         const std::vector<double> &q_max, double range_margin_rad, int watchdog_periods,
         double ramp_in_s, double ramp_out_s, double wait_ratio, double connect_timeout_s,
         int priority, bool lock_memory, std::size_t ring_rows, double gate_stale_s)
      : driver(uri, library) {
    host::HostSettings s;
    s.period_s = period_s;
    s.joints = joints;
    s.forces = forces;
    if (joints < 1 || joints > host::kMaxJoints) {
      throw std::invalid_argument("host: joints must be within [1, 8]");
    }
    s.torque_limit = joints_of(torque_limit, joints, "torque_limit");
    s.q_min = joints_of(q_min, joints, "q_min");
    s.q_max = joints_of(q_max, joints, "q_max");
    s.range_margin_rad = range_margin_rad;
    s.watchdog_periods = watchdog_periods;
    s.ramp_in_s = ramp_in_s;
    s.ramp_out_s = ramp_out_s;
    s.wait_ratio = wait_ratio;
    s.connect_timeout_s = connect_timeout_s;
    s.priority = priority;
    s.lock_memory = lock_memory;
    s.ring_rows = ring_rows;
    s.gate_stale_s = gate_stale_s;
    std::vector<armweight::Controller *> native;
    for (nb::handle c : controllers) {
      adapters.emplace_back();
      native.push_back(native_controller(c, adapters.back()));
      owners.push_back(nb::borrow<nb::object>(c));
    }
    std::vector<host::Segment> schedule;
    for (const SegmentTuple &t : segments) {
      host::Segment g;
      std::vector<double> from, to;
      int reference;
      std::tie(g.controller, g.periods, reference, g.from_current, from, to, g.table_row, g.cue,
               g.pose, g.movement, g.target, g.phase, g.hand_over_s, g.checked, g.extend_periods,
               g.attempts) = t;
      if (reference < 0 || reference > 3) throw std::invalid_argument("host: unknown reference");
      g.reference = static_cast<host::Reference>(reference);
      g.from = joints_of(from, joints, "q_from");
      g.to = joints_of(to, joints, "q_to");
      schedule.push_back(g);
    }
    std::vector<double> rows(table.data(), table.data() + table.size());
    instance = std::make_unique<host::Host>(driver.driver, driver.device, s, std::move(native),
                                            std::move(schedule), std::move(rows));
  }
  ~PyHost() {
    if (instance) {
      instance->request_stop();
      nb::gil_scoped_release release;
      instance->join();
    }
  }

  Driver driver;
  std::vector<std::unique_ptr<armweight::Controller>> adapters;
  std::vector<nb::object> owners;
  std::unique_ptr<host::Host> instance;
};

nb::dict layout_dict(const host::Layout &l) {
  nb::dict out;
  const std::pair<const char *, const host::Section *> named[] = {
      {"t", &l.t},           {"host_time", &l.host_time},
      {"device_time", &l.device_time},
      {"state_sequence", &l.state_sequence}, {"fresh", &l.fresh},
      {"status", &l.status}, {"q", &l.q},
      {"dq", &l.dq},         {"force", &l.force},
      {"tau_motor", &l.tau_motor}, {"tau", &l.tau},
      {"q_ref", &l.q_ref},   {"law_mode", &l.law_mode},
      {"saturated", &l.saturated}, {"force_target", &l.force_target},
      {"segment", &l.segment}, {"pose", &l.pose},
      {"movement", &l.movement}, {"target", &l.target},
      {"cue", &l.cue},       {"phase", &l.phase},
      {"relaxed", &l.relaxed}, {"attempt", &l.attempt},
      {"ramp", &l.ramp},     {"latency", &l.latency},
      {"period", &l.period}, {"work", &l.work},
  };
  for (const auto &[name, section] : named) {
    out[name] = nb::make_tuple(section->offset, section->size);
  }
  return out;
}

}  // namespace

void bind_host(nb::module_ &m) {
  nb::class_<PyHost>(m, "Host", "The session host: a real-time loop driving a device.")
      .def(nb::init<const std::string &, const std::optional<std::string> &, nb::list,
                    const std::vector<SegmentTuple> &, Table, double, int, int,
                    const std::vector<double> &, const std::vector<double> &,
                    const std::vector<double> &, double, int, double, double, double, double,
                    int, bool, std::size_t, double>(),
           "device"_a, "driver"_a.none(), "controllers"_a, "segments"_a, "table"_a,
           "period_s"_a, "joints"_a, "forces"_a, "torque_limit"_a, "q_min"_a, "q_max"_a,
           "range_margin_rad"_a, "watchdog_periods"_a, "ramp_in_s"_a, "ramp_out_s"_a,
           "wait_ratio"_a, "connect_timeout_s"_a, "priority"_a, "lock_memory"_a, "ring_rows"_a,
           "gate_stale_s"_a = 0.25,
           "segments: (controller, periods, reference, from_current, q_from, q_to, table_row, "
           "cue, pose, movement, target, phase, hand_over_s, checked, extend_periods, attempts) "
           "each; table: (rows, 2 joints); gate_stale_s: a relaxation verdict further than "
           "this from the period's host_time is unknown [s].")
      .def("start", [](PyHost &h) { h.instance->start(); })
      .def("request_stop", [](PyHost &h) { h.instance->request_stop(); })
      .def_prop_ro("finished", [](const PyHost &h) { return h.instance->finished(); })
      .def(
          "join",
          [](PyHost &h) {
            nb::gil_scoped_release release;
            h.instance->join();
          },
          "Wait for the loop to end.")
      .def(
          "drain",
          [](PyHost &h, std::size_t max_rows) {
            const std::size_t width = static_cast<std::size_t>(h.instance->layout().columns);
            auto *data = new double[max_rows * width];
            std::size_t n;
            {
              nb::gil_scoped_release release;
              n = h.instance->drain(data, max_rows);
            }
            nb::capsule owner(data, [](void *p) noexcept { delete[] static_cast<double *>(p); });
            return nb::ndarray<nb::numpy, double, nb::ndim<2>>(data, {n, width}, owner);
          },
          "max_rows"_a, "Up to max_rows recorded rows, (n, columns).")
      .def_prop_ro("layout", [](const PyHost &h) { return layout_dict(h.instance->layout()); })
      .def_prop_ro("columns", [](const PyHost &h) { return h.instance->layout().columns; })
      .def_prop_ro("reason",
                   [](const PyHost &h) { return std::string(host::reason_name(h.instance->reason())); })
      .def_prop_ro("segment", [](const PyHost &h) { return h.instance->segment(); })
      .def_prop_ro("periods", [](const PyHost &h) { return h.instance->periods(); })
      .def_prop_ro("scheduled_periods",
                   [](const PyHost &h) { return h.instance->scheduled_periods(); })
      .def_prop_ro("extended_periods",
                   [](const PyHost &h) { return h.instance->extended_periods(); },
                   "Periods the checked holds ran beyond their nominal ones so far.")
      .def_prop_ro("max_periods", [](const PyHost &h) { return h.instance->max_periods(); },
                   "The most periods the schedule can take (every check at its last attempt).")
      .def(
          "set_relaxed",
          [](PyHost &h, int verdict, double host_time_s) {
            return h.instance->set_relaxed(verdict, host_time_s);
          },
          "verdict"_a, "host_time_s"_a,
          "The relaxation gate: 1 relaxed, 0 not, -1 unknown, decided at host_time_s [s] (one "
          "atomic store; False when the time is negative or not finite).")
      .def_prop_ro(
          "attempts",
          [](const PyHost &h) {
            static const char *outcomes[] = {"interrupted", "not_relaxed", "relaxed"};
            nb::list out;
            const std::size_t n = h.instance->attempt_count();
            for (std::size_t k = 0; k < n; ++k) {
              const host::AttemptRecord &r = h.instance->attempt_record(k);
              nb::dict d;
              d["segment"] = r.segment;
              d["pose"] = r.pose;
              d["attempt"] = r.attempt;
              d["first_period"] = r.first_period;
              d["last_period"] = r.last_period;
              d["outcome"] = outcomes[static_cast<int>(r.outcome) + 1];
              d["uncounted_periods"] = r.uncounted_periods;
              out.append(d);
            }
            return out;
          },
          "The attempts at checked holds closed so far, in order: segment, pose, attempt (1..), "
          "first_period and last_period (row indices), outcome (relaxed, not_relaxed, "
          "interrupted), uncounted_periods.")
      .def_prop_ro("boot_id", [](const PyHost &h) { return h.instance->boot_id(); })
      .def_prop_ro("realtime_priority",
                   [](const PyHost &h) { return h.instance->realtime_priority(); })
      .def_prop_ro("notes", [](const PyHost &h) { return h.instance->notes(); })
      .def_prop_ro(
          "start_monotonic_s",
          [](const PyHost &h) -> std::optional<double> {
            const std::int64_t ns = h.instance->start_ns();
            if (ns == 0) return std::nullopt;
            return static_cast<double>(ns) * 1e-9;
          },
          "CLOCK_MONOTONIC [s] at the loop's first period (host_time 0), None before it: "
          "time.monotonic() and pylsl.local_clock() map onto host_time by subtracting it.")
      .def_prop_ro(
          "counters",
          [](const PyHost &h) {
            if (!h.instance->finished()) {
              throw std::logic_error("host: counters are read after the loop ended");
            }
            const host::Counters c = h.instance->counters();
            nb::dict out;
            out["periods"] = c.periods;
            out["fresh"] = c.fresh;
            out["missed"] = c.missed;
            aw_driver_counters d{};
            if (h.driver.driver.counters != nullptr) h.driver.driver.counters(h.driver.device, &d);
            // The sequence's gaps less the states the driver skipped for a newer one: lost.
            out["lost"] = c.lost >= d.superseded ? c.lost - d.superseded : 0;
            out["superseded"] = d.superseded;
            out["invalid"] = c.invalid;
            out["overruns"] = c.overruns;
            out["clamped"] = c.clamped;
            out["ring_overflows"] = c.ring_overflows;
            out["torque_off"] = c.torque_off;
            out["longest_gap"] = c.longest_gap;
            out["driver_received"] = d.received;
            out["driver_accepted"] = d.accepted;
            out["driver_sent"] = d.sent;
            out["dropped_short"] = d.dropped_short;
            out["dropped_oversized"] = d.dropped_oversized;
            out["dropped_version"] = d.dropped_version;
            out["dropped_corrupt"] = d.dropped_corrupt;
            out["dropped_stale"] = d.dropped_stale;
            out["dropped_foreign"] = d.dropped_foreign;
            out["send_errors"] = d.send_errors;
            return out;
          },
          "What the loop and its driver counted (after the loop ended).")
      .def_prop_ro(
          "timing",
          [](const PyHost &h) {
            if (!h.instance->finished()) {
              throw std::logic_error("host: timing is read after the loop ended");
            }
            nb::dict out;
            out["period"] = timing(h.instance->period_histogram());
            out["latency"] = timing(h.instance->latency_histogram());
            out["work"] = timing(h.instance->work_histogram());
            return out;
          },
          "Period, wake-up latency and work per period: count, p50, p99, p99.9, max [s].");

  nb::class_<armweight::sim::DeviceLink, armweight::Controller>(
      m, "DeviceLink", "The virtual device's end of the UDP device protocol (a native law).")
      .def(
          "__init__",
          [](armweight::sim::DeviceLink *self, const std::string &bind, int port, int joints,
             int forces, const std::vector<double> &torque_limit, double period_s,
             double watchdog_s, double loss, double delay_s, double spike_s,
             double spike_every_s, double bad_packets, double silent_after_s,
             double estop_at_s, std::uint64_t seed) {
            armweight::sim::LinkSettings s;
            s.bind = bind;
            s.port = port;
            s.joints = joints;
            s.forces = forces;
            s.torque_limit = torque_limit;
            s.period_s = period_s;
            s.watchdog_s = watchdog_s;
            s.loss = loss;
            s.delay_s = delay_s;
            s.spike_s = spike_s;
            s.spike_every_s = spike_every_s;
            s.bad_packets = bad_packets;
            s.silent_after_s = silent_after_s;
            s.estop_at_s = estop_at_s;
            s.seed = seed;
            new (self) armweight::sim::DeviceLink(s);
          },
          "bind"_a, "port"_a, "joints"_a, "forces"_a, "torque_limit"_a, "period_s"_a,
          "watchdog_s"_a, "loss"_a, "delay_s"_a, "spike_s"_a, "spike_every_s"_a,
          "bad_packets"_a, "silent_after_s"_a, "estop_at_s"_a, "seed"_a)
      .def_prop_ro("port", &armweight::sim::DeviceLink::port)
      .def_prop_ro("boot_id", &armweight::sim::DeviceLink::boot_id)
      .def_prop_ro("cue", &armweight::sim::DeviceLink::cue)
      .def_prop_ro("cue_time", &armweight::sim::DeviceLink::cue_time)
      .def_prop_ro("cue_changes", &armweight::sim::DeviceLink::cue_changes)
      .def_prop_ro("commanded", &armweight::sim::DeviceLink::commanded)
      .def_prop_ro("time", &armweight::sim::DeviceLink::time)
      .def_prop_ro("counters", [](const armweight::sim::DeviceLink &d) {
        const armweight::sim::LinkCounters &c = d.counters();
        nb::dict out;
        out["periods"] = c.periods;
        out["states_sent"] = c.states_sent;
        out["states_lost"] = c.states_lost;
        out["commands"] = c.commands;
        out["commands_lost"] = c.commands_lost;
        out["dropped_short"] = c.dropped_short;
        out["dropped_oversized"] = c.dropped_oversized;
        out["dropped_version"] = c.dropped_version;
        out["dropped_corrupt"] = c.dropped_corrupt;
        out["dropped_stale"] = c.dropped_stale;
        out["wrong_boot"] = c.wrong_boot;
        out["torque_off"] = c.torque_off;
        out["overruns"] = c.overruns;
        out["bad_sent"] = c.bad_sent;
        out["queue_full"] = c.queue_full;
        out["watchdog_trips"] = c.watchdog_trips;
        out["longest_trip_s"] = c.longest_trip_s;
        return out;
      });
}
