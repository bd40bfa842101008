// armweight._core's simulator classes (armweight.sim): the plants, the closed loop, the devices'
// position modes, the virtual users. MuJoCo's model and data come from Python's
// mujoco.MjModel/MjData by address.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include <mujoco/mujoco.h>

#include "arm_binding.hpp"
#include "controllers.hpp"
#include "armweight/law.hpp"
#include "armweight/sim.hpp"

namespace nb = nanobind;
using namespace nb::literals;
namespace sim = armweight::sim;

namespace {

using Vector = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Matrix = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Log = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A MuJoCo error inside the native loop (armweight._core.MujocoError, a RuntimeError): one
// line, "MuJoCo error at t = ... s: <MuJoCo's message>".
class MujocoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

void raise_if_mujoco_failed(const sim::Loop &loop) {
  if (!loop.mujoco_failed()) return;
  char time[64];
  std::snprintf(time, sizeof time, "%.4f", loop.mujoco_error_time());
  throw MujocoError(std::string("MuJoCo error at t = ") + time + " s: " + loop.mujoco_error());
}

// The warnings a loop counted, by mjtWarning name, the non-zero ones only.
nb::dict mujoco_warnings(const sim::Loop &loop) {
  nb::dict out;
  for (int k = 0; k < sim::kMujocoWarnings; ++k) {
    const long long count = loop.mujoco_warnings()[static_cast<std::size_t>(k)];
    if (count != 0) out[sim::mujoco_warning_name(k)] = count;
  }
  return out;
}

// What a Python callback inside the native loop does with an exception: the loop cannot
// throw, so the error is kept, the loop ends its stretch, and the binding raises it again.
class PythonCallback {
 public:
  bool callback_failed() const noexcept { return failed_; }
  void raise_if_failed() {
    if (!failed_) return;
    failed_ = false;
    if (error_.has_value()) {
      nb::python_error error = std::move(*error_);
      error_.reset();
      throw error;
    }
    throw std::runtime_error(message_);
  }

 protected:
  // Call `body`, keeping any exception for raise_if_failed.
  template <class Body>
  void guarded(Body &&body) noexcept {
    try {
      body();
    } catch (nb::python_error &error) {
      error_.emplace(std::move(error));
      failed_ = true;
    } catch (const std::exception &error) {
      message_ = error.what();
      failed_ = true;
    }
  }

 private:
  bool failed_ = false;
  std::optional<nb::python_error> error_;
  std::string message_;
};

// A 1-DoF law written in Python: called back once per period (the slow path, with the GIL
// held). A Python exception stops the stretch and is raised again by Loop.run.
class PythonLaw final : public sim::Law, public PythonCallback {
 public:
  explicit PythonLaw(nb::object law)
      : law_(std::move(law)),
        has_mode_(nb::hasattr(law_, "mode_code")),
        has_saturated_(nb::hasattr(law_, "saturated")),
        has_target_(nb::hasattr(law_, "last_target")) {}

  int joints() const noexcept override { return 1; }
  int forces() const noexcept override { return 1; }
  void step(const double *q, const double *dq, const double *force, double dt,
            double *tau) noexcept override {
    tau[0] = 0.0;
    guarded([&] {
      tau[0] = nb::cast<double>(
          law_.attr("step")("q"_a = q[0], "dq"_a = dq[0], "F"_a = force[0], "dt"_a = dt));
      mode_ = has_mode_ ? nb::cast<int>(law_.attr("mode_code")) : 0;
      saturated_ = has_saturated_ && nb::cast<bool>(law_.attr("saturated"));
      target_ = has_target_ ? nb::cast<double>(law_.attr("last_target")) : kNaN;
    });
  }
  void reset() noexcept override {
    guarded([&] {
      if (nb::hasattr(law_, "reset")) law_.attr("reset")();
    });
  }
  int mode() const noexcept override { return mode_; }
  bool saturated() const noexcept override { return saturated_; }
  double force_target() const noexcept override { return target_; }
  bool failed() const noexcept override { return callback_failed(); }

