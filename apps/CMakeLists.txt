find_package(CLI11 REQUIRED)
file(GLOB DCOUPLING_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
# The program is its verbs (an object library) and the seam of the MPI tests (commands/
# rank_faults.hpp): the shipped program links the empty one, tests/mpi a build that fails ranks.
list(REMOVE_ITEM DCOUPLING_COMMANDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/rank_faults_none.cpp)
add_library(dcoupling_cli_verbs OBJECT main.cpp ${DCOUPLING_COMMANDS})
target_link_libraries(dcoupling_cli_verbs PUBLIC dcoupling::experiments dcoupling::codegen dcoupling::runtime CLI11::CLI11 PRIVATE dcoupling_warnings)
target_include_directories(dcoupling_cli_verbs PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/commands)
add_executable(dcoupling_cli commands/rank_faults_none.cpp)
set_target_properties(dcoupling_cli PROPERTIES OUTPUT_NAME dcoupling)
target_link_libraries(dcoupling_cli PRIVATE dcoupling_cli_verbs dcoupling_warnings)
install(TARGETS dcoupling_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})

# The survey's solver (Ceres) is a module that only `dcoupling survey` loads (apps/survey):
# linked into the program, Ceres' libraries were loaded on every start of every verb.
add_library(dcoupling_survey_solver MODULE survey/survey_module.cpp)
target_link_libraries(dcoupling_survey_solver PRIVATE dcoupling::survey dcoupling_warnings)
target_compile_features(dcoupling_survey_solver PRIVATE cxx_std_20)
set_target_properties(dcoupling_survey_solver PROPERTIES PREFIX "lib" CXX_VISIBILITY_PRESET hidden
                      VISIBILITY_INLINES_HIDDEN ON LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
install(TARGETS dcoupling_survey_solver LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/dcoupling)
file(RELATIVE_PATH survey_module_dir ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/dcoupling)
target_sources(dcoupling_cli_verbs PRIVATE survey/survey_module_loader.cpp modules/program_module.cpp)
set_source_files_properties(modules/program_module.cpp PROPERTIES
                            COMPILE_DEFINITIONS DCOUPLING_MODULE_DIR="${survey_module_dir}")
target_link_libraries(dcoupling_cli_verbs PUBLIC ${CMAKE_DL_LIBS})
add_dependencies(dcoupling_cli_verbs dcoupling_survey_solver)

# `live --dds`: the DDS publisher (Cyclone DDS) is a module too, loaded only with --dds.
if(TARGET dcoupling_dds)
  add_library(dcoupling_dds_publisher MODULE dds/dds_module.cpp)
  target_link_libraries(dcoupling_dds_publisher PRIVATE dcoupling_dds dcoupling_warnings)
  target_compile_features(dcoupling_dds_publisher PRIVATE cxx_std_20)
  set_target_properties(dcoupling_dds_publisher PROPERTIES PREFIX "lib" CXX_VISIBILITY_PRESET hidden
                        VISIBILITY_INLINES_HIDDEN ON LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  install(TARGETS dcoupling_dds_publisher LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/dcoupling)
  target_sources(dcoupling_cli_verbs PRIVATE dds/dds_module_loader.cpp)
  target_compile_definitions(dcoupling_cli_verbs PRIVATE DCOUPLING_HAVE_DDS)
  add_dependencies(dcoupling_cli_verbs dcoupling_dds_publisher)
endif()

# MPI transport for distributed sweeps (apps/mpi): OpenMPI when found (AUTO), required (ON)
# or left out (OFF). MPI is initialised only under a launcher (mpirun, srun), never otherwise.
set(DCOUPLING_MPI AUTO CACHE STRING "Build the MPI transport for distributed sweeps: AUTO, ON or OFF")
set_property(CACHE DCOUPLING_MPI PROPERTY STRINGS AUTO ON OFF)
set(MPI_CXX_SKIP_MPICXX TRUE)  # the C API only
if(NOT DCOUPLING_MPI STREQUAL "OFF")
  if(DCOUPLING_MPI STREQUAL "ON")
    find_package(MPI REQUIRED COMPONENTS CXX)
  else()
    find_package(MPI QUIET COMPONENTS CXX)
  endif()
endif()
if(MPI_CXX_FOUND)
  # The transport is a module loaded only under a launcher: the program itself does not link
  # OpenMPI, so its libraries are not loaded on every start.
  add_library(dcoupling_mpi MODULE mpi/mpi_cluster.cpp)
  target_link_libraries(dcoupling_mpi PRIVATE MPI::MPI_CXX dcoupling_warnings)
  target_compile_features(dcoupling_mpi PRIVATE cxx_std_20)
  set_target_properties(dcoupling_mpi PROPERTIES PREFIX "lib" LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  install(TARGETS dcoupling_mpi LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/dcoupling)
  file(RELATIVE_PATH mpi_module_dir ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/dcoupling)
  add_library(dcoupling_mpi_cluster STATIC mpi/mpi_module_loader.cpp mpi/launcher.cpp)
  target_compile_definitions(dcoupling_mpi_cluster PRIVATE DCOUPLING_MPI_MODULE_DIR="${mpi_module_dir}")
  target_link_libraries(dcoupling_mpi_cluster PRIVATE ${CMAKE_DL_LIBS} dcoupling_warnings)
  target_compile_features(dcoupling_mpi_cluster PRIVATE cxx_std_20)
  add_dependencies(dcoupling_cli dcoupling_mpi)
  message(STATUS "dcoupling: MPI transport on (${MPI_CXX_LIBRARIES}, as the module libdcoupling_mpi.so)")
else()
  add_library(dcoupling_mpi_cluster STATIC mpi/no_mpi_cluster.cpp mpi/launcher.cpp)
  target_compile_features(dcoupling_mpi_cluster PRIVATE cxx_std_20)
  message(STATUS "dcoupling: MPI transport off (DCOUPLING_MPI=${DCOUPLING_MPI})")
endif()
set(DCOUPLING_HAVE_MPI ${MPI_CXX_FOUND} PARENT_SCOPE)
target_link_libraries(dcoupling_cli_verbs PUBLIC dcoupling_mpi_cluster)

# Shell completion, into the folders bash-completion and zsh look in.
install(FILES ${PROJECT_SOURCE_DIR}/completion/dcoupling.bash
        DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions RENAME dcoupling)
install(FILES ${PROJECT_SOURCE_DIR}/completion/_dcoupling DESTINATION ${CMAKE_INSTALL_DATADIR}/zsh/site-functions)

# The man page, made from `dcoupling --help` and each verb's --help by help2man (optional).
find_program(DCOUPLING_HELP2MAN help2man)
if(DCOUPLING_HELP2MAN)
  set(DCOUPLING_MAN ${CMAKE_CURRENT_BINARY_DIR}/dcoupling.1)
  add_custom_command(OUTPUT ${DCOUPLING_MAN}
    COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/man_page.sh ${DCOUPLING_HELP2MAN} $<TARGET_FILE:dcoupling_cli> ${DCOUPLING_MAN}
    DEPENDS dcoupling_cli ${CMAKE_CURRENT_SOURCE_DIR}/man_page.sh VERBATIM)
  add_custom_target(dcoupling_man ALL DEPENDS ${DCOUPLING_MAN})
  install(FILES ${DCOUPLING_MAN} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
else()
  message(STATUS "help2man not found: the dcoupling.1 man page is skipped (apt-get install help2man)")
endif()

dcoupling_unity_batches(dcoupling_cli_verbs dcoupling_mpi_cluster)
