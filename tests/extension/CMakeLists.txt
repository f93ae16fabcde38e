# A law and a body defined outside the library's sources (toy_law.hpp, toy_body.hpp), run through
# the library's group simulator: the extension points of docs/architecture.md ("Adding a
# formation law", "Adding a body") proven by a target that links only the installed core.
add_executable(dcoupling_extension_tests test_extension.cpp)
target_link_libraries(dcoupling_extension_tests PRIVATE dcoupling::dcoupling GTest::gtest_main dcoupling_warnings)
gtest_discover_tests(dcoupling_extension_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "unit;extension")
