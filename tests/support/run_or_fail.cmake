# run(<what> <command> [args...]) for the test scripts run with `cmake -P`: runs the command;
# a non-zero exit fails the script with what the command printed. `run_output` (parent scope):
# its standard output.
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc)
    message(FATAL_ERROR "${what} failed (${rc}):\n${out}${err}")
  endif()
  set(run_output "${out}" PARENT_SCOPE)
endfunction()
