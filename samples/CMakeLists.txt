# One sample per folder; each registers its own tests. (The top level adds this directory before
# it enables testing, so enable it here for the samples' add_test calls to count.)
if(COMOCAP_BUILD_TESTS)
  enable_testing()
endif()
add_subdirectory(plugin_host)
add_subdirectory(handshake)
