// The session host's ring of rows and its duration histograms; see host.hpp.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "armweight/host.hpp"

namespace armweight::host {
namespace {

// 1 us bins up to 50 ms (host.hpp).
constexpr std::size_t kBins = 50000;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void require(bool condition, const char *message) {
  if (!condition) throw std::invalid_argument(message);
}

}  // namespace

// --- Ring ------------------------------------------------------------------------------------

Ring::Ring(std::size_t rows, std::size_t width) : rows_(rows), width_(width) {
  require(rows >= 16 && width >= 1, "host: the ring needs at least 16 rows of one value");
  data_.assign(rows * width, 0.0);
}

bool Ring::push(const double *row) noexcept {
  const std::uint64_t head = head_.load(std::memory_order_relaxed);
  if (head - tail_.load(std::memory_order_acquire) >= rows_) return false;
  std::memcpy(&data_[(head % rows_) * width_], row, width_ * sizeof(double));
  head_.store(head + 1, std::memory_order_release);
  return true;
}

std::size_t Ring::pop(double *out, std::size_t max_rows) noexcept {
  const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
  const std::uint64_t available = head_.load(std::memory_order_acquire) - tail;
  const std::size_t n = static_cast<std::size_t>(std::min<std::uint64_t>(available, max_rows));
  for (std::size_t k = 0; k < n; ++k) {
    std::memcpy(out + k * width_, &data_[((tail + k) % rows_) * width_], width_ * sizeof(double));
  }
  tail_.store(tail + n, std::memory_order_release);
  return n;
}

// --- Histogram -------------------------------------------------------------------------------

Histogram::Histogram() : bins_(kBins, 0) {}

void Histogram::add(double seconds) noexcept {
  if (!(seconds >= 0.0)) return;
  const double us = seconds * 1e6;
  const std::size_t bin = us >= static_cast<double>(kBins - 1)
                              ? kBins - 1
                              : static_cast<std::size_t>(us);
  ++bins_[bin];
  ++count_;
  max_ = std::max(max_, seconds);
}

double Histogram::quantile(double q) const noexcept {
  if (count_ == 0) return kNaN;
  const double rank = q * static_cast<double>(count_);
  std::uint64_t seen = 0;
  for (std::size_t b = 0; b < kBins; ++b) {
    seen += bins_[b];
    if (static_cast<double>(seen) >= rank && seen > 0) {
      return std::min(static_cast<double>(b + 1) * 1e-6, max_);
    }
  }
  return max_;
}

}  // namespace armweight::host
