cmake_minimum_required(VERSION 3.20)
# The one source of the library version is the public header (COMOCAP_HEADER_VERSION in
# sdk/include/comocap/comocap.h), read here, rather than project(VERSION) configured into a
# generated header: comocap.h is compiled straight from sdk/include with no configure step (the
# guide's examples in scripts/build-docs.sh, the plugin and its host, engines that copy the
# headers), so a generated comocap_version.h would be missing there. Everything else derives from
# it (SOVERSION, comocapConfigVersion.cmake, the .pc files, comocap_get_version_string()), and the
# version_consistency test (tests/version/check_versions.cmake) fails while a doc or the C#
# binding states another.
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/sdk/include/comocap/comocap.h COMOCAP_VERSION_LINE
     REGEX "^#define COMOCAP_HEADER_VERSION COMOCAP_MAKE_VERSION\\(")
if(NOT COMOCAP_VERSION_LINE MATCHES "MAKE_VERSION\\(([0-9]+), *([0-9]+), *([0-9]+)\\)")
  message(FATAL_ERROR "sdk/include/comocap/comocap.h: no '#define COMOCAP_HEADER_VERSION COMOCAP_MAKE_VERSION(a, b, c)'")
endif()
project(comocap VERSION ${CMAKE_MATCH_1}.${CMAKE_MATCH_2}.${CMAKE_MATCH_3} LANGUAGES C CXX
        DESCRIPTION "Cooperative motion capture SDK: live multi-user avatar poses from ranges")

option(COMOCAP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(COMOCAP_BUILD_RENDER "Build the OpenGL renderer (OSMesa and GLFW)" ON)
option(COMOCAP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(COMOCAP_FUZZ "Build libFuzzer targets (needs clang)" OFF)
# Precompiled GoogleTest and Eigen headers, shared by every test executable: about 2 s of parsing
# saved per test source. Off under a compiler launcher (ccache does not cache PCH builds unless
# configured for them), so that incremental developer builds keep their cache hits.
if(CMAKE_CXX_COMPILER_LAUNCHER)
  set(comocap_pch_default OFF)
else()
  set(comocap_pch_default ON)
endif()
option(COMOCAP_TEST_PCH "Precompile the GoogleTest and Eigen headers for the tests" ${comocap_pch_default})
set(COMOCAP_ARCH "" CACHE STRING "Value for -march (empty = compiler default; 'native' for local benchmarks)")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 99)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_CXX_VISIBILITY_PRESET hidden)
set(CMAKE_C_VISIBILITY_PRESET hidden)
set(CMAKE_VISIBILITY_INLINES_HIDDEN ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(GNUInstallDirs)
find_package(Eigen3 3.4 REQUIRED CONFIG)
find_package(nlohmann_json 3.10 REQUIRED CONFIG)
find_package(TinyGLTF 2.7 REQUIRED CONFIG)
find_package(CLI11 REQUIRED CONFIG)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)

# Warnings for the project's own code only; third-party headers come in as system includes.
add_library(comocap_warnings INTERFACE)
target_compile_options(comocap_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic>
  $<$<AND:$<COMPILE_LANGUAGE:CXX>,$<CXX_COMPILER_ID:GNU>>:-Wshadow=local -Wno-psabi>
  $<$<COMPILE_LANGUAGE:C>:-Wall -Wextra -Wpedantic>)
if(COMOCAP_ARCH)
  add_compile_options(-march=${COMOCAP_ARCH})
  # GCC 12 reports false maybe-uninitialized warnings from inside its own AVX-512 headers.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-Wno-maybe-uninitialized>)
  endif()
endif()
if(COMOCAP_FUZZ)
  # Coverage feedback from inside the library too, not only from the fuzz entry points.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(COMOCAP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # C programs (the plugin host, the C API tests) load the C++ library: clang must give them the
  # C++ part of the UBSan runtime too.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    add_link_options(-fsanitize-link-c++-runtime)
  endif()
endif()

