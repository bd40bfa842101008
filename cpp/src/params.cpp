// Parameter files to validated law parameters, at construction only (this code may allocate and
// throw). The readings are those of armweight.control.factory: the same keys, defaults and
// refusals, so that a device and Python build the same law from the same files.
#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string>

#include "armweight/law.hpp"
#include "armweight/supervisor.hpp"

namespace armweight {
namespace {

using nlohmann::json;

// The parameter files' schema this core reads, armweight.io.params.SCHEMA_VERSION.
constexpr long kSchemaVersion = 1;
// The longest plausible lever arm [m], as the recordings' sidecars are checked
// (armweight.io.recording): 180 is a lever in millimetres, not a 180-m one.
constexpr double kMaxLever_m = 2.0;

json parse(const std::string &text, const char *kind) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception &) {
    throw std::invalid_argument(std::string("not a JSON '") + kind + "' file");
  }
  if (!j.is_object()) throw std::invalid_argument(std::string("not a '") + kind + "' file");
  const auto found = j.find("kind");
  if (found == j.end() || !found->is_string() || found->get<std::string>() != kind) {
    const std::string got = found == j.end() ? "none" : found->dump();
    throw std::invalid_argument(std::string("expected a '") + kind + "' parameter file, got kind " +
                                got);
  }
  // The files armweight writes carry schema_version (armweight.io.params.SCHEMA_VERSION); a
  // dict written by hand may leave it out. A version this core does not know is refused: its
  // fields may mean something else.
  const auto version = j.find("schema_version");
  if (version != j.end() && !(version->is_number_integer() && version->get<long>() >= 1 &&
                              version->get<long>() <= kSchemaVersion)) {
    throw std::invalid_argument("schema_version " + version->dump() +
                                " is not readable by this armweight (reads 1 to " +
                                std::to_string(kSchemaVersion) + "); upgrade armweight");
  }
  return j;
}

double number(const json &j, const char *key, const char *kind) {
  const auto found = j.find(key);
  if (found == j.end() || found->is_null()) {
    throw std::invalid_argument(std::string("not a usable '") + kind + "' file (missing '" + key +
                                "')");
  }
  if (!found->is_number()) {
    throw std::invalid_argument(std::string("not a usable '") + kind + "' file ('" + key +
                                "' is not a number)");
  }
  return found->get<double>();
}

double number_or(const json &j, const char *key, double fallback, const char *kind) {
  const auto found = j.find(key);
  if (found == j.end()) return fallback;
  return number(j, key, kind);
}

// A feedforward stage: an object, or null/absent/empty for "not learned".
const json *stage(const json &j, const char *key) {
  const auto found = j.find(key);
  if (found == j.end() || found->is_null()) return nullptr;
  if (!found->is_object()) {
    throw std::invalid_argument(std::string("not a usable 'feedforward' file ('") + key +
                                "' is not an object)");
  }
  return found->empty() ? nullptr : &*found;
}

}  // namespace

SupportModel read_support(const std::string &params_json, double lever_m) {
  const char *kind = "sagittal_weight";
  const json p = parse(params_json, kind);
  SupportModel model;
  model.m_eq_kg = number(p, "m_eq_kg", kind);
  if (lever_m < 0) {
    if (p.find("l_m") == p.end() || p["l_m"].is_null()) {
      throw std::invalid_argument(
          "the parameter file has no l_m (the recording had no sidecar lever arm): pass lever_m "
          "(metres)");
    }
    lever_m = number(p, "l_m", kind);
    if (!(lever_m > 0 && lever_m <= kMaxLever_m)) {
      throw std::invalid_argument("l_m = " + shortest(lever_m) +
                                  " m is not a lever arm; give it in metres (0 to 2 m)");
    }
  }
  model.lever_m = lever_m;
  model.g = number_or(p, "g_m_s2", kStandardGravity, kind);
  // An untared sensor's offset (armweight identify --offset); absent: a tared sensor.
  model.offset_N = number_or(p, "offset_N", 0.0, kind);
  // phi_poly_rad when the file has it, else phi_rad, else 0; "nojm" means phi = 0.
  const char *phi_key = p.find("phi_poly_rad") != p.end() ? "phi_poly_rad" : "phi_rad";
  const auto phi = p.find(phi_key);
  model.phi_terms = 1;
  model.phi_poly_rad[0] = 0.0;
  if (phi != p.end() && phi->is_array()) {
    if (phi->empty() || phi->size() > kMaxPhiCoefficients) {
      throw std::invalid_argument("not a usable 'sagittal_weight' file (phi_poly_rad needs 1 to "
                                  "8 coefficients)");
    }
    model.phi_terms = phi->size();
    for (std::size_t k = 0; k < phi->size(); ++k) {
      if (!(*phi)[k].is_number()) {
        throw std::invalid_argument("not a usable 'sagittal_weight' file (phi is not numeric)");
      }
      model.phi_poly_rad[k] = (*phi)[k].get<double>();
    }
  } else if (phi != p.end()) {
    model.phi_poly_rad[0] = number(p, phi_key, kind);
  }
  const auto m = p.find("model");
  if (m != p.end() && m->is_string() && m->get<std::string>() == "nojm") {
    model.phi_terms = 1;
    model.phi_poly_rad[0] = 0.0;
  }
  return model;
}

