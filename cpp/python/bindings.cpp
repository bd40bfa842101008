// armweight._core: the Python face of the native core (nanobind). Names mirror the C++ ones:
// the structs (LawSettings, ArmLawSettings, RobotCompensation, SupportModel, Feedforward) are
// classes with one read-write attribute per field, of the C++ field's name, and cross the
// binding as themselves (no positional tuples). std::invalid_argument reaches Python as
// ValueError with the core's one-line message.
#include <nanobind/nanobind.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/optional.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/tuple.h>
#include <nanobind/stl/vector.h>

#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "arm_binding.hpp"
#include "armweight/arm.hpp"
#include "armweight/law.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using armweight::ArmLaw;
using armweight::ForceLaw;

namespace {

// A C++ struct bound field by field: a default constructor, def_rw per field, the field names
// in the class attribute `_fields` (the struct's order) and a __repr__ built from them.
template <class T>
class Struct {
 public:
  Struct(nb::module_ &m, const char *name, const char *doc) : cls_(m, name, doc) {
    cls_.def(nb::init<>(), "The C++ defaults.");
  }
  template <class M>
  Struct &field(const char *name, M T::*member, const char *doc) {
    cls_.def_rw(name, member, doc);
    names_.append(name);
    return *this;
  }
  // A field that needs a conversion (SupportModel's fixed array).
  template <class Getter, class Setter>
  Struct &field(const char *name, Getter &&get, Setter &&set, const char *doc) {
    cls_.def_prop_rw(name, std::forward<Getter>(get), std::forward<Setter>(set), doc);
    names_.append(name);
    return *this;
  }
  nb::class_<T> &done() {
    cls_.attr("_fields") = nb::tuple(names_);
    cls_.def("__repr__", [](nb::handle self) {
      nb::handle type = self.type();
      std::string out = nb::cast<std::string>(type.attr("__name__")) + "(";
      const nb::tuple names = nb::borrow<nb::tuple>(type.attr("_fields"));
      for (std::size_t k = 0; k < names.size(); ++k) {
        const nb::object name = names[k];
        if (k > 0) out += ", ";
        out += nb::cast<std::string>(name) + "=" +
               nb::cast<std::string>(nb::repr(self.attr(name)));
      }
      return out + ")";
    });
    return cls_;
  }

