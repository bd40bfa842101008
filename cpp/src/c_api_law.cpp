// The C ABI of armweight.h for the 1-DoF laws (libarmweight): every exception stops here.
#include <cmath>
#include <cstddef>
#include <stdexcept>
#include <string>

#include "armweight/armweight.h"
#include "armweight/law.hpp"
#include "c_api_common.hpp"

struct aw_law {
  armweight::ForceLaw law;
};

namespace {

using armweight::c_api::created;
using armweight::c_api::in_file;
using armweight::c_api::known_size;
using armweight::c_api::read_file;
using armweight::c_api::read_struct;
using armweight::c_api::size_error;
using armweight::c_api::write_error;
using armweight::c_api::write_struct;

// armweight 0.1's aw_settings ends with q_max_rad: fields are appended after it, never before.
constexpr size_t kFirstSettingsSize = offsetof(aw_settings, q_max_rad) + sizeof(double);

aw_settings c_settings(const armweight::LawSettings &d) noexcept {
  aw_settings s;
  s.struct_size = sizeof(aw_settings);
  s.kp = d.kp;
  s.ki = d.ki;
  s.torque_limit = d.torque_limit;
  s.rate_limit = d.rate_limit;
  s.force_range = d.force_range;
  s.max_speed = d.max_speed;
  s.lever_m = d.lever_m;
  s.stuck_samples = d.stuck_samples;
  s.hold_samples = d.hold_samples;
  s.fallback = static_cast<int>(d.fallback);
  s.partial = d.partial ? 1 : 0;
  s.partial_speed_rad_s = d.partial_speed_rad_s;
  s.partial_floor = d.partial_floor;
  s.partial_time_s = d.partial_time_s;
  s.period_s = d.period_s;
  s.period_ratio = d.period_ratio;
  s.q_min_rad = d.q_min_rad;
  s.q_max_rad = d.q_max_rad;
  return s;
}

// A caller's settings as the core's (checked by the law that takes them); alpha is the
// create argument or the law's own.
armweight::LawSettings settings_of(const aw_settings &caller, double alpha) {
  if (!known_size<aw_settings>(caller.struct_size, kFirstSettingsSize)) {
    throw std::invalid_argument(size_error("settings", caller.struct_size, kFirstSettingsSize,
                                           sizeof(aw_settings)));
  }
  const aw_settings s = read_struct(caller, c_settings(armweight::LawSettings()));
  armweight::LawSettings out;
  out.alpha = alpha;
  out.kp = s.kp;
  out.ki = s.ki;
  out.torque_limit = s.torque_limit;
  out.rate_limit = s.rate_limit;
  out.force_range = s.force_range;
  out.max_speed = s.max_speed;
  out.lever_m = s.lever_m;
  out.stuck_samples = s.stuck_samples;
  out.hold_samples = s.hold_samples;
  out.fallback = static_cast<armweight::Fallback>(s.fallback);  // validate() checks the value
  if (s.partial != 0 && s.partial != 1) {
    throw std::invalid_argument("settings.partial = " + std::to_string(s.partial) +
                                ": must be 0 (full support) or 1 (partial)");
  }
  out.partial = s.partial == 1;
  out.partial_speed_rad_s = s.partial_speed_rad_s;
  out.partial_floor = s.partial_floor;
  out.partial_time_s = s.partial_time_s;
  out.period_s = s.period_s;
  out.period_ratio = s.period_ratio;
  out.q_min_rad = s.q_min_rad;
  out.q_max_rad = s.q_max_rad;
  return out;
}

}  // namespace

