// Loading YAML files with seamap's errors (private to seamap_core).
#pragma once

#include <string>

#include <yaml-cpp/yaml.h>

namespace seamap::internal {

// Parses `path`; IoError when unreadable, InputError (with the line) when not YAML.
YAML::Node LoadYamlFile(const std::string& path);

}  // namespace seamap::internal
