// Helpers shared by the `seamap <stage>` subcommands (included only by
// command.cc files: CLI11 is heavy to compile).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "seamap/core/error.h"
#include "seamap/core/options.h"

namespace seamap {

// Command-line options generated from option tables: `--config FILE` (the
// tables' sections of a run config) and `--KEY VALUE` per row (underscores
// become dashes), each with its type, unit, range and default in --help.
// Precedence: defaults < config file < flags.
class TableFlags {
 public:
  TableFlags(CLI::App* command, BoundOptions options) : TableFlags(command, std::vector<BoundOptions>{options}) {}
  // Several tables on one command (their keys differ), one --config for all.
  TableFlags(CLI::App* command, std::vector<BoundOptions> tables);
  // Applies the config file, then the flags given; call in the callback.
  void Apply() const;
  // Sets `key` as if its flag had been given (for convenience flags like --no-fixes).
  void Force(const std::string& key, const std::string& value) { forced_[key] = value; }
  // The --config file given (empty when none), for a stage that also reads another section of it.
  const std::string& config() const { return config_; }

 private:
  // The table with the row `key`.
  const BoundOptions& TableOf(const std::string& key) const;

  std::vector<BoundOptions> tables_;
  std::string config_;
  std::shared_ptr<std::map<std::string, std::string>> given_ = std::make_shared<std::map<std::string, std::string>>();
  std::map<std::string, std::string> forced_;
};

// A tool's tunables on its command: the flags of each Options::Table() (and
// one --config), and the callback that applies them, checks each options
// struct (OptionError) and calls `run`. The options outlive the command
// (members of the shared state `run` holds).
template <typename... Options>
void OnTableCommandOf(CLI::App* command, std::function<void()> run, Options*... options) {
  auto flags = std::make_shared<TableFlags>(command, std::vector<BoundOptions>{Options::Table().Bind(options)...});
  command->callback([flags, run, options...] {
    flags->Apply();
    (CheckOptionsOrThrow(*options), ...);
    run();
  });
}
template <typename Options>
void OnTableCommand(CLI::App* command, Options* options, std::function<void()> run) {
  OnTableCommandOf(command, std::move(run), options);
}
template <typename A, typename B>
void OnTableCommand(CLI::App* command, A* a, B* b, std::function<void()> run) {
  OnTableCommandOf(command, std::move(run), a, b);
}

}  // namespace seamap
