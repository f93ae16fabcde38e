cmake_minimum_required(VERSION 3.25)
project(dcoupling VERSION 0.1.0 LANGUAGES CXX
        DESCRIPTION "Distance-coupled position and formation control")
# Every target of this project is C++20, also those that link no dcoupling library (clang
# defaults to C++14; the exported targets carry cxx_std_20 for consumers).
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

option(DCOUPLING_BUILD_TESTS "Build the test suite" ON)
option(DCOUPLING_BUILD_APPS "Build the dcoupling command-line program" ON)
option(DCOUPLING_BUILD_BENCHMARKS "Build the Google Benchmark suite" OFF)
option(DCOUPLING_BUILD_FUZZERS "Build the libFuzzer targets (clang only)" OFF)
option(DCOUPLING_BUILD_IO "Build io, scenario, codegen, plot, runtime and experiments (nlohmann-json, yaml-cpp); OFF: the core alone" ON)
option(DCOUPLING_BUILD_SURVEY "Build the anchor survey library dcoupling::survey; the program and the Python package need it" ON)
option(DCOUPLING_WITH_CERES "Give the survey Ceres' solver (--solver ceres) when Ceres is found; without it the survey has its own solver only" ON)
option(DCOUPLING_UNITY_BUILD "Compile the libraries, the program and the unit, CLI and allocation tests as unity batches (faster cold builds)" OFF)
# Test groups on their own: OFF recompiles only the edited test file (a group is 30-110 CPU s at -O3).
option(DCOUPLING_UNITY_TESTS "With DCOUPLING_UNITY_BUILD, also compile the unit, CLI and allocation tests in unity groups" ON)
option(BUILD_SHARED_LIBS "Build the libraries as shared objects (soname lib*.so.MAJOR.MINOR)" OFF)
option(DCOUPLING_WERROR "Treat the project's own compiler warnings as errors (CI)" OFF)
if(NOT DCOUPLING_BUILD_IO AND (DCOUPLING_BUILD_APPS OR DCOUPLING_BUILD_TESTS OR DCOUPLING_BUILD_FUZZERS
                                OR DCOUPLING_BUILD_BENCHMARKS))
  message(FATAL_ERROR "DCOUPLING_BUILD_IO=OFF builds the core alone: also set DCOUPLING_BUILD_APPS, "
                      "DCOUPLING_BUILD_TESTS, DCOUPLING_BUILD_FUZZERS and DCOUPLING_BUILD_BENCHMARKS to OFF")
endif()
if(NOT DCOUPLING_BUILD_SURVEY AND (DCOUPLING_BUILD_APPS OR DCOUPLING_BUILD_TESTS))
  message(FATAL_ERROR "DCOUPLING_BUILD_SURVEY=OFF builds the libraries without the survey: also set DCOUPLING_BUILD_APPS "
                      "and DCOUPLING_BUILD_TESTS to OFF")
endif()
set(CMAKE_CXX_EXTENSIONS OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# ccache, when installed, makes rebuilds and fresh clones cheap; never required. Its paths are
# relative to CCACHE_BASEDIR, the source folder unless the configuring environment names one,
# whatever environment the build later runs in: a fresh clone anywhere, and the shared-core
# consumer test's build beside this one, then reuse what was compiled.
find_program(DCOUPLING_CCACHE ccache)
if(DCOUPLING_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(DCOUPLING_CCACHE_BASEDIR "${PROJECT_SOURCE_DIR}")
  if(DEFINED ENV{CCACHE_BASEDIR})
    set(DCOUPLING_CCACHE_BASEDIR "$ENV{CCACHE_BASEDIR}")
  endif()
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env "CCACHE_BASEDIR=${DCOUPLING_CCACHE_BASEDIR}" ${DCOUPLING_CCACHE})
  set(CMAKE_C_COMPILER_LAUNCHER ${CMAKE_CXX_COMPILER_LAUNCHER})
endif()

include(GNUInstallDirs)
include(cmake/dcouplingPackage.cmake)
# An installed program finds the installed shared libraries beside it.
if(BUILD_SHARED_LIBS AND NOT DEFINED CMAKE_INSTALL_RPATH)
  set(CMAKE_INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
endif()
find_package(Eigen3 3.4 REQUIRED NO_MODULE)

# Warnings for the project's own targets only: linked as $<BUILD_INTERFACE:...>, never installed.
add_library(dcoupling_warnings INTERFACE)
target_compile_options(dcoupling_warnings INTERFACE
  $<$<CXX_COMPILER_ID:GNU,Clang>:-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor>
  # GCC 12 reports std::string concatenations as overlapping memcpy (GCC PR 105329).
  $<$<CXX_COMPILER_ID:GNU>:-Wno-restrict>)
if(DCOUPLING_WERROR)
  target_compile_options(dcoupling_warnings INTERFACE $<$<CXX_COMPILER_ID:GNU,Clang>:-Werror>)
endif()

# Unity batches (DCOUPLING_UNITY_BUILD) for the libraries and the program, and for the unit,
# CLI and allocation tests in hand-checked groups (tests/CMakeLists.txt); benchmarks and
# fuzzers keep one translation unit per file.
include(cmake/UnityBatches.cmake)
add_subdirectory(src)
if(DCOUPLING_BUILD_APPS)
  add_subdirectory(apps)
endif()
# Python package (python/): AUTO builds it when pybind11 and the interpreter's numpy are found.
set(DCOUPLING_PYTHON AUTO CACHE STRING "Build the Python package: AUTO, ON or OFF")
set_property(CACHE DCOUPLING_PYTHON PROPERTY STRINGS AUTO ON OFF)
if(NOT DCOUPLING_PYTHON STREQUAL "OFF" AND DCOUPLING_BUILD_SURVEY)  # the package binds the survey
  add_subdirectory(python)
endif()
# Literal implementations that tests check the library against and benchmarks time it against.
if(DCOUPLING_BUILD_TESTS OR DCOUPLING_BUILD_BENCHMARKS)
  add_subdirectory(oracles)
endif()
if(DCOUPLING_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DCOUPLING_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(DCOUPLING_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()

# Installed, exported package: find_package(dcoupling COMPONENTS core io plot survey);
# components and their dependencies: cmake/dcouplingConfig.cmake.in. Each library's export
# set is installed by dcoupling_package_library() (cmake/dcouplingPackage.cmake).
include(CMakePackageConfigHelpers)
# detail/ folders hold internals of the programs and bindings (not API), experiments/ the
# program's reproduce (an internal library): neither is installed.
install(DIRECTORY include/dcoupling DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} PATTERN detail EXCLUDE
        PATTERN experiments EXCLUDE)
install(FILES ${PROJECT_BINARY_DIR}/include/dcoupling/version.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dcoupling)
# The survey component needs Ceres only when it was built with it.
set(DCOUPLING_SURVEY_PACKAGES "")
if(DCOUPLING_HAVE_CERES)
  set(DCOUPLING_SURVEY_PACKAGES "Ceres")
endif()
configure_package_config_file(cmake/dcouplingConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/dcouplingConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dcoupling)
# 0.x: a minor release may break the API, so only the same major.minor is compatible.
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/dcouplingConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/dcouplingConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/dcouplingConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/dcoupling)
