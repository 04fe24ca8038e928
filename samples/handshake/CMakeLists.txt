# The end-to-end sample: simulator -> tracker -> retargeting -> rendering, public C API only.
# comocap_render_shared is defined after the samples, so test for the renderer it wraps.
if(TARGET comocap_render)
  add_executable(handshake handshake.c)
  set_target_properties(handshake PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
  target_compile_definitions(handshake PRIVATE _POSIX_C_SOURCE=200809L
    SAMPLE_DATA_DIR="${CMAKE_SOURCE_DIR}/samples/data")
  target_link_libraries(handshake PRIVATE comocap_render_shared comocap comocap_warnings m)
  if(COMOCAP_BUILD_TESTS)
    # A short headless range around the start of the handshake. Label "slow-under-asan": OSMesa
    # under AddressSanitizer takes minutes, so the sanitizer run may skip it (ctest -LE).
    add_test(NAME sample_handshake_headless
      COMMAND handshake --frames 0:150 --every 50 --side-by-side --size 160x120 --out ${CMAKE_BINARY_DIR}/handshake-test)
    set_tests_properties(sample_handshake_headless PROPERTIES LABELS "sample;render;slow-under-asan"
      PASS_REGULAR_EXPRESSION "summary.txt are in")
    add_test(NAME sample_handshake_bad_frames COMMAND handshake --frames 9:3)
    set_tests_properties(sample_handshake_bad_frames PROPERTIES LABELS "sample" WILL_FAIL ON)
  endif()
endif()
