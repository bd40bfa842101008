// Counts the C++ allocations of a test while `counting` is set: the real-time path must make
// none. Included once, by each test program's main file (it replaces operator new).
#ifndef ARMWEIGHT_TESTS_COUNTING_NEW_HPP
#define ARMWEIGHT_TESTS_COUNTING_NEW_HPP

#include <cstdlib>
#include <new>

static bool counting = false;
static long allocations = 0;
void *operator new(std::size_t size) {
  if (counting) ++allocations;
  if (void *p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void *p) noexcept { std::free(p); }
void operator delete(void *p, std::size_t) noexcept { std::free(p); }

#endif  // ARMWEIGHT_TESTS_COUNTING_NEW_HPP
