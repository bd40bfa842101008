// The C ABI of armweight.h for J's arm torques and the multi-DoF law (libarmweight_arm): every
// exception stops here.
#include <array>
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
using armweight::c_api::read_file;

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

// An arm model's error naming its file: the arm_weight file's, unless it already names the URDF.
std::invalid_argument arm_error(const std::invalid_argument &e, const char *arm_json,
                                const char *urdf) {
  const std::string message = e.what();
  return std::invalid_argument(message.rfind(urdf, 0) == 0 ? message : in_file(arm_json, message));
}


// Build an arm model's object, its errors naming their file (arm_error).
template <class Make>
auto naming_arm_file(const char *arm_json, const char *urdf, Make make) -> decltype(make()) {
  try {
    return make();
  } catch (const std::invalid_argument &e) {
    throw arm_error(e, arm_json, urdf);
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
    return naming_arm_file(arm_json, urdf, [&] {
      return new aw_arm(armweight::ArmModel(urdf, files.cuffs, files.arm));
    });
  });
}

int aw_arm_nq(const aw_arm *arm) { return arm ? arm->model.nq() : -1; }

void aw_arm_torque(aw_arm *arm, const double *q, double *tau) {
  if (arm && q && tau) armweight::arm_torque(arm->model, arm->data, q, tau);
}

void aw_arm_destroy(aw_arm *arm) { delete arm; }

aw_arm_law *aw_arm_law_create(const char *name, const char *arm_json, const char *urdf,
                              const char *device_toml, double alpha, char *err,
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
    const ArmFiles files = read_arm_files(arm_json, urdf, device_toml);
    armweight::ArmLawSettings settings;
    settings.alpha = alpha;
    settings.feedback = law == "bc";
    return naming_arm_file(arm_json, urdf, [&] {
      return new aw_arm_law(armweight::ArmLaw(urdf, files.cuffs, files.arm, settings));
    });
  });
}

void aw_arm_law_step(aw_arm_law *law, const double *q, const double *dq, const double *wrenches,
                     double dt, double *tau) {
  if (law && q && dq && wrenches && tau) law->law.step(q, dq, wrenches, dt, tau);
}

int aw_arm_law_mode(const aw_arm_law *law) {
  return law ? static_cast<int>(law->law.mode()) : -1;
}

void aw_arm_law_reset(aw_arm_law *law) {
  if (law) law->law.reset();
}

int aw_arm_law_nq(const aw_arm_law *law) { return law ? law->law.nq() : -1; }

void aw_arm_law_destroy(aw_arm_law *law) { delete law; }

}  // extern "C"