 private:
  nb::object law_;
  bool has_mode_, has_saturated_, has_target_;
  int mode_ = 0;
  bool saturated_ = false;
  double target_ = kNaN;
};

// The loops are compiled against MuJoCo's headers: the library loaded must be that version.
void require_built_mujoco() {
  if (mj_version() != mjVERSION_HEADER) {
    throw std::invalid_argument(
        "loop: the installed MuJoCo (" + std::to_string(mj_version()) +
        ") is not the one armweight was built against (" + std::to_string(mjVERSION_HEADER) +
        "): reinstall armweight (uv sync --reinstall-package armweight)");
  }
}

// The C structures behind Python's mujoco.MjModel and MjData (their `_address`).
template <class T>
T *pointer_of(nb::handle object, const char *what) {
  if (!nb::hasattr(object, "_address")) {
    throw std::invalid_argument(std::string("plant: expected a mujoco.") + what);
  }
  const auto address = nb::cast<std::uintptr_t>(object.attr("_address"));
  if (address == 0) throw std::invalid_argument(std::string("plant: an empty mujoco.") + what);
  return reinterpret_cast<T *>(address);
}
const mjModel_ *model_of(nb::handle model) {
  return pointer_of<const mjModel_>(model, "MjModel");
}
mjData_ *data_of(nb::handle data) { return pointer_of<mjData_>(data, "MjData"); }

using IntVector = nb::ndarray<const std::int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using AnyArray = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using SensorTuple = std::tuple<double, double, double, double, double, double>;

std::vector<int> ints(IntVector v) {
  std::vector<int> out(v.shape(0));
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = static_cast<int>(v.data()[k]);
  return out;
}

std::vector<double> doubles(Vector v) { return {v.data(), v.data() + v.shape(0)}; }

template <std::size_t N, class T>
std::array<T, N> fixed(const std::vector<T> &v, const char *what) {
  if (v.size() != N) throw std::invalid_argument(what);
  std::array<T, N> out{};
  for (std::size_t k = 0; k < N; ++k) out[k] = v[k];
  return out;
}

sim::ForceSensorSpec sensor_of(const SensorTuple &s) {
  sim::ForceSensorSpec spec;
  std::tie(spec.cutoff_hz, spec.noise_N, spec.bias_drift_N_sqrt_s, spec.tare_error_N,
           spec.range_N, spec.offset_N) = s;
  return spec;
}

// Zero support: the robot transparent (gravity compensation only), J's "active" condition.
class ZeroSupport final : public sim::Support {
 public:
  void torque(const double *, double *tau) noexcept override {
    for (int j = 0; j < nq; ++j) tau[j] = 0.0;
  }
  int nq = 0;
};

// A support written in Python, q -> tau, called back once per period (the slow path).
class PythonSupport final : public sim::Support, public PythonCallback {
 public:
  PythonSupport(nb::object fn, int nq)
      : fn_(std::move(fn)),
        contiguous_(nb::module_::import_("numpy").attr("ascontiguousarray")),
        nq_(nq) {}
  void torque(const double *q, double *tau) noexcept override {
    guarded([&] {
      nb::ndarray<nb::numpy, double, nb::ndim<1>> array(const_cast<double *>(q),
                                                        {static_cast<std::size_t>(nq_)});
      nb::object out = fn_(array.cast().attr("copy")());
      Vector values = nb::cast<Vector>(contiguous_(out, "dtype"_a = "float64"));
      if (values.shape(0) != static_cast<std::size_t>(nq_)) {
        throw std::invalid_argument("a support torque needs one value per robot joint");
      }
      for (int j = 0; j < nq_; ++j) tau[j] = values.data()[j];
    });
  }
  bool failed() const noexcept override { return callback_failed(); }

 private:
  nb::object fn_;
  nb::object contiguous_;  // numpy.ascontiguousarray, looked up once, not every period
  int nq_;
};

// The arm controller with the support object it borrows kept alive.
struct PyArmController {
  PyArmController(const std::string &urdf, const std::array<double, 3> &gravity, Vector kp,
                  Vector kd, Vector ki)
      : controller(armweight::RobotGravity(urdf, gravity), doubles(kp), doubles(kd),
                   doubles(ki)) {
    zero.nq = controller.joints();
  }