# Shared libraries are linked with --no-undefined, except in clang's instrumented builds: clang
# links the sanitizer runtime into executables only, and a shared library finds it at load time.
set(COMOCAP_NO_UNDEFINED -Wl,--no-undefined)
if((COMOCAP_SANITIZE OR COMOCAP_FUZZ) AND CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  set(COMOCAP_NO_UNDEFINED "")
endif()

# ---- the layers: one static library per folder of sdk/src ----------------------------------
# The data's way (docs/architecture.md): core -> io (a RecordSink of core) -> filter; core -> motion -> sim, retarget;
# core -> avatar -> retarget. No layer links against that direction. Each
# layer links PUBLIC exactly the layers it includes, and its headers are reachable only through
# its target: sdk/src is on no include path; each layer gets an include root of its own in the
# build tree, ${CMAKE_BINARY_DIR}/layer-include/<layer>/, holding one link <layer> ->
# sdk/src/<layer>. So `#include "sim/scenario.hpp"` compiles only in a target that links the sim layer
# (tests/layers checks that a wrong include fails to build). scripts/check-architecture.sh keeps
# the table in docs/architecture.md equal to these edges.
# comocap_layer_include(<target> <name> [<folder>]): the folder (default sdk/src/<name>) reachable
# as "<name>/..." from the target and whatever links it.
function(comocap_layer_include target layer)
  set(folder ${CMAKE_SOURCE_DIR}/sdk/src/${layer})
  if(ARGC GREATER 2)
    set(folder ${ARGV2})
  endif()
  set(root ${CMAKE_BINARY_DIR}/layer-include/${layer})
  file(MAKE_DIRECTORY ${root})
  file(CREATE_LINK ${folder} ${root}/${layer} SYMBOLIC)
  get_target_property(type ${target} TYPE)
  if(type STREQUAL "INTERFACE_LIBRARY")
    target_include_directories(${target} INTERFACE $<BUILD_INTERFACE:${root}>)
  else()
    target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${root}>)
  endif()
