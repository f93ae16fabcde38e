#pragma once
// Counts every global operator new in this test binary (replaced in allocation_counter.cpp).
#include <cstddef>

namespace dcoupling::testing {
std::size_t allocation_count();
}
