#include "seamap/core/command.h"

namespace seamap {

TableFlags::TableFlags(CLI::App* command, const OptionTable& table) : table_(table) {
  command->add_option("--config", config_, "Run configuration (YAML); its '" + table.section() + "' section applies");
  for (const auto& [key, doc] : table.Docs()) {
    std::string flag = "--" + key;
    for (char& c : flag) c = c == '_' ? '-' : c;
    auto given = given_;
    const std::string k = key;
    flags_[key] = command->add_option_function<std::string>(
        flag, [given, k](const std::string& v) { (*given)[k] = v; }, doc);
  }
}

void TableFlags::Apply() const {
  if (!config_.empty()) table_.ApplyYamlFile(config_);
  for (const auto& [key, value] : *given_) table_.Set(key, value, "command line");
  for (const auto& [key, value] : forced_) table_.Set(key, value, "command line");
}

}  // namespace seamap
