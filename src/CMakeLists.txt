# Core library: Eigen only. Knows nothing of files, the command line or plots.
add_library(dcoupling
  estimation/pair_set.cpp
  estimation/distance_coupled_estimator.cpp
  geometry/transform.cpp
  geometry/kabsch.cpp
  control/homing_controller.cpp
  control/formation_controller.cpp
  control/gradient_formation.cpp
  analysis/stability.cpp
  analysis/homing_prediction.cpp
  analysis/formation_linearization.cpp
  sim/measurement.cpp
  sim/simulation_options.cpp
  sim/homing_simulation.cpp
  sim/homing_scenario.cpp
  analysis/sweep.cpp
  analysis/sweep_schedule.cpp
  localization/anchor_geometry.cpp
  localization/range_localizer.cpp
  localization/range_bias.cpp
  localization/range_tracker.cpp
  localization/error_statistics.cpp
  sim/formation_simulation.cpp
  sim/formation_scenario.cpp
)
add_library(dcoupling::dcoupling ALIAS dcoupling)
target_compile_features(dcoupling PUBLIC cxx_std_20)
target_include_directories(dcoupling PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
find_package(Threads REQUIRED)
target_link_libraries(dcoupling PUBLIC Eigen3::Eigen Threads::Threads PRIVATE dcoupling_warnings)
set_target_properties(dcoupling PROPERTIES POSITION_INDEPENDENT_CODE ON)

install(TARGETS dcoupling dcoupling_warnings EXPORT dcouplingTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})

# File formats and scenario files: the core plus yaml-cpp and nlohmann-json.
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
add_library(dcoupling_io
  io/input_error.cpp
  io/output_files.cpp
  io/yaml_reader.cpp
  io/scenario.cpp
  io/homing_output.cpp
  io/csv_stream.cpp
  io/localization_csv.cpp
  io/localization_pipeline.cpp
  io/localization_survey.cpp
  io/formation_scenario.cpp
  io/formation_output.cpp
  io/c_header.cpp
  io/sweep_checkpoint.cpp
  io/scenario_sweep.cpp
)
add_library(dcoupling::io ALIAS dcoupling_io)
set_target_properties(dcoupling_io PROPERTIES EXPORT_NAME io POSITION_INDEPENDENT_CODE ON)
target_link_libraries(dcoupling_io PUBLIC dcoupling yaml-cpp nlohmann_json::nlohmann_json PRIVATE dcoupling_warnings)
install(TARGETS dcoupling_io EXPORT dcouplingTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})

# Anchor survey (joint anchors + tag path, robust NLS): the only target that needs Ceres,
# so the core stays Eigen-only. Exported in its own set; find_package(dcoupling COMPONENTS
# survey) finds Ceres for it.
find_package(Ceres REQUIRED)
add_library(dcoupling_survey localization/anchor_survey.cpp)
add_library(dcoupling::survey ALIAS dcoupling_survey)
set_target_properties(dcoupling_survey PROPERTIES EXPORT_NAME survey POSITION_INDEPENDENT_CODE ON)
target_link_libraries(dcoupling_survey PUBLIC dcoupling PRIVATE Ceres::ceres dcoupling_warnings)
install(TARGETS dcoupling_survey EXPORT dcouplingSurveyTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})

# Figures: data + gnuplot script + rendered SVG/PNG.
add_library(dcoupling_plot plot/gnuplot.cpp plot/figures.cpp)
add_library(dcoupling::plot ALIAS dcoupling_plot)
set_target_properties(dcoupling_plot PROPERTIES EXPORT_NAME plot POSITION_INDEPENDENT_CODE ON)
target_link_libraries(dcoupling_plot PUBLIC dcoupling_io PRIVATE dcoupling_warnings)
install(TARGETS dcoupling_plot EXPORT dcouplingTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})

# The paper's experiments and the reproduction report (core + io + plot).
add_library(dcoupling_experiments
  experiments/reproduce.cpp
  experiments/experiment_support.cpp
  experiments/homing_experiments.cpp
  experiments/formation_experiments.cpp
)
add_library(dcoupling::experiments ALIAS dcoupling_experiments)
set_target_properties(dcoupling_experiments PROPERTIES EXPORT_NAME experiments POSITION_INDEPENDENT_CODE ON)
target_link_libraries(dcoupling_experiments PUBLIC dcoupling_plot PRIVATE dcoupling_warnings)
install(TARGETS dcoupling_experiments EXPORT dcouplingTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
