// libFuzzer target: any bytes as a scenario file. The loader must either accept them or
// throw InputError (located message); anything else (a crash, another exception, a hang)
// is a bug.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "dcoupling/scenario/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const auto scenario =
        dcoupling::scenario::parse_scenario(dcoupling::scenario::load_yaml_text(text, "fuzz.yaml"));
    (void)scenario;
  } catch (const dcoupling::io::InputError&) {
    // expected for bad input
  } catch (const std::exception& e) {
    std::fprintf(stderr, "unexpected exception: %s\n", e.what());
    std::abort();
  }
  return 0;
}
