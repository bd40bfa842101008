// Counts every heap allocation of a test program while `counting` is set: the real-time path
// must make none. It counts malloc itself, not only operator new (Eigen allocates with
// malloc), in every library of the process (Pinocchio's and MuJoCo's included):
// - under AddressSanitizer, through its allocation hooks (every malloc, calloc, realloc,
//   aligned allocation and operator new runs them);
// - otherwise, by interposing malloc, calloc, realloc and the aligned allocators over glibc's.
// Included once, by each test program's main file.
#ifndef ARMWEIGHT_TESTS_COUNTING_ALLOC_HPP
#define ARMWEIGHT_TESTS_COUNTING_ALLOC_HPP

#include <cstddef>
#include <cstdlib>

static volatile bool counting = false;
static volatile long allocations = 0;

#if defined(__SANITIZE_ADDRESS__)
// From <sanitizer/allocator_interface.h>, which not every compiler installation ships: the
// function is part of the sanitizer runtime's public interface.
extern "C" int __sanitizer_install_malloc_and_free_hooks(
    void (*malloc_hook)(const volatile void *, std::size_t),
    void (*free_hook)(const volatile void *));

namespace counting_alloc {
inline void on_malloc(const volatile void *, std::size_t) {
  if (counting) allocations = allocations + 1;
}
inline void on_free(const volatile void *) {}
// Installed before main: a static object's constructor.
struct Install {
  Install() {
    if (__sanitizer_install_malloc_and_free_hooks(on_malloc, on_free) == 0) std::abort();
  }
};
static const Install install;
}  // namespace counting_alloc

#else
extern "C" {
void *__libc_malloc(std::size_t);
void *__libc_calloc(std::size_t, std::size_t);
void *__libc_realloc(void *, std::size_t);
void *__libc_memalign(std::size_t, std::size_t);

void *malloc(std::size_t size) {
  if (counting) allocations = allocations + 1;
  return __libc_malloc(size);
}
void *calloc(std::size_t n, std::size_t size) {
  if (counting) allocations = allocations + 1;
  return __libc_calloc(n, size);
}
void *realloc(void *p, std::size_t size) {
  if (counting) allocations = allocations + 1;
  return __libc_realloc(p, size);
}
void *aligned_alloc(std::size_t alignment, std::size_t size) {
  if (counting) allocations = allocations + 1;
  return __libc_memalign(alignment, size);
}
void *memalign(std::size_t alignment, std::size_t size) {
  if (counting) allocations = allocations + 1;
  return __libc_memalign(alignment, size);
}
int posix_memalign(void **out, std::size_t alignment, std::size_t size) {
  if (counting) allocations = allocations + 1;
  *out = __libc_memalign(alignment, size);
  return *out ? 0 : 12;  // ENOMEM
}
}
#endif

#endif  // ARMWEIGHT_TESTS_COUNTING_ALLOC_HPP