 private:
  nb::class_<T> cls_;
  nb::list names_;
};

std::vector<double> phi_of(const armweight::SupportModel &m) {
  return {m.phi_poly_rad.begin(),
          m.phi_poly_rad.begin() + static_cast<std::ptrdiff_t>(m.phi_terms)};
}

void set_phi(armweight::SupportModel &m, const std::vector<double> &phi) {
  if (phi.empty() || phi.size() > armweight::kMaxPhiCoefficients) {
    throw std::invalid_argument("weight model: phi_poly_rad needs 1 to " +
                                std::to_string(armweight::kMaxPhiCoefficients) +
                                " coefficients, got " + std::to_string(phi.size()));
  }
  m.phi_poly_rad.fill(0.0);
  for (std::size_t k = 0; k < phi.size(); ++k) m.phi_poly_rad[k] = phi[k];
  m.phi_terms = phi.size();
}

// n values per joint, or the one-line refusal.
void require_joints(const std::optional<std::vector<double>> &values, int n, const char *what) {
  if (values && values->size() != static_cast<std::size_t>(n)) {
    throw std::invalid_argument(std::string("joint limits: ") + what + " needs " +
                                std::to_string(n) + " values (one per joint), got " +
                                std::to_string(values->size()));
  }
}

void bind_structs(nb::module_ &m) {
  using armweight::Fallback;
  nb::enum_<Fallback>(m, "Fallback", "What a law does after a sustained fault.")
      .value("zero", Fallback::zero, "No torque.")
      .value("transparent", Fallback::transparent,
             "The robot's own compensation only (V(14) without inertia).");

  using armweight::LawSettings;
  Struct<LawSettings>(m, "LawSettings",
                      "Gains, limits and safety of a ForceLaw (law.hpp; armweight.control."
                      "settings.LawSettings mirrors it).")
      .field("alpha", &LawSettings::alpha, "Support level of V(12) in [0, 1].")
      .field("lever_m", &LawSettings::lever_m,
             "Lever of the feedforward torque [m]; < 0: the weight model's.")
      .field("kp", &LawSettings::kp, "Proportional gain [N m per N of force error].")
      .field("ki", &LawSettings::ki, "Integral gain [N m per N s].")
      .field("torque_limit", &LawSettings::torque_limit, "|tau| limit [N m].")
      .field("rate_limit", &LawSettings::rate_limit, "|d tau / dt| limit [N m/s].")
      .field("force_range", &LawSettings::force_range, "Largest plausible |F| [N].")
      .field("max_speed", &LawSettings::max_speed,
             "Largest plausible |dq|, and |q jump| / dt [rad/s].")
      .field("stuck_samples", &LawSettings::stuck_samples,
             "Identical F readings meaning a frozen sensor (0: off).")
      .field("hold_samples", &LawSettings::hold_samples,
             "Periods the last safe torque is held after a fault.")
      .field("fallback", &LawSettings::fallback, "Fallback after a sustained fault.")
      .field("partial", &LawSettings::partial, "Partial support: less of it moving down.")
      .field("partial_speed_rad_s", &LawSettings::partial_speed_rad_s,
             "Downward speed that reduces the support [rad/s].")
      .field("partial_floor", &LawSettings::partial_floor,
             "Share of the support kept while moving down, [0, 1].")
      .field("partial_time_s", &LawSettings::partial_time_s,
             "Time constant of the partial support's switch [s].")
      .field("period_s", &LawSettings::period_s, "Nominal control period [s].")
      .field("period_ratio", &LawSettings::period_ratio,
             "dt outside [period_s / period_ratio, period_s * period_ratio] is a fault.")
      .field("q_min_rad", &LawSettings::q_min_rad, "Lower end of the joint's range [rad].")
      .field("q_max_rad", &LawSettings::q_max_rad, "Upper end of the joint's range [rad].")
      .done();

  using armweight::ArmLawSettings;
  Struct<ArmLawSettings>(m, "ArmLawSettings",
                         "Gains, limits and safety of an ArmLaw (arm.hpp; armweight.control."
                         "settings.ArmLawSettings mirrors it).")
      .field("alpha", &ArmLawSettings::alpha, "Support level in [0, 1].")
      .field("feedback", &ArmLawSettings::feedback,
             "False: J's compensation alone (feedforward); True: bc.")
      .field("kp", &ArmLawSettings::kp, "Proportional gain on the torque error [N m/N m].")
      .field("ki", &ArmLawSettings::ki, "Integral gain [1/s].")
      .field("torque_limit", &ArmLawSettings::torque_limit,
             "|tau_j| cap [N m] (joint j: the lower of it and the URDF's effort).")
      .field("rate_limit", &ArmLawSettings::rate_limit, "|d tau_j / dt| limit [N m/s].")
      .field("force_range", &ArmLawSettings::force_range,
             "Largest plausible |force| component at a cuff [N].")
      .field("max_speed", &ArmLawSettings::max_speed, "Largest plausible |dq_j| [rad/s].")
      .field("stuck_samples", &ArmLawSettings::stuck_samples,
             "Identical wrench readings meaning a frozen sensor (0: off).")
      .field("hold_samples", &ArmLawSettings::hold_samples,
             "Periods the last safe torques are held after a fault.")
      .field("period_s", &ArmLawSettings::period_s, "Nominal control period [s].")
      .field("period_ratio", &ArmLawSettings::period_ratio,
             "dt outside [period_s / period_ratio, period_s * period_ratio] is a fault.")
      .field("range_margin_rad", &ArmLawSettings::range_margin_rad,
             "Joint j's range: the URDF's widened by it on both sides [rad].")
      .done();

  using armweight::RobotCompensation;
  Struct<RobotCompensation>(m, "RobotCompensation", "V(14) for one joint (law.hpp).")
      .field("inertia_kgm2", &RobotCompensation::inertia_kgm2, "M [kg m^2].")
      .field("gravity_cos_Nm", &RobotCompensation::gravity_cos_Nm, "a of a cos q [N m].")
      .field("gravity_sin_Nm", &RobotCompensation::gravity_sin_Nm, "b of b sin q [N m].")
      .field("coulomb_Nm", &RobotCompensation::coulomb_Nm, "tau_C [N m].")
      .field("viscous_Nms_rad", &RobotCompensation::viscous_Nms_rad, "nu [N m s/rad].")
      .field("coulomb_velocity_rad_s", &RobotCompensation::coulomb_velocity_rad_s,
             "omega_C of the smooth Coulomb zero crossing [rad/s].")
      .done()
      .def("torque", &RobotCompensation::torque, "q"_a, "dq"_a, "ddq"_a = 0.0,
           "V(14) at (q, dq, ddq) [N m].");

  using armweight::SupportModel;
  Struct<SupportModel>(m, "SupportModel", "The weight model of V(7) and V(12) (law.hpp).")
      .field("m_eq_kg", &SupportModel::m_eq_kg, "Equivalent mass [kg].")
      .field("phi_poly_rad", &phi_of, &set_phi,
             "phi_h(q) coefficients, low order first [rad, rad/rad, ...]: the first phi_terms "
             "of the C++ array (1 to 8; setting it sets phi_terms).")
      .field("lever_m", &SupportModel::lever_m, "l of V(8): robot axis to slider [m].")
      .field("g", &SupportModel::g, "Gravity [m/s^2].")
      .field("offset_N", &SupportModel::offset_N, "Constant offset of the force sensor [N].")
      .done()
      .def_ro("phi_terms", &SupportModel::phi_terms,
              "Number of phi_h coefficients used (set through phi_poly_rad).")
      .def("phi", &SupportModel::phi, "q"_a, "phi_h(q) [rad].")
      .def("force", &SupportModel::force, "q"_a, "V(7) at q [rad]: F [N], without offset_N.");

  using armweight::Feedforward;
  Struct<Feedforward>(m, "Feedforward", "Learned feedforward terms, V(15)-V(16) and FFDYN.")
      .field("fftf_slope", &Feedforward::fftf_slope, "K_FF,tau of V(15) [N/N].")
      .field("fftf_intercept_N", &Feedforward::fftf_intercept_N, "F_FF,tau0 of V(15) [N].")
      .field("ffcm_slope_N_rad", &Feedforward::ffcm_slope_N_rad, "K_FF,q of V(16) [N/rad].")
      .field("ffcm_intercept_N", &Feedforward::ffcm_intercept_N, "F_FF,q0 of V(16) [N].")
      .field("ffdyn_intercept_N", &Feedforward::ffdyn_intercept_N, "FFDYN's c_0 [N].")
      .field("ffdyn_slope_N_rad", &Feedforward::ffdyn_slope_N_rad, "FFDYN's c_q [N/rad].")
      .field("ffdyn_accel_Ns2_rad", &Feedforward::ffdyn_accel_Ns2_rad,
             "FFDYN's K_a [N s^2/rad].")
      .field("ffdyn_rate_s", &Feedforward::ffdyn_rate_s, "FFDYN's K_d [s].")
      .field("ffdyn_cutoff_hz", &Feedforward::ffdyn_cutoff_hz,
             "Corner of FFDYN's smoothing [Hz]; 0: no FFDYN term.")
      .field("ffdyn_kp", &Feedforward::ffdyn_kp,
             "k_p of the loop FFDYN's deficit was observed under [N m/N].")
      .done()
      .def("has_ffdyn", &Feedforward::has_ffdyn, "Whether the terms carry FFDYN's.");

  m.def("validate", nb::overload_cast<const LawSettings &>(&armweight::validate), "settings"_a,
        "Raise ValueError (one line naming the field) unless every setting is usable.");
  m.def("validate", nb::overload_cast<const ArmLawSettings &>(&armweight::validate),
        "settings"_a,
        "Raise ValueError (one line naming the field) unless every setting is usable.");
}

}  // namespace

