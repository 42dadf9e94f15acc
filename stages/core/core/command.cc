#include "seamap/core/command.h"

namespace seamap {
TableFlags::TableFlags(CLI::App* command, BoundOptions options) : options_(options) {
  command->add_option("--config", config_, "Run configuration (YAML); its '" + options.section() + "' section applies");
  for (const OptionRow& row : options.table().rows()) {
    std::string flag = "--" + row.key;
    for (char& c : flag) c = c == '_' ? '-' : c;
    auto given = given_;
    const std::string key = row.key;
    command->add_option_function<std::string>(flag, [given, key](const std::string& v) { (*given)[key] = v; }, row.Help())
        ->type_name(row.TypeName())
        ->default_str(row.DefaultText());
  }
}

void TableFlags::Apply() const {
  if (!config_.empty()) options_.ApplyYamlFile(config_);
  for (const auto& [key, value] : *given_) options_.Set(key, value, "command line");
  for (const auto& [key, value] : forced_) options_.Set(key, value, "command line");
}

}  // namespace seamap
