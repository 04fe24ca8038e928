# libFuzzer targets: tests/fuzz/fuzz_<name>.cpp, each defining LLVMFuzzerTestOneInput.
# Built only with -DCOMOCAP_FUZZ=ON and clang (scripts/fuzz.sh does both). Seeds and the
# interesting inputs found live in tests/fuzz/corpus/<name>/ and are also replayed as regression
# tests by the normal GoogleTest suites of the layers they fuzz.
file(GLOB fuzz_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${fuzz_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_libraries(${name} PRIVATE comocap_core comocap_lab)
endforeach()
