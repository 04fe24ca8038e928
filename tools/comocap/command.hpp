// Subcommands of the `comocap` tool register themselves here, one file each (cmd_*.cpp), so that
// adding a command never touches main.cpp.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <vector>

namespace comocap::tool {

// Exit codes: 0 ok, 1 a failure while running, 2 bad input (arguments, files).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;

struct Command {
  // Adds the subcommand's options to `sub`; returns the function that runs it after parsing.
  std::function<std::function<int()>(CLI::App& sub)> setup;
  std::string name, description;
  // For nested commands such as "bench paper": the parent's name, or empty.
  std::string parent;
};

std::vector<Command>& registry();

struct Register {
  Register(std::string parent, std::string name, std::string description,
           std::function<std::function<int()>(CLI::App&)> setup) {
    registry().push_back({std::move(setup), std::move(name), std::move(description), std::move(parent)});
  }
};

}  // namespace comocap::tool
