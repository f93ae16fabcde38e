# One benchmark binary's smoke run (ctest bench.<name>, label bench): it starts, lists its
# benchmarks, and runs the first one briefly. What it checks is that the suite still builds and
# runs, not its figures (those come from bench/run.sh on a quiet machine).
# Run: cmake -D BINARY=<path> -P smoke.cmake
cmake_minimum_required(VERSION 3.25)
include(${CMAKE_CURRENT_LIST_DIR}/../tests/support/run_or_fail.cmake)
run("${BINARY} --benchmark_list_tests" ${BINARY} --benchmark_list_tests=true)
string(REGEX MATCH "^[^\n]+" first "${run_output}")
if(NOT first)
  message(FATAL_ERROR "${BINARY} lists no benchmark")
endif()
string(REGEX REPLACE "([][().*+?^$|\\])" "\\\\\\1" pattern "${first}")
run("${BINARY} ${first}" ${BINARY} "--benchmark_filter=^${pattern}$" --benchmark_min_time=0.01)
if(NOT run_output MATCHES "${pattern}")
  message(FATAL_ERROR "${BINARY}: ran no benchmark named ${first}:\n${run_output}")
endif()
message(STATUS "${first}: ran")