extern "C" {

int aw_settings_init(aw_settings *settings, size_t struct_size) {
  if (settings == nullptr) return AW_ERROR_NULL;
  if (!known_size<aw_settings>(struct_size, kFirstSettingsSize)) return AW_ERROR_VERSION;
  settings->struct_size = struct_size;
  write_struct(c_settings(armweight::LawSettings()), settings);
  return AW_OK;
}

aw_law *aw_law_create(const char *name, const char *params_json, const char *robot_json,
                      const char *ff_json, double alpha, char *err, size_t err_len) {
  return aw_law_create_with(name, params_json, robot_json, ff_json, alpha, nullptr, err, err_len);
}

aw_law *aw_law_create_with(const char *name, const char *params_json, const char *robot_json,
                           const char *ff_json, double alpha, const aw_settings *settings,
                           char *err, size_t err_len) {
  return created(err, err_len, [&] {
    if (name == nullptr) throw std::invalid_argument("name is NULL; give a law name");
    if (robot_json == nullptr) {
      throw std::invalid_argument("robot_json is NULL: give the file of `armweight identify-robot`");
    }
    const std::string robot = read_file(robot_json, "robot_dynamics");
    const std::string params = read_file(params_json, "sagittal_weight");
    const std::string ff = read_file(ff_json, "feedforward");
    const armweight::LawSettings chosen =
        settings_of(settings ? *settings : aw_settings_default(), alpha);
    // Name the file a reading error comes from.
    try {
      armweight::read_robot(robot);
    } catch (const std::invalid_argument &e) {
      throw std::invalid_argument(in_file(robot_json, e.what()));
    }
    const std::string law = name;
    if (params_json != nullptr) {
      try {
        armweight::read_support(params, chosen.lever_m);
      } catch (const std::invalid_argument &e) {
        throw std::invalid_argument(in_file(params_json, e.what()));
      }
    }
    if (ff_json != nullptr && armweight::is_law_name(law)) {
      try {
        if (law == "transparent" || law == "bc") {
          throw std::invalid_argument("law '" + law +
                                      "' takes no feedforward file: leave it out (NULL), or "
                                      "choose fftf, ffcm or ffdyn to use its terms");
        }
        armweight::read_feedforward(ff, law);
      } catch (const std::invalid_argument &e) {
        throw std::invalid_argument(in_file(ff_json, e.what()));
      }
    }
    if (params_json != nullptr && law == "transparent") {
      throw std::invalid_argument(in_file(
          params_json, "law 'transparent' takes no weight parameters (F^ = 0): leave them out "
                       "(NULL), or choose bc, fftf, ffcm or ffdyn"));
    }
    return new aw_law{armweight::make_law(law, params, robot, ff, chosen)};
  });
}

double aw_law_step(aw_law *law, double q, double dq, double F, double dt) {
  return law ? law->law.step(q, dq, F, dt) : 0.0;
}

int aw_law_mode(const aw_law *law) { return law ? static_cast<int>(law->law.mode()) : -1; }

int aw_law_reason_code(const aw_law *law) {
  return law ? static_cast<int>(law->law.reason()) : -1;
}

const char *aw_law_reason(const aw_law *law) {
  return law ? armweight::reason_text(law->law.reason()) : "";
}

double aw_law_target(const aw_law *law) { return law ? law->law.last_target() : 0.0; }

int aw_law_saturated(const aw_law *law) { return law ? (law->law.saturated() ? 1 : 0) : -1; }

double aw_law_integral(const aw_law *law) { return law ? law->law.integral() : 0.0; }

double aw_law_torque(const aw_law *law) { return law ? law->law.last_torque() : 0.0; }

double aw_law_alpha(const aw_law *law) { return law ? law->law.alpha() : -1.0; }

int aw_law_set_alpha(aw_law *law, double alpha, double ramp_s) {
  if (law == nullptr) return AW_ERROR_NULL;
  // Checked here, so that a refusal allocates nothing either (ForceLaw::set_alpha would throw).
  if (!(0.0 <= alpha && alpha <= 1.0) || !(std::isfinite(ramp_s) && ramp_s >= 0)) {
    return AW_ERROR_INVALID;
  }
  law->law.set_alpha(alpha, ramp_s);
  return AW_OK;
}

int aw_law_set_settings(aw_law *law, const aw_settings *settings, char *err, size_t err_len) {
  if (law == nullptr || settings == nullptr) {
    write_error(err, err_len, "aw_law_set_settings needs a law and settings (NULL given)");
    return AW_ERROR_NULL;
  }
  if (!known_size<aw_settings>(settings->struct_size, kFirstSettingsSize)) {
    write_error(err, err_len, size_error("settings", settings->struct_size, kFirstSettingsSize,
                                         sizeof(aw_settings)));
    return AW_ERROR_VERSION;
  }
  try {
    law->law.set_settings(settings_of(*settings, law->law.settings().alpha));
  } catch (const std::exception &e) {
    write_error(err, err_len, e.what());
    return AW_ERROR_INVALID;
  }
  return AW_OK;
}

int aw_law_get_settings(const aw_law *law, aw_settings *settings) {
  if (law == nullptr || settings == nullptr) return AW_ERROR_NULL;
  if (!known_size<aw_settings>(settings->struct_size, kFirstSettingsSize)) {
    return AW_ERROR_VERSION;
  }
  write_struct(c_settings(law->law.settings()), settings);
  return AW_OK;
}

void aw_law_reset(aw_law *law) {
  if (law) law->law.reset_bumpless();
}

void aw_law_destroy(aw_law *law) { delete law; }

const char *aw_version(void) { return armweight::version(); }

}  // extern "C"