  void set_support(nb::handle support) {
    controller.set_support(nullptr);
    arm.reset();
    feedback.reset();
    python.reset();
    owner = nb::none();
    if (support.is_none()) return;
    if (nb::isinstance<nb::str>(support) && nb::cast<std::string>(support) == "zero") {
      controller.set_support(&zero);
    } else if (nb::isinstance<armweight::ArmLaw>(support)) {
      armweight::ArmLaw &law = nb::cast<armweight::ArmLaw &>(support);
      if (law.nq() != controller.joints()) {
        throw std::invalid_argument("arm controller: the arm law is for another robot (nq differs)");
      }
      owner = nb::borrow<nb::object>(support);
      feedback.emplace(law);
      controller.set_support(&*feedback);
    } else if (nb::isinstance<Arm>(support)) {
      Arm &model = nb::cast<Arm &>(support);
      if (model.model.nq() != controller.joints()) {
        throw std::invalid_argument(
            "arm controller: the arm model is for another robot (nq differs)");
      }
      owner = nb::borrow<nb::object>(support);
      arm.emplace(model.model, model.data);
      controller.set_support(&*arm);
    } else {
      python.emplace(nb::borrow<nb::object>(support), controller.joints());
      controller.set_support(&*python);
    }
  }

  sim::ArmController controller;
  ZeroSupport zero;
  std::optional<sim::ArmSupport> arm;
  std::optional<sim::ArmLawSupport> feedback;
  std::optional<PythonSupport> python;
  nb::object owner;
};

// The law behind a Python object: a native law, the arm controller, or a 1-DoF callback.
struct LawHandle {
  explicit LawHandle(nb::handle law) {
    if (nb::isinstance<armweight::ForceLaw>(law)) {
      force.emplace(*nb::cast<armweight::ForceLaw *>(law));
      native = &*force;
    } else if (nb::isinstance<PyArmController>(law)) {
      arm = nb::cast<PyArmController *>(law);
      native = &arm->controller;
    } else if (nb::isinstance<sim::Law>(law)) {
      native = nb::cast<sim::Law *>(law);
    } else {
      python.emplace(nb::borrow<nb::object>(law));
      native = &*python;
    }
  }
  bool calls_python() const { return python.has_value() || (arm != nullptr && arm->python); }
  void raise_if_failed() {
    if (python) python->raise_if_failed();
    if (arm != nullptr && arm->python) arm->python->raise_if_failed();
  }
  std::optional<sim::ForceLawRef> force;
  std::optional<PythonLaw> python;
  PyArmController *arm = nullptr;
  sim::Law *native = nullptr;
};

sim::Human &human_of(nb::handle human) {
  if (!nb::isinstance<sim::Human>(human)) {
    throw nb::type_error("the loop's user must be an armweight.sim.human model "
                         "(RelaxedUser or PointingUser) or the arm's posture user");
  }
  return *nb::cast<sim::Human *>(human);
}

// An optional (n, width) array argument: its data, borrowed from the caller's array. No
// conversion (a converted copy would die before the loop reads it): float64, C-contiguous, the
// exact shape; a 1-D (n,) array stands for (n, 1).
const double *optional_data(nb::handle array, std::size_t n, std::size_t width,
                            const char *what) {
  if (array.is_none()) return nullptr;
  AnyArray values;
  if (!nb::try_cast<AnyArray>(array, values, /*convert=*/false)) {
    throw std::invalid_argument(std::string("run: ") + what +
                                " must be a C-contiguous float64 numpy array");
  }
  const bool matches = (values.ndim() == 2 && values.shape(0) == n && values.shape(1) == width) ||
                       (values.ndim() == 1 && width == 1 && values.shape(0) == n);
  if (!matches) {
    throw std::invalid_argument(std::string("run: ") + what + " needs shape (" +
                                std::to_string(n) + ", " + std::to_string(width) + ")");
  }
  return values.data();
}

nb::dict sections(const sim::Layout &l) {
  nb::dict out;
  const std::pair<const char *, const sim::Section *> named[] = {
      {"t", &l.t},
      {"q", &l.q},
      {"dq", &l.dq},
      {"force", &l.force},
      {"tau_cmd", &l.tau_cmd},
      {"tau_motor", &l.tau_motor},
      {"human_position", &l.human_position},
      {"human_torque", &l.human_torque},
      {"human_drive", &l.human_drive},
      {"law_mode", &l.law_mode},
      {"saturated", &l.saturated},
      {"force_target", &l.force_target},
      {"force_true", &l.force_true},
      {"record", &l.record},
  };
  for (const auto &[name, section] : named) {
    out[name] = nb::make_tuple(section->offset, section->size);
  }
  return out;
}

}  // namespace

