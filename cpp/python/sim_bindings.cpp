// armweight._core's simulator classes (armweight.sim): the closed loop, the position mode, the
// virtual users. MuJoCo's model and data come from Python's mujoco.MjModel/MjData by address.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include <mujoco/mujoco.h>

#include "arm_binding.hpp"
#include "armweight/law.hpp"
#include "armweight/sim.hpp"

namespace nb = nanobind;
using namespace nb::literals;
namespace sim = armweight::sim;

namespace {

using Vector = nb::ndarray<const double, nb::ndim<1>, nb::c_contig, nb::device::cpu>;
using Matrix = nb::ndarray<const double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using Log = nb::ndarray<double, nb::ndim<2>, nb::c_contig, nb::device::cpu>;
using RobotTuple = std::tuple<double, double, double, double, double, double>;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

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

// A law written in Python: called back once per period (the slow path, with the GIL held). A
// Python exception stops the stretch and is raised again by Loop.run.
class PythonLaw final : public sim::Law, public PythonCallback {
 public:
  explicit PythonLaw(nb::object law)
      : law_(std::move(law)),
        has_mode_(nb::hasattr(law_, "mode_code")),
        has_saturated_(nb::hasattr(law_, "saturated")),
        has_target_(nb::hasattr(law_, "last_target")) {}

  double step(double q, double dq, double F, double dt) noexcept override {
    double tau = 0.0;
    guarded([&] {
      tau = nb::cast<double>(law_.attr("step")("q"_a = q, "dq"_a = dq, "F"_a = F, "dt"_a = dt));
      mode_ = has_mode_ ? nb::cast<int>(law_.attr("mode_code")) : 0;
      saturated_ = has_saturated_ && nb::cast<bool>(law_.attr("saturated"));
      target_ = has_target_ ? nb::cast<double>(law_.attr("last_target")) : kNaN;
    });
    return tau;
  }
  void reset() noexcept override {
    guarded([&] {
      if (nb::hasattr(law_, "reset")) law_.attr("reset")();
    });
  }
  int mode() const noexcept override { return mode_; }
  bool saturated() const noexcept override { return saturated_; }
  double target() const noexcept override { return target_; }
  bool failed() const noexcept override { return callback_failed(); }

 private:
  nb::object law_;
  bool has_mode_, has_saturated_, has_target_;
  int mode_ = 0;
  bool saturated_ = false;
  double target_ = kNaN;
};

armweight::RobotCompensation robot_of(const RobotTuple &r) {
  armweight::RobotCompensation c;
  std::tie(c.inertia_kgm2, c.gravity_cos_Nm, c.gravity_sin_Nm, c.coulomb_Nm, c.viscous_Nms_rad,
           c.coulomb_velocity_rad_s) = r;
  return c;
}

// The loops are compiled against MuJoCo's headers: the library loaded must be that version.
void require_built_mujoco() {
  if (mj_version() != mjVERSION_HEADER) {
    throw std::invalid_argument(
        "loop: the installed MuJoCo (" + std::to_string(mj_version()) +
        ") is not the one armweight was built against (" + std::to_string(mjVERSION_HEADER) +
        "): reinstall armweight (uv sync --reinstall-package armweight)");
  }
}

template <class T>
T *pointer_of(std::uintptr_t address, const char *what) {
  if (address == 0) throw std::invalid_argument(std::string("loop: no MuJoCo ") + what);
  return reinterpret_cast<T *>(address);
}

// The loop with what Python hands it per stretch.
struct PyLoop {
  PyLoop(std::uintptr_t model, std::uintptr_t data, const std::tuple<int, int, int, int, int,
                                                                      int, int, double> &plant,
         const std::tuple<double, double, double, double, double> &sensor, double dt,
         int substeps, int delay_samples, double encoder_resolution_rad,
         double velocity_cutoff_hz)
      : loop(plant_of(model, data, plant), sensor_of(sensor), dt, substeps, delay_samples,
             encoder_resolution_rad, velocity_cutoff_hz) {}

