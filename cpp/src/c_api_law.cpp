// The C ABI of armweight.h for the 1-DoF laws (libarmweight): every exception stops here.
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
using armweight::c_api::read_file;

armweight::LawSettings settings_of(const aw_settings &s, double alpha) {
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
  if (s.fallback != 0 && s.fallback != 1) {
    throw std::invalid_argument("settings.fallback must be 0 (no torque) or 1 (the robot's V(14))");
  }
  out.fallback = s.fallback ? armweight::Fallback::transparent : armweight::Fallback::zero;
  if (s.partial != 0 && s.partial != 1) {
    throw std::invalid_argument("settings.partial must be 0 (full support) or 1 (partial)");
  }
  out.partial = s.partial == 1;
  out.partial_speed_rad_s = s.partial_speed_rad_s;
  out.partial_floor = s.partial_floor;
  out.partial_time_s = s.partial_time_s;
  return out;
}

}  // namespace

extern "C" {

aw_settings aw_settings_default(void) {
  const armweight::LawSettings d;
  return aw_settings{d.kp,
                     d.ki,
                     d.torque_limit,
                     d.rate_limit,
                     d.force_range,
                     d.max_speed,
                     d.lever_m,
                     d.stuck_samples,
                     d.hold_samples,
                     d.fallback == armweight::Fallback::transparent ? 1 : 0,
                     d.partial ? 1 : 0,
                     d.partial_speed_rad_s,
                     d.partial_floor,
                     d.partial_time_s};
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
    if (params_json != nullptr) {
      try {
        armweight::read_support(params, chosen.lever_m);
      } catch (const std::invalid_argument &e) {
        throw std::invalid_argument(in_file(params_json, e.what()));
      }
    }
    return new aw_law{armweight::make_law(name, params, robot, ff, chosen)};
  });
}

double aw_law_step(aw_law *law, double q, double dq, double F, double dt) {
  return law ? law->law.step(q, dq, F, dt) : 0.0;
}

int aw_law_mode(const aw_law *law) { return law ? static_cast<int>(law->law.mode()) : -1; }

const char *aw_law_reason(const aw_law *law) {
  return law ? armweight::reason_text(law->law.reason()) : "";
}

double aw_law_target(const aw_law *law) { return law ? law->law.last_target() : 0.0; }

void aw_law_reset(aw_law *law) {
  if (law) law->law.reset();
}

void aw_law_destroy(aw_law *law) { delete law; }

const char *aw_version(void) { return armweight::version(); }

}  // extern "C"
