# A C99 host that loads the plugin with dlopen and drives a two-person scene through its table.
# It does not link libcomocap: the headers give it the types, the table gives it the functions.
add_executable(plugin_host plugin_host.c)
target_include_directories(plugin_host PRIVATE ${CMAKE_SOURCE_DIR}/plugin/include ${CMAKE_SOURCE_DIR}/sdk/include)
target_link_libraries(plugin_host PRIVATE comocap_warnings Threads::Threads ${CMAKE_DL_LIBS} m)
# The scene must be reproducible bit for bit by the C# test: no fused multiply-adds.
target_compile_options(plugin_host PRIVATE -ffp-contract=off)
add_dependencies(plugin_host comocap_plugin)

if(COMOCAP_BUILD_TESTS)
  enable_testing()
  set(out ${CMAKE_BINARY_DIR}/plugin_host)
  file(MAKE_DIRECTORY ${out})
  # Short headless run; its final estimates are the reference for the C# binding's test.
  add_test(NAME plugin_host_direct
    COMMAND plugin_host --plugin $<TARGET_FILE:comocap_plugin> --frames 150 --feed direct
            --out ${out}/estimates_direct.txt --max-rms-mm 5)
  set_tests_properties(plugin_host_direct PROPERTIES LABELS "plugin;sample" FIXTURES_SETUP plugin_host_reference)
  # The same scene fed from a network thread through the inbox: the same final estimates.
  add_test(NAME plugin_host_inbox
    COMMAND plugin_host --plugin $<TARGET_FILE:comocap_plugin> --frames 150 --feed inbox
            --out ${out}/estimates_inbox.txt --max-rms-mm 5)
  set_tests_properties(plugin_host_inbox PROPERTIES LABELS "plugin;sample;tsan" FIXTURES_SETUP plugin_host_inbox_estimates)
  add_test(NAME plugin_host_inbox_matches_direct
    COMMAND ${CMAKE_COMMAND} -E compare_files ${out}/estimates_direct.txt ${out}/estimates_inbox.txt)
  set_tests_properties(plugin_host_inbox_matches_direct PROPERTIES LABELS "plugin;sample"
    FIXTURES_REQUIRED "plugin_host_reference;plugin_host_inbox_estimates")
  # The CMU handshake through the simulator of table 1.1, a short range; its final estimates are
  # the reference for the C# binding's handshake run.
  set(cmu ${CMAKE_SOURCE_DIR}/samples/data/mocap/cmu)
  add_test(NAME plugin_host_handshake
    COMMAND plugin_host --plugin $<TARGET_FILE:comocap_plugin> --scene handshake --frames 150
            --bvh-a ${cmu}/18_01.bvh --bvh-b ${cmu}/19_01.bvh --out ${out}/handshake_estimates.txt
            --max-rms-mm 10)
  set_tests_properties(plugin_host_handshake PROPERTIES LABELS "plugin;sample" FIXTURES_SETUP plugin_host_handshake_reference)
  # Bad input: exit code 2 and a message; a missing plugin: exit code 1.
  set(expect ${CMAKE_SOURCE_DIR}/tests/plugin/expect_exit.cmake)
  add_test(NAME plugin_host_bad_option
    COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:plugin_host>;--frames;zero" -DEXIT=2
            "-DPATTERN=--frames wants an integer" -P ${expect})
  add_test(NAME plugin_host_bad_method
    COMMAND ${CMAKE_COMMAND}
            "-DCOMMAND=$<TARGET_FILE:plugin_host>;--plugin;$<TARGET_FILE:comocap_plugin>;--method;kalman"
            -DEXIT=2 "-DPATTERN=--method wants comocap" -P ${expect})
  add_test(NAME plugin_host_missing_plugin
    COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:plugin_host>;--plugin;${out}/no-such-plugin.so"
            -DEXIT=1 "-DPATTERN=cannot load .*no-such-plugin.so" -P ${expect})
  # A host asking for a table major the plugin does not have is refused, and says so.
  add_test(NAME plugin_host_refused_major
    COMMAND ${CMAKE_COMMAND}
            "-DCOMMAND=$<TARGET_FILE:plugin_host>;--plugin;$<TARGET_FILE:comocap_plugin>;--api-version;1.4"
            -DEXIT=1 "-DPATTERN=refused table version 1.4 .result -7, COMOCAP_ERROR_VERSION_UNSUPPORTED" -P ${expect})
  add_test(NAME plugin_host_bad_scene
    COMMAND ${CMAKE_COMMAND} "-DCOMMAND=$<TARGET_FILE:plugin_host>;--scene;dance" -DEXIT=2
            "-DPATTERN=--scene wants synthetic or handshake" -P ${expect})
  add_test(NAME plugin_host_handshake_missing_bvh
    COMMAND ${CMAKE_COMMAND}
            "-DCOMMAND=$<TARGET_FILE:plugin_host>;--plugin;$<TARGET_FILE:comocap_plugin>;--scene;handshake;--bvh-a;${out}/no-such.bvh;--bvh-b;${cmu}/19_01.bvh"
            -DEXIT=1 "-DPATTERN=sim_scenario_create_bvh failed: COMOCAP_ERROR_FILE_IO.*no-such.bvh" -P ${expect})
  set_tests_properties(plugin_host_bad_option plugin_host_bad_method plugin_host_missing_plugin plugin_host_refused_major
    plugin_host_bad_scene plugin_host_handshake_missing_bvh
    PROPERTIES LABELS "plugin;sample")
endif()