endfunction()
# comocap_add_layer(<layer> [LINKS <layer>...] [PUBLIC_DEPS <target>...] [PRIVATE_DEPS <target>...])
# -> comocap_layer_<layer>, the sources sdk/src/<layer>/*.cpp.
function(comocap_add_layer layer)
  cmake_parse_arguments(arg "" "" "LINKS;PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/sdk/src/${layer}/*.cpp)
  add_library(comocap_layer_${layer} STATIC ${sources})
  comocap_layer_include(comocap_layer_${layer} ${layer})
  list(TRANSFORM arg_LINKS PREPEND comocap_layer_)
  target_link_libraries(comocap_layer_${layer} PUBLIC ${arg_LINKS} ${arg_PUBLIC_DEPS}
                        PRIVATE ${arg_PRIVATE_DEPS} comocap_warnings)
endfunction()

# core: ids, status codes (the public comocap.h), limits, the rig and its JSON file.
comocap_add_layer(core PUBLIC_DEPS Eigen3::Eigen nlohmann_json::nlohmann_json Threads::Threads)
target_include_directories(comocap_layer_core PUBLIC $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/sdk/include>)
target_compile_definitions(comocap_layer_core PUBLIC COMOCAP_BUILDING_LIBRARY)
# filter: the tracker (motion and range models, the steps, observability).
comocap_add_layer(filter LINKS core PUBLIC_DEPS Threads::Threads)
# motion: motion data: BVH and CSV motion files, transceiver placement and room layouts.
comocap_add_layer(motion LINKS core)
# sim: the measurement model (the scenario: simulated ranges, headset fixes, truth).
comocap_add_layer(sim LINKS core motion)
# io: the wire format, UDP, recordings, ordering and ingest.
comocap_add_layer(io LINKS core PUBLIC_DEPS Threads::Threads)
# avatar: glTF/VRM import (the only user of tinygltf, whose header includes stb_image), skinning.
comocap_add_layer(avatar LINKS core PRIVATE_DEPS TinyGLTF::TinyGLTF PkgConfig::STB)
# retarget: skeleton, solver, calibration, avatar retargeting, contacts. Its reference skeleton
# uses motion's BVH parser (motion/bvh.hpp) and transceiver placement (motion/placement.hpp).
comocap_add_layer(retarget LINKS core avatar motion)

# comocap_core: every layer below the C API, the one target the API, the tool, the plugin, the
# tests and the fuzz targets link.
set(COMOCAP_CORE_LAYERS core filter motion sim io avatar retarget)
add_library(comocap_core INTERFACE)
foreach(layer ${COMOCAP_CORE_LAYERS})
  target_link_libraries(comocap_core INTERFACE comocap_layer_${layer})
endforeach()
# The source tree's path is compiled into the in-tree programs only (the tool's sample data, the
# tests' fixtures), never into a library that is installed (tests/install checks the installed
# files do not contain it).
add_library(comocap_source_dir INTERFACE)
target_compile_definitions(comocap_source_dir INTERFACE COMOCAP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# ---- the published shared library: the C API only ------------------------------------------
# The API layer is compiled once (an object library) into both the shared library and the
# static archive the tool and the plugin use.
file(GLOB COMOCAP_API_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/sdk/src/api/*.cpp)
# comocap_api_headers: the API layer's include root ("api/...", for the tool and the render API)
# on top of every layer.
add_library(comocap_api_headers INTERFACE)
comocap_layer_include(comocap_api_headers api)
target_link_libraries(comocap_api_headers INTERFACE comocap_core)
add_library(comocap_api_objects OBJECT ${COMOCAP_API_SOURCES})
target_link_libraries(comocap_api_objects PRIVATE comocap_api_headers comocap_warnings)
add_library(comocap SHARED $<TARGET_OBJECTS:comocap_api_objects>)
add_library(comocap::comocap ALIAS comocap)
target_link_libraries(comocap PRIVATE comocap_core comocap_warnings)
target_include_directories(comocap PUBLIC
  $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/sdk/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
set_target_properties(comocap PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
# Only comocap_* symbols leave the library (static libstdc++ parts stay hidden).
target_link_options(comocap PRIVATE
  -Wl,--version-script=${CMAKE_SOURCE_DIR}/sdk/src/api/exports.map ${COMOCAP_NO_UNDEFINED})
set_property(TARGET comocap APPEND PROPERTY LINK_DEPENDS ${CMAKE_SOURCE_DIR}/sdk/src/api/exports.map)
# The API layer's object code is also used in-tree by the tool (static, all symbols).
add_library(comocap_api_static STATIC $<TARGET_OBJECTS:comocap_api_objects>)
target_link_libraries(comocap_api_static PUBLIC comocap_api_headers PRIVATE comocap_warnings)

# ---- the renderer (OpenGL 3.3 core; OSMesa off-screen, GLFW window) --------------------------
# The renderer calls no gl* symbol directly: each context loads its own entry points (OSMesa's
# GetProcAddress, glfwGetProcAddress), and libOSMesa is opened with dlopen at run time. So neither
# libGL nor libOSMesa is on the link line and the OSMesa/GLVND link-order trap cannot happen
# (docs/renderer.md); a machine without OSMesa gets COMOCAP_ERROR_GL_CONTEXT, not a loader error.
if(COMOCAP_BUILD_RENDER)
  find_package(glfw3 3.3 REQUIRED CONFIG)
  find_path(COMOCAP_GLCOREARB_DIR GL/glcorearb.h REQUIRED)
  file(GLOB COMOCAP_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/sdk/src/render/*.cpp)
  if(COMOCAP_RENDER_SOURCES)
    add_library(comocap_render STATIC ${COMOCAP_RENDER_SOURCES})
    comocap_layer_include(comocap_render render)
    target_link_libraries(comocap_render PUBLIC comocap_layer_core comocap_layer_avatar glfw ${CMAKE_DL_LIBS}
                          PRIVATE PkgConfig::STB comocap_warnings)
    target_include_directories(comocap_render SYSTEM PUBLIC ${COMOCAP_GLCOREARB_DIR})
        # Shaders are found at run time (render/shader_dir.cpp): <dir of the module>/<this relative
    # path> is where `cmake --install` puts them, relative to the installed libcomocap_render.so,
    # so an installed tree can be moved; no absolute path is compiled in.
    file(RELATIVE_PATH COMOCAP_SHADER_RELATIVE_DIR ${CMAKE_INSTALL_FULL_LIBDIR}
         ${CMAKE_INSTALL_FULL_DATADIR}/comocap/shaders)
    target_compile_definitions(comocap_render PRIVATE
      COMOCAP_SHADER_RELATIVE_DIR="${COMOCAP_SHADER_RELATIVE_DIR}")
    # The build tree mirrors that layout: bin/ and lib/ beside share/comocap/shaders, a link to the
    # source shaders (edits take effect without a build step).
    file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/share/comocap)
    file(CREATE_LINK ${CMAKE_SOURCE_DIR}/shaders ${CMAKE_BINARY_DIR}/share/comocap/shaders SYMBOLIC)
    if(COMOCAP_BUILD_TESTS)
      # The command line: frames written, and bad input refused with exit code 2 and a message
      # (tests/render/render_cli_test.cpp draws a recording). The GLFW viewer runs in
      # scripts/window-test.sh (Xvfb).
      set(avatars "${CMAKE_SOURCE_DIR}/samples/data/avatars/human-male.glb,${CMAKE_SOURCE_DIR}/samples/data/avatars/cryptovoxels_vrm0.vrm")
      set(render_cli_cases
        "reach|0|wrote 2 frames|--scenario reach --frames 46:47 --size 160x120 --camera contact --overlay transceivers,ellipsoids,links"
        "size_zero|2|outside 1..8192|--scenario reach --size 0x512"
        "size_huge|2|outside 1..8192|--scenario reach --size 100000x100000"
        "bad_camera|2|unknown camera|--scenario reach --camera fisheye"
        "bad_frames|2|is not A:B|--scenario reach --frames 9:3"
        "both_sources|2|exactly one of|--scenario reach --recording x.rec"
        "handshake|0|wrote 2 frames|--scenario handshake --frames 36:37 --size 128x128 --camera contact --overlay transceivers,ellipsoids,links"
        "bad_scenario|2|unknown scenario|--scenario dance"
        "recording_missing|2|missing.rec|--recording ${CMAKE_BINARY_DIR}/missing.rec")
      foreach(case ${render_cli_cases})
        string(REPLACE "|" ";" parts "${case}")
        list(GET parts 0 name)
        list(GET parts 1 code)
        list(GET parts 2 expect)
        list(GET parts 3 args)
        add_test(NAME render_cli_${name}
          COMMAND sh -c "out=$(\"$0\" render --avatar ${avatars} ${args} --out ${CMAKE_BINARY_DIR}/render-cli 2>&1); rc=$?; echo \"$out\"; echo \"exit code $rc\"; test $rc -eq ${code} && echo \"$out\" | grep -qF -- '${expect}'"
                  $<TARGET_FILE:comocap_tool>)
        set_tests_properties(render_cli_${name} PROPERTIES LABELS render
                             FAIL_REGULAR_EXPRESSION "Segmentation|Aborted|terminate called")
      endforeach()
    endif()
  endif()
endif()

# ---- the lab: what the tool, the tests, the benchmarks and the fuzz targets use, never installed
# Evaluation against the truth and the bounds (PCRLB), the reference filters (the tests' textbook
# EKF, the benchmarks' dense baselines), synthetic scenes and sessions (the walkers' rooms, the
# filter tests' scenes, the CMU handshake, the I/O tests' sessions) and the frame sources of
# `comocap render` (with the renderer only). In no layer and in neither shared library: the C API
# and the install do not contain it.
# "lab/..." through its own include root, like a layer's.
file(GLOB COMOCAP_LAB_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/lab/*.cpp)
if(NOT TARGET comocap_render)
  list(REMOVE_ITEM COMOCAP_LAB_SOURCES ${CMAKE_SOURCE_DIR}/lab/frame_source.cpp)  # needs the renderer
endif()
add_library(comocap_lab STATIC ${COMOCAP_LAB_SOURCES})
comocap_layer_include(comocap_lab lab ${CMAKE_SOURCE_DIR}/lab)
target_link_libraries(comocap_lab PUBLIC comocap_layer_core comocap_layer_filter comocap_layer_motion
                      comocap_layer_sim comocap_layer_io PRIVATE comocap_warnings)
if(TARGET comocap_render)
  target_link_libraries(comocap_lab PUBLIC comocap_render)
endif()

# ---- the command line tool -------------------------------------------------------------------
file(GLOB COMOCAP_TOOL_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tools/comocap/*.cpp)
add_executable(comocap_tool ${COMOCAP_TOOL_SOURCES})
# The benchmarks record what they were built with beside their timings (run_info.cpp).
set_source_files_properties(${CMAKE_SOURCE_DIR}/tools/comocap/run_info.cpp PROPERTIES COMPILE_DEFINITIONS
  "COMOCAP_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\";COMOCAP_ARCH=\"${COMOCAP_ARCH}\"")
set_target_properties(comocap_tool PROPERTIES OUTPUT_NAME comocap)
target_link_libraries(comocap_tool PRIVATE comocap_api_static comocap_lab CLI11::CLI11 PkgConfig::STB comocap_warnings
                      comocap_source_dir)
if(TARGET comocap_render)
  target_link_libraries(comocap_tool PRIVATE comocap_render)
  target_compile_definitions(comocap_tool PRIVATE COMOCAP_HAVE_RENDER=1)
endif()

# ---- samples, plugin -------------------------------------------------------------------------
if(COMOCAP_BUILD_TESTS)
  enable_testing()  # before the subdirectories, which register their own tests
endif()
foreach(sub plugin samples)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${sub}/CMakeLists.txt)
    add_subdirectory(${sub})
  endif()
endforeach()

# ---- tests -----------------------------------------------------------------------------------
if(COMOCAP_BUILD_TESTS)
  add_subdirectory(tests)
endif()

if(COMOCAP_FUZZ)
  add_subdirectory(tests/fuzz ${CMAKE_BINARY_DIR}/fuzz)
endif()

# ---- the public rendering API: libcomocap_render.so (comocap_render.h) -----------------------
# A shared library of its own, so that a program that only tracks never loads GL or GLFW. It
# links libcomocap for the avatar handles it draws (one copy of tracker, retarget and avatar
# state) and the static renderer internals, hidden by its exports map (comocap_render_* only).
if(TARGET comocap_render)
  add_library(comocap_render_shared SHARED ${CMAKE_SOURCE_DIR}/sdk/src/render_api/api_render.cpp)
  add_library(comocap::render ALIAS comocap_render_shared)
  set_target_properties(comocap_render_shared PROPERTIES OUTPUT_NAME comocap_render
    VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
  target_link_libraries(comocap_render_shared PUBLIC comocap
                        PRIVATE comocap_render comocap_api_headers comocap_warnings)
  target_link_options(comocap_render_shared PRIVATE
    -Wl,--version-script=${CMAKE_SOURCE_DIR}/sdk/src/render_api/render_exports.map ${COMOCAP_NO_UNDEFINED})
  set_property(TARGET comocap_render_shared APPEND PROPERTY LINK_DEPENDS
    ${CMAKE_SOURCE_DIR}/sdk/src/render_api/render_exports.map)
  if(TARGET test_api_render)
    target_link_libraries(test_api_render PRIVATE comocap_render_shared)
  endif()
  if(TARGET test_api_handle)  # the renderer's handles are checked with the others'
    target_link_libraries(test_api_handle PRIVATE comocap_render_shared)
    target_compile_definitions(test_api_handle PRIVATE COMOCAP_TEST_RENDER=1)
  endif()
endif()

# ---- install: headers, shared libraries, shaders, CMake package, pkg-config ------------------
# The package: comocap::comocap always, comocap::render (COMPONENTS render) when the renderer was
# built. Only the shared libraries are exported; their static internals (comocap_core,
# comocap_render, glfw, the GL header directory) are PRIVATE and stay out of the interface.
include(CMakePackageConfigHelpers)
install(TARGETS comocap EXPORT comocapTargets
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
set(COMOCAP_HEADERS_EXCLUDE)
if(NOT TARGET comocap_render_shared)
  set(COMOCAP_HEADERS_EXCLUDE PATTERN comocap_render.h EXCLUDE)  # its library is not installed
endif()
install(DIRECTORY sdk/include/comocap DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} ${COMOCAP_HEADERS_EXCLUDE})
install(EXPORT comocapTargets NAMESPACE comocap:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/comocap)
if(TARGET comocap_render_shared)
  # EXPORT_NAME render: comocap::render, the in-tree alias name.
  set_target_properties(comocap_render_shared PROPERTIES EXPORT_NAME render)
  install(TARGETS comocap_render_shared EXPORT comocapRenderTargets
          LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR}
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT comocapRenderTargets NAMESPACE comocap:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/comocap)
  # Found at run time relative to the installed library (render/shader_dir.hpp).
  install(DIRECTORY shaders/ DESTINATION ${CMAKE_INSTALL_DATADIR}/comocap/shaders)
endif()
configure_package_config_file(cmake/comocapConfig.cmake.in
  ${CMAKE_BINARY_DIR}/comocapConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/comocap)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/comocapConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMajorVersion)
install(FILES ${CMAKE_BINARY_DIR}/comocapConfig.cmake ${CMAKE_BINARY_DIR}/comocapConfigVersion.cmake
        DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/comocap)
file(RELATIVE_PATH COMOCAP_PC_UP /root/${CMAKE_INSTALL_LIBDIR}/pkgconfig /root)
configure_file(cmake/comocap.pc.in ${CMAKE_BINARY_DIR}/comocap.pc @ONLY)
install(FILES ${CMAKE_BINARY_DIR}/comocap.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
if(TARGET comocap_render_shared)
  configure_file(cmake/comocap_render.pc.in ${CMAKE_BINARY_DIR}/comocap_render.pc @ONLY)
  install(FILES ${CMAKE_BINARY_DIR}/comocap_render.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
endif()
