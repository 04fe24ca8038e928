// Where the renderer reads its GLSL sources (shaders/*.vert, *.frag), found at run time so that an
// installed libcomocap_render.so needs no path compiled in (docs/renderer.md, "Shaders"):
//   1. an explicit directory (comocap_renderer_config::shader_dir, RendererOptions::shader_dir),
//   2. else the COMOCAP_SHADER_DIR environment variable, when set and not empty,
//   3. else <dir of the module holding the renderer>/<COMOCAP_SHADER_RELATIVE_DIR>: the installed
//      layout, <libdir>/../share/comocap/shaders for the usual libdir,
//   4. else <dir of that module>/../share/comocap/shaders: the build tree, whose bin/ and lib/ sit
//      beside share/comocap/shaders (a link to the source tree's shaders/).
// 1 and 2 are used alone (a wrong override is an error, not a fallback); 3 and 4 are taken when
// they hold every shader file.
#pragma once

#include <string>
#include <vector>

#include "core/status.hpp"

namespace comocap::render {

// The files a shader directory must hold.
const std::vector<std::string>& shader_file_names();

// The path of the shared object (or executable) that holds this code: dladdr on one of its own
// functions, /proc/self/exe for the main program. Empty when neither answers.
std::string renderer_module_path();

// The lookup above, with its inputs explicit (testable): explicit_dir and env_dir empty when not
// given, module_path from renderer_module_path(). On success *out is the directory. When none
// fits: COMOCAP_ERROR_FILE_IO naming every directory tried and what was wrong with it.
Status find_shader_dir(const std::string& explicit_dir, const std::string& env_dir, const std::string& module_path,
                       std::string* out);

// find_shader_dir with the environment variable and this module's path.
Status find_shader_dir(const std::string& explicit_dir, std::string* out);

}  // namespace comocap::render
