// The C ABI of armweight.h for J's arm torques and the multi-DoF law (libarmweight_arm): every
// exception stops here.
#include <array>
#include <cmath>
#include <cstddef>
#include <fstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "armweight/arm.hpp"
#include "armweight/armweight.h"
#include "c_api_common.hpp"

struct aw_arm {
  explicit aw_arm(armweight::ArmModel &&m) : model(std::move(m)), data(model) {}
  armweight::ArmModel model;
  armweight::ArmData data;
};

struct aw_arm_law {
  explicit aw_arm_law(armweight::ArmLaw &&l) : law(std::move(l)) {}
  armweight::ArmLaw law;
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

// armweight 0.1's aw_arm_settings ends with range_margin_rad: fields are appended after it.
constexpr size_t kFirstArmSettingsSize =
    offsetof(aw_arm_settings, range_margin_rad) + sizeof(double);

aw_arm_settings c_arm_settings(const armweight::ArmLawSettings &d) noexcept {
  aw_arm_settings s;
  s.struct_size = sizeof(aw_arm_settings);
  s.kp = d.kp;
  s.ki = d.ki;
  s.torque_limit = d.torque_limit;
  s.rate_limit = d.rate_limit;
  s.force_range = d.force_range;
  s.max_speed = d.max_speed;
  s.stuck_samples = d.stuck_samples;
  s.hold_samples = d.hold_samples;
  s.period_s = d.period_s;
  s.period_ratio = d.period_ratio;
  s.range_margin_rad = d.range_margin_rad;
  return s;
}

armweight::ArmLawSettings arm_settings_of(const aw_arm_settings &caller, double alpha) {
  if (!known_size<aw_arm_settings>(caller.struct_size, kFirstArmSettingsSize)) {
    throw std::invalid_argument(size_error("arm settings", caller.struct_size,
                                           kFirstArmSettingsSize, sizeof(aw_arm_settings)));
  }
  const aw_arm_settings s = read_struct(caller, c_arm_settings(armweight::ArmLawSettings()));
  armweight::ArmLawSettings out;
  out.alpha = alpha;
  out.kp = s.kp;
  out.ki = s.ki;
  out.torque_limit = s.torque_limit;
  out.rate_limit = s.rate_limit;
  out.force_range = s.force_range;
  out.max_speed = s.max_speed;
  out.stuck_samples = s.stuck_samples;
  out.hold_samples = s.hold_samples;
  out.period_s = s.period_s;
  out.period_ratio = s.period_ratio;
  out.range_margin_rad = s.range_margin_rad;
  return out;
}

// The texts an arm model needs: its arm_weight file and its device's cuff frames, with the URDF
// checked to be readable; each error names its file.
struct ArmFiles {
  std::string arm;
  std::array<std::string, 2> cuffs;
};

ArmFiles read_arm_files(const char *arm_json, const char *urdf, const char *device_toml) {
  ArmFiles files;
  files.arm = read_file(arm_json, "arm_weight");
  const std::string device = read_file(device_toml, "device");
  try {
    files.cuffs = armweight::read_device_cuffs(device);
  } catch (const std::invalid_argument &e) {
    throw std::invalid_argument(in_file(device_toml, e.what()));
  }
  if (!std::ifstream(urdf)) {
    throw std::invalid_argument(std::string(urdf) + ": cannot read the URDF; check the path");
  }
  return files;
}

// Build an arm model's object, its errors naming the file at fault (ArmFileError says which;
// the URDF's messages start with its path already; a setting's names the setting).
template <class Make>
auto naming_arm_file(const char *arm_json, const char *device_toml, Make make)
    -> decltype(make()) {
  try {
    return make();
  } catch (const armweight::ArmFileError &e) {
    switch (e.file()) {
      case armweight::ArmFileError::File::arm:
        throw std::invalid_argument(in_file(arm_json, e.what()));
      case armweight::ArmFileError::File::device:
        throw std::invalid_argument(in_file(device_toml, e.what()));
      case armweight::ArmFileError::File::urdf: break;
    }
    throw std::invalid_argument(e.what());
  }
}

}  // namespace

