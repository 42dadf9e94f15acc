#include "seamap/core/command.h"

namespace seamap {

TableFlags::TableFlags(CLI::App* command, std::vector<BoundOptions> tables) : tables_(std::move(tables)) {
  std::string sections;
  for (const BoundOptions& t : tables_) sections += (sections.empty() ? "'" : ", '") + t.section() + "'";
  command->add_option("--config", config_,
                      "Run configuration (YAML); its " + sections + (tables_.size() == 1 ? " section applies"
                                                                                         : " sections apply"));
  for (const BoundOptions& t : tables_) {
    for (const OptionRow& row : t.table().rows()) {
      std::string flag = "--" + row.key;
      for (char& c : flag) c = c == '_' ? '-' : c;
      auto given = given_;
      const std::string key = row.key;
      command->add_option_function<std::string>(flag, [given, key](const std::string& v) { (*given)[key] = v; },
                                                row.Help())
          ->type_name(row.TypeName())
          ->default_str(row.DefaultText());
    }
  }
}

const BoundOptions& TableFlags::TableOf(const std::string& key) const {
  for (const BoundOptions& t : tables_) {
    if (t.table().Find(key) != nullptr) return t;
  }
  return tables_.front();  // Set then names the unknown key and the closest one
}

void TableFlags::Apply() const {
  for (const BoundOptions& t : tables_) {
    if (!config_.empty()) t.ApplyYamlFile(config_);
  }
  for (const auto& [key, value] : *given_) TableOf(key).Set(key, value, "command line");
  for (const auto& [key, value] : forced_) TableOf(key).Set(key, value, "command line");
}

}  // namespace seamap
