find_package(GTest REQUIRED)
include(GoogleTest)

add_library(dcoupling_test_support STATIC support/eigen_testing.cpp)
target_include_directories(dcoupling_test_support PUBLIC support)
target_link_libraries(dcoupling_test_support PUBLIC dcoupling::dcoupling GTest::gtest)

# Every tests/unit/*.cpp joins one binary; each TEST is its own ctest entry.
file(GLOB DCOUPLING_UNIT_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/unit/*.cpp)
add_executable(dcoupling_unit_tests ${DCOUPLING_UNIT_TESTS})
target_link_libraries(dcoupling_unit_tests PRIVATE dcoupling_test_support dcoupling_oracles dcoupling::io dcoupling::survey dcoupling::runtime GTest::gtest_main dcoupling_warnings)
# DCOUPLING_TEST_CERES: the survey has Ceres' solver (the ceres-only cases skip without it).
if(DCOUPLING_HAVE_CERES)
  set(DCOUPLING_TEST_CERES 1)
else()
  set(DCOUPLING_TEST_CERES 0)
endif()
target_compile_definitions(dcoupling_unit_tests PRIVATE
  DCOUPLING_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# On the survey's test files only, so the other test files keep their flags (and ccache's objects).
set_source_files_properties(unit/test_localization_survey.cpp cli/test_track_survey_cli.cpp PROPERTIES
                            COMPILE_DEFINITIONS DCOUPLING_TEST_CERES=${DCOUPLING_TEST_CERES})
# Unity batches (DCOUPLING_UNITY_BUILD): gtest, Eigen and the library's headers parsed once per
# batch, not once per file. The files of a group define no helper of the same name (a file's
# anonymous namespace is shared with the others of its batch), and one that includes gmock
# comes before any that says `using namespace dcoupling` (dcoupling::testing would hide
# ::testing); a file in no group (a new one, the survey's own flags) is compiled alone. Groups
# of about equal cost (CPU seconds per file, -O3, 2026-12-24), so -j2 keeps both cores busy.
dcoupling_unity_group(dcoupling_unit_tests 0 unit/test_argument_checks.cpp unit/test_estimator.cpp
  unit/test_invalid_input.cpp unit/test_localization_csv.cpp unit/test_measurement.cpp
  unit/test_sampled_convergence.cpp unit/test_theory.cpp)
dcoupling_unity_group(dcoupling_unit_tests 1 unit/test_agent_model.cpp unit/test_cancel.cpp
  unit/test_gradient_formation.cpp unit/test_localization.cpp unit/test_locate_pipeline.cpp
  unit/test_range_faults.cpp unit/test_sweep_schedule.cpp)
dcoupling_unity_group(dcoupling_unit_tests 2 unit/test_sampled_control.cpp
  unit/test_barrier_filter.cpp unit/test_determinism.cpp unit/test_formation_scenario_file.cpp
  unit/test_live_runtime.cpp unit/test_localization_tracking.cpp unit/test_sweep.cpp)
dcoupling_unity_group(dcoupling_unit_tests 3 unit/test_barrier_kernel.cpp unit/test_contracts.cpp
  unit/test_layer_homes.cpp unit/test_localization_rigid_body.cpp unit/test_prediction.cpp
  unit/test_schedule.cpp unit/test_sweep_checkpoint.cpp)
dcoupling_unity_group(dcoupling_unit_tests 4 unit/test_formation_csv_stream.cpp
  unit/test_formation_simulation.cpp unit/test_kabsch.cpp unit/test_localization_pattern.cpp
  unit/test_number_format.cpp unit/test_scenario_override.cpp unit/test_verdicts.cpp)
dcoupling_unity_group(dcoupling_unit_tests 5 unit/test_formation_controller.cpp
  unit/test_formation_linearization.cpp unit/test_homing.cpp unit/test_localization_tdoa.cpp
  unit/test_safety_simulation.cpp unit/test_sin_cos.cpp unit/test_yaml_documents.cpp)
gtest_discover_tests(dcoupling_unit_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# A law and a body from outside the library through its simulator (tests/extension, labels unit + extension).
add_subdirectory(extension)

# Every planted bug of tests/mutants still applies to the tree (read only, ~6 s): a refactor that
# moves a mutant's lines fails here, not silently at the next mutation run.
add_test(NAME mutants.all_apply COMMAND bash ${PROJECT_SOURCE_DIR}/scripts/mutants.sh --check)
set_tests_properties(mutants.all_apply PROPERTIES LABELS cli)

# End-to-end tests that run the real dcoupling binary (tests/cli/*.cpp).
if(TARGET dcoupling_cli)
  file(GLOB DCOUPLING_CLI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*.cpp)
  add_executable(dcoupling_cli_tests ${DCOUPLING_CLI_TESTS})
  target_include_directories(dcoupling_cli_tests PRIVATE cli)
  target_link_libraries(dcoupling_cli_tests PRIVATE dcoupling_test_support dcoupling::io GTest::gtest_main)
  target_compile_definitions(dcoupling_cli_tests PRIVATE
    DCOUPLING_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DCOUPLING_BINARY="$<TARGET_FILE:dcoupling_cli>"
    DCOUPLING_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  add_dependencies(dcoupling_cli_tests dcoupling_cli)
  if(TARGET dcoupling_man)  # the man page, checked by tests/cli/test_onboarding_cli.cpp
    add_dependencies(dcoupling_cli_tests dcoupling_man)
    target_compile_definitions(dcoupling_cli_tests PRIVATE DCOUPLING_MAN_PAGE="$<TARGET_FILE_DIR:dcoupling_cli>/dcoupling.1")
  endif()
  # Unity batches as for the unit tests (cli_harness.cpp and the survey's file alone).
  dcoupling_unity_group(dcoupling_cli_tests 0 cli/test_bad_input_cli.cpp cli/test_interrupts_cli.cpp
    cli/test_onboarding_cli.cpp cli/test_run_cli.cpp cli/test_sampled_convergence_cli.cpp
    cli/test_view_cli.cpp)
  dcoupling_unity_group(dcoupling_cli_tests 1 cli/test_export_cli.cpp cli/test_live_cli.cpp
    cli/test_outputs_cli.cpp cli/test_range_faults_cli.cpp cli/test_schedule_cli.cpp
    cli/test_tdoa_cli.cpp)
  dcoupling_unity_group(dcoupling_cli_tests 2 cli/test_far_target_cli.cpp cli/test_locate_cli.cpp
    cli/test_prediction_cli.cpp cli/test_safety_cli.cpp cli/test_sweep_cli.cpp)
  dcoupling_unity_group(dcoupling_cli_tests 3 cli/test_formation_cli.cpp cli/test_messages_cli.cpp
    cli/test_reproduce_cli.cpp cli/test_sampled_cli.cpp cli/test_sweep_vary_cli.cpp)
  gtest_discover_tests(dcoupling_cli_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS cli)
  # The exported header on an emulated Cortex-M4F (label firmware; skips without the cross tools).
  add_subdirectory(firmware)
  # The bash completion, sourced and driven as bash would (COMP_WORDS, compgen).
  add_test(NAME completion.bash
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_completion.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:dcoupling_cli>)
  set_tests_properties(completion.bash PROPERTIES LABELS cli)
  # The zsh completion under `zsh -f` + compinit; skipped (exit 77) when zsh is not installed.
  add_test(NAME completion.zsh
           COMMAND sh -c "command -v zsh >/dev/null || { echo 'skipped: zsh is not installed (Debian: zsh)'; exit 77; }; exec zsh -f \"$0\" \"$1\" \"$2\""
                   ${CMAKE_CURRENT_SOURCE_DIR}/cli/test_completion.zsh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:dcoupling_cli>)
  set_tests_properties(completion.zsh PROPERTIES LABELS cli SKIP_RETURN_CODE 77)
endif()

# The interactive viewer in headless Chromium (tests/viewer, label viewer): pages of real run
# and sweep folders load offline, draw the agents where they are and follow the slider.
# Skipped (77) without chromium, chromium-driver or python3-selenium.
if(TARGET dcoupling_cli)
  add_test(NAME viewer.browser
           COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/viewer/test_viewer.py
                   $<TARGET_FILE:dcoupling_cli> ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/viewer)
  set_tests_properties(viewer.browser PROPERTIES LABELS viewer SKIP_RETURN_CODE 77 TIMEOUT 180)
endif()

# The program's start loads no optional library: Ceres (the survey's solver module), Cyclone
# DDS (live --dds) and OpenMPI (the transport module) are loaded by the verbs that use them.
if(TARGET dcoupling_cli)
  add_test(NAME program.start_loads_no_solver_or_mpi_library
           COMMAND sh -c "needed=$(readelf -d \"$0\" | grep NEEDED) || exit 1; echo \"$needed\"; ! echo \"$needed\" | grep -E 'ceres|glog|cholmod|spqr|lapack|blas|gfortran|mpi|ddsc'"
                   $<TARGET_FILE:dcoupling_cli>)
  set_tests_properties(program.start_loads_no_solver_or_mpi_library PROPERTIES LABELS cli)
endif()

# find_package(dcoupling) against an installed tree: this build (core + io, then core alone
# with yaml-cpp and nlohmann_json unavailable), and the core alone built as a shared library.
foreach(mode static shared)
  add_test(NAME install.find_package_consumer_${mode}
           COMMAND ${CMAKE_COMMAND} -D MODE=${mode} -D BUILD_DIR=${PROJECT_BINARY_DIR} -D SOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -D WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer_${mode} -D VERSION=${PROJECT_VERSION}
                   -D NM=${CMAKE_NM} -D CONSUMER_CXX_COMPILER=${CMAKE_CXX_COMPILER}
                   "-D CONSUMER_CXX_FLAGS=${CMAKE_CXX_FLAGS}" "-D CONSUMER_LINKER_FLAGS=${CMAKE_EXE_LINKER_FLAGS}"
                   "-D CONSUMER_SHARED_LINKER_FLAGS=${CMAKE_SHARED_LINKER_FLAGS}"
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run_consumer_test.cmake)
  set_tests_properties(install.find_package_consumer_${mode} PROPERTIES LABELS consumer)
endforeach()

# The project configures without Ceres and the survey's no-Ceres back end compiles (a scratch
# configure, one object: a few seconds).
add_test(NAME install.configures_without_ceres
         COMMAND ${CMAKE_COMMAND} -D SOURCE_DIR=${PROJECT_SOURCE_DIR} -D WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/without_ceres
                 -D CXX_COMPILER=${CMAKE_CXX_COMPILER} -D CMAKE_MAKE_PROGRAM=make
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/without_ceres.cmake)
set_tests_properties(install.configures_without_ceres PROPERTIES LABELS consumer)

# Allocation counting: a binary with a replaced global operator new (tests/alloc/*.cpp).
file(GLOB DCOUPLING_ALLOC_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/alloc/*.cpp)
add_executable(dcoupling_alloc_tests ${DCOUPLING_ALLOC_TESTS})
target_link_libraries(dcoupling_alloc_tests PRIVATE dcoupling::dcoupling dcoupling::runtime GTest::gtest_main)
target_include_directories(dcoupling_alloc_tests PRIVATE support extension)
# The tests in one batch; the counter alone (its DCOUPLING_COUNT_MALLOC is not the tests' macro).
dcoupling_unity_group(dcoupling_alloc_tests 0 alloc/test_barrier_no_allocation.cpp alloc/test_formation_no_allocation.cpp
  alloc/test_live_no_allocation.cpp alloc/test_localizer_no_allocation.cpp alloc/test_no_allocation.cpp)
gtest_discover_tests(dcoupling_alloc_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS alloc)

# Distributed and checkpointed sweeps (tests/mpi, label mpi): mpirun -np 2 and 3 when the
# MPI transport is built; those cases skip with a message otherwise.
if(TARGET dcoupling_cli)
  file(GLOB DCOUPLING_MPI_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/mpi/*.cpp)
  add_executable(dcoupling_mpi_tests ${DCOUPLING_MPI_TESTS} cli/cli_harness.cpp)
  target_include_directories(dcoupling_mpi_tests PRIVATE cli)
  target_link_libraries(dcoupling_mpi_tests PRIVATE GTest::gtest_main dcoupling_warnings)
  if(DCOUPLING_HAVE_MPI AND MPIEXEC_EXECUTABLE)
    set(DCOUPLING_TEST_MPI 1)
  else()
    set(DCOUPLING_TEST_MPI 0)
  endif()
  target_compile_definitions(dcoupling_mpi_tests PRIVATE
    DCOUPLING_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    DCOUPLING_BINARY="$<TARGET_FILE:dcoupling_cli>"
    DCOUPLING_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
    DCOUPLING_TEST_MPI=${DCOUPLING_TEST_MPI}
    DCOUPLING_MPIEXEC="${MPIEXEC_EXECUTABLE}")
  add_dependencies(dcoupling_mpi_tests dcoupling_cli)
  # The program again with a rank that fails on request (tests/mpi/fault_injection), beside
  # the real one so it loads the same MPI module; never installed.
  add_executable(dcoupling_fault_injection mpi/fault_injection/rank_faults.cpp)
  target_link_libraries(dcoupling_fault_injection PRIVATE dcoupling_cli_verbs dcoupling_warnings)
  set_target_properties(dcoupling_fault_injection PROPERTIES RUNTIME_OUTPUT_DIRECTORY $<TARGET_FILE_DIR:dcoupling_cli>)
  target_compile_definitions(dcoupling_mpi_tests PRIVATE
    DCOUPLING_FAULT_BINARY="$<TARGET_FILE:dcoupling_fault_injection>")
  add_dependencies(dcoupling_mpi_tests dcoupling_fault_injection)
  gtest_discover_tests(dcoupling_mpi_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS mpi TIMEOUT 600)
endif()

# The Python package's pytest suite (tests/python/, label `python`) when the package is built.
if(TARGET dcoupling_python)
  add_subdirectory(python)
endif()

# Include direction between layers (docs/architecture.md): the real tree passes, and a tree
# with a prediction that includes sim/ must fail (so the check itself can fail).
add_test(NAME layers.include_direction
         COMMAND ${CMAKE_COMMAND} -D ROOT=${PROJECT_SOURCE_DIR} -P ${CMAKE_CURRENT_SOURCE_DIR}/layers/check_layers.cmake)
add_test(NAME layers.rejects_upward_include
         COMMAND ${CMAKE_COMMAND} -D ROOT=${CMAKE_CURRENT_SOURCE_DIR}/layers/bad_tree -P ${CMAKE_CURRENT_SOURCE_DIR}/layers/check_layers.cmake)
set_tests_properties(layers.rejects_upward_include PROPERTIES
  PASS_REGULAR_EXPRESSION "analysis/ may not include sim/")
# ... and a tree whose installed header includes a detail/ header (not installed) must fail.
add_test(NAME layers.rejects_installed_detail_include
         COMMAND ${CMAKE_COMMAND} -D ROOT=${CMAKE_CURRENT_SOURCE_DIR}/layers/bad_detail_tree -P ${CMAKE_CURRENT_SOURCE_DIR}/layers/check_layers.cmake)
set_tests_properties(layers.rejects_installed_detail_include PROPERTIES
  PASS_REGULAR_EXPRESSION "an installed header includes a detail/ header")
set_tests_properties(layers.include_direction layers.rejects_upward_include layers.rejects_installed_detail_include
  PROPERTIES LABELS unit)

# The longest cases start first, also in a fresh build folder (a long one started last would
# leave a core idle at the end): COST for the discovered gtest cases in test_costs.cmake
# (included by ctest after their discovery), for the others here. Seconds, 2026-12-24.
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${CMAKE_CURRENT_SOURCE_DIR}/test_costs.cmake)
set_tests_properties(install.find_package_consumer_shared PROPERTIES COST 60)
set_tests_properties(mutants.all_apply PROPERTIES COST 23)
if(TARGET dcoupling_cli)
  set_tests_properties(completion.bash PROPERTIES COST 24)
  set_tests_properties(completion.zsh PROPERTIES COST 11)
  set_tests_properties(viewer.browser PROPERTIES COST 8)
endif()
set_tests_properties(install.find_package_consumer_static PROPERTIES COST 8)

# DDS (dcoupling live --dds): a Cyclone DDS subscriber in the test; every test pinned to
# loopback through CYCLONEDDS_URI (tests/dds/cyclonedds-loopback.xml). Label dds.
if(TARGET dcoupling_dds)
  add_executable(dcoupling_dds_tests dds/test_dds.cpp)
  target_link_libraries(dcoupling_dds_tests PRIVATE dcoupling_dds dcoupling_ros2_types GTest::gtest_main)
  target_compile_definitions(dcoupling_dds_tests PRIVATE DCOUPLING_BINARY="$<TARGET_FILE:dcoupling_cli>")
  add_dependencies(dcoupling_dds_tests dcoupling_cli)
  gtest_discover_tests(dcoupling_dds_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS dds
                       ENVIRONMENT "CYCLONEDDS_URI=file://${CMAKE_CURRENT_SOURCE_DIR}/dds/cyclonedds-loopback.xml")
endif()
