find_package(GTest REQUIRED)
include(GoogleTest)

add_library(dcoupling_test_support STATIC support/eigen_testing.cpp)
target_include_directories(dcoupling_test_support PUBLIC support)
target_link_libraries(dcoupling_test_support PUBLIC dcoupling::dcoupling GTest::gtest)

# Every tests/unit/*.cpp joins one binary; each TEST is its own ctest entry.
file(GLOB DCOUPLING_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp)
add_executable(dcoupling_unit_tests ${DCOUPLING_UNIT_TESTS})
target_link_libraries(dcoupling_unit_tests PRIVATE dcoupling_test_support GTest::gtest_main dcoupling_warnings)
target_compile_definitions(dcoupling_unit_tests PRIVATE
  DCOUPLING_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
gtest_discover_tests(dcoupling_unit_tests DISCOVERY_TIMEOUT 60)
