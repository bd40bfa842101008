// The simulator's internal helpers, shared by sim.cpp, sim_users.cpp and sim_mujoco.cpp.
#ifndef ARMWEIGHT_SIM_DETAIL_HPP
#define ARMWEIGHT_SIM_DETAIL_HPP

#include <cmath>
#include <cstddef>
#include <limits>
#include <stdexcept>
#include <string>

namespace armweight::sim::detail {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.141592653589793;

// Python's min and max: the first argument unless the second is strictly smaller (larger).
inline double py_min(double a, double b) noexcept { return b < a ? b : a; }
inline double py_max(double a, double b) noexcept { return b > a ? b : a; }

inline void require(bool ok, const std::string &message) {
  if (!ok) throw std::invalid_argument(message);
}

inline bool positive(double value) noexcept { return std::isfinite(value) && value > 0.0; }

inline std::size_t size_of(int n) noexcept { return static_cast<std::size_t>(n); }

}  // namespace armweight::sim::detail

#endif  // ARMWEIGHT_SIM_DETAIL_HPP
