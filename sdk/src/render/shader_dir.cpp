#include "render/shader_dir.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <system_error>

#ifndef COMOCAP_SHADER_RELATIVE_DIR
#define COMOCAP_SHADER_RELATIVE_DIR "../share/comocap/shaders"
#endif

namespace comocap::render {
namespace fs = std::filesystem;

namespace {

constexpr const char* kBuildTreeRelativeDir = "../share/comocap/shaders";

// Empty when every shader file is there, else what is wrong ("does not exist", "has no floor.vert").
std::string check_dir(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return "is not a directory";
  for (const std::string& name : shader_file_names())
    if (!fs::is_regular_file(fs::path(dir) / name, ec)) return "has no " + name;
  return "";
}

std::string normal(const fs::path& p) { return p.lexically_normal().string(); }

}  // namespace

const std::vector<std::string>& shader_file_names() {
  static const std::vector<std::string> names = {"avatar.vert",  "avatar.frag",  "floor.vert",
                                                 "floor.frag",   "overlay.vert", "overlay.frag"};
  return names;
}

std::string renderer_module_path() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&renderer_module_path), &info) != 0 && info.dli_fname != nullptr &&
      info.dli_fname[0] != '\0') {
    // The main program is reported by the name it was started with, a shared object by the path it
    // was loaded from; both are made absolute against the current directory (unchanged since load
    // for the libraries this matters to).
    const std::string name = info.dli_fname;
    if (name.find('/') != std::string::npos) {
      std::error_code ec;
      const fs::path p = fs::absolute(name, ec);
      if (!ec && fs::exists(p, ec)) return normal(p);
    }
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : exe.string();
}

Status find_shader_dir(const std::string& explicit_dir, const std::string& env_dir, const std::string& module_path,
                       std::string* out) {
  if (!explicit_dir.empty() || !env_dir.empty()) {
    const bool is_explicit = !explicit_dir.empty();
    const std::string& dir = is_explicit ? explicit_dir : env_dir;
    const std::string why = check_dir(dir);
    if (!why.empty())
      return Status(COMOCAP_ERROR_FILE_IO, "shader directory " + dir + " (" +
                                               (is_explicit ? "the shader_dir given" : "COMOCAP_SHADER_DIR") + ") " + why);
    *out = dir;
    return Status::ok();
  }
  std::string tried;
  if (!module_path.empty()) {
    const fs::path module_dir = fs::path(module_path).parent_path();
    std::vector<std::string> candidates = {normal(module_dir / COMOCAP_SHADER_RELATIVE_DIR)};
    const std::string build_tree = normal(module_dir / kBuildTreeRelativeDir);
    if (build_tree != candidates[0]) candidates.push_back(build_tree);
    for (const std::string& dir : candidates) {
      const std::string why = check_dir(dir);
      if (why.empty()) {
        *out = dir;
        return Status::ok();
      }
      tried += "\n  " + dir + " " + why;
    }
  } else {
    tried = "\n  (none: the renderer's own module path is unknown)";
  }
  return Status(COMOCAP_ERROR_FILE_IO,
                "no shader directory found (set comocap_renderer_config::shader_dir or COMOCAP_SHADER_DIR); "
                "tried, relative to " +
                    (module_path.empty() ? std::string("?") : module_path) + ":" + tried);
}

Status find_shader_dir(const std::string& explicit_dir, std::string* out) {
  const char* env = std::getenv("COMOCAP_SHADER_DIR");
  return find_shader_dir(explicit_dir, env != nullptr ? env : "", renderer_module_path(), out);
}

}  // namespace comocap::render
