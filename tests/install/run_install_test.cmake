# Installs the built tree into a scratch prefix, then builds a C99 consumer against it twice:
# with find_package(comocap) and with pkg-config. Each consumer must run and exit 0. With RENDER:
# the same for comocap::render / comocap_render.pc, and one frame drawn with the shaders the
# installed libcomocap_render.so finds beside itself (not the build tree's). Last, no installed
# file may contain the source or build directory's path.
#   cmake -DSOURCE_DIR= -DBINARY_DIR= -DWORK_DIR= -DC_COMPILER= -DVERSION= -DRENDER=ON|OFF -P ...
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)
unset(ENV{COMOCAP_SHADER_DIR})  # the lookup under test, not an override

function(run)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  endif()
  message(STATUS "${out}")
endfunction()

run(${CMAKE_COMMAND} --install ${BINARY_DIR} --prefix ${prefix})
set(expected include/comocap/comocap.h lib/pkgconfig/comocap.pc lib/cmake/comocap/comocapConfig.cmake
             lib/cmake/comocap/comocapConfigVersion.cmake lib/libcomocap.so)
if(RENDER)
  string(REGEX MATCH "^[0-9]+" major "${VERSION}")
  list(APPEND expected include/comocap/comocap_render.h lib/pkgconfig/comocap_render.pc
       lib/cmake/comocap/comocapRenderTargets.cmake lib/libcomocap_render.so lib/libcomocap_render.so.${major}
       lib/libcomocap_render.so.${VERSION})
  foreach(s avatar floor overlay)
    list(APPEND expected share/comocap/shaders/${s}.vert share/comocap/shaders/${s}.frag)
  endforeach()
endif()
foreach(f ${expected})
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "install is missing ${f}")
  endif()
endforeach()
if(RENDER AND NOT IS_SYMLINK ${prefix}/lib/libcomocap_render.so)
  message(FATAL_ERROR "lib/libcomocap_render.so is not the SOVERSION link")
endif()

# 0) No installed file names the trees it was built from (binary files included: an absolute
#    shader path, an RPATH or an include directory would show here).
file(GLOB_RECURSE installed LIST_DIRECTORIES false ${prefix}/*)
foreach(f ${installed})
  foreach(tree ${SOURCE_DIR} ${BINARY_DIR})
    string(REGEX REPLACE "([][+.*?()^$|\\])" "\\\\\\1" tree_regex "${tree}")
    file(STRINGS ${f} hits LIMIT_COUNT 1 REGEX "${tree_regex}")
    if(hits)
      file(RELATIVE_PATH rel ${prefix} ${f})
      message(FATAL_ERROR "installed ${rel} contains the path ${tree}: ${hits}")
    endif()
  endforeach()
endforeach()
list(LENGTH installed n)
message(STATUS "${n} installed files, none names ${SOURCE_DIR} or ${BINARY_DIR}")

# 1) find_package (COMPONENTS render with the renderer)
run(${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/install/consumer -B ${WORK_DIR}/consumer-build
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_C_COMPILER=${C_COMPILER} -DCMAKE_BUILD_TYPE=Release
    -DCONSUMER_RENDER=${RENDER})
run(${CMAKE_COMMAND} --build ${WORK_DIR}/consumer-build)
run(${WORK_DIR}/consumer-build/consumer)

# A frame drawn from the installed tree: the shaders must come from <prefix>/share/comocap/shaders,
# found beside the installed library; with them moved away creation fails naming that directory
# (so nothing else, such as the build tree, is looked at).
set(render_ran OFF)
function(run_render)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  message(STATUS "${out}${err}")
  if(rc EQUAL 77)
    set(render_ran SKIPPED PARENT_SCOPE)
  elseif(NOT rc EQUAL 0)
    message(FATAL_ERROR "failed (${rc}): ${ARGN}\n${out}\n${err}")
  else()
    set(render_ran ON PARENT_SCOPE)
  endif()
endfunction()
if(RENDER)
  set(shaders ${prefix}/share/comocap/shaders)
  run_render(${WORK_DIR}/consumer-build/consumer_render ${shaders})
  if(render_ran STREQUAL "ON")
    file(RENAME ${shaders} ${shaders}.away)
    run_render(${WORK_DIR}/consumer-build/consumer_render --missing ${shaders})
    file(RENAME ${shaders}.away ${shaders})
  endif()
  # find_package(COMPONENTS render) against a package without the component fails, clearly.
  file(COPY ${prefix}/lib/cmake DESTINATION ${WORK_DIR}/no-render/lib)
  file(COPY ${prefix}/lib/libcomocap.so ${prefix}/lib/libcomocap.so.${major} ${prefix}/lib/libcomocap.so.${VERSION}
       DESTINATION ${WORK_DIR}/no-render/lib)
  file(REMOVE ${WORK_DIR}/no-render/lib/cmake/comocap/comocapRenderTargets.cmake
       ${WORK_DIR}/no-render/lib/cmake/comocap/comocapRenderTargets-release.cmake)
  execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/tests/install/consumer -B ${WORK_DIR}/no-render-build
                          -DCMAKE_PREFIX_PATH=${WORK_DIR}/no-render -DCMAKE_C_COMPILER=${C_COMPILER} -DCONSUMER_RENDER=ON
                  RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(rc EQUAL 0 OR NOT err MATCHES "component 'render' is not installed")
    message(FATAL_ERROR "COMPONENTS render without the component: expected a clear failure (${rc}):\n${err}")
  endif()
  message(STATUS "COMPONENTS render without the component fails: component 'render' is not installed")
endif()

# 2) pkg-config, plain C compiler command line
set(ENV{PKG_CONFIG_PATH} ${prefix}/lib/pkgconfig)
function(pc_flags module out)
  execute_process(COMMAND pkg-config --cflags --libs ${module}
    RESULT_VARIABLE rc OUTPUT_VARIABLE flags OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "pkg-config cannot find ${module}")
  endif()
  execute_process(COMMAND pkg-config --modversion ${module} OUTPUT_VARIABLE v OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT v STREQUAL VERSION)
    message(FATAL_ERROR "pkg-config --modversion ${module} is ${v}, the project ${VERSION}")
  endif()
  separate_arguments(flags UNIX_COMMAND "${flags}")
  set(${out} ${flags} PARENT_SCOPE)
endfunction()
pc_flags(comocap flags)
run(${C_COMPILER} -std=c99 -Wall -Wextra -Wpedantic -Werror ${SOURCE_DIR}/tests/install/consumer/main.c
    ${flags} -Wl,-rpath,${prefix}/lib -lm -o ${WORK_DIR}/consumer-pc)
run(${WORK_DIR}/consumer-pc)
if(RENDER)
  pc_flags(comocap_render flags)
  run(${C_COMPILER} -std=c99 -Wall -Wextra -Wpedantic -Werror ${SOURCE_DIR}/tests/install/consumer/render.c
      ${flags} -Wl,-rpath,${prefix}/lib -o ${WORK_DIR}/consumer-render-pc)
  if(render_ran STREQUAL "ON")
    run(${WORK_DIR}/consumer-render-pc ${prefix}/share/comocap/shaders)
  endif()
endif()
if(render_ran STREQUAL "SKIPPED")
  message(STATUS "no OSMesa: the render consumers were built but drew no frame")
endif()
