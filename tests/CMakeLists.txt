find_package(GTest REQUIRED)
include(GoogleTest)

# The tests' compile definitions (one set for every test executable, so that they can share one
# precompiled header).
set(COMOCAP_TEST_DEFINITIONS
  COMOCAP_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data"
  COMOCAP_SAMPLE_DATA_DIR="${CMAKE_SOURCE_DIR}/samples/data"
  COMOCAP_BINARY_DIR="${CMAKE_BINARY_DIR}"
  COMOCAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}"  # fixtures; the libraries do not have it
  COMOCAP_TEST_SHADER_DIR="${CMAKE_SOURCE_DIR}/shaders"
  COMOCAP_PROJECT_VERSION="${PROJECT_VERSION}")
if(COMOCAP_TEST_PCH)
  # An executable (with gtest_main, no test of its own), so that it is compiled with the tests'
  # flags (-fPIE): GCC uses a precompiled header only under the options it was made with.
  add_executable(comocap_test_pch ${CMAKE_CURRENT_SOURCE_DIR}/common/pch.cpp)
  target_link_libraries(comocap_test_pch PRIVATE GTest::gtest_main Eigen3::Eigen comocap_warnings)
  target_compile_definitions(comocap_test_pch PRIVATE ${COMOCAP_TEST_DEFINITIONS})
  target_precompile_headers(comocap_test_pch PRIVATE <gtest/gtest.h> <Eigen/Core> <Eigen/Dense>
                            <algorithm> <cmath> <cstdint> <memory> <string> <vector>)
endif()

# One GoogleTest executable per test file: tests/<layer>/<module>_test.cpp -> test_<layer>_<module>.
# Layers link what they test: api tests see only the shared library's C API.
function(comocap_add_layer_tests layer)
  file(GLOB test_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${layer}/*_test.cpp)
  foreach(src ${test_sources})
    get_filename_component(stem ${src} NAME_WE)
    string(REGEX REPLACE "_test$" "" module ${stem})
    if(layer STREQUAL "api" AND module STREQUAL "render" AND NOT TARGET comocap_render)
      continue()  # the public render API is built only with the renderer
    endif()
    set(target test_${layer}_${module})
    add_executable(${target} ${src})
    target_link_libraries(${target} PRIVATE GTest::gtest_main comocap_warnings ${ARGN})
    target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_definitions(${target} PRIVATE ${COMOCAP_TEST_DEFINITIONS})
    if(COMOCAP_TEST_PCH)
      target_link_libraries(${target} PRIVATE Eigen3::Eigen)  # the precompiled header's includes
      target_precompile_headers(${target} REUSE_FROM comocap_test_pch)
    endif()
    # One label a test (gtest_discover_tests of this CMake does not keep a list of them): the
    # layer; "render" for the GL tests of the public API (make sanitize leaves GL out); "bench" for
    # whole benchmark runs, seconds in Release and minutes under the sanitizers (left out there too).
    set(label ${layer})
    if(layer STREQUAL "api" AND module STREQUAL "render")
      set(label render)
    elseif(layer STREQUAL "tool" AND module MATCHES "^bench_")
      set(label bench)
    endif()
    gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS ${label})
  endforeach()
endfunction()

# The layers' tests, the lab's (tests/lab) and the tool's link the lab (comocap_lab: synthetic
# scenes, the textbook EKF, evaluation); the api tests do not.
comocap_add_layer_tests(core comocap_core comocap_lab)
comocap_add_layer_tests(filter comocap_core comocap_lab)
comocap_add_layer_tests(motion comocap_core comocap_lab)
comocap_add_layer_tests(sim comocap_core comocap_lab)
comocap_add_layer_tests(io comocap_core comocap_lab)
comocap_add_layer_tests(avatar comocap_core comocap_lab)
comocap_add_layer_tests(retarget comocap_core comocap_lab)
comocap_add_layer_tests(lab comocap_core comocap_lab)
comocap_add_layer_tests(api comocap)
comocap_add_layer_tests(tool comocap_api_static comocap_lab)
if(TARGET comocap_render)
  comocap_add_layer_tests(render comocap_render comocap_core comocap_lab)  # the fixtures use every layer
endif()

# The installed package: install to a scratch prefix, then build and run a C99 program against it
# with find_package and with pkg-config (with the render component and a frame drawn from the
# installed shaders when the renderer is built), and check no installed file names this tree.
set(install_test_render OFF)
if(TARGET comocap_render)
  set(install_test_render ON)
endif()
add_test(NAME install_consumer_c99
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DBINARY_DIR=${CMAKE_BINARY_DIR}
          -DWORK_DIR=${CMAKE_BINARY_DIR}/install-test -DC_COMPILER=${CMAKE_C_COMPILER}
          -DVERSION=${PROJECT_VERSION} -DRENDER=${install_test_render}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/install/run_install_test.cmake)
set_tests_properties(install_consumer_c99 PROPERTIES LABELS install TIMEOUT 300)

# Every statement of a version agrees with its one source (comocap.h, read by CMake).
add_test(NAME version_consistency
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/version/check_versions.cmake)
set_tests_properties(version_consistency PROPERTIES LABELS version)

# The API registry (docs/api-reference.md): every generated file (the plugin table and its checks,
# the C# native layer, the struct-layout program, the names, the reference lists, registry.json)
# is what the headers give, and the headers keep the API's rules.
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME api_registry_up_to_date
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/api_registry.py --check)
set_tests_properties(api_registry_up_to_date PROPERTIES LABELS version)

# The layers' boundaries (CMakeLists.txt, docs/architecture.md): a source compiled against the
# filter layer only finds filter's and core's headers, and fails to build when it includes
# retarget's (header not found); one compiled against every layer (comocap_core, what the C API
# is built from) fails when it includes the lab's. Object libraries, out of `all`, built by the
# tests themselves.
foreach(probe wrong right)
  add_library(layer_probe_${probe}_include OBJECT EXCLUDE_FROM_ALL
              ${CMAKE_CURRENT_SOURCE_DIR}/layers/${probe}_include.cpp)
  target_link_libraries(layer_probe_${probe}_include PRIVATE comocap_layer_filter)
endforeach()
add_library(layer_probe_lab_include OBJECT EXCLUDE_FROM_ALL ${CMAKE_CURRENT_SOURCE_DIR}/layers/lab_include.cpp)
target_link_libraries(layer_probe_lab_include PRIVATE comocap_core)
add_test(NAME layer_boundary_wrong_include
  COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
          -DTARGET=layer_probe_wrong_include -DEXPECT=fail -DHEADER=retarget/skeleton.hpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/layers/check_include.cmake)
add_test(NAME layer_boundary_lab_include
  COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
          -DTARGET=layer_probe_lab_include -DEXPECT=fail -DHEADER=lab/evaluate.hpp
          -P ${CMAKE_CURRENT_SOURCE_DIR}/layers/check_include.cmake)
add_test(NAME layer_boundary_right_include
  COMMAND ${CMAKE_COMMAND} -DBINARY_DIR=${CMAKE_BINARY_DIR} -DSOURCE_DIR=${CMAKE_SOURCE_DIR}
          -DTARGET=layer_probe_right_include -DEXPECT=pass
          -P ${CMAKE_CURRENT_SOURCE_DIR}/layers/check_include.cmake)
# All three run the build tool on this tree: one at a time.
set_tests_properties(layer_boundary_wrong_include layer_boundary_lab_include layer_boundary_right_include PROPERTIES
                     LABELS layers RESOURCE_LOCK comocap_build_tree TIMEOUT 300)
