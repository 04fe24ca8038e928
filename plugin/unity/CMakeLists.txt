# The C# binding (Comocap.dll) and its test, built with Mono's mcs and run with mono against the
# built plugin. Skipped, with a message, when mono-mcs / mono-runtime are not installed.
find_program(COMOCAP_MCS mcs)
find_program(COMOCAP_MONO mono)
if(NOT COMOCAP_MCS OR NOT COMOCAP_MONO)
  message(STATUS "comocap: mcs or mono not found, the C# binding is not built (apt-get install mono-mcs mono-runtime)")
  return()
endif()

set(unity_out ${CMAKE_BINARY_DIR}/unity)
file(MAKE_DIRECTORY ${unity_out})
# -warnaserror: the binding compiles without a warning at level 4.
add_custom_command(OUTPUT ${unity_out}/Comocap.dll ${unity_out}/Comocap.dll.config
  COMMAND ${COMOCAP_MCS} -nologo -warn:4 -warnaserror+ -target:library -out:${unity_out}/Comocap.dll
          ${CMAKE_CURRENT_SOURCE_DIR}/Comocap.cs ${CMAKE_CURRENT_SOURCE_DIR}/ComocapNative.g.cs
  COMMAND ${CMAKE_COMMAND} -E copy ${CMAKE_CURRENT_SOURCE_DIR}/Comocap.dll.config ${unity_out}/Comocap.dll.config
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/Comocap.cs ${CMAKE_CURRENT_SOURCE_DIR}/ComocapNative.g.cs
          ${CMAKE_CURRENT_SOURCE_DIR}/Comocap.dll.config
  COMMENT "mcs Comocap.dll" VERBATIM)
add_custom_command(OUTPUT ${unity_out}/BindingTest.exe
  COMMAND ${COMOCAP_MCS} -nologo -warn:4 -warnaserror+ -out:${unity_out}/BindingTest.exe
          -r:${unity_out}/Comocap.dll ${CMAKE_CURRENT_SOURCE_DIR}/tests/BindingTest.cs
  DEPENDS ${unity_out}/Comocap.dll ${CMAKE_CURRENT_SOURCE_DIR}/tests/BindingTest.cs
  COMMENT "mcs BindingTest.exe" VERBATIM)
add_custom_target(comocap_unity ALL DEPENDS ${unity_out}/Comocap.dll ${unity_out}/BindingTest.exe comocap_plugin)

if(NOT COMOCAP_BUILD_TESTS)
  return()
endif()

# The C structs' sizes and offsets, for the binding test to compare with its own.
add_executable(plugin_struct_layout ${CMAKE_SOURCE_DIR}/tests/plugin/struct_layout.c)
target_include_directories(plugin_struct_layout PRIVATE ${CMAKE_SOURCE_DIR}/plugin/include ${CMAKE_SOURCE_DIR}/sdk/include)
target_link_libraries(plugin_struct_layout PRIVATE comocap_warnings)
add_dependencies(comocap_unity plugin_struct_layout)
add_test(NAME plugin_struct_layout COMMAND plugin_struct_layout ${unity_out}/layout.txt)
set_tests_properties(plugin_struct_layout PROPERTIES LABELS "plugin;csharp" FIXTURES_SETUP plugin_struct_layout)

# The binding test: the same scene as plugin_host_direct (same frame count), compared to 1e-12.
# Mono finds libcomocap_plugin.so through LD_LIBRARY_PATH (Comocap.dll.config maps the name).
# Not under ASan/UBSan (label nosanitize): mono cannot load a sanitized library without preloading
# the sanitizer runtime.
add_test(NAME plugin_csharp_binding
  COMMAND ${CMAKE_COMMAND} -E env LD_LIBRARY_PATH=$<TARGET_FILE_DIR:comocap_plugin>
          ${COMOCAP_MONO} --debug ${unity_out}/BindingTest.exe
          ${CMAKE_BINARY_DIR}/plugin_host/estimates_direct.txt ${unity_out}/layout.txt 150)
set_tests_properties(plugin_csharp_binding PROPERTIES LABELS "plugin;csharp;nosanitize" TIMEOUT 300
  FIXTURES_REQUIRED "plugin_host_reference;plugin_struct_layout")

# The handshake (the CMU pair through the simulator of table 1.1) in C#: the same cycles as
# plugin_host_handshake, final estimates compared with that test's --out file to 1e-12.
add_test(NAME plugin_csharp_handshake
  COMMAND ${CMAKE_COMMAND} -E env LD_LIBRARY_PATH=$<TARGET_FILE_DIR:comocap_plugin>
          ${COMOCAP_MONO} --debug ${unity_out}/BindingTest.exe --handshake
          ${CMAKE_BINARY_DIR}/plugin_host/handshake_estimates.txt
          ${CMAKE_SOURCE_DIR}/samples/data/mocap/cmu/18_01.bvh ${CMAKE_SOURCE_DIR}/samples/data/mocap/cmu/19_01.bvh 150)
set_tests_properties(plugin_csharp_handshake PROPERTIES LABELS "plugin;csharp;nosanitize" TIMEOUT 300
  FIXTURES_REQUIRED plugin_host_handshake_reference)
