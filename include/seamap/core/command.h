// Helpers shared by the `seamap <stage>` subcommands (included only by
// command.cc files: CLI11 is heavy to compile).
#pragma once

#include <string>

#include <CLI/CLI.hpp>

#include "seamap/core/error.h"

namespace seamap {

// Throws OptionError (exit code 2) when `options.Check()` fails.
template <typename Options>
void CheckOptionsOrThrow(const Options& options) {
  std::string why;
  if (!options.Check(&why)) throw OptionError(why);
}

}  // namespace seamap
