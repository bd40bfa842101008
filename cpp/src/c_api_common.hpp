// What both halves of the C ABI share (c_api_law.cpp, c_api_arm.cpp): the error boundary and the
// reading of files. Internal: not installed.
#ifndef ARMWEIGHT_C_API_COMMON_HPP
#define ARMWEIGHT_C_API_COMMON_HPP

#include <cstddef>
#include <cstdio>
#include <exception>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace armweight::c_api {

inline void write_error(char *err, size_t err_len, const std::string &message) {
  if (err == nullptr || err_len == 0) return;
  std::snprintf(err, err_len, "%s", message.c_str());
}

inline std::string read_file(const char *path, const char *what) {
  if (path == nullptr) return std::string();
  std::ifstream file(path, std::ios::binary);
  if (!file) {
    throw std::invalid_argument(std::string(path) + ": cannot read the " + what +
                                " file; check the path");
  }
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

// "path: message", keeping the message one line.
inline std::string in_file(const char *path, const std::string &message) {
  return path ? std::string(path) + ": " + message : message;
}

// The C boundary: what `make` builds, or NULL with the exception's message in err.
template <class Make>
auto created(char *err, size_t err_len, Make make) noexcept -> decltype(make()) {
  try {
    return make();
  } catch (const std::exception &e) {
    write_error(err, err_len, e.what());
  } catch (...) {
    write_error(err, err_len, "unknown error");
  }
  return nullptr;
}

}  // namespace armweight::c_api

#endif  // ARMWEIGHT_C_API_COMMON_HPP
