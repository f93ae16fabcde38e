# libFuzzer targets (clang): cmake --preset fuzz && cmake --build --preset fuzz --target fuzzers
# Run: build/fuzz/fuzz/fuzz_scenario -max_total_time=60 fuzz/corpus/scenario
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "DCOUPLING_BUILD_FUZZERS needs clang (use the fuzz preset)")
endif()
set(DCOUPLING_FUZZ_FLAGS -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=all)
file(GLOB DCOUPLING_FUZZERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
# `--target fuzzers` builds these and what they link (not the plot and experiments layers).
add_custom_target(fuzzers)
foreach(source ${DCOUPLING_FUZZERS})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  target_compile_options(${name} PRIVATE ${DCOUPLING_FUZZ_FLAGS})
  target_link_options(${name} PRIVATE ${DCOUPLING_FUZZ_FLAGS})
  target_link_libraries(${name} PRIVATE dcoupling::scenario)
  add_dependencies(fuzzers ${name})
endforeach()
