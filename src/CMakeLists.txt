# Core library: Eigen only. Knows nothing of files, the command line or plots.
add_library(dcoupling
  estimation/pair_set.cpp
  estimation/distance_coupled_estimator.cpp
  geometry/transform.cpp
  control/homing_controller.cpp
  analysis/homing_prediction.cpp
  sim/measurement.cpp
  sim/simulation_options.cpp
  sim/homing_simulation.cpp
)
add_library(dcoupling::dcoupling ALIAS dcoupling)
target_compile_features(dcoupling PUBLIC cxx_std_20)
target_include_directories(dcoupling PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(dcoupling PUBLIC Eigen3::Eigen PRIVATE dcoupling_warnings)
set_target_properties(dcoupling PROPERTIES POSITION_INDEPENDENT_CODE ON)

install(TARGETS dcoupling dcoupling_warnings EXPORT dcouplingTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
