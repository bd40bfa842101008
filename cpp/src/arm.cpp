// J's compensation torques with Pinocchio's kinematics; see arm.hpp.
#include "armweight/arm.hpp"

#include <nlohmann/json.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/multibody/data.hpp>
#include <pinocchio/multibody/model.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <console_bridge/console.h>

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "armweight/law.hpp"

namespace armweight {

struct ArmModelImpl {
  pinocchio::Model model;
  std::array<pinocchio::FrameIndex, 2> cuffs{};
  ArmMethod method = ArmMethod::average;
  std::array<SegmentLoad, 2> loads{};
  Eigen::Vector3d gravity{0.0, 0.0, -kStandardGravity};
};

struct ArmDataImpl {
  explicit ArmDataImpl(const pinocchio::Model &model)
      : data(model), q(Eigen::VectorXd::Zero(model.nq)), tau(Eigen::VectorXd::Zero(model.nv)),
        J(pinocchio::Data::Matrix6x::Zero(6, model.nv)), up_row(Eigen::RowVectorXd::Zero(model.nv)) {}
  pinocchio::Data data;
  Eigen::VectorXd q;
  Eigen::VectorXd tau;
  pinocchio::Data::Matrix6x J;
  Eigen::RowVectorXd up_row;  // e_z^T R J_lin of one cuff (Equilibrium), preallocated
};

namespace {

using nlohmann::json;

double number(const json &j, const char *key, const std::string &where) {
  const auto found = j.find(key);
  if (found == j.end() || !found->is_number()) {
    throw std::invalid_argument("the arm_weight file has no number " + where + "." + key);
  }
  const double value = found->get<double>();
  if (!std::isfinite(value)) {
    throw std::invalid_argument("the arm_weight file's " + where + "." + key + " is not finite");
  }
  return value;
}

std::array<SegmentLoad, 2> read_loads(const json &p, ArmMethod method) {
  std::array<SegmentLoad, 2> loads{};
  const json support = p.value("support", json::object());
  for (int s = 0; s < 2; ++s) {
    const std::string segment = kSegments[s];
    SegmentLoad &load = loads[static_cast<std::size_t>(s)];
    if (support.is_object() && support.contains(segment)) {
      load.support = number(support, segment.c_str(), "support");
      if (load.support < 0.0 || load.support > 1.0) {
        throw std::invalid_argument("support levels must be in [0, 1], got " +
                                    std::to_string(load.support) + " for " + segment);
      }
    }
    if (method == ArmMethod::equilibrium) {
      const json forces = p.value("support_N", json::object());
      if (!forces.is_object() || !forces.contains(segment)) {
        throw std::invalid_argument("the arm_weight file has no support_N for " + segment);
      }
      load.support_N = number(forces, segment.c_str(), "support_N");
      if (load.support_N < 0) {
        throw std::invalid_argument("support_N." + segment + " = " + shortest(load.support_N) +
                                    ": a support force must be >= 0 N (upward)");
      }
      continue;
    }
    const json segments = p.value("segments", json::object());
    if (!segments.is_object() || !segments.contains(segment)) {
      throw std::invalid_argument("the arm_weight file has no segments." + segment);
    }
    const json &seg = segments[segment];
    load.mass_kg = number(seg, "mass_kg", "segments." + segment);
    if (load.mass_kg < 0) {
      throw std::invalid_argument("segments." + segment + ".mass_kg = " + shortest(load.mass_kg) +
                                  ": a segment's mass must be >= 0 kg");
    }
    const auto com = seg.find("com_cuff_m");
    if (com == seg.end() || !com->is_array() || com->size() != 3) {
      throw std::invalid_argument("segments." + segment + ".com_cuff_m must hold 3 numbers [m]");
    }
    for (std::size_t k = 0; k < 3; ++k) {
      if (!(*com)[k].is_number()) {
        throw std::invalid_argument("segments." + segment + ".com_cuff_m must hold 3 numbers");
      }
      load.com_cuff_m[k] = (*com)[k].get<double>();
    }
  }
  return loads;
}

ArmMethod read_method(const json &p) {
  const std::string method = p.value("method", std::string());
  if (method == "average") return ArmMethod::average;
  if (method == "full") return ArmMethod::full;
  if (method == "equilibrium") return ArmMethod::equilibrium;
  throw std::invalid_argument("unknown arm_weight method '" + method +
                              "'; expected average, full or equilibrium");
}

std::string strip(const std::string &text) {
  const auto begin = text.find_first_not_of(" \t\r");
  if (begin == std::string::npos) return std::string();
  const auto end = text.find_last_not_of(" \t\r");
  return text.substr(begin, end - begin + 1);
}

// urdfdom reports through console_bridge, which prints to stderr by default: while a URDF is
// parsed, its lines are kept (the first error goes into armweight's one-line message) and
// nothing is printed. console_bridge's handler is process-wide: the previous one is restored
// on the way out, whatever happens (construction only, never on a control path).
class UrdfMessages final : public console_bridge::OutputHandler {
 public:
  UrdfMessages() { console_bridge::useOutputHandler(this); }
  ~UrdfMessages() override { console_bridge::restorePreviousOutputHandler(); }
  UrdfMessages(const UrdfMessages &) = delete;
  UrdfMessages &operator=(const UrdfMessages &) = delete;
  void log(const std::string &text, console_bridge::LogLevel level, const char *, int) override {
    if (first_error.empty() && level >= console_bridge::CONSOLE_BRIDGE_LOG_ERROR) {
      first_error = text.substr(0, text.find('\n'));
    }
  }
  std::string first_error;
};

// The robot of a URDF file, with a one-line error for a file Pinocchio cannot read.
void load_urdf(const std::string &urdf_path, pinocchio::Model &model) {
  std::string why;
  {
    UrdfMessages messages;
    try {
      pinocchio::urdf::buildModel(urdf_path, model);
    } catch (const std::exception &e) {
      why = e.what();
      why = why.substr(0, why.find('\n'));
      if (!messages.first_error.empty()) why += ": " + messages.first_error;
    }
  }
  if (!why.empty()) {
    throw ArmFileError(ArmFileError::File::urdf, urdf_path + ": not a readable URDF (" + why + ")");
  }
  if (model.nq != model.nv) {
    throw ArmFileError(ArmFileError::File::urdf,
                       urdf_path + ": only revolute and prismatic joints are supported");
  }
}

}  // namespace

ArmModel::ArmModel(const std::string &urdf_path, const std::array<std::string, 2> &cuff_frames,
                   const std::string &arm_json)
    : impl_(std::make_unique<ArmModelImpl>()) {
  try {
    json p;
    try {
      p = json::parse(arm_json);
    } catch (const json::exception &) {
      throw std::invalid_argument("not a JSON 'arm_weight' file");
    }
    if (!p.is_object() || p.value("kind", std::string()) != "arm_weight") {
      throw std::invalid_argument(
          "not an 'arm_weight' parameter file (its kind is not arm_weight)");
    }
    const auto version = p.find("schema_version");
    if (version != p.end() && !(version->is_number_integer() && version->get<long>() == 1)) {
      throw std::invalid_argument("schema_version " + version->dump() +
                                  " is not readable by this armweight (reads 1); upgrade "
                                  "armweight");
    }
    impl_->method = read_method(p);
    impl_->loads = read_loads(p, impl_->method);
  } catch (const ArmFileError &) {
    throw;
  } catch (const std::invalid_argument &e) {
    throw ArmFileError(ArmFileError::File::arm, e.what());
  }
  load_urdf(urdf_path, impl_->model);
  for (std::size_t s = 0; s < 2; ++s) {
    if (!impl_->model.existFrame(cuff_frames[s])) {
      throw ArmFileError(ArmFileError::File::device,
                         std::string("[cuffs] ") + kSegments[s] + " = '" + cuff_frames[s] +
                             "' is not a frame of " + urdf_path + "; name one of its frames");
    }
    impl_->cuffs[s] = impl_->model.getFrameId(cuff_frames[s]);
  }
}

ArmModel::~ArmModel() = default;
ArmModel::ArmModel(ArmModel &&) noexcept = default;
ArmModel &ArmModel::operator=(ArmModel &&) noexcept = default;
int ArmModel::nq() const noexcept { return impl_->model.nq; }
double ArmModel::effort_limit(int j) const noexcept { return impl_->model.effortLimit[j]; }
double ArmModel::lower_limit(int j) const noexcept { return impl_->model.lowerPositionLimit[j]; }
double ArmModel::upper_limit(int j) const noexcept { return impl_->model.upperPositionLimit[j]; }
ArmMethod ArmModel::method() const noexcept { return impl_->method; }
const SegmentLoad &ArmModel::load(int segment) const noexcept {
  return impl_->loads[static_cast<std::size_t>(segment)];
}

ArmData::ArmData(const ArmModel &model)
    : impl_(std::make_unique<ArmDataImpl>(model.impl().model)) {}
ArmData::~ArmData() = default;
ArmData::ArmData(ArmData &&) noexcept = default;
ArmData &ArmData::operator=(ArmData &&) noexcept = default;

namespace {

// The kinematics both torques need at q: false (and nothing computed) for a non-finite q.
bool cuff_kinematics(const ArmModelImpl &m, ArmDataImpl &d, const double *q) noexcept {
  bool finite = true;
  for (Eigen::Index k = 0; k < m.model.nq; ++k) {
    d.q[k] = q[k];
    finite = finite && std::isfinite(q[k]);
  }
  d.tau.setZero();
  if (finite) {
    pinocchio::computeJointJacobians(m.model, d.data, d.q);
    pinocchio::updateFramePlacements(m.model, d.data);
  }
  return finite;
}

}  // namespace

void arm_and_cuff_torque(const ArmModel &model, ArmData &data, const double *q,
                         const double *wrenches, double *tau_arm, double *tau_cuff) noexcept {
  const ArmModelImpl &m = model.impl();
  ArmDataImpl &d = data.impl();
  const Eigen::Index nq = m.model.nq;
  // Both outputs accumulate in place (maps of the caller's arrays: no allocation).
  Eigen::Map<Eigen::VectorXd> arm(tau_arm, tau_arm ? nq : 0);
  Eigen::Map<Eigen::VectorXd> cuff(tau_cuff, tau_cuff ? nq : 0);
  arm.setZero();
  cuff.setZero();
  if (!cuff_kinematics(m, d, q)) return;
  for (std::size_t s = 0; s < 2; ++s) {
    d.J.setZero();
    pinocchio::getFrameJacobian(m.model, d.data, m.cuffs[s], pinocchio::LOCAL, d.J);
    if (tau_cuff != nullptr) {
      const Eigen::Map<const Eigen::Matrix<double, 6, 1>> wrench(wrenches + 6 * s);
      cuff.noalias() += d.J.transpose() * wrench;  // J(6)
    }
    if (tau_arm == nullptr) continue;
    const SegmentLoad &load = m.loads[s];
    const Eigen::Matrix3d &R = d.data.oMf[m.cuffs[s]].rotation();
    if (m.method == ArmMethod::equilibrium) {
      // J(5): a vertical force at the cuff; row z of the base-aligned linear Jacobian.
      // Into preallocated scratch: the product of a fixed row and a dynamic block would
      // otherwise be a heap temporary.
      const Eigen::RowVector3d up = R.row(2);
      d.up_row.noalias() = up * d.J.topRows<3>();
      arm.noalias() += (load.support * load.support_N) * d.up_row.transpose();
      continue;
    }
    // J(1)-J(2): the segment's weight wrench at its cuff, in the cuff frame.
    const Eigen::Vector3d force = R.transpose() * (load.mass_kg * m.gravity);
    const Eigen::Vector3d r(load.com_cuff_m[0], load.com_cuff_m[1], load.com_cuff_m[2]);
    Eigen::Matrix<double, 6, 1> wrench;
    wrench << force, r.cross(force);
    wrench *= load.support;
    arm.noalias() -= d.J.transpose() * wrench;  // a product straight into the caller's array
  }
}

void arm_torque(const ArmModel &model, ArmData &data, const double *q, double *tau) noexcept {
  arm_and_cuff_torque(model, data, q, nullptr, tau, nullptr);
}

void cuff_torque(const ArmModel &model, ArmData &data, const double *q, const double *wrenches,
                 double *tau) noexcept {
  arm_and_cuff_torque(model, data, q, wrenches, nullptr, tau);
}

std::array<std::string, 2> read_device_cuffs(const std::string &toml_text) {
  std::array<std::string, 2> cuffs;
  std::istringstream lines(toml_text);
  std::string line, table;
  while (std::getline(lines, line)) {
    const auto hash = line.find('#');
    line = strip(hash == std::string::npos ? line : line.substr(0, hash));
    if (line.empty()) continue;
    if (line.front() == '[') {
      table = strip(line.substr(1, line.find(']') - 1));
      continue;
    }
    if (table != "cuffs") continue;
    const auto eq = line.find('=');
    if (eq == std::string::npos) {
      throw std::invalid_argument("device file: a line of [cuffs] is not segment = \"frame\"");
    }
    const std::string key = strip(line.substr(0, eq));
    std::string value = strip(line.substr(eq + 1));
    if (value.size() < 2 || value.front() != '"' || value.back() != '"') {
      throw std::invalid_argument("device file: [cuffs] " + key + " must be a quoted frame name");
    }
    value = value.substr(1, value.size() - 2);
    for (std::size_t s = 0; s < 2; ++s) {
      if (key == kSegments[s]) cuffs[s] = value;
    }
  }
  for (std::size_t s = 0; s < 2; ++s) {
    if (cuffs[s].empty()) {
      throw std::invalid_argument(std::string("device file: [cuffs] must name a frame for ") +
                                  kSegments[s]);
    }
  }
  return cuffs;
}

struct RobotGravityImpl {
  pinocchio::Model model;
  std::unique_ptr<pinocchio::Data> data;
  Eigen::VectorXd q;
};

RobotGravity::RobotGravity(const std::string &urdf_path, const std::array<double, 3> &gravity)
    : impl_(std::make_unique<RobotGravityImpl>()) {
  load_urdf(urdf_path, impl_->model);
  impl_->model.gravity.linear(Eigen::Vector3d(gravity[0], gravity[1], gravity[2]));
  impl_->data = std::make_unique<pinocchio::Data>(impl_->model);
  impl_->q = Eigen::VectorXd::Zero(impl_->model.nq);
}

RobotGravity::~RobotGravity() = default;
RobotGravity::RobotGravity(RobotGravity &&) noexcept = default;
RobotGravity &RobotGravity::operator=(RobotGravity &&) noexcept = default;

int RobotGravity::nq() const noexcept { return impl_->model.nq; }

void RobotGravity::torque(const double *q, double *tau) noexcept {
  const int n = impl_->model.nq;
  for (int j = 0; j < n; ++j) impl_->q[j] = q[j];
  const Eigen::VectorXd &g = pinocchio::computeGeneralizedGravity(impl_->model, *impl_->data,
                                                                  impl_->q);
  for (int j = 0; j < n; ++j) tau[j] = g[j];
}

}  // namespace armweight
