// Binding of an options struct to run-config keys: every option has a key, a
// type and a one-line doc; config files and --set overrides are applied
// through the table, so unknown keys and wrong types fail with the key's path.
#pragma once

#include <limits>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

namespace seamap {

class OptionTable {
 public:
  explicit OptionTable(std::string section) : section_(std::move(section)) {}

  void Add(const std::string& key, bool* value, const std::string& doc);
  void Add(const std::string& key, int* value, const std::string& doc);
  // `nullable`: the key may be null in YAML, stored as NaN.
  void Add(const std::string& key, double* value, const std::string& doc, bool nullable = false);
  void Add(const std::string& key, std::string* value, const std::string& doc);

  const std::string& section() const { return section_; }

  // Applies `value` (YAML scalar text: true, 3, 0.5, null, text) to `key`;
  // throws OptionError naming section.key and the expected type.
  void Set(const std::string& key, const std::string& value, const std::string& where) const;
  // Applies the mapping `section` of a YAML file; unknown keys are errors
  // that name the file, line and key path. A missing section changes nothing.
  void ApplyYamlFile(const std::string& path) const;
  // The effective values ({key: value}); NaN nullables are null.
  nlohmann::json Values() const;
  // Keys with their docs, for --help text.
  std::vector<std::pair<std::string, std::string>> Docs() const;

 private:
  struct Entry {
    std::string key, doc;
    std::variant<bool*, int*, double*, std::string*> target;
    bool nullable = false;
  };
  const Entry* Find(const std::string& key) const;

  std::string section_;
  std::vector<Entry> entries_;
};

}  // namespace seamap