extern "C" {

aw_arm *aw_arm_create(const char *arm_json, const char *urdf, const char *device_toml,
                      char *err, size_t err_len) {
  return created(err, err_len, [&] {
    if (arm_json == nullptr || urdf == nullptr || device_toml == nullptr) {
      throw std::invalid_argument("aw_arm_create needs the arm_weight, URDF and device paths");
    }
    const ArmFiles files = read_arm_files(arm_json, urdf, device_toml);
    return naming_arm_file(arm_json, device_toml, [&] {
      return new aw_arm(armweight::ArmModel(urdf, files.cuffs, files.arm));
    });
  });
}

int aw_arm_nq(const aw_arm *arm) { return arm ? arm->model.nq() : -1; }

void aw_arm_torque(aw_arm *arm, const double *q, double *tau) {
  if (arm == nullptr || tau == nullptr) return;
  if (q == nullptr) {  // the documented safe output: zero torques, as for a non-finite q
    for (int j = 0; j < arm->model.nq(); ++j) tau[j] = 0.0;
    return;
  }
  armweight::arm_torque(arm->model, arm->data, q, tau);
}

void aw_arm_destroy(aw_arm *arm) { delete arm; }

int aw_arm_settings_init(aw_arm_settings *settings, size_t struct_size) {
  if (settings == nullptr) return AW_ERROR_NULL;
  if (!known_size<aw_arm_settings>(struct_size, kFirstArmSettingsSize)) return AW_ERROR_VERSION;
  settings->struct_size = struct_size;
  write_struct(c_arm_settings(armweight::ArmLawSettings()), settings);
  return AW_OK;
}

aw_arm_law *aw_arm_law_create(const char *name, const char *arm_json, const char *urdf,
                              const char *device_toml, double alpha, char *err,
                              size_t err_len) {
  return aw_arm_law_create_with(name, arm_json, urdf, device_toml, alpha, nullptr, err,
                                err_len);
}

aw_arm_law *aw_arm_law_create_with(const char *name, const char *arm_json, const char *urdf,
                                   const char *device_toml, double alpha,
                                   const aw_arm_settings *settings, char *err,
                                   size_t err_len) {
  return created(err, err_len, [&] {
    if (name == nullptr || arm_json == nullptr || urdf == nullptr || device_toml == nullptr) {
      throw std::invalid_argument(
          "aw_arm_law_create needs the law's name and the arm_weight, URDF and device paths");
    }
    const std::string law = name;
    if (law != "feedforward" && law != "bc") {
      throw std::invalid_argument("unknown arm law '" + law + "'; choose feedforward or bc");
    }
    armweight::ArmLawSettings chosen =
        arm_settings_of(settings ? *settings : aw_arm_settings_default(), alpha);
    chosen.feedback = law == "bc";
    armweight::validate(chosen);
    const ArmFiles files = read_arm_files(arm_json, urdf, device_toml);
    return naming_arm_file(arm_json, device_toml, [&] {
      return new aw_arm_law(armweight::ArmLaw(urdf, files.cuffs, files.arm, chosen));
    });
  });
}

void aw_arm_law_step(aw_arm_law *law, const double *q, const double *dq, const double *wrenches,
                     double dt, double *tau) {
  if (law) law->law.step(q, dq, wrenches, dt, tau);
}

int aw_arm_law_mode(const aw_arm_law *law) {
  return law ? static_cast<int>(law->law.mode()) : -1;
}

int aw_arm_law_reason_code(const aw_arm_law *law) {
  return law ? static_cast<int>(law->law.reason()) : -1;
}

const char *aw_arm_law_reason(const aw_arm_law *law) {
  return law ? armweight::reason_text(law->law.reason()) : "";
}

int aw_arm_law_saturated(const aw_arm_law *law) {
  return law ? (law->law.saturated() ? 1 : 0) : -1;
}

double aw_arm_law_alpha(const aw_arm_law *law) { return law ? law->law.alpha() : -1.0; }

int aw_arm_law_set_alpha(aw_arm_law *law, double alpha, double ramp_s) {
  if (law == nullptr) return AW_ERROR_NULL;
  if (!(0.0 <= alpha && alpha <= 1.0) || !(std::isfinite(ramp_s) && ramp_s >= 0)) {
    return AW_ERROR_INVALID;
  }
  law->law.set_alpha(alpha, ramp_s);
  return AW_OK;
}

int aw_arm_law_set_settings(aw_arm_law *law, const aw_arm_settings *settings, char *err,
                            size_t err_len) {
  if (law == nullptr || settings == nullptr) {
    write_error(err, err_len, "aw_arm_law_set_settings needs a law and settings (NULL given)");
    return AW_ERROR_NULL;
  }
  if (!known_size<aw_arm_settings>(settings->struct_size, kFirstArmSettingsSize)) {
    write_error(err, err_len, size_error("arm settings", settings->struct_size,
                                         kFirstArmSettingsSize, sizeof(aw_arm_settings)));
    return AW_ERROR_VERSION;
  }
  try {
    armweight::ArmLawSettings chosen = arm_settings_of(*settings, law->law.settings().alpha);
    chosen.feedback = law->law.settings().feedback;
    law->law.set_settings(chosen);
  } catch (const std::exception &e) {
    write_error(err, err_len, e.what());
    return AW_ERROR_INVALID;
  }
  return AW_OK;
}

int aw_arm_law_get_settings(const aw_arm_law *law, aw_arm_settings *settings) {
  if (law == nullptr || settings == nullptr) return AW_ERROR_NULL;
  if (!known_size<aw_arm_settings>(settings->struct_size, kFirstArmSettingsSize)) {
    return AW_ERROR_VERSION;
  }
  write_struct(c_arm_settings(law->law.settings()), settings);
  return AW_OK;
}

int aw_arm_law_joint_limits(const aw_arm_law *law, double *torque_limit, double *q_min,
                            double *q_max) {
  if (law == nullptr) return AW_ERROR_NULL;
  const armweight::Supervisor &supervisor = law->law.supervisor();
  for (int j = 0; j < law->law.nq(); ++j) {
    if (torque_limit) torque_limit[j] = supervisor.torque_limit(j);
    if (q_min) q_min[j] = supervisor.q_min(j);
    if (q_max) q_max[j] = supervisor.q_max(j);
  }
  return AW_OK;
}

int aw_arm_law_set_joint_limits(aw_arm_law *law, const double *torque_limit,
                                const double *q_min, const double *q_max, char *err,
                                size_t err_len) {
  if (law == nullptr) {
    write_error(err, err_len, "aw_arm_law_set_joint_limits needs a law (NULL given)");
    return AW_ERROR_NULL;
  }
  try {
    law->law.set_joint_limits(torque_limit, q_min, q_max);
  } catch (const std::exception &e) {
    write_error(err, err_len, e.what());
    return AW_ERROR_INVALID;
  }
  return AW_OK;
}

void aw_arm_law_reset(aw_arm_law *law) {
  if (law) law->law.reset_bumpless();
}

int aw_arm_law_nq(const aw_arm_law *law) { return law ? law->law.nq() : -1; }

void aw_arm_law_destroy(aw_arm_law *law) { delete law; }

}  // extern "C"
