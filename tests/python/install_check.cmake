# Installs the `python` component into a scratch prefix and imports it from there alone.
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --component python --prefix ${WORK_DIR}/prefix
                RESULT_VARIABLE rc OUTPUT_QUIET)
if(rc)
  message(FATAL_ERROR "install failed: ${rc}")
endif()
set(ENV{PYTHONPATH} ${WORK_DIR}/prefix/${SITE_DIR})
execute_process(COMMAND ${PYTHON} -c "import dcoupling, sys; assert dcoupling.__file__.startswith(sys.argv[1]), dcoupling.__file__; print(dcoupling.Estimator([[0, 0], [1, 0], [0, 1]]).estimate([1, 1, 1]))"
                        ${WORK_DIR}/prefix
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(rc)
  message(FATAL_ERROR "import of the installed package failed: ${rc}\n${out}${err}")
endif()
message(STATUS "installed package imports: ${out}")
