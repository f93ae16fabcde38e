# Core library: Eigen only. Knows nothing of files, the command line or plots.
add_library(dcoupling
  estimation/pair_set.cpp
  estimation/distance_coupled_estimator.cpp
  estimation/range_subset_estimator.cpp
  geometry/transform.cpp
  geometry/kabsch.cpp
  geometry/distance_error.cpp
  control/homing_controller.cpp
  control/formation_controller.cpp
  control/gradient_formation.cpp
  control/formation_laws.cpp
  analysis/stability.cpp
  analysis/homing_prediction.cpp
  analysis/formation_linearization.cpp
  analysis/sampled_loop.cpp
  control/agent_model.cpp
  control/barrier_filter.cpp
  sim/measurement.cpp
  sim/simulation_options.cpp
  sim/homing_simulation.cpp
  sim/homing_scenario.cpp
  sim/safety.cpp
  studies/sweep.cpp
  studies/sweep_schedule.cpp
  studies/formation_prediction.cpp
  localization/anchor_geometry.cpp
  localization/anchor_subset.cpp
  localization/range_localizer.cpp
  localization/range_bias.cpp
  localization/range_tracker.cpp
  localization/rigid_body_tracker.cpp
  localization/tdoa_localizer.cpp
  localization/measurement_simulator.cpp
  localization/error_statistics.cpp
  localization/locate_request.cpp
  localization/locate_pipeline.cpp
  localization/calibration.cpp
  sim/formation_simulation.cpp
  sim/formation_scenario.cpp
)
add_library(dcoupling::dcoupling ALIAS dcoupling)
# The range noise's AVX-512 lanes and the bodies' avx512f clones must round as the scalar
# loops do: no fused multiply-add.
set_source_files_properties(sim/measurement.cpp control/agent_model.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
# GCC 12 -O2 reports Eigen's packet loads on vectors of at most 3 rows (Matrix<double, Dynamic,
# 1, 0, 3, 1>) as out of bounds: a known false positive (the loads are guarded by the size);
# the sanitizer build checks these files for real out-of-bounds reads.
set_source_files_properties(localization/range_tracker.cpp localization/rigid_body_tracker.cpp
                            localization/tdoa_localizer.cpp localization/locate_pipeline.cpp localization/calibration.cpp
                            io/localization_pipeline.cpp io/calibration_pipeline.cpp
                            PROPERTIES COMPILE_OPTIONS "$<$<CXX_COMPILER_ID:GNU>:-Wno-array-bounds>")
target_compile_features(dcoupling PUBLIC cxx_std_20)
target_include_directories(dcoupling PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
find_package(Threads REQUIRED)
target_link_libraries(dcoupling PUBLIC Eigen3::Eigen Threads::Threads PRIVATE $<BUILD_INTERFACE:dcoupling_warnings>)
# Generated header: dcoupling/version.hpp (from project(VERSION)). What a shared library
# exports is cmake/dcoupling.map's (the dcoupling:: namespaces), so no export macros.
configure_file(${PROJECT_SOURCE_DIR}/cmake/version.hpp.in ${PROJECT_BINARY_DIR}/include/dcoupling/version.hpp @ONLY)
dcoupling_package_library(dcoupling COMPONENT core)

# Batched here, before a core-only build stops: a core built alone compiles the same batches.
dcoupling_unity_batches(dcoupling)

# The rest needs yaml-cpp and nlohmann-json; -DDCOUPLING_BUILD_IO=OFF stops at the core.
if(NOT DCOUPLING_BUILD_IO)
  return()
endif()

# File formats and staged output: the core plus nlohmann-json (no yaml: scenarios are above).
find_package(nlohmann_json 3 REQUIRED)
add_library(dcoupling_io
  io/input_error.cpp
  io/output_files.cpp
  io/atomic_file.cpp
  io/interrupt_cleanup.cpp
  io/csv_stream.cpp
  io/anchor_tables.cpp
  io/ranges_reader.cpp
  io/range_table.cpp
  io/epoch_assembler.cpp
  io/localization_pipeline.cpp
  io/calibration_pipeline.cpp
  io/localization_survey.cpp
  io/sweep_checkpoint.cpp
  io/roa_output.cpp
)
add_library(dcoupling::io ALIAS dcoupling_io)
target_link_libraries(dcoupling_io PUBLIC dcoupling nlohmann_json::nlohmann_json
                      PRIVATE $<BUILD_INTERFACE:dcoupling_warnings>)
dcoupling_package_library(dcoupling_io COMPONENT io EXPORT_NAME io)

# Scenario files (yaml-cpp) and the records of their runs: load, override and sweep a scenario;
# trajectory, metrics and summary.json. Each law's and body's keys and summary fields together.
find_package(yaml-cpp REQUIRED)
add_library(dcoupling_scenario
  scenario/yaml_reader.cpp
  scenario/scenario.cpp
  scenario/formation_scenario.cpp
  scenario/formation_law_keys.cpp
  scenario/agent_body_keys.cpp
  scenario/scenario_override.cpp
  scenario/scenario_sweep.cpp
  scenario/homing_output.cpp
  scenario/formation_output.cpp
)
add_library(dcoupling::scenario ALIAS dcoupling_scenario)
target_link_libraries(dcoupling_scenario PUBLIC dcoupling_io yaml-cpp PRIVATE $<BUILD_INTERFACE:dcoupling_warnings>)
dcoupling_package_library(dcoupling_scenario COMPONENT scenario EXPORT_NAME scenario)

# The exported C header (`dcoupling export`) and its emulation. The header's C kernels
# (codegen/*.h), written once: embedded here for the header, compiled as they are by the
# emulation, the tests (tests/unit/test_barrier_kernel.cpp) and the firmware.
set(DCOUPLING_KERNELS_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/codegen_kernels.hpp)
add_custom_command(OUTPUT ${DCOUPLING_KERNELS_HEADER}
  COMMAND ${CMAKE_COMMAND} -D OUTPUT=${DCOUPLING_KERNELS_HEADER} -D NAMESPACE=dcoupling::codegen
          "-D INPUTS=estimator_kernel_source=${CMAKE_CURRENT_SOURCE_DIR}/codegen/estimator.h;barrier_filter_kernel_source=${CMAKE_CURRENT_SOURCE_DIR}/codegen/barrier_filter.h"
          -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/codegen/estimator.h ${CMAKE_CURRENT_SOURCE_DIR}/codegen/barrier_filter.h
          ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  COMMENT "Embedding the header's C kernels (src/codegen/)" VERBATIM)
add_library(dcoupling_codegen codegen/c_header.cpp codegen/body_steps.cpp codegen/c_header_emulation.cpp
            codegen/c_header_export.cpp
            ${DCOUPLING_KERNELS_HEADER})
add_library(dcoupling::codegen ALIAS dcoupling_codegen)
target_include_directories(dcoupling_codegen PRIVATE $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
target_link_libraries(dcoupling_codegen PUBLIC dcoupling_scenario PRIVATE $<BUILD_INTERFACE:dcoupling_warnings>)
dcoupling_package_library(dcoupling_codegen COMPONENT codegen EXPORT_NAME codegen)

# Anchor survey (joint anchors + tag path, robust NLS): its own solver (SurveySolver::schur, the
# default) needs Eigen alone; Ceres' (SurveySolver::ceres) is built in when Ceres is found
# (looked for only with DCOUPLING_BUILD_SURVEY and DCOUPLING_WITH_CERES), so the core stays
# Eigen-only and a build without Ceres still has the survey. Its own component:
# find_package(dcoupling COMPONENTS survey) finds Ceres for it when it was built with Ceres
# (cmake/dcouplingConfig.cmake.in).
set(DCOUPLING_HAVE_CERES OFF)
if(DCOUPLING_BUILD_SURVEY)
  if(DCOUPLING_WITH_CERES)
    find_package(Ceres QUIET)
  endif()
  if(Ceres_FOUND)
    set(DCOUPLING_HAVE_CERES ON)
    add_library(dcoupling_survey localization/anchor_survey.cpp localization/anchor_survey_schur.cpp
                localization/anchor_survey_starts.cpp localization/anchor_survey_ceres.cpp)
    target_link_libraries(dcoupling_survey PRIVATE Ceres::ceres)
    message(STATUS "dcoupling: survey with Ceres ${Ceres_VERSION} (--solver ceres) and its own solver (the default)")
  else()
    add_library(dcoupling_survey localization/anchor_survey.cpp localization/anchor_survey_schur.cpp
                localization/anchor_survey_starts.cpp localization/anchor_survey_no_ceres.cpp)
    message(STATUS "dcoupling: survey without Ceres (DCOUPLING_WITH_CERES=${DCOUPLING_WITH_CERES}): "
                   "its own solver only; --solver ceres is refused (apt-get install libceres-dev)")
  endif()
  add_library(dcoupling::survey ALIAS dcoupling_survey)
  target_link_libraries(dcoupling_survey PUBLIC dcoupling PRIVATE $<BUILD_INTERFACE:dcoupling_warnings>)
  dcoupling_package_library(dcoupling_survey COMPONENT survey EXPORT_NAME survey)
endif()
set(DCOUPLING_HAVE_CERES ${DCOUPLING_HAVE_CERES} PARENT_SCOPE)

# Figures: data + gnuplot script + rendered SVG/PNG.
# And the interactive viewer: viewer/'s page sources embedded as a generated header.
set(DCOUPLING_VIEWER_FILES html=viewer.html css=viewer.css js=viewer.js report_html=report.html report_css=report.css)
set(DCOUPLING_VIEWER_INPUTS "")
set(DCOUPLING_VIEWER_DEPENDS "")
foreach(entry IN LISTS DCOUPLING_VIEWER_FILES)
  string(REGEX REPLACE "=.*" "" name "${entry}")
  string(REGEX REPLACE "^[^=]*=" "" file "${entry}")
  list(APPEND DCOUPLING_VIEWER_INPUTS "viewer_${name}=${PROJECT_SOURCE_DIR}/viewer/${file}")
  list(APPEND DCOUPLING_VIEWER_DEPENDS ${PROJECT_SOURCE_DIR}/viewer/${file})
endforeach()
string(REPLACE "viewer_report_" "report_" DCOUPLING_VIEWER_INPUTS "${DCOUPLING_VIEWER_INPUTS}")
set(DCOUPLING_VIEWER_HEADER ${CMAKE_CURRENT_BINARY_DIR}/generated/view_assets.hpp)
add_custom_command(OUTPUT ${DCOUPLING_VIEWER_HEADER}
  COMMAND ${CMAKE_COMMAND} -D OUTPUT=${DCOUPLING_VIEWER_HEADER} -D NAMESPACE=dcoupling::plot::view_assets
          "-D INPUTS=${DCOUPLING_VIEWER_INPUTS}" -P ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  DEPENDS ${DCOUPLING_VIEWER_DEPENDS} ${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake
  COMMENT "Embedding the viewer's page (viewer/)" VERBATIM)
add_library(dcoupling_plot plot/gnuplot.cpp plot/figures.cpp plot/html_view.cpp plot/report_page.cpp plot/page_encoding.cpp ${DCOUPLING_VIEWER_HEADER})
add_library(dcoupling::plot ALIAS dcoupling_plot)
target_include_directories(dcoupling_plot PRIVATE $<BUILD_INTERFACE:${CMAKE_CURRENT_BINARY_DIR}/generated>)
target_link_libraries(dcoupling_plot PUBLIC dcoupling_io PRIVATE $<BUILD_INTERFACE:dcoupling_warnings>)
dcoupling_package_library(dcoupling_plot COMPONENT plot EXPORT_NAME plot)

# The paper's experiments and the reproduction report (core + io + plot).
# Internal: what `dcoupling reproduce` runs, linked into the program and never installed
# (static whatever BUILD_SHARED_LIBS, so the installed program needs no library of it).
add_library(dcoupling_experiments STATIC
  experiments/reproduce.cpp
  experiments/experiment_support.cpp
  experiments/homing_experiments.cpp
  experiments/formation_experiments.cpp
  experiments/field_support.cpp
  experiments/unicycle_formation_experiment.cpp
  experiments/range_faults_experiment.cpp
  experiments/formation_change_experiment.cpp
  experiments/swap_experiment.cpp
)
add_library(dcoupling::experiments ALIAS dcoupling_experiments)
target_link_libraries(dcoupling_experiments PUBLIC dcoupling_plot dcoupling_scenario PRIVATE $<BUILD_INTERFACE:dcoupling_warnings>)

# The live runtime (dcoupling live / plant, the Python Live): the controller in a robot's
# loop, streamed ranges in and commands out, over the core's controllers and io's formats;
# POSIX sockets and termios (the verbs load the scenario and hand the runtime its problem).
add_library(dcoupling_runtime
  runtime/live_controller.cpp
  runtime/range_lines.cpp
  runtime/live_session.cpp
  runtime/transport.cpp
  runtime/plant.cpp
)
add_library(dcoupling::runtime ALIAS dcoupling_runtime)
target_link_libraries(dcoupling_runtime PUBLIC dcoupling_io PRIVATE $<BUILD_INTERFACE:dcoupling_warnings>)
dcoupling_package_library(dcoupling_runtime COMPONENT runtime EXPORT_NAME runtime)

# ROS 2 topics through Cyclone DDS (`dcoupling live --dds`, runtime/dds_publisher.hpp): built
# when Cyclone DDS is found (AUTO), required (ON) or left out (OFF). The messages' IDL is
# compiled by idlc at build time. A static library for the program and the tests, not installed.
set(DCOUPLING_DDS AUTO CACHE STRING "Build the DDS publisher of dcoupling live: AUTO, ON or OFF")
set_property(CACHE DCOUPLING_DDS PROPERTY STRINGS AUTO ON OFF)
if(DCOUPLING_DDS STREQUAL "ON")
  find_package(CycloneDDS REQUIRED)
elseif(DCOUPLING_DDS STREQUAL "AUTO")
  find_package(CycloneDDS QUIET)
endif()
if(CycloneDDS_FOUND)
  enable_language(C)
  idlc_generate(TARGET dcoupling_ros2_messages FILES ${CMAKE_CURRENT_SOURCE_DIR}/runtime/idl/ros2_messages.idl
                ${CMAKE_CURRENT_SOURCE_DIR}/runtime/idl/range_messages.idl)
  # idlc's C sources compiled on their own (the project's warning flags are C++'s).
  add_library(dcoupling_ros2_types STATIC)
  target_link_libraries(dcoupling_ros2_types PUBLIC CycloneDDS::ddsc PRIVATE dcoupling_ros2_messages)
  target_include_directories(dcoupling_ros2_types PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
  add_library(dcoupling_dds STATIC runtime/dds_publisher.cpp runtime/dds_ranges.cpp)
  target_link_libraries(dcoupling_dds PUBLIC dcoupling_runtime PRIVATE dcoupling_ros2_types
                        $<BUILD_INTERFACE:dcoupling_warnings>)
  target_compile_definitions(dcoupling_dds PUBLIC DCOUPLING_HAVE_DDS)
  # Linked into the program's DDS module (apps/dds) as well as the tests.
  set_target_properties(dcoupling_dds dcoupling_ros2_types PROPERTIES POSITION_INDEPENDENT_CODE ON)
  message(STATUS "dcoupling: DDS publisher on (Cyclone DDS ${CycloneDDS_VERSION})")
else()
  message(STATUS "dcoupling: DDS publisher off (DCOUPLING_DDS=${DCOUPLING_DDS}; Debian: cyclonedds-dev cyclonedds-tools)")
endif()

dcoupling_unity_batches(dcoupling_io dcoupling_scenario dcoupling_codegen dcoupling_survey dcoupling_plot dcoupling_experiments dcoupling_runtime)
