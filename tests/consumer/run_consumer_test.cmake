# find_package(dcoupling) from outside, against an installed tree.
#   -D MODE=static  install this build tree; build the consumer with core + scenario (which
#                   brings io), with core + io while yaml-cpp cannot be found, then with the
#                   core alone while yaml-cpp and nlohmann_json cannot be found
#   -D MODE=shared  configure and build the core alone as a shared library, beside BUILD_DIR
#                   (BUILD_SHARED_LIBS=ON, DCOUPLING_BUILD_IO=OFF), install it, build the
#                   core-only consumer against it and check the soname and the export list
# Also -D BUILD_DIR=... -D SOURCE_DIR=... -D WORK_DIR=... -D NM=... and the build's generator,
# compiler, flags, DCOUPLING_WERROR and DCOUPLING_UNITY_BUILD (a sanitizer build's library
# needs a sanitizer-built consumer).
file(REMOVE_RECURSE ${WORK_DIR})

include(${CMAKE_CURRENT_LIST_DIR}/../support/run_or_fail.cmake)

set(flags -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CONSUMER_CXX_COMPILER}
          "-DCMAKE_CXX_FLAGS=${CONSUMER_CXX_FLAGS}" "-DCMAKE_EXE_LINKER_FLAGS=${CONSUMER_LINKER_FLAGS}"
          "-DCMAKE_SHARED_LINKER_FLAGS=${CONSUMER_SHARED_LINKER_FLAGS}")
set(prefix ${WORK_DIR}/prefix)

# Configures, builds and runs the consumer:
# consumer(<name> <components> <expect io> <expect scenario> [cmake args...]).
function(consumer name components expect_io expect_scenario)
  run("consumer ${name} configure" ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/consumer -B ${WORK_DIR}/${name}
      -DCMAKE_PREFIX_PATH=${prefix} ${flags} "-DCONSUMER_COMPONENTS=${components}" -DEXPECT_IO=${expect_io}
      -DEXPECT_SCENARIO=${expect_scenario} ${ARGN})
  run("consumer ${name} build" ${CMAKE_COMMAND} --build ${WORK_DIR}/${name})
  run("consumer ${name} run" ${WORK_DIR}/${name}/consumer)
  message(STATUS "${name}: ${run_output}")
endfunction()

set(core_only -DCMAKE_DISABLE_FIND_PACKAGE_yaml-cpp=ON -DCMAKE_DISABLE_FIND_PACKAGE_nlohmann_json=ON)

if(MODE STREQUAL "static")
  run("install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
  foreach(f include/dcoupling/estimation/distance_coupled_estimator.hpp include/dcoupling/version.hpp
            bin/dcoupling)
    if(NOT EXISTS ${prefix}/${f})
      message(FATAL_ERROR "not installed: ${f}")
    endif()
  endforeach()
  # Internals are not installed: the experiments (the program's reproduce) and detail/ headers.
  foreach(f include/dcoupling/experiments include/dcoupling/io/detail include/dcoupling/scenario/detail
            include/dcoupling/export.hpp)
    if(EXISTS ${prefix}/${f})
      message(FATAL_ERROR "installed, but internal: ${f}")
    endif()
  endforeach()
  file(GLOB experiment_libraries ${prefix}/lib*/libdcoupling_experiments*)
  if(experiment_libraries)
    message(FATAL_ERROR "installed, but internal: ${experiment_libraries}")
  endif()
  # The survey's solver is a module beside the libraries, where the installed program looks.
  file(GLOB solver ${prefix}/lib*/dcoupling/libdcoupling_survey_solver.so)
  if(NOT solver)
    message(FATAL_ERROR "not installed: <libdir>/dcoupling/libdcoupling_survey_solver.so")
  endif()
  # The warnings target is build-only: nothing installed may name it.
  file(GLOB exports ${prefix}/lib*/cmake/dcoupling/*.cmake)
  foreach(f IN LISTS exports)
    file(READ ${f} text)
    if(text MATCHES "dcoupling_warnings")
      message(FATAL_ERROR "${f} names the build-only dcoupling_warnings target")
    endif()
  endforeach()
  consumer(with_scenario "core,scenario" TRUE TRUE)  # commas: a ";" would split the argument
  consumer(io_without_yaml "core,io" TRUE FALSE -DCMAKE_DISABLE_FIND_PACKAGE_yaml-cpp=ON)
  consumer(core_only "core" FALSE FALSE ${core_only})
  run("installed dcoupling --version" ${prefix}/bin/dcoupling --version)
  if(NOT run_output MATCHES "dcoupling ${VERSION}")
    message(FATAL_ERROR "dcoupling --version printed '${run_output}', expected 'dcoupling ${VERSION}'")
  endif()
elseif(MODE STREQUAL "shared")
  # The shared core's build folder sits beside this build's, at the same depth, with the same
  # generator, unity batches and flags: its compile commands are then this build's own, word
  # for word once ccache (when installed) writes paths relative to the folder, so it reuses
  # this build's objects instead of compiling the core again (~280 CPU s at -O3).
  set(library_dir ${BUILD_DIR}-shared-core)
  file(REMOVE_RECURSE ${library_dir})
  run("shared core configure" ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${library_dir} -G ${GENERATOR} ${flags}
      -DBUILD_SHARED_LIBS=ON -DDCOUPLING_BUILD_IO=OFF -DDCOUPLING_BUILD_APPS=OFF -DDCOUPLING_BUILD_TESTS=OFF
      -DDCOUPLING_BUILD_FUZZERS=OFF -DDCOUPLING_BUILD_BENCHMARKS=OFF -DDCOUPLING_WERROR=${WERROR}
      -DDCOUPLING_UNITY_BUILD=${UNITY_BUILD})
  run("shared core build" ${CMAKE_COMMAND} --build ${library_dir} --parallel 2)
  run("shared core install" ${CMAKE_COMMAND} --install ${library_dir} --prefix ${prefix})
  file(GLOB_RECURSE library ${prefix}/lib*/libdcoupling.so.${VERSION})
  if(NOT library)
    message(FATAL_ERROR "no libdcoupling.so.${VERSION} installed")
  endif()
  string(REGEX MATCH "^[0-9]+\\.[0-9]+" major_minor "${VERSION}")
  get_filename_component(libdir ${library} DIRECTORY)
  if(NOT EXISTS ${libdir}/libdcoupling.so.${major_minor})
    message(FATAL_ERROR "no soname link libdcoupling.so.${major_minor}")
  endif()
  foreach(component io scenario codegen)
    if(EXISTS ${libdir}/libdcoupling_${component}.so OR EXISTS ${libdir}/cmake/dcoupling/dcoupling-${component}-targets.cmake)
      message(FATAL_ERROR "DCOUPLING_BUILD_IO=OFF installed the ${component} component")
    endif()
  endforeach()
  # The export list: the API is there, Eigen's template instances are not.
  run("nm" ${NM} -D --defined-only ${library})
  if(NOT run_output MATCHES "_ZN9dcoupling24DistanceCoupledEstimatorC[12]E")
    message(FATAL_ERROR "the shared core does not export the estimator's constructor")
  endif()
  if(run_output MATCHES "\n[0-9a-f]+ [A-Za-z] _ZNK?5Eigen")
    string(REGEX MATCH "_ZNK?5Eigen[^\n]*" first "${run_output}")
    message(FATAL_ERROR "the shared core exports Eigen's template instances, e.g. ${first}")
  endif()
  consumer(shared_core_only "core" FALSE FALSE ${core_only})
else()
  message(FATAL_ERROR "MODE must be static or shared, got '${MODE}'")
endif()
