# Literal implementations of the paper's formulas: the oracles tests compare the library's
# fast forms against, and the baselines benchmarks time them against. Never installed.
add_library(dcoupling_oracles STATIC matrix_form_estimator.cpp literal_formation_controller.cpp)
target_include_directories(dcoupling_oracles PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dcoupling_oracles PUBLIC dcoupling::dcoupling PRIVATE dcoupling_warnings)
