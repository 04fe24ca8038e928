# Builds one probe target (an object library, so a failure can only be a compile error) and
# checks the result: -DEXPECT=fail: the build must fail because HEADER is not found, and HEADER
# must exist in the source tree (so it fails for the boundary, not for a wrong name);
# -DEXPECT=pass: the build must succeed.
foreach(var BINARY_DIR SOURCE_DIR TARGET EXPECT)
  if(NOT DEFINED ${var})
    message(FATAL_ERROR "check_include.cmake: -D${var}=... is required")
  endif()
endforeach()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${BINARY_DIR} --target ${TARGET}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
set(log "${out}${err}")
if(EXPECT STREQUAL "pass")
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${TARGET} should build (an allowed include) but did not:\n${log}")
  endif()
  message(STATUS "${TARGET} builds: its layer's own headers and those of the layers it links are found")
  return()
endif()
if(NOT DEFINED HEADER)
  message(FATAL_ERROR "check_include.cmake: -DHEADER=... is required with EXPECT=fail")
endif()
if(NOT EXISTS ${SOURCE_DIR}/sdk/src/${HEADER} AND NOT EXISTS ${SOURCE_DIR}/${HEADER})  # a layer's, or lab/...
  message(FATAL_ERROR "${HEADER} exists neither in sdk/src nor in the source tree: the probe would fail for the wrong reason")
endif()
if(rc EQUAL 0)
  message(FATAL_ERROR "${TARGET} built: \"${HEADER}\" is reachable from a layer that does not link it")
endif()
string(REPLACE "." "\\." header_re "${HEADER}")
# GCC: "fatal error: x/y.hpp: No such file or directory"; clang: "fatal error: 'x/y.hpp' file not found".
if(NOT log MATCHES "${header_re}: No such file or directory" AND NOT log MATCHES "'${header_re}' file not found")
  message(FATAL_ERROR "${TARGET} failed, but not because \"${HEADER}\" was not found:\n${log}")
endif()
message(STATUS "${TARGET} fails to build as it should: \"${HEADER}\" is not found")
