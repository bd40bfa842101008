// What both halves of the C ABI share (c_api_law.cpp, c_api_arm.cpp): the error boundary and the
// reading of files. Internal: not installed.
#ifndef ARMWEIGHT_C_API_COMMON_HPP
#define ARMWEIGHT_C_API_COMMON_HPP

#include <cstddef>
#include <cstdio>
#include <cstring>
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

// A caller's struct_size this library can serve: at least the size of the struct's first
// version (first), at most this library's sizeof (a caller built against a newer header asks
// for fields it cannot honour).
template <class Struct>
bool known_size(size_t size, size_t first) noexcept {
  return size >= first && size <= sizeof(Struct);
}

// A caller's struct over this library's defaults: its struct_size bytes are the caller's.
template <class Struct>
Struct read_struct(const Struct &caller, Struct defaults) noexcept {
  std::memcpy(&defaults, &caller, caller.struct_size);
  defaults.struct_size = sizeof(Struct);
  return defaults;
}

// This library's struct into a caller's, up to the caller's struct_size bytes.
template <class Struct>
void write_struct(const Struct &ours, Struct *caller) noexcept {
  const size_t size = caller->struct_size;
  std::memcpy(caller, &ours, size);
  caller->struct_size = size;
}

// "the struct_size ... " one line for a size known_size refuses.
inline std::string size_error(const char *what, size_t size, size_t first, size_t ours) {
  return std::string(what) + ".struct_size = " + std::to_string(size) + ": this library reads " +
         std::to_string(first) + " to " + std::to_string(ours) +
         " bytes; fill it with the *_default() of the armweight.h you compile against (a "
         "newer header needs a newer library)";
}

}  // namespace armweight::c_api

#endif  // ARMWEIGHT_C_API_COMMON_HPP