RobotCompensation read_robot(const std::string &robot_json) {
  const char *kind = "robot_dynamics";
  const json r = parse(robot_json, kind);
  RobotCompensation c;
  c.inertia_kgm2 = number(r, "inertia_kgm2", kind);
  c.gravity_cos_Nm = number(r, "gravity_cos_Nm", kind);
  c.gravity_sin_Nm = number(r, "gravity_sin_Nm", kind);
  c.coulomb_Nm = number(r, "coulomb_Nm", kind);
  c.viscous_Nms_rad = number(r, "viscous_Nms_rad", kind);
  c.coulomb_velocity_rad_s = number_or(r, "coulomb_velocity_rad_s", 0.02, kind);
  return c;
}

Feedforward read_feedforward(const std::string &ff_json, const std::string &law) {
  const char *kind = "feedforward";
  const json f = parse(ff_json, kind);
  const json *fftf = stage(f, "fftf");
  const json *ffcm = stage(f, "ffcm");
  const json *ffdyn = stage(f, "ffdyn");
  if ((law == "ffcm" || law == "ffdyn") && (fftf == nullptr || ffcm == nullptr)) {
    throw std::invalid_argument(
        "law '" + law +
        "' builds on V(17): it needs both the FFTF and the FFCM lines in ff (learn the FFCM "
        "stage from FFTF blocks)");
  }
  if (law == "ffdyn" && ffdyn == nullptr) {
    throw std::invalid_argument(
        "law 'ffdyn' needs the FFDYN terms in ff (`armweight learn-ff FFCM_BLOCKS... --stage "
        "ffdyn --ffcm FF.json`)");
  }
  Feedforward terms;
  if (fftf != nullptr) {
    terms.fftf_slope = number_or(*fftf, "slope", 0.0, kind);
    terms.fftf_intercept_N = number_or(*fftf, "intercept_N", 0.0, kind);
  }
  if (ffcm != nullptr && law != "fftf") {  // FFTF is V(13) + V(15): no FFCM line
    terms.ffcm_slope_N_rad = number_or(*ffcm, "slope_N_rad", 0.0, kind);
    terms.ffcm_intercept_N = number_or(*ffcm, "intercept_N", 0.0, kind);
  }
  if (ffdyn != nullptr && (law == "ffdyn" || law.empty())) {
    terms.ffdyn_intercept_N = number_or(*ffdyn, "intercept_N", 0.0, kind);
    terms.ffdyn_slope_N_rad = number_or(*ffdyn, "slope_N_rad", 0.0, kind);
    terms.ffdyn_accel_Ns2_rad = number_or(*ffdyn, "accel_Ns2_rad", 0.0, kind);
    terms.ffdyn_rate_s = number_or(*ffdyn, "rate_s", 0.0, kind);
    terms.ffdyn_cutoff_hz = number(*ffdyn, "cutoff_hz", kind);
    terms.ffdyn_kp = number(*ffdyn, "kp", kind);
    if (!(terms.ffdyn_cutoff_hz > 0) || terms.ffdyn_kp < 0) {
      throw std::invalid_argument(
          "not a usable 'feedforward' file: ffdyn needs cutoff_hz > 0 and kp >= 0");
    }
  }
  return terms;
}

ForceLaw make_law(const std::string &name, const std::string &params_json,
                  const std::string &robot_json, const std::string &ff_json,
                  const LawSettings &settings) {
  if (!is_law_name(name)) {
    throw std::invalid_argument("unknown law '" + name +
                                "'; choose one of transparent, bc, fftf, ffcm, ffdyn");
  }
  if (robot_json.empty()) {
    throw std::invalid_argument(
        "a robot-dynamics file is required (the file of `armweight identify-robot`)");
  }
  const RobotCompensation robot = read_robot(robot_json);
  if (name == "transparent") {
    if (!params_json.empty() || !ff_json.empty()) {
      throw std::invalid_argument(
          "law 'transparent' takes no weight parameters and no feedforward file (F^ = 0): "
          "leave them out, or choose bc, fftf, ffcm or ffdyn");
    }
    return ForceLaw(robot, nullptr, nullptr, settings);
  }
  if (params_json.empty()) {
    throw std::invalid_argument("law '" + name +
                                "' needs the weight parameters (the file of `armweight identify`)");
  }
  const SupportModel support = read_support(params_json, settings.lever_m);
  if (name == "bc") {
    if (!ff_json.empty()) {
      throw std::invalid_argument(
          "law 'bc' takes no feedforward file (V(13) alone): leave it out, or choose fftf, "
          "ffcm or ffdyn to use its terms");
    }
    return ForceLaw(robot, &support, nullptr, settings);
  }
  if (ff_json.empty()) {
    throw std::invalid_argument("law '" + name +
                                "' needs the feedforward terms (the file of `armweight learn-ff`)");
  }
  const Feedforward terms = read_feedforward(ff_json, name);
  return ForceLaw(robot, &support, &terms, settings);
}

}  // namespace armweight
