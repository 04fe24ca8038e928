# The engine plugin: one shared library with the whole SDK inside and one exported symbol,
# comocap_plugin_get_api (see include/comocap/comocap_plugin.h and docs/plugin.md).
file(GLOB COMOCAP_PLUGIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(comocap_plugin SHARED ${COMOCAP_PLUGIN_SOURCES})
add_library(comocap::plugin ALIAS comocap_plugin)
target_include_directories(comocap_plugin PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(comocap_plugin PRIVATE comocap_api_static comocap_warnings)
# Engines copy and load one file by name (Unity: Assets/Plugins/x86_64/libcomocap_plugin.so), so
# no SONAME version chain. Everything but the entry point stays local, including the comocap_*
# functions of the static API it carries, so it can sit next to another libcomocap in a process.
target_link_options(comocap_plugin PRIVATE
  -Wl,--version-script=${CMAKE_CURRENT_SOURCE_DIR}/exports.map ${COMOCAP_NO_UNDEFINED}
  -Wl,--exclude-libs,ALL)
set_property(TARGET comocap_plugin APPEND PROPERTY LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/exports.map)

install(TARGETS comocap_plugin OPTIONAL LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(FILES include/comocap/comocap_plugin.h DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/comocap)
install(DIRECTORY unity/ DESTINATION ${CMAKE_INSTALL_DATADIR}/comocap/unity
        FILES_MATCHING PATTERN "*.cs" PATTERN "*.config" PATTERN "tests" EXCLUDE)

# The top level adds this directory before it enables testing: enable it here for add_test.
if(COMOCAP_BUILD_TESTS)
  enable_testing()
endif()

# The C# binding for Unity-style engines (and its test).
add_subdirectory(unity)

if(NOT COMOCAP_BUILD_TESTS)
  return()
endif()

# ---- tests (tests/plugin/) ------------------------------------------------------------------
set(plugin_tests ${CMAKE_SOURCE_DIR}/tests/plugin)
find_package(GTest REQUIRED)
include(GoogleTest)

# The table, its negotiation and the inbox, through the entry point (dlopen), like a host.
add_executable(test_plugin_api ${plugin_tests}/plugin_api_test.cpp)
target_link_libraries(test_plugin_api PRIVATE GTest::gtest_main comocap_warnings ${CMAKE_DL_LIBS})
target_include_directories(test_plugin_api PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include
                           ${CMAKE_SOURCE_DIR}/sdk/include)
target_compile_definitions(test_plugin_api PRIVATE COMOCAP_PLUGIN_PATH="$<TARGET_FILE:comocap_plugin>"
                           COMOCAP_PLUGIN_HEADER="${CMAKE_CURRENT_SOURCE_DIR}/include/comocap/comocap_plugin.h"
                           COMOCAP_SAMPLE_DATA_DIR="${CMAKE_SOURCE_DIR}/samples/data")
add_dependencies(test_plugin_api comocap_plugin)
gtest_discover_tests(test_plugin_api DISCOVERY_TIMEOUT 60 PROPERTIES LABELS plugin)

# Only the entry point is exported.
add_test(NAME plugin_exports
  COMMAND ${CMAKE_COMMAND} -DLIBRARY=$<TARGET_FILE:comocap_plugin> -DNM=${CMAKE_NM}
          -P ${plugin_tests}/check_exports.cmake)
set_tests_properties(plugin_exports PROPERTIES LABELS plugin)

# One producer thread and one consumer polling per frame; scripts/tsan-test.sh runs it under
# ThreadSanitizer (label tsan).
add_executable(test_plugin_inbox_threads ${plugin_tests}/inbox_threads_test.c)
target_link_libraries(test_plugin_inbox_threads PRIVATE comocap_warnings Threads::Threads ${CMAKE_DL_LIBS} m)
target_include_directories(test_plugin_inbox_threads PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include
                           ${CMAKE_SOURCE_DIR}/sdk/include)
add_dependencies(test_plugin_inbox_threads comocap_plugin)
add_test(NAME plugin_inbox_threads
  COMMAND test_plugin_inbox_threads $<TARGET_FILE:comocap_plugin>)
set_tests_properties(plugin_inbox_threads PROPERTIES LABELS "plugin;tsan" TIMEOUT 300)
