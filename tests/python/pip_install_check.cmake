# `pip install .` (pyproject.toml + setup.py) into a fresh venv, the way docs/python.md says,
# reusing this build tree (DCOUPLING_CMAKE_BUILD_DIR) so the test does not compile the library
# again; then the installed package imports from the venv and reports project(VERSION).
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR}/source)
foreach(f pyproject.toml setup.py CMakeLists.txt docs/python.md)
  configure_file(${SOURCE_DIR}/${f} ${WORK_DIR}/source/${f} COPYONLY)
endforeach()
include(${CMAKE_CURRENT_LIST_DIR}/../support/run_or_fail.cmake)
run("venv" ${PYTHON} -m venv --system-site-packages ${WORK_DIR}/venv)
set(ENV{DCOUPLING_CMAKE_BUILD_DIR} ${BUILD_DIR})
set(ENV{PIP_NO_INDEX} 1)
unset(ENV{PYTHONPATH})
run("pip install" ${WORK_DIR}/venv/bin/python -m pip install --no-build-isolation --no-deps -q ${WORK_DIR}/source)
run("import" ${WORK_DIR}/venv/bin/python -c
    "import dcoupling, sys\nassert dcoupling.__file__.startswith(sys.argv[1]), dcoupling.__file__\nprint(dcoupling.__version__)"
    ${WORK_DIR}/venv)
string(STRIP "${run_output}" installed_version)
if(NOT installed_version STREQUAL VERSION)
  message(FATAL_ERROR "the pip-installed package says version '${installed_version}', CMakeLists.txt says '${VERSION}'")
endif()
message(STATUS "pip install . -> dcoupling ${installed_version} in ${WORK_DIR}/venv")
