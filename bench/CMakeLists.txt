# Google Benchmark suite: cmake --preset bench && cmake --build --preset bench
# Each bench_*.cpp is its own binary; bench/run.sh runs them all and writes docs/performance.md.
find_package(benchmark REQUIRED)
file(GLOB DCOUPLING_BENCHES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(source ${DCOUPLING_BENCHES})
  get_filename_component(name ${source} NAME_WE)
  add_executable(dcoupling_${name} ${source})
  target_link_libraries(dcoupling_${name} PRIVATE dcoupling::dcoupling dcoupling_oracles benchmark::benchmark dcoupling_warnings)
  # With the tests (the release preset): each binary's smoke run, so the suite cannot rot unseen.
  if(DCOUPLING_BUILD_TESTS)
    add_test(NAME bench.${name} COMMAND ${CMAKE_COMMAND} -D BINARY=$<TARGET_FILE:dcoupling_${name}>
                                        -P ${CMAKE_CURRENT_SOURCE_DIR}/smoke.cmake)
    set_tests_properties(bench.${name} PROPERTIES LABELS bench)
  endif()
endforeach()
# bench_locate also streams CSV through the io layer.
target_link_libraries(dcoupling_bench_locate PRIVATE dcoupling::io)
# The C++ side of the numpy comparison and the peak-RSS run (bench/peers/compare.py, bench/run.sh).
add_executable(dcoupling_bench_peer_driver peers/peer_driver.cpp)
target_link_libraries(dcoupling_bench_peer_driver PRIVATE dcoupling::dcoupling dcoupling_warnings)
# bench_live runs the live session over UDP loopback (runtime) and reads a scenario (scenario).
target_link_libraries(dcoupling_bench_live PRIVATE dcoupling::runtime dcoupling::scenario)
