// Helpers shared by the `seamap <stage>` subcommands (included only by
// command.cc files: CLI11 is heavy to compile).
#pragma once

#include <map>
#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "seamap/core/error.h"
#include "seamap/core/options.h"

namespace seamap {

// Command-line options generated from an option table: `--config FILE` (the
// table's section of a run config) and `--KEY VALUE` per row (underscores
// become dashes), each with its type, unit, range and default in --help.
// Precedence: defaults < config file < flags.
class TableFlags {
 public:
  TableFlags(CLI::App* command, BoundOptions options);
  // Applies the config file, then the flags given; call in the callback.
  void Apply() const;
  // Sets `key` as if its flag had been given (for convenience flags like --no-fixes).
  void Force(const std::string& key, const std::string& value) { forced_[key] = value; }
  // The --config file given (empty when none), for a stage that also reads another section of it.
  const std::string& config() const { return config_; }

 private:
  BoundOptions options_;
  std::string config_;
  std::shared_ptr<std::map<std::string, std::string>> given_ = std::make_shared<std::map<std::string, std::string>>();
  std::map<std::string, std::string> forced_;
};

}  // namespace seamap
