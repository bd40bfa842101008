// The native controller behind a Python object, shared by sim_bindings.cpp (which knows the
// arm controller's binding) and host_bindings.cpp (the session host runs native controllers
// only: its real-time thread never takes the GIL).
#ifndef ARMWEIGHT_PYTHON_CONTROLLERS_HPP
#define ARMWEIGHT_PYTHON_CONTROLLERS_HPP

#include <nanobind/nanobind.h>

#include <memory>

#include "armweight/controller.hpp"

//! A native ForceLaw, a position mode or an arm controller whose support is native: its
//! controller, with `owned` keeping any adapter alive. Throws nb::type_error otherwise (a law
//! written in Python, or an arm controller with a Python support).
armweight::Controller *native_controller(nanobind::handle law,
                                         std::unique_ptr<armweight::Controller> &owned);

#endif  // ARMWEIGHT_PYTHON_CONTROLLERS_HPP
