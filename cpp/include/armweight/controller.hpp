// armweight native core: what runs each control period, as the loops see it.
//
// One interface for every loop that drives a device: the simulator's closed loop
// (armweight::sim::Loop, which calls it sim::Law) and the session host (armweight::host::Host).
// A controller computes the motor torques from the measured state once per period; step() and
// everything else here is noexcept and allocates nothing. Construction may throw.
#ifndef ARMWEIGHT_CONTROLLER_HPP
#define ARMWEIGHT_CONTROLLER_HPP

#include <limits>

namespace armweight {

//! A law of a device's joints, stepped once per control period.
class Controller {
 public:
  virtual ~Controller() = default;
  //! Joints the controller drives.
  virtual int joints() const noexcept = 0;
  //! Force channels it reads.
  virtual int forces() const noexcept { return 0; }
  //! Motor torques [N m] from the measured q [rad], dq [rad/s], force channels, period dt [s].
  virtual void step(const double *q, const double *dq, const double *force, double dt,
                    double *tau) noexcept = 0;
  virtual void reset() noexcept {}
  //! 0 normal, 1 holding, 2 fallback (ForceLaw's modes); 0 for laws without modes.
  virtual int mode() const noexcept { return 0; }
  //! The law clipped its torque in the last step.
  virtual bool saturated() const noexcept { return false; }
  //! The law's target force F^ of the last step [N]; NaN for laws without one.
  virtual double force_target() const noexcept {
    return std::numeric_limits<double>::quiet_NaN();
  }
  //! The host asked the loop to stop (a callback failed); the loop ends the stretch.
  virtual bool failed() const noexcept { return false; }
  //! A position mode's reference for the next step: q_ref [rad] and dq_ref [rad/s], one per
  //! joint. Returns false for a controller without one (a law), which ignores it.
  virtual bool set_reference(const double * /*q_ref*/, const double * /*dq_ref*/) noexcept {
    return false;
  }
};

}  // namespace armweight

#endif  // ARMWEIGHT_CONTROLLER_HPP