void bind_sim(nb::module_ &m);   // sim_bindings.cpp
void bind_host(nb::module_ &m);  // host_bindings.cpp

NB_MODULE(_core, m) {
  m.doc() = "The native core of armweight: weight models, V(14) and the laws of V section 2.2.";
  m.def("version", &armweight::version, "The core's version string.");
  bind_structs(m);

  m.def(
      "support_force",
      [](const armweight::SupportModel &support, double q) { return support.force(q); },
      "support"_a, "q"_a,
      "V(7) of a SupportModel at q [rad]: F [N] (the user's, without the sensor offset).");
  m.def(
      "robot_torque",
      [](const armweight::RobotCompensation &robot, double q, double dq, double ddq) {
        return robot.torque(q, dq, ddq);
      },
      "robot"_a, "q"_a, "dq"_a, "ddq"_a = 0.0, "V(14) of a RobotCompensation [N m].");
  m.def("read_support", &armweight::read_support, "text"_a, "lever_m"_a = -1.0,
        "A sagittal_weight file's text: its SupportModel (lever_m >= 0 replaces the file's).");
  m.def("read_robot", &armweight::read_robot, "text"_a,
        "A robot_dynamics file's text: its RobotCompensation.");
  m.def("read_feedforward", &armweight::read_feedforward, "text"_a, "law"_a = "",
        "A feedforward file's text: its Feedforward, for a law ('fftf' keeps the FFTF line, "
        "'ffcm' needs both of V's, 'ffdyn' FFDYN's too; '': every stage the file has).");
  m.def(
      "smooth_derivative",
      [](const std::vector<double> &x, double dt, double cutoff_hz,
         const std::optional<std::vector<bool>> &valid) {
        if (!(dt > 0) || !(cutoff_hz > 0)) {
          throw std::invalid_argument("smooth_derivative needs dt > 0 and cutoff_hz > 0");
        }
        if (valid && valid->size() != x.size()) {
          throw std::invalid_argument("smooth_derivative: valid needs one flag per sample");
        }
        armweight::SmoothDerivative derivative(cutoff_hz);
        std::vector<double> out(x.size());
        for (std::size_t k = 0; k < x.size(); ++k) {
          if (valid && !(*valid)[k]) {  // as the law after a fault: nothing is kept
            derivative.reset();
            out[k] = std::numeric_limits<double>::quiet_NaN();
            continue;
          }
          out[k] = derivative.step(x[k], dt);
        }
        return out;
      },
      "x"_a, "dt"_a, "cutoff_hz"_a, "valid"_a = nb::none(),
      "FFDYN's SmoothDerivative run over a series sampled every dt [s]: what the law computes "
      "from the same samples. Where valid is False (the law faulted there) the output is NaN "
      "and the filter starts afresh, as the law's does.");

  m.def("read_device_cuffs", &armweight::read_device_cuffs, "text"_a,
        "The [cuffs] frames (upper_arm, forearm) of a device file's text.");

  nb::class_<Arm>(m, "ArmModel", "J's compensation torque on a URDF robot (armweight.arm).")
      .def(nb::init<const std::string &, const std::array<std::string, 2> &, const std::string &>(),
           "urdf"_a, "cuffs"_a, "arm_json"_a,
           "The robot's URDF path, its (upper-arm, forearm) cuff frames, an arm_weight text.")
      .def_prop_ro("nq", [](const Arm &a) { return a.model.nq(); }, "Number of joints.")
      .def(
          "torque",
          [](Arm &a, const std::vector<double> &q) {
            if (q.size() != static_cast<std::size_t>(a.model.nq())) {
              throw std::invalid_argument("q must hold " + std::to_string(a.model.nq()) +
                                          " joint angles");
            }
            std::vector<double> tau(q.size());
            armweight::arm_torque(a.model, a.data, q.data(), tau.data());
            return tau;
          },
          "q"_a, "Joint torques [N m] that carry the arm at q [rad], J(2)/J(4)/J(5).");

  nb::class_<ArmLaw>(m, "ArmLaw", nb::dynamic_attr(),
                     "V's force feedback per joint toward J's compensation (armweight.control."
                     "arm binds it).")
      .def(nb::init<const std::string &, const std::array<std::string, 2> &, const std::string &,
                    const armweight::ArmLawSettings &>(),
           "urdf"_a, "cuffs"_a, "arm_json"_a, "settings"_a,
           "The robot's URDF path, its (upper-arm, forearm) cuff frames, an arm_weight text and "
           "the ArmLawSettings.")
      .def(
          "step_native",
          [](ArmLaw &law, const std::vector<double> &q, const std::vector<double> &dq,
             const std::vector<double> &wrenches, double dt) {
            const std::size_t n = static_cast<std::size_t>(law.nq());
            if (q.size() != n || dq.size() != n || wrenches.size() != 12) {
              throw std::invalid_argument("the arm law needs " + std::to_string(n) +
                                          " angles, " + std::to_string(n) +
                                          " rates and 12 wrench values");
            }
            std::vector<double> tau(n);
            law.step(q.data(), dq.data(), wrenches.data(), dt, tau.data());
            return tau;
          },
          "q"_a, "dq"_a, "wrenches"_a, "dt"_a,
          "One period: nq torques [N m] from q [rad], dq [rad/s], the 12 cuff wrench values "
          "(upper-arm force, moment, forearm force, moment) and dt [s].")
      .def("reset", &ArmLaw::reset,
           "Clear the integrals, the fault state and the input history; the limiter starts "
           "from zero.")
      .def("reset_bumpless", &ArmLaw::reset_bumpless,
           "As reset, but the limiter starts from the torques commanded last.")
      .def("set_alpha", &ArmLaw::set_alpha, "alpha"_a, "ramp_s"_a = 0.0,
           "Move alpha to a new level in [0, 1], linearly over ramp_s [s] of normal periods.")
      .def("set_settings", &ArmLaw::set_settings, "settings"_a,
           "New ArmLawSettings, validated (the law unchanged on error), the state kept; "
           "feedback cannot change; the per-joint limits are recomputed from the URDF.")
      .def(
          "set_joint_limits",
          [](ArmLaw &law, const std::optional<std::vector<double>> &torque_limit,
             const std::optional<std::vector<double>> &q_min,
             const std::optional<std::vector<double>> &q_max) {
            require_joints(torque_limit, law.nq(), "torque_limit");
            require_joints(q_min, law.nq(), "q_min");
            require_joints(q_max, law.nq(), "q_max");
            law.set_joint_limits(torque_limit ? torque_limit->data() : nullptr,
                                 q_min ? q_min->data() : nullptr,
                                 q_max ? q_max->data() : nullptr);
          },
          "torque_limit"_a = nb::none(), "q_min"_a = nb::none(), "q_max"_a = nb::none(),
          "Per-joint torque limits [N m] and ranges [rad], nq values each (None keeps that "
          "kind).")
      .def_prop_ro(
          "joint_limits",
          [](const ArmLaw &law) {
            const armweight::Supervisor &s = law.supervisor();
            std::vector<double> torque, low, high;
            for (int j = 0; j < law.nq(); ++j) {
              torque.push_back(s.torque_limit(j));
              low.push_back(s.q_min(j));
              high.push_back(s.q_max(j));
            }
            return std::make_tuple(torque, low, high);
          },
          "(torque_limit [N m], q_min [rad], q_max [rad]): lists of one value per joint.")
      .def_prop_ro("settings", [](const ArmLaw &l) { return l.settings(); },
                   "A copy of the ArmLawSettings (alpha: the level a ramp moves to).")
      .def_prop_ro("nq", &ArmLaw::nq, "Number of joints.")
      .def_prop_ro("mode", [](const ArmLaw &l) { return armweight::mode_text(l.mode()); },
                   "'normal', 'holding' or 'fallback'.")
      .def_prop_ro("mode_code", [](const ArmLaw &l) { return static_cast<int>(l.mode()); },
                   "mode as 0 (normal), 1 (holding) or 2 (fallback), for logs.")
      .def_prop_ro("reason", [](const ArmLaw &l) { return armweight::reason_text(l.reason()); },
                   "Why the law left its normal mode ('' in normal mode).")
      .def_prop_ro("reason_code", [](const ArmLaw &l) { return static_cast<int>(l.reason()); },
                   "reason as the C ABI's AW_REASON_* code (0: none).")
      .def_prop_ro("saturated", &ArmLaw::saturated, "A torque was clipped in the last step.")
      .def_prop_ro("feedback", [](const ArmLaw &l) { return l.settings().feedback; },
                   "True for 'bc' (V's feedback), False for 'feedforward'.")
      .def_prop_ro("alpha", &ArmLaw::alpha,
                   "The support level applied now (moving during a set_alpha ramp).")
      .def_prop_ro(
          "last_torque",
          [](const ArmLaw &l) {
            std::vector<double> out;
            for (int j = 0; j < l.nq(); ++j) out.push_back(l.supervisor().last(j));
            return out;
          },
          "The torques commanded last [N m].")
      .def_prop_ro("target", &ArmLaw::target, "tau^ of the last normal step [N m].")
      .def_prop_ro("carried", &ArmLaw::carried,
                   "The torques the cuffs carried at the last normal step (bc) [N m].")
      .def_prop_ro("integral", &ArmLaw::integral, "Integral of the torque error [N m s].");

  nb::class_<ForceLaw>(m, "ForceLaw", nb::dynamic_attr(),
                       "V(17) with its safety (armweight.control.laws.ForceLaw binds it).")
      .def(nb::init<const armweight::RobotCompensation &, const armweight::SupportModel *,
                    const armweight::Feedforward *, const armweight::LawSettings &>(),
           "robot"_a, "support"_a.none(), "feedforward"_a.none(), "settings"_a,
           "A RobotCompensation, a SupportModel (None: transparent), Feedforward terms (None: "
           "BC) and the LawSettings.")
      .def("step", &ForceLaw::step, "q"_a, "dq"_a, "F"_a, "dt"_a,
           "One control period: the motor torque [N m] from q [rad], dq [rad/s], F [N] and "
           "the period dt [s].")
      .def("reset", &ForceLaw::reset,
           "Clear the integral, the fault state, the input history and the partial share; the "
           "rate limiter starts from zero.")
      .def("reset_bumpless", &ForceLaw::reset_bumpless,
           "As reset, but the rate limiter starts from the torque commanded last.")
      .def("set_alpha", &ForceLaw::set_alpha, "alpha"_a, "ramp_s"_a = 0.0,
           "Move alpha to a new level in [0, 1], linearly over ramp_s [s] of normal periods "
           "(0: at the next period).")
      .def("set_settings", &ForceLaw::set_settings, "settings"_a,
           "New LawSettings, validated (the law unchanged on error), taking effect at the next "
           "period with the state kept (integral, torque, mode).")
      .def("target_force", &ForceLaw::target_force, "q"_a,
           "F^(q) = alpha V(7) [N] at the current alpha; 0 in transparent mode.")
      .def_prop_ro("settings", [](const ForceLaw &l) { return l.settings(); },
                   "A copy of the LawSettings (alpha: the level a ramp moves to).")
      .def_prop_ro("mode", [](const ForceLaw &l) { return armweight::mode_text(l.mode()); },
                   "'normal', 'holding' or 'fallback'.")
      .def_prop_ro("mode_code", [](const ForceLaw &l) { return static_cast<int>(l.mode()); },
                   "mode as 0 (normal), 1 (holding) or 2 (fallback), for logs.")
      .def_prop_ro("reason", [](const ForceLaw &l) { return armweight::reason_text(l.reason()); },
                   "Why the law left its normal mode ('' in normal mode).")
      .def_prop_ro("reason_code", [](const ForceLaw &l) { return static_cast<int>(l.reason()); },
                   "reason as the C ABI's AW_REASON_* code (0: none).")
      .def_prop_ro("saturated", &ForceLaw::saturated, "The last torque was clipped.")
      .def_prop_ro("integral", &ForceLaw::integral, "Integral of the force error [N s].")
      .def_prop_ro("last_torque", &ForceLaw::last_torque, "The last torque [N m].")
      .def_prop_ro("last_target", &ForceLaw::last_target,
                   "F^ of the last normal step [N] (NaN before the first).")
      .def_prop_ro("lever_m", &ForceLaw::lever_m,
                   "Lever of the feedforward torque [m] (the model's when settings.lever_m < 0).")
      .def_prop_ro("alpha", &ForceLaw::alpha,
                   "The support level applied now (moving during a set_alpha ramp).")
      .def_prop_ro("share", &ForceLaw::share,
                   "The share of the target the partial support applies now (1 without).")
      .def_prop_ro("has_support", &ForceLaw::has_support, "A weight model is tracked.")
      .def_prop_ro("has_feedforward", &ForceLaw::has_feedforward, "Feedforward terms are added.");
  bind_sim(m);
  bind_host(m);
}