  static sim::AblePlant plant_of(std::uintptr_t model, std::uintptr_t data,
                                 const std::tuple<int, int, int, int, int, int, int, double> &p) {
    require_built_mujoco();
    sim::AblePlant plant;
    plant.model = pointer_of<const mjModel_>(model, "model");
    plant.data = pointer_of<mjData_>(data, "data");
    std::tie(plant.q_qpos, plant.q_dof, plant.elbow_qpos, plant.elbow_dof, plant.force_adr,
             plant.motor_ctrl, plant.muscle_ctrl, plant.torque_limit_Nm) = p;
    return plant;
  }
  static sim::ForceSensorSpec sensor_of(const std::tuple<double, double, double, double, double> &s) {
    sim::ForceSensorSpec spec;
    std::tie(spec.cutoff_hz, spec.noise_N, spec.bias_drift_N_sqrt_s, spec.tare_error_N,
             spec.range_N) = s;
    return spec;
  }

  sim::Loop loop;
};

// The law behind a Python object: a native ForceLaw, the native position mode, or a callback.
struct LawHandle {
  explicit LawHandle(nb::handle law) {
    if (nb::isinstance<armweight::ForceLaw>(law)) {
      force.emplace(*nb::cast<armweight::ForceLaw *>(law));
      native = &*force;
    } else if (nb::isinstance<sim::PositionLaw>(law)) {
      native = nb::cast<sim::PositionLaw *>(law);
    } else {
      python.emplace(nb::borrow<nb::object>(law));
      native = &*python;
    }
  }
  std::optional<sim::ForceLawRef> force;
  std::optional<PythonLaw> python;
  sim::Law *native = nullptr;
};

sim::Human &human_of(nb::handle human) {
  if (!nb::isinstance<sim::Human>(human)) {
    throw nb::type_error("the loop's user must be an armweight.sim.human model "
                         "(RelaxedUser or PointingUser)");
  }
  return *nb::cast<sim::Human *>(human);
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

using IntVector = nb::ndarray<const std::int64_t, nb::ndim<1>, nb::c_contig, nb::device::cpu>;

std::vector<int> ints(IntVector v) {
  std::vector<int> out(v.shape(0));
  for (std::size_t k = 0; k < out.size(); ++k) out[k] = static_cast<int>(v.data()[k]);
  return out;
}

std::vector<double> doubles(Vector v) { return {v.data(), v.data() + v.shape(0)}; }

template <std::size_t N, class T>
std::array<T, N> fixed(const std::vector<T> &v, const char *what) {
  if (v.size() != N) throw std::invalid_argument(std::string("arm loop: ") + what);
  std::array<T, N> out{};
  for (std::size_t k = 0; k < N; ++k) out[k] = v[k];
  return out;
}

// The arm loop with the support object it borrows kept alive.
struct PyArmLoop {
  PyArmLoop(std::uintptr_t model, std::uintptr_t data, IntVector robot_qpos, IntVector robot_dof,
            IntVector actuators, int ball_qpos, IntVector human_dof, IntVector hinge_qpos,
            IntVector sensor_index, int upper_arm_body, const std::string &urdf,
            const std::array<double, 3> &gravity, Vector kp, Vector kd, Vector ki, Vector limits,
            Vector human_kp, Vector human_kd, Vector human_ki, Vector tone_scale, double dt,
            int substeps)
      : loop(spec(model, data, robot_qpos, robot_dof, actuators, ball_qpos, human_dof,
                  hinge_qpos, sensor_index, upper_arm_body),
             armweight::RobotGravity(urdf, gravity),
             gains(kp, kd, ki, limits, human_kp, human_kd, human_ki, tone_scale), dt, substeps) {
    zero.nq = loop.nq();
  }

  static sim::ArmPlantSpec spec(std::uintptr_t model, std::uintptr_t data, IntVector robot_qpos,
                                IntVector robot_dof, IntVector actuators, int ball_qpos,
                                IntVector human_dof, IntVector hinge_qpos,
                                IntVector sensor_index, int upper_arm_body) {
    require_built_mujoco();
    sim::ArmPlantSpec s;
    s.model = pointer_of<const mjModel_>(model, "model");
    s.data = pointer_of<mjData_>(data, "data");
    s.robot_qpos = ints(robot_qpos);
    s.robot_dof = ints(robot_dof);
    s.actuators = ints(actuators);
    s.ball_qpos = ball_qpos;
    s.human_dof = fixed<5>(ints(human_dof), "five human dofs");
    s.hinge_qpos = fixed<2>(ints(hinge_qpos), "two human hinges");
    s.sensor_index = fixed<12>(ints(sensor_index), "twelve cuff sensor values");
    s.upper_arm_body = upper_arm_body;
    return s;
  }

  static sim::ArmGains gains(Vector kp, Vector kd, Vector ki, Vector limits, Vector human_kp,
                             Vector human_kd, Vector human_ki, Vector tone_scale) {
    sim::ArmGains g;
    g.kp = doubles(kp);
    g.kd = doubles(kd);
    g.ki = doubles(ki);
    g.limits = doubles(limits);
    g.human_kp = fixed<5>(doubles(human_kp), "five human kp");
    g.human_kd = fixed<5>(doubles(human_kd), "five human kd");
    g.human_ki = fixed<5>(doubles(human_ki), "five human ki");
    g.tone_scale = fixed<5>(doubles(tone_scale), "five tone scales");
    return g;
  }

  void set_support(nb::handle support) {
    arm.reset();
    python.reset();
    owner = nb::none();
    if (support.is_none()) {
      loop.set_support(nullptr);
    } else if (nb::isinstance<nb::str>(support) && nb::cast<std::string>(support) == "zero") {
      loop.set_support(&zero);
    } else if (nb::isinstance<Arm>(support)) {
      Arm &model = nb::cast<Arm &>(support);
      if (model.model.nq() != loop.nq()) {
        throw std::invalid_argument("arm loop: the arm model is for another robot (nq differs)");
      }
      owner = nb::borrow<nb::object>(support);
      arm.emplace(model.model, model.data);
      loop.set_support(&*arm);
    } else {
      python.emplace(nb::borrow<nb::object>(support), loop.nq());
      loop.set_support(&*python);
    }
  }

  sim::ArmLoop loop;
  ZeroSupport zero;
  std::optional<sim::ArmSupport> arm;
  std::optional<PythonSupport> python;
  nb::object owner;
};

}  // namespace

void bind_sim(nb::module_ &m) {
  m.attr("LOOP_COLUMNS") = static_cast<int>(sim::kColumns);
  m.def("mujoco_header_version", &sim::mujoco_header_version,
        "MuJoCo's version this core was compiled against (mjVERSION_HEADER).");
  m.def("mujoco_library_version", &sim::mujoco_library_version,
        "The version of the MuJoCo library loaded (mj_version()).");

  nb::class_<sim::Law>(m, "SimLaw", "A law the native loop can drive.");
  nb::class_<sim::PositionLaw, sim::Law>(
      m, "PositionLaw", nb::dynamic_attr(),
      "The device's position mode: PID on the angle over the V(14) compensation.")
      .def("__init__",
           [](sim::PositionLaw *self, const RobotTuple &robot, double kp, double kd, double ki,
              double integral_limit) {
             new (self) sim::PositionLaw(robot_of(robot), kp, kd, ki, integral_limit);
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
      .def("step", &sim::PositionLaw::step, "q"_a, "dq"_a, "F"_a, "dt"_a,
           "PID torque [N m] towards the reference.")
      .def("reset", &sim::PositionLaw::reset, "Clear the integral.")
      .def_prop_ro("integral", &sim::PositionLaw::integral, "Integral of the error [rad s].");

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
      .def_rw("adaptation_rate", &sim::MotorParameters::adaptation_rate)
      .def_rw("initial_load_belief", &sim::MotorParameters::initial_load_belief)
      .def_rw("max_flexor_Nm", &sim::MotorParameters::max_flexor_Nm)
      .def_rw("max_extensor_Nm", &sim::MotorParameters::max_extensor_Nm)
      .def_rw("cocontraction", &sim::MotorParameters::cocontraction)
      .def_rw("cocontraction_gain", &sim::MotorParameters::cocontraction_gain)
      .def_rw("activation_s", &sim::MotorParameters::activation_s);

  nb::class_<sim::PointingUser, sim::Human>(m, "PointingUser", nb::dynamic_attr(),
                                            "A user who holds postures and points at targets.")
      .def(nb::init<const sim::MotorParameters &, double, double, double>(), "motor"_a,
           "gravity_Nm"_a, "inertia_kgm2"_a, "theta_start"_a)
      .def("set_target", &sim::PointingUser::set_target, "aimed"_a, "start_time"_a,
           "duration"_a, "The user will move to aimed [rad] at start_time [s] for duration [s].")
      .def_prop_ro("load_belief", &sim::PointingUser::load_belief,
                   "The fraction of its arm's weight the user expects to carry.")
      .def_prop_ro(
          "movements",
          [](const sim::PointingUser &user) {
            std::vector<std::tuple<double, double, double, double>> out;
            for (const sim::Movement &mv : user.history()) {
              out.emplace_back(mv.t, mv.target, mv.duration, mv.load);
            }
            return out;
          },
          "(t, target, duration, load belief) of each movement started.");

  nb::class_<PyLoop>(m, "Loop", "The native closed loop of the ABLE-like plant.")
      .def(nb::init<std::uintptr_t, std::uintptr_t,
                    const std::tuple<int, int, int, int, int, int, int, double> &,
                    const std::tuple<double, double, double, double, double> &, double, int, int,
                    double, double>(),
           "model"_a, "data"_a, "plant"_a, "sensor"_a, "dt"_a, "substeps"_a, "delay_samples"_a,
           "encoder_resolution_rad"_a, "velocity_cutoff_hz"_a)
      .def(
          "start",
          [](PyLoop &self, nb::handle law, nb::handle human, double tare_draw) {
            LawHandle handle(law);
            sim::Human &user = human_of(human);
            user.prepare(self.loop.dt());
            self.loop.start(*handle.native, user, tare_draw);
            if (handle.python) handle.python->raise_if_failed();
          },
          "law"_a, "human"_a, "tare_draw"_a,
          "Reset the sensor on the plant's force, the law and the user.")
      .def(
          "run",
          [](PyLoop &self, nb::handle law, nb::handle human, Matrix sensor_draws,
             nb::object human_draws, nb::object force_override, Log log) {
            const std::size_t n = log.shape(0);
            if (log.shape(1) != sim::kColumns) {
              throw std::invalid_argument("run: the log needs one column per loop column");
            }
            if (sensor_draws.shape(0) != n || sensor_draws.shape(1) != 2) {
              throw std::invalid_argument("run: sensor_draws needs shape (n, 2)");
            }
            sim::Human &user = human_of(human);
            const double *draws = nullptr;
            if (user.draws_per_step() > 0) {
              Vector array = nb::cast<Vector>(human_draws);
              if (array.shape(0) != n * static_cast<std::size_t>(user.draws_per_step())) {
                throw std::invalid_argument("run: human_draws needs one draw per period");
              }
              draws = array.data();
            }
            const double *override_data = nullptr;
            if (!force_override.is_none()) {
              Vector array = nb::cast<Vector>(force_override);
              if (array.shape(0) != n) {
                throw std::invalid_argument("run: force_override needs one value per period");
              }
              override_data = array.data();
            }
            LawHandle handle(law);
            std::size_t rows;
            if (handle.python) {
              rows = self.loop.run(*handle.native, user, n, sensor_draws.data(), draws,
                                   override_data, log.data());
              handle.python->raise_if_failed();
            } else {
              // Nothing in the stretch touches Python: let other threads run.
              nb::gil_scoped_release release;
              rows = self.loop.run(*handle.native, user, n, sensor_draws.data(), draws,
                                   override_data, log.data());
            }
            return rows;
          },
          "law"_a, "human"_a, "sensor_draws"_a, "human_draws"_a.none(), "force_override"_a.none(), "log"_a,
          "Run log.shape[0] periods, writing one row per period into log.");

  nb::class_<PyArmLoop>(m, "ArmLoop", "The native loop of the ARMin-like plant (J's protocols).")
      .def(nb::init<std::uintptr_t, std::uintptr_t, IntVector, IntVector, IntVector, int,
                    IntVector, IntVector, IntVector, int, const std::string &,
                    const std::array<double, 3> &, Vector, Vector, Vector, Vector, Vector, Vector,
                    Vector, Vector, double, int>(),
           "model"_a, "data"_a, "robot_qpos"_a, "robot_dof"_a, "actuators"_a, "ball_qpos"_a,
           "human_dof"_a, "hinge_qpos"_a, "sensor_index"_a, "upper_arm_body"_a, "urdf"_a,
           "gravity"_a, "kp"_a, "kd"_a, "ki"_a, "limits"_a, "human_kp"_a, "human_kd"_a,
           "human_ki"_a, "tone_scale"_a, "dt"_a, "substeps"_a)
      .def_prop_ro("nq", [](const PyArmLoop &self) { return self.loop.nq(); })
      .def_prop_ro("columns", [](const PyArmLoop &self) { return self.loop.columns(); },
                   "Columns of a logged row: t, q, tau, 12 wrench values, 9 of R, 5 human.")
      .def("set_support", &PyArmLoop::set_support, "support"_a.none(),
           "None (position mode), 'zero', an ArmModel, or a callable q -> tau.")
      .def_prop_ro("has_support", [](const PyArmLoop &self) { return self.loop.has_support(); })
      .def_prop_rw("blend", [](const PyArmLoop &self) { return self.loop.blend(); },
                   [](PyArmLoop &self, double value) { self.loop.set_blend(value); })
      .def_prop_rw(
          "target", [](const PyArmLoop &self) { return self.loop.target(); },
          [](PyArmLoop &self, Vector q) {
            if (q.shape(0) != static_cast<std::size_t>(self.loop.nq())) {
              throw std::invalid_argument("arm loop: a target has one angle per robot joint");
            }
            self.loop.set_target(q.data());
          })
      .def("clear_integral", [](PyArmLoop &self) { self.loop.clear_integral(); })
      .def("relax", [](PyArmLoop &self) { self.loop.relax(); })
      .def("hold", [](PyArmLoop &self, Vector quat, Vector hinges) {
             if (quat.shape(0) != 4 || hinges.shape(0) != 2) {
               throw std::invalid_argument("hold: a quaternion (4) and two hinge angles");
             }
             self.loop.hold(quat.data(), hinges.data());
           }, "quat"_a, "hinges"_a)
      .def(
          "run",
          [](PyArmLoop &self, std::size_t n, nb::object path, double blend_s, Matrix tone_draws,
             nb::object log) {
            const auto nq = static_cast<std::size_t>(self.loop.nq());
            const double *path_data = nullptr;
            if (!path.is_none()) {
              Matrix array = nb::cast<Matrix>(path);
              if (array.shape(0) != n || array.shape(1) != nq) {
                throw std::invalid_argument("run: path needs shape (n, nq)");
              }
              path_data = array.data();
            }
            if (tone_draws.shape(0) != n || tone_draws.shape(1) != 5) {
              throw std::invalid_argument("run: tone_draws needs shape (n, 5)");
            }
            double *log_data = nullptr;
            if (!log.is_none()) {
              Log array = nb::cast<Log>(log);
              if (array.shape(0) != n ||
                  array.shape(1) != static_cast<std::size_t>(self.loop.columns())) {
                throw std::invalid_argument("run: log needs shape (n, columns)");
              }
              log_data = array.data();
            }
            std::size_t rows;
            if (self.python) {
              rows = self.loop.run(n, path_data, blend_s, tone_draws.data(), log_data);
              self.python->raise_if_failed();
            } else {
              nb::gil_scoped_release release;
              rows = self.loop.run(n, path_data, blend_s, tone_draws.data(), log_data);
            }
            return rows;
          },
          "n"_a, "path"_a.none(), "blend_s"_a, "tone_draws"_a, "log"_a.none(),
          "Run n periods (path: n x nq targets or None; log: n x columns or None).");
}
