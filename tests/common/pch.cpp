// The object the tests' precompiled header (tests/CMakeLists.txt, COMOCAP_TEST_PCH) is built with.
