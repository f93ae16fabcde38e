#pragma once
// The InvalidInput a call throws, so a test can assert its structure (field, entries, expected,
// got) instead of matching its text.
#include <gtest/gtest.h>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling::testing {

template <class Call>
InvalidInput thrown_invalid_input(Call&& call) {
  try {
    call();
  } catch (const InvalidInput& e) {
    return e;
  }
  ADD_FAILURE() << "no InvalidInput thrown";
  return InvalidInput("(nothing thrown)", "an InvalidInput");
}

}  // namespace dcoupling::testing
