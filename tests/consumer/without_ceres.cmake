# The project without Ceres (DCOUPLING_WITH_CERES=OFF): it configures with everything else as
# this build has it (program, tests, Python package), says so, gives the survey no Ceres (no
# Ceres in its flags, none in the installed package's survey component), and the survey's
# no-Ceres back end compiles. The rest of the survey is the code this build compiles and tests
# (anchor_survey.cpp); a whole build and suite without Ceres: docs/localization.md.
# -D SOURCE_DIR=... -D WORK_DIR=... -D CXX_COMPILER=... [-D WITH_CERES=ON: must fail, a check of the checks]
if(NOT DEFINED WITH_CERES)
  set(WITH_CERES OFF)
endif()
file(REMOVE_RECURSE ${WORK_DIR})

include(${CMAKE_CURRENT_LIST_DIR}/../support/run_or_fail.cmake)

run("configure without Ceres" ${CMAKE_COMMAND} -S ${SOURCE_DIR} -B ${WORK_DIR} -G "Unix Makefiles"
    -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=${CXX_COMPILER} -DDCOUPLING_WITH_CERES=${WITH_CERES}
    -DDCOUPLING_UNITY_BUILD=OFF)
if(NOT run_output MATCHES "dcoupling: survey without Ceres")
  message(FATAL_ERROR "the configure did not say it builds the survey without Ceres:\n${run_output}")
endif()
foreach(f src/CMakeFiles/dcoupling_survey.dir/flags.make apps/CMakeFiles/dcoupling_survey_solver.dir/link.txt)
  file(READ ${WORK_DIR}/${f} text)
  if(text MATCHES "libceres|/ceres|GLOG|glog")
    message(FATAL_ERROR "${f} names Ceres in a build without it:\n${text}")
  endif()
endforeach()
file(STRINGS ${WORK_DIR}/dcouplingConfig.cmake packages REGEX "^set\\(_dcoupling_survey_packages")
if(NOT packages MATCHES "_packages \"\"")
  message(FATAL_ERROR "the package's survey component needs a package without Ceres: ${packages}")
endif()
run("compile the survey's no-Ceres back end" ${CMAKE_COMMAND} -E chdir ${WORK_DIR}/src ${CMAKE_MAKE_PROGRAM}
    localization/anchor_survey_no_ceres.cpp.o)
message(STATUS "configured and compiled without Ceres")
