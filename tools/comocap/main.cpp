// The comocap command line: simulate, track, record, replay, benchmark and render.
#include <malloc.h>

#include <iostream>
#include <map>

#include "comocap/comocap.h"
#include "command.hpp"

namespace comocap::tool {
std::vector<Command>& registry() {
  static std::vector<Command> commands;
  return commands;
}
}  // namespace comocap::tool

int main(int argc, char** argv) {
  // Large freed buffers otherwise go back to the kernel and fault in again (docs/toolchain.md).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 128 << 20);
  using comocap::tool::registry;
  CLI::App app{"comocap " + std::string(comocap_get_version_string()) +
               ": cooperative motion capture for multi-user VR"};
  app.require_subcommand(1);
  app.set_version_flag("--version", comocap_get_version_string());
  std::map<std::string, CLI::App*> parents;
  std::function<int()> run;
  auto parent_app = [&](const std::string& name) -> CLI::App* {
    if (name.empty()) return &app;
    auto it = parents.find(name);
    if (it != parents.end()) return it->second;
    CLI::App* p = app.add_subcommand(name, name == "bench" ? "measure accuracy and speed" : name);
    p->require_subcommand(1);
    parents[name] = p;
    return p;
  };
  for (auto& c : registry()) {
    CLI::App* sub = parent_app(c.parent)->add_subcommand(c.name, c.description);
    auto runner = std::make_shared<std::function<int()>>();
    auto setup = c.setup;
    *runner = setup(*sub);
    sub->callback([&run, runner] { run = *runner; });
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : comocap::tool::kExitBadInput;
  }
  if (!run) return comocap::tool::kExitBadInput;
  try {
    return run();
  } catch (const std::exception& e) {
    std::cerr << "comocap: " << e.what() << "\n";
    return comocap::tool::kExitFailure;
  }
}
