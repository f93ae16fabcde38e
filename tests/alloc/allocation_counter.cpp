// One allocation counter for the whole test binary. Eigen's heap buffers come from
// std::malloc, not operator new, so the malloc family is interposed here (forwarding to
// glibc); operator new lands there too. Under AddressSanitizer, which owns malloc, counting
// is off and allocation_counting() says so.
#include "allocation_counter.hpp"

#include <atomic>
#include <cstddef>

#if defined(__SANITIZE_ADDRESS__)
#define DCOUPLING_COUNT_MALLOC 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(memory_sanitizer)
#define DCOUPLING_COUNT_MALLOC 0
#endif
#endif
#if !defined(DCOUPLING_COUNT_MALLOC) && defined(__GLIBC__)
#define DCOUPLING_COUNT_MALLOC 1
#endif
#if !defined(DCOUPLING_COUNT_MALLOC)
#define DCOUPLING_COUNT_MALLOC 0
#endif

namespace {
std::atomic<std::size_t> g_allocations{0};
}

namespace dcoupling::testing {
std::size_t allocation_count() { return g_allocations.load(std::memory_order_relaxed); }
bool allocation_counting() { return DCOUPLING_COUNT_MALLOC != 0; }
}  // namespace dcoupling::testing

#if DCOUPLING_COUNT_MALLOC
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* pointer, std::size_t size);

void* malloc(std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(count, size);
}
void* realloc(void* pointer, std::size_t size) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(pointer, size);
}
}
#endif
