#pragma once
// Counts malloc-family calls in this test binary (allocation_counter.cpp); operator new and
// Eigen's buffers both end there.
#include <cstddef>

namespace dcoupling::testing {
std::size_t allocation_count();
/// False where counting is impossible (sanitizers own malloc): tests skip then.
bool allocation_counting();
}  // namespace dcoupling::testing
