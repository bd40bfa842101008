// armweight native core: the compensation torque of J's three methods on a URDF robot.
//
// Pinocchio's habit: an immutable ArmModel (the robot, its cuff frames and the fitted arm,
// from files, at construction) and a per-loop ArmData (all scratch memory, allocated once);
// arm_torque(model, data, q, tau) allocates nothing and throws nothing.
#ifndef ARMWEIGHT_ARM_HPP
#define ARMWEIGHT_ARM_HPP

#include <array>
#include <memory>
#include <string>

namespace armweight {

//! The arm segments, in the order of every per-segment array.
constexpr const char *kSegments[2] = {"upper_arm", "forearm"};

//! J's methods: point masses carried by the cuffs (Average, Full; J(1)-J(4)) or one vertical
//! support force per cuff (Equilibrium; J(5)).
enum class ArmMethod { average = 0, full = 1, equilibrium = 2 };

//! What an arm_weight file says of one segment.
struct SegmentLoad {
  double mass_kg = 0.0;                    //!< Average, Full: mass [kg]
  std::array<double, 3> com_cuff_m{};      //!< Average, Full: CoM in the cuff frame [m]
  double support_N = 0.0;                  //!< Equilibrium: vertical support force [N]
  double support = 1.0;                    //!< support level in [0, 1]
};

struct ArmModelImpl;
struct ArmDataImpl;

//! The robot (URDF), its two cuff frames and the fitted arm. Immutable after construction.
class ArmModel {
 public:
  //! urdf_path: the robot; cuff_frames: the URDF frames of the upper-arm and forearm cuffs;
  //! arm_json: the text of an arm_weight file. Throws std::invalid_argument (one line).
  ArmModel(const std::string &urdf_path, const std::array<std::string, 2> &cuff_frames,
           const std::string &arm_json);
  ~ArmModel();
  ArmModel(ArmModel &&) noexcept;
  ArmModel &operator=(ArmModel &&) noexcept;

  int nq() const noexcept;
  ArmMethod method() const noexcept;
  const SegmentLoad &load(int segment) const noexcept;
  const ArmModelImpl &impl() const noexcept { return *impl_; }

 private:
  std::unique_ptr<ArmModelImpl> impl_;
};

//! Scratch memory for arm_torque: one per control loop (never shared between threads).
class ArmData {
 public:
  explicit ArmData(const ArmModel &model);
  ~ArmData();
  ArmData(ArmData &&) noexcept;
  ArmData &operator=(ArmData &&) noexcept;
  ArmDataImpl &impl() noexcept { return *impl_; }

 private:
  std::unique_ptr<ArmDataImpl> impl_;
};

//! Joint torques [N m] that carry the arm at q [rad] (model.nq() values each), J(2)/J(4)/J(5):
//! Average and Full: tau = -sum_c s_c J_c^T [f_c; r_c x f_c] with f_c = R_c^T m_c g;
//! Equilibrium: tau = sum_c s_c F_c (e_z^T R_c J_c,lin). A non-finite q gives zero torques.
void arm_torque(const ArmModel &model, ArmData &data, const double *q, double *tau) noexcept;

struct RobotGravityImpl;

//! The gravity torque of the robot's own links, tau = g(q) (Pinocchio's
//! computeGeneralizedGravity on the URDF): what a device's gravity compensation adds.
class RobotGravity {
 public:
  //! Throws std::invalid_argument (one line) for a URDF that cannot be read.
  RobotGravity(const std::string &urdf_path, const std::array<double, 3> &gravity);
  ~RobotGravity();
  RobotGravity(RobotGravity &&) noexcept;
  RobotGravity &operator=(RobotGravity &&) noexcept;
  int nq() const noexcept;
  //! nq joint torques [N m] at q [rad]; allocates nothing (its scratch memory is its own: one
  //! object per loop).
  void torque(const double *q, double *tau) noexcept;

 private:
  std::unique_ptr<RobotGravityImpl> impl_;
};

//! The cuff frames of a device file (the TOML subset armweight's device files use: a [cuffs]
//! table of segment = "frame" lines). Throws std::invalid_argument (one line).
std::array<std::string, 2> read_device_cuffs(const std::string &toml_text);

}  // namespace armweight

#endif  // ARMWEIGHT_ARM_HPP
