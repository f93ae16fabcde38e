# pytest files, one ctest entry each (label `python`), against the package in <build>/python.
execute_process(COMMAND ${DCOUPLING_PYTHON_EXECUTABLE} -c "import pytest" RESULT_VARIABLE no_pytest
                OUTPUT_QUIET ERROR_QUIET)
if(no_pytest)
  message(STATUS "dcoupling Python tests: skipped (${DCOUPLING_PYTHON_EXECUTABLE} has no pytest; Debian: python3-pytest)")
  return()
endif()
set(environment "PYTHONPATH=${PROJECT_BINARY_DIR}/python" "DCOUPLING_SOURCE_DIR=${PROJECT_SOURCE_DIR}"
    "MPLBACKEND=Agg" "PYTHONDONTWRITEBYTECODE=1")
if(TARGET dcoupling_cli)
  list(APPEND environment "DCOUPLING_BINARY=$<TARGET_FILE:dcoupling_cli>")
endif()
file(GLOB DCOUPLING_PYTESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.py)
foreach(file ${DCOUPLING_PYTESTS})
  get_filename_component(name ${file} NAME_WE)
  add_test(NAME python.${name}
           COMMAND ${DCOUPLING_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
                   --basetemp=${CMAKE_CURRENT_BINARY_DIR}/tmp_${name} ${file})
  set_tests_properties(python.${name} PROPERTIES LABELS python ENVIRONMENT "${environment}")
endforeach()
# cmake --install puts an importable package under the prefix's site directory.
add_test(NAME python.install
         COMMAND ${CMAKE_COMMAND} -D BUILD_DIR=${PROJECT_BINARY_DIR} -D WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_work
                 -D PYTHON=${DCOUPLING_PYTHON_EXECUTABLE} -D SITE_DIR=${DCOUPLING_PYTHON_INSTALL_DIR}
                 -P ${CMAKE_CURRENT_SOURCE_DIR}/install_check.cmake)
set_tests_properties(python.install PROPERTIES LABELS python)
# pip install . (pyproject.toml) into a venv; skipped when the interpreter has no venv module.
execute_process(COMMAND ${DCOUPLING_PYTHON_EXECUTABLE} -c "import venv, ensurepip" RESULT_VARIABLE no_venv
                OUTPUT_QUIET ERROR_QUIET)
if(no_venv)
  message(STATUS "dcoupling pip install test: skipped (${DCOUPLING_PYTHON_EXECUTABLE} has no venv/ensurepip; Debian: python3-venv)")
else()
  add_test(NAME python.pip_install
           COMMAND ${CMAKE_COMMAND} -D BUILD_DIR=${PROJECT_BINARY_DIR} -D SOURCE_DIR=${PROJECT_SOURCE_DIR}
                   -D WORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/pip_work -D PYTHON=${DCOUPLING_PYTHON_EXECUTABLE}
                   -D VERSION=${PROJECT_VERSION} -P ${CMAKE_CURRENT_SOURCE_DIR}/pip_install_check.cmake)
  set_tests_properties(python.pip_install PROPERTIES LABELS python)
endif()
# The longest files start first under ctest -j (tests/CMakeLists.txt: COST). Seconds, 2026-12-24.
foreach(entry "test_survey 10" "test_examples 9")
  string(REPLACE " " ";" entry "${entry}")
  list(GET entry 0 name)
  list(GET entry 1 cost)
  if(TEST python.${name})
    set_tests_properties(python.${name} PROPERTIES COST ${cost})
  endif()
endforeach()
