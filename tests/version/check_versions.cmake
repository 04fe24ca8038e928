# Every place that states a version agrees with its one source (cmake -P, the version_consistency
# test). The library version: COMOCAP_HEADER_VERSION in comocap.h, which CMake reads for
# project(VERSION) (passed in as VERSION). The plugin table version: COMOCAP_PLUGIN_API_VERSION in
# comocap_plugin.h. A bump in one place fails here until the others follow.
#   cmake -DSOURCE_DIR=<repo> -DVERSION=<PROJECT_VERSION> -P check_versions.cmake
set(errors "")
macro(mismatch what)
  string(APPEND errors "\n  ${what}")
endmacro()
function(read_file rel out)
  if(NOT EXISTS ${SOURCE_DIR}/${rel})
    message(FATAL_ERROR "check_versions: ${rel} is missing")
  endif()
  file(READ ${SOURCE_DIR}/${rel} text)
  set(${out} "${text}" PARENT_SCOPE)
endfunction()
string(REGEX MATCH "^([0-9]+)\\.([0-9]+)\\.([0-9]+)$" _ "${VERSION}")
set(major ${CMAKE_MATCH_1})
set(minor ${CMAKE_MATCH_2})
set(major_minor "${major}.${minor}")

# -- the library version ----------------------------------------------------------------------
read_file(sdk/include/comocap/comocap.h header)
string(REGEX MATCH "#define COMOCAP_HEADER_VERSION COMOCAP_MAKE_VERSION\\(([0-9]+), *([0-9]+), *([0-9]+)\\)" _ "${header}")
if(NOT "${CMAKE_MATCH_1}.${CMAKE_MATCH_2}.${CMAKE_MATCH_3}" STREQUAL "${VERSION}")
  mismatch("comocap.h COMOCAP_HEADER_VERSION is ${CMAKE_MATCH_1}.${CMAKE_MATCH_2}.${CMAKE_MATCH_3}, CMake's ${VERSION} (reconfigure)")
endif()
# No other source file spells the version out.
foreach(rel sdk/src/api/api_tracker.cpp cmake/comocap.pc.in cmake/comocap_render.pc.in CMakeLists.txt)
  read_file(${rel} text)
  if(text MATCHES "\"${VERSION}\"|VERSION ${VERSION}|Version: [0-9]")
    mismatch("${rel} states the version ${VERSION} itself; derive it (PROJECT_VERSION, COMOCAP_HEADER_VERSION)")
  endif()
endforeach()
# Docs: each statement of the full version or of the find_package major.minor.
foreach(spec
    "README.md|find_package\\(comocap ([0-9.]+) |${major_minor}"
    "docs/getting-started.md|find_package\\(comocap ([0-9.]+) |${major_minor}"
    "docs/getting-started.md|pkg-config --modversion comocap +# ([0-9.]+)|${VERSION}"
    "docs/plugin.md|the library is ([0-9.]+)\\)|${VERSION}"
    "docs/plugin.md|: comocap ([0-9.]+), table|${VERSION}"
    "docs/Doxyfile|PROJECT_NUMBER += ([0-9.]+)|${VERSION}"
    "tests/install/consumer/CMakeLists.txt|find_package\\(comocap ([0-9.]+) |${major_minor}")
  string(REPLACE "|" ";" parts "${spec}")
  list(GET parts 0 rel)
  list(GET parts 1 regex)
  list(GET parts 2 want)
  read_file(${rel} text)
  string(REGEX MATCHALL "${regex}" hits "${text}")
  if(NOT hits)
    mismatch("${rel}: no statement matching '${regex}' (the check is out of date)")
  endif()
  foreach(hit IN LISTS hits)
    string(REGEX MATCH "${regex}" _ "${hit}")
    if(NOT CMAKE_MATCH_1 STREQUAL want)
      mismatch("${rel}: '${hit}' says ${CMAKE_MATCH_1}, the version is ${want}")
    endif()
  endforeach()
endforeach()

# -- the plugin table version and its counts ----------------------------------------------------
read_file(plugin/include/comocap/comocap_plugin.h plugin)
string(REGEX MATCH "#define COMOCAP_PLUGIN_API_VERSION COMOCAP_PLUGIN_API_VERSION_([0-9]+)_([0-9]+)" _ "${plugin}")
set(table_major ${CMAKE_MATCH_1})
set(table_minor ${CMAKE_MATCH_2})
read_file(docs/plugin.md plugin_md)
string(REGEX MATCH "`COMOCAP_PLUGIN_API_VERSION` = ([0-9]+)\\.([0-9]+)\\.([0-9]+)" _ "${plugin_md}")
if(NOT "${CMAKE_MATCH_1}.${CMAKE_MATCH_2}" STREQUAL "${table_major}.${table_minor}")
  mismatch("docs/plugin.md: COMOCAP_PLUGIN_API_VERSION = ${CMAKE_MATCH_1}.${CMAKE_MATCH_2}, comocap_plugin.h ${table_major}.${table_minor}")
endif()
# The docs' row for the newest table: its size is 8 bytes of header words and 8 per member of
# sdk/api/plugin_table.txt (the generated table, whose slots plugin/src/plugin_table.inc checks).
file(STRINGS ${SOURCE_DIR}/sdk/api/plugin_table.txt table_lines)
set(members 0)
foreach(line IN LISTS table_lines)
  string(REGEX REPLACE "#.*" "" line "${line}")
  string(STRIP "${line}" line)
  if(line STREQUAL "" OR line MATCHES "^(version|minor) ")
    continue()
  endif()
  math(EXPR members "${members} + 1")
endforeach()
math(EXPR table_bytes "8 + 8 * ${members}")
if(NOT plugin_md MATCHES "\n\\| ${table_major}\\.${table_minor} \\| ${table_bytes} bytes")
  mismatch("docs/plugin.md: no row '| ${table_major}.${table_minor} | ${table_bytes} bytes' (${members} members)")
endif()
if(NOT plugin_md MATCHES "table ${table_major}\\.${table_minor} \\(${table_bytes} bytes\\)")
  mismatch("docs/plugin.md: the plugin_host line does not say table ${table_major}.${table_minor} (${table_bytes} bytes)")
endif()
# The C# binding's native layer is generated for the header's table version.
read_file(plugin/unity/ComocapNative.g.cs cs)
string(REGEX MATCH "Major = ([0-9]+), Minor = ([0-9]+);" _ "${cs}")
set(cs_major ${CMAKE_MATCH_1})
set(cs_minor ${CMAKE_MATCH_2})
if(NOT "${cs_major}.${cs_minor}" STREQUAL "${table_major}.${table_minor}")
  mismatch("plugin/unity/ComocapNative.g.cs: table ${cs_major}.${cs_minor}, comocap_plugin.h ${table_major}.${table_minor}")
endif()

if(errors)
  message(FATAL_ERROR "versions disagree:${errors}")
endif()
message(STATUS "versions agree: library ${VERSION}, plugin table ${table_major}.${table_minor} (${table_bytes} bytes), C# binding ${cs_major}.${cs_minor}")