armweight::Controller *native_controller(nb::handle law,
                                         std::unique_ptr<armweight::Controller> &owned) {
  if (nb::isinstance<armweight::ForceLaw>(law)) {
    owned = std::make_unique<sim::ForceLawRef>(*nb::cast<armweight::ForceLaw *>(law));
    return owned.get();
  }
  if (nb::isinstance<PyArmController>(law)) {
    PyArmController *arm = nb::cast<PyArmController *>(law);
    if (arm->python) {
      throw nb::type_error("the session host runs native controllers only: give the arm "
                           "controller a native support (an ArmModel or an ArmLaw)");
    }
    return &arm->controller;
  }
  if (nb::isinstance<sim::Law>(law)) return nb::cast<sim::Law *>(law);
  throw nb::type_error("the session host runs native controllers only (a law from "
                       "armweight.control.make_law, a position mode, an arm controller), not a "
                       "law written in Python");
}

void bind_sim(nb::module_ &m) {
  nb::exception<MujocoError>(m, "MujocoError", PyExc_RuntimeError);
  m.def("mujoco_warning_name", &sim::mujoco_warning_name, "kind"_a,
        "The name of MuJoCo's warning kind (mjtWarning), '' outside.");
  m.def("mujoco_header_version", &sim::mujoco_header_version,
        "MuJoCo's version this core was compiled against (mjVERSION_HEADER).");
  m.def("mujoco_library_version", &sim::mujoco_library_version,
        "The version of the MuJoCo library loaded (mj_version()).");

  // --- Plants ---
  nb::class_<sim::Plant>(m, "Plant", "A MuJoCo device with its user, as the loop sees it.")
      .def_prop_ro("joints", [](const sim::Plant &p) { return p.shape().joints; })
      .def_prop_ro("forces", [](const sim::Plant &p) { return p.shape().forces; })
      .def_prop_ro("torque_limits", &sim::Plant::torque_limits, "Per joint [N m].");
  // The plants borrow MuJoCo's model and data: they take Python's mujoco.MjModel and MjData
  // and keep them alive (keep_alive), so the memory they step cannot be freed under them.
  nb::class_<sim::AblePlant, sim::Plant>(m, "AblePlant", "The ABLE-like 1-DoF plant (V).")
      .def("__init__",
           [](sim::AblePlant *self, nb::handle model, nb::handle data,
              const std::tuple<int, int, int, int, int, int, int, double> &addresses) {
             require_built_mujoco();
             sim::AbleAddresses a;
             std::tie(a.q_qpos, a.q_dof, a.elbow_qpos, a.elbow_dof, a.force_adr, a.motor_ctrl,
                      a.muscle_ctrl, a.torque_limit_Nm) = addresses;
             new (self) sim::AblePlant(model_of(model), data_of(data), a);
           },
           "model"_a, "data"_a, "addresses"_a, nb::keep_alive<1, 2>(), nb::keep_alive<1, 3>(),
           "model, data: mujoco.MjModel and MjData; addresses: (q qpos, q dof, elbow qpos, "
           "elbow dof, force sensor adr, motor ctrl, muscle ctrl, torque limit [N m]).");
  nb::class_<sim::ArmPlant, sim::Plant>(m, "ArmPlant", "The ARMin-like plant (J).")
      .def("__init__",
           [](sim::ArmPlant *self, nb::handle model, nb::handle data, IntVector robot_qpos,
              IntVector robot_dof, IntVector actuators, Vector limits, int ball_qpos,
              IntVector human_dof, IntVector hinge_qpos, IntVector sensor_index,
              int upper_arm_body) {
             require_built_mujoco();
             sim::ArmAddresses a;
             a.robot_qpos = ints(robot_qpos);
             a.robot_dof = ints(robot_dof);
             a.actuators = ints(actuators);
             a.torque_limits = doubles(limits);
             a.ball_qpos = ball_qpos;
             a.human_dof = fixed<5>(ints(human_dof), "arm plant: five human dofs");
             a.hinge_qpos = fixed<2>(ints(hinge_qpos), "arm plant: two human hinges");
             a.sensor_index = fixed<12>(ints(sensor_index), "arm plant: twelve cuff sensor values");
             a.upper_arm_body = upper_arm_body;
             new (self) sim::ArmPlant(model_of(model), data_of(data), a);
           },
           "model"_a, "data"_a, "robot_qpos"_a, "robot_dof"_a, "actuators"_a, "limits"_a,
           "ball_qpos"_a, "human_dof"_a, "hinge_qpos"_a, "sensor_index"_a, "upper_arm_body"_a,
           nb::keep_alive<1, 2>(), nb::keep_alive<1, 3>());

  // --- Laws ---
  nb::class_<sim::Law>(m, "SimLaw", "A law the native loop can drive.")
      .def_prop_ro("joints", &sim::Law::joints);
  nb::class_<sim::PositionLaw, sim::Law>(
      m, "PositionLaw", nb::dynamic_attr(),
      "A 1-DoF device's position mode: PID on the angle over the V(14) compensation.")
      .def("__init__",
           [](sim::PositionLaw *self, const armweight::RobotCompensation &robot, double kp,
              double kd, double ki, double integral_limit) {
             new (self) sim::PositionLaw(robot, kp, kd, ki, integral_limit);
           },
           "robot"_a, "kp"_a, "kd"_a, "ki"_a, "integral_limit"_a = 0.05)
      .def("hold", &sim::PositionLaw::hold, "target"_a, "Hold target [rad].")
      .def(
          "follow",
          [](sim::PositionLaw &law, Vector q_ref, Vector dq_ref) {
            if (q_ref.shape(0) != dq_ref.shape(0)) {
              throw std::invalid_argument("follow: q_ref and dq_ref differ in length");
            }
            law.follow(q_ref.data(), dq_ref.data(), q_ref.shape(0));
          },
          "q_ref"_a, "dq_ref"_a, "Track q_ref [rad] and dq_ref [rad/s], one sample per period.")
      .def(
          "step",
          [](sim::PositionLaw &law, double q, double dq, double F, double dt) {
            double tau = 0.0;
            law.step(&q, &dq, &F, dt, &tau);
            return tau;
          },
          "q"_a, "dq"_a, "F"_a, "dt"_a, "PID torque [N m] towards the reference.")
      .def("reset", &sim::PositionLaw::reset, "Clear the integral.")
      .def_prop_ro("integral", &sim::PositionLaw::integral, "Integral of the error [rad s].");

  nb::class_<PyArmController>(
      m, "ArmController",
      "A multi-DoF device's controller: its gravity from the URDF, plus a PID position mode or a "
      "support condition.")
      .def(nb::init<const std::string &, const std::array<double, 3> &, Vector, Vector,
                    Vector>(),
           "urdf"_a, "gravity"_a, "kp"_a, "kd"_a, "ki"_a)
      .def_prop_ro("joints", [](const PyArmController &c) { return c.controller.joints(); })
      .def("set_support", &PyArmController::set_support, "support"_a.none(),
           "None (position mode), 'zero', an ArmModel, or a callable q -> tau.")
      .def_prop_ro("has_support",
                   [](const PyArmController &c) { return c.controller.has_support(); })
      .def_prop_rw(
          "blend", [](const PyArmController &c) { return c.controller.blend(); },
          [](PyArmController &c, double value) { c.controller.set_blend(value); })
      .def_prop_rw(
          "target", [](const PyArmController &c) { return c.controller.target(); },
          [](PyArmController &c, Vector q) {
            if (q.shape(0) != static_cast<std::size_t>(c.controller.joints())) {
              throw std::invalid_argument("arm controller: a target has one angle per joint");
            }
            c.controller.set_target(q.data());
          })
      .def(
          "follow",
          [](PyArmController &c, Matrix path) {
            if (path.shape(1) != static_cast<std::size_t>(c.controller.joints())) {
              throw std::invalid_argument("follow: the path needs shape (n, nq)");
            }
            c.controller.follow(path.data(), path.shape(0));
          },
          "path"_a, "Targets of the next periods, one row per period.")
      .def(
          "hand_over", [](PyArmController &c, double blend_s) { c.controller.hand_over(blend_s); },
          "blend_s"_a, "The support's hand-over time of the next stretch [s] (0: at once).")
      .def("clear_integral", [](PyArmController &c) { c.controller.clear_integral(); });

  // --- Users ---
  nb::class_<sim::Human>(m, "Human", "A virtual user's motor control.")
      .def("reset", &sim::Human::reset, "Back to the initial state.")
      .def_prop_ro("draws_per_step", &sim::Human::draws_per_step,
                   "Standard normal draws the model needs per period.");

  nb::class_<sim::RelaxedUser, sim::Human>(m, "RelaxedUser", nb::dynamic_attr(),
                                           "A relaxed user's involuntary torque.")
      .def(nb::init<double, double>(), "sway_Nm"_a, "sway_bandwidth_hz"_a);

  nb::class_<sim::MotorParameters>(m, "MotorParameters", "PointingUser's parameters.")
      .def(nb::init<>())
      .def_rw("feedback_delay_s", &sim::MotorParameters::feedback_delay_s)
      .def_rw("stiffness_Nm_rad", &sim::MotorParameters::stiffness_Nm_rad)
      .def_rw("damping_Nms_rad", &sim::MotorParameters::damping_Nms_rad)
      .def_rw("integral_Nm_rad_s", &sim::MotorParameters::integral_Nm_rad_s)
      .def_rw("intrinsic_stiffness_Nm_rad", &sim::MotorParameters::intrinsic_stiffness_Nm_rad)
      .def_rw("intrinsic_damping_Nms_rad", &sim::MotorParameters::intrinsic_damping_Nms_rad)
      .def_rw("fast_retention", &sim::MotorParameters::fast_retention)
      .def_rw("fast_rate", &sim::MotorParameters::fast_rate)
      .def_rw("slow_retention", &sim::MotorParameters::slow_retention)
      .def_rw("slow_rate", &sim::MotorParameters::slow_rate)
      .def_rw("initial_fast", &sim::MotorParameters::initial_fast)
      .def_rw("initial_slow", &sim::MotorParameters::initial_slow)
      .def_rw("noise_cv", &sim::MotorParameters::noise_cv)
      .def_rw("noise_bandwidth_hz", &sim::MotorParameters::noise_bandwidth_hz)
      .def_rw("correction_threshold_rad", &sim::MotorParameters::correction_threshold_rad)
      .def_rw("correction_latency_s", &sim::MotorParameters::correction_latency_s)
      .def_rw("correction_duration_s", &sim::MotorParameters::correction_duration_s)
      .def_rw("max_corrections", &sim::MotorParameters::max_corrections)
      .def_rw("endpoint_sd_rad", &sim::MotorParameters::endpoint_sd_rad)
      .def_rw("endpoint_sd_per_speed_s", &sim::MotorParameters::endpoint_sd_per_speed_s)
      .def_rw("max_flexor_Nm", &sim::MotorParameters::max_flexor_Nm)
      .def_rw("max_extensor_Nm", &sim::MotorParameters::max_extensor_Nm)
      .def_rw("cocontraction", &sim::MotorParameters::cocontraction)
      .def_rw("cocontraction_gain", &sim::MotorParameters::cocontraction_gain)
      .def_rw("activation_s", &sim::MotorParameters::activation_s);

  nb::class_<sim::PointingUser, sim::Human>(m, "PointingUser", nb::dynamic_attr(),
                                            "A user who holds postures and points at targets.")
      .def(nb::init<const sim::MotorParameters &, double, double, double>(), "motor"_a,
           "gravity_Nm"_a, "inertia_kgm2"_a, "theta_start"_a)
      .def("set_target", &sim::PointingUser::set_target, "target"_a, "aimed"_a, "start_time"_a,
           "duration"_a,
           "The LED of target [rad] turns on: the user will move to aimed [rad] at start_time "
           "[s] for duration [s].")
      .def_prop_ro("load_belief", &sim::PointingUser::load_belief,
                   "The fraction of its arm's weight the user expects to carry.")
      .def_prop_ro(
          "adaptation_state",
          [](const sim::PointingUser &user) {
            return std::make_tuple(user.fast_state(), user.slow_state());
          },
          "(fast, slow): the internal model's two states, deviations of the load belief from 1.")
      .def_prop_ro(
          "movements",
          [](const sim::PointingUser &user) {
            std::vector<std::tuple<double, double, double, double, double, double, bool>> out;
            for (const sim::Movement &mv : user.history()) {
              out.emplace_back(mv.t, mv.target, mv.duration, mv.load, mv.fast, mv.slow,
                               mv.correction);
            }
            return out;
          },
          "(t, aimed target, duration, load belief, fast state, slow state, is a correction) of "
          "each movement started.");

  nb::class_<sim::PostureUser, sim::Human>(
      m, "PostureUser", nb::dynamic_attr(),
      "A whole arm that relaxes or holds a posture (J's protocols): tone, and a PID when holding.")
      .def("__init__",
           [](sim::PostureUser *self, Vector kp, Vector kd, Vector ki, Vector tone_scale,
              double tone_time_constant_s) {
             sim::PostureGains g;
             g.kp = fixed<5>(doubles(kp), "posture user: five kp");
             g.kd = fixed<5>(doubles(kd), "posture user: five kd");
             g.ki = fixed<5>(doubles(ki), "posture user: five ki");
             g.tone_scale = fixed<5>(doubles(tone_scale), "posture user: five tone scales");
             g.tone_time_constant_s = tone_time_constant_s;
             new (self) sim::PostureUser(g);
           },
           "kp"_a, "kd"_a, "ki"_a, "tone_scale"_a, "tone_time_constant_s"_a = 0.5)
      .def("relax", &sim::PostureUser::relax, "Relax: the tone only.")
      .def(
          "hold",
          [](sim::PostureUser &user, Vector quat, Vector hinges) {
            if (quat.shape(0) != 4 || hinges.shape(0) != 2) {
              throw std::invalid_argument("hold: a quaternion (4) and two hinge angles");
            }
            user.hold(quat.data(), hinges.data());
          },
          "quat"_a, "hinges"_a, "Hold the shoulder quaternion and the two hinge angles.")
      .def_prop_ro("holding", &sim::PostureUser::holding);

  // --- The loop ---
  nb::class_<sim::Loop>(m, "Loop", "The native closed loop over any plant.")
      .def(
          "__init__",
          [](sim::Loop *self, sim::Plant &plant, double dt, int substeps, int delay_samples,
             double encoder_resolution_rad, double velocity_cutoff_hz,
             const std::vector<SensorTuple> &sensors) {
            sim::Measurement measurement;
            measurement.delay_samples = delay_samples;
            measurement.encoder_resolution_rad = encoder_resolution_rad;
            measurement.velocity_cutoff_hz = velocity_cutoff_hz;
            for (const SensorTuple &s : sensors) measurement.forces.push_back(sensor_of(s));
            new (self) sim::Loop(plant, measurement, dt, substeps);
          },
          "plant"_a, "dt"_a, "substeps"_a, "delay_samples"_a, "encoder_resolution_rad"_a,
          "velocity_cutoff_hz"_a, "sensors"_a, nb::keep_alive<1, 2>(),
          "sensors: (cutoff_hz, noise_N, bias_drift_N_sqrt_s, tare_error_N, range_N) per force "
          "channel; velocity_cutoff_hz 0 takes the simulator's joint velocity.")
      .def_prop_ro("layout", [](const sim::Loop &loop) { return sections(loop.layout()); },
                   "Name -> (offset, size) of each quantity in a logged row.")
      .def_prop_ro("columns", [](const sim::Loop &loop) { return loop.layout().columns; })
      .def_prop_ro("dt", &sim::Loop::dt)
      .def(
          "start",
          [](sim::Loop &loop, nb::handle law, nb::handle human, nb::handle tare_draws) {
            LawHandle handle(law);
            sim::Human &user = human_of(human);
            loop.check(*handle.native, user);
            user.prepare(loop.dt());
            const double *tare = optional_data(
                tare_draws, static_cast<std::size_t>(loop.plant().shape().forces), 1,
                "tare_draws");
            loop.start(*handle.native, user, tare);
            handle.raise_if_failed();
          },
          "law"_a, "human"_a, "tare_draws"_a.none(),
          "Reset the sensors on the plant's forces, the law and the user.")
      .def(
          "run",
          [](sim::Loop &loop, nb::handle law, nb::handle human, std::size_t n,
             nb::handle sensor_draws, nb::handle human_draws, nb::handle force_override,
             nb::handle log) {
            const auto forces = static_cast<std::size_t>(loop.plant().shape().forces);
            LawHandle handle(law);
            sim::Human &user = human_of(human);
            loop.check(*handle.native, user);
            // Idempotent: sizes the user's buffers for this period if start() did not.
            user.prepare(loop.dt());
            const double *sensor = optional_data(sensor_draws, n, 2 * forces, "sensor_draws");
            const std::size_t per_step = static_cast<std::size_t>(user.draws_per_step());
            const double *draws = nullptr;
            if (per_step > 0) {
              if (human_draws.is_none()) {
                throw std::invalid_argument("run: this user needs human_draws");
              }
              draws = optional_data(human_draws, n, per_step, "human_draws");
            }
            const double *override_data =
                optional_data(force_override, n, forces, "force_override");
            double *log_data = nullptr;
            if (!log.is_none()) {
              Log array;
              if (!nb::try_cast<Log>(log, array, /*convert=*/false) || array.shape(0) != n ||
                  array.shape(1) != static_cast<std::size_t>(loop.layout().columns)) {
                throw std::invalid_argument(
                    "run: the log needs a C-contiguous float64 array of shape (n, loop.columns)");
              }
              log_data = array.data();
            }
            std::size_t rows;
            if (handle.calls_python()) {
              rows = loop.run(*handle.native, user, n, sensor, draws, override_data, log_data);
              handle.raise_if_failed();
            } else {
              // Nothing in the stretch touches Python: let other threads run. (A native arm
              // support uses its ArmModel's own scratch memory: the model must not be used
              // from another thread meanwhile, as arm.hpp says of ArmData.)
              nb::gil_scoped_release release;
              rows = loop.run(*handle.native, user, n, sensor, draws, override_data, log_data);
            }
            raise_if_mujoco_failed(loop);
            return rows;
          },
          "law"_a, "human"_a, "n"_a, "sensor_draws"_a.none() = nb::none(),
          "human_draws"_a.none() = nb::none(), "force_override"_a.none() = nb::none(),
          "log"_a.none() = nb::none(),
          "Run n periods, writing one row per period into log (n x columns) when given. A "
          "MuJoCo error raises MujocoError (the rows before it are written); reset the "
          "plant's data and call start() before running again.")
      .def_prop_ro("mujoco_warnings", &mujoco_warnings,
                   "MuJoCo's warnings while this loop stepped: mjtWarning name -> count, the "
                   "non-zero ones.")
      .def_prop_ro(
          "mujoco_error",
          [](const sim::Loop &loop) -> std::optional<std::string> {
            if (!loop.mujoco_failed()) return std::nullopt;
            return std::string(loop.mujoco_error());
          },
          "MuJoCo's message if it raised an error in the last run, else None.");
}
