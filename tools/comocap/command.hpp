// Subcommands of the `comocap` tool register themselves here, one file each (cmd_*.cpp), so that
// adding a command never touches main.cpp.
#pragma once

#include <CLI/CLI.hpp>
#include <fstream>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "comocap/comocap.h"
#include "core/status.hpp"

namespace comocap::tool {

// Exit codes: 0 ok, 1 a failure while running, 2 bad input (arguments, files).
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailure = 1;
inline constexpr int kExitBadInput = 2;

// A failed Status as the command's exit: its message on stderr after the command's name, then
// kExitBadInput for what the input got wrong (files, arguments, a layout without anchors) and
// kExitFailure for the rest.
inline int exit_for(const char* command, const Status& s) {
  std::cerr << command << ": " << s.message() << "\n";
  switch (s.code()) {
    case COMOCAP_ERROR_PARSE:
    case COMOCAP_ERROR_TRUNCATED:
    case COMOCAP_ERROR_FILE_IO:
    case COMOCAP_ERROR_INVALID_ARGUMENT:
    case COMOCAP_ERROR_NO_ENVIRONMENT:
      return kExitBadInput;
    default:
      return kExitFailure;
  }
}

// A bench command's results: the JSON at `json_path` and, when `markdown_path` is not empty, the
// docs tables derived from it there. FILE_IO naming the path that cannot be written.
inline Status write_results(const std::string& json_path, const std::string& json_text,
                            const std::string& markdown_path, const std::string& markdown_text) {
  for (const auto& [path, text] : {std::pair{&json_path, &json_text}, std::pair{&markdown_path, &markdown_text}}) {
    if (path->empty()) continue;
    std::ofstream out(*path);
    if (!out || !(out << *text)) return {COMOCAP_ERROR_FILE_IO, *path + ": cannot write"};
  }
  return Status::ok();
}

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
