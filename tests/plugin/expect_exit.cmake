# Runs COMMAND (a ;-list) and checks its exit code is EXIT and its stderr matches PATTERN.
#   cmake -DCOMMAND="prog;arg" -DEXIT=2 -DPATTERN="regex" -P expect_exit.cmake
execute_process(COMMAND ${COMMAND} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc STREQUAL "${EXIT}")
  message(FATAL_ERROR "expected exit code ${EXIT}, got ${rc}\nstdout: ${out}\nstderr: ${err}")
endif()
if(NOT err MATCHES "${PATTERN}")
  message(FATAL_ERROR "stderr does not match '${PATTERN}':\n${err}")
endif()
message(STATUS "exit ${rc} as expected: ${err}")
