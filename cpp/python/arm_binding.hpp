// The Python face of an arm model: the model with its own scratch memory (one per thread, as in
// C), shared by bindings.cpp (armweight._core.ArmModel) and sim_bindings.cpp (the arm loop).
#ifndef ARMWEIGHT_ARM_BINDING_HPP
#define ARMWEIGHT_ARM_BINDING_HPP

#include <array>
#include <string>

#include "armweight/arm.hpp"

struct Arm {
  Arm(const std::string &urdf, const std::array<std::string, 2> &cuffs, const std::string &arm)
      : model(urdf, cuffs, arm), data(model) {}
  armweight::ArmModel model;
  armweight::ArmData data;
};

#endif  // ARMWEIGHT_ARM_BINDING_HPP
