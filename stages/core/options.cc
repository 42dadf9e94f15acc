#include "seamap/core/options.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

#include <yaml-cpp/yaml.h>

#include "seamap/core/error.h"
#include "yaml_file.h"

namespace seamap {
namespace {

std::string KnownKeys(const std::vector<std::pair<std::string, std::string>>& docs) {
  std::string out;
  for (const auto& d : docs) out += (out.empty() ? "" : ", ") + d.first;
  return out;
}

}  // namespace

void OptionTable::Add(const std::string& key, bool* value, const std::string& doc) { entries_.push_back({key, doc, value}); }
void OptionTable::Add(const std::string& key, int* value, const std::string& doc) { entries_.push_back({key, doc, value}); }
void OptionTable::Add(const std::string& key, double* value, const std::string& doc, bool nullable) {
  entries_.push_back({key, doc, value, nullable});
}
void OptionTable::Add(const std::string& key, std::string* value, const std::string& doc) {
  entries_.push_back({key, doc, value});
}

const OptionTable::Entry* OptionTable::Find(const std::string& key) const {
  for (const Entry& e : entries_) {
    if (e.key == key) return &e;
  }
  return nullptr;
}

void OptionTable::Set(const std::string& key, const std::string& text, const std::string& where) const {
  const Entry* e = Find(key);
  const std::string path = section_ + "." + key;
  const std::string prefix = where.empty() ? "" : where + ": ";
  if (!e) throw OptionError(prefix + "unknown key '" + path + "' (known in '" + section_ + "': " + KnownKeys(Docs()) + ")");
  auto fail = [&](const std::string& expected) {
    throw OptionError(prefix + "'" + path + "': expected " + expected + ", found '" + text + "'");
  };
  if (auto* b = std::get_if<bool*>(&e->target)) {
    if (text == "true" || text == "True" || text == "yes") **b = true;
    else if (text == "false" || text == "False" || text == "no") **b = false;
    else fail("true or false");
  } else if (auto* i = std::get_if<int*>(&e->target)) {
    char* end = nullptr;
    errno = 0;
    const long v = std::strtol(text.c_str(), &end, 10);
    if (text.empty() || *end != '\0' || errno == ERANGE || v < INT32_MIN || v > INT32_MAX) fail("an integer");
    **i = static_cast<int>(v);
  } else if (auto* d = std::get_if<double*>(&e->target)) {
    if (e->nullable && (text == "null" || text == "~" || text.empty())) {
      **d = std::numeric_limits<double>::quiet_NaN();
      return;
    }
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || *end != '\0' || !std::isfinite(v)) fail(e->nullable ? "a number or null" : "a number");
    **d = v;
  } else {
    *std::get<std::string*>(e->target) = text;
  }
}

void OptionTable::ApplyYamlFile(const std::string& path) const {
  const YAML::Node root = internal::LoadYamlFile(path);
  if (!root || root.IsNull()) return;  // empty or comments only: defaults
  if (!root.IsMap()) throw InputError(path, 1, "expected a YAML mapping of sections");
  const YAML::Node section = root[section_];
  if (!section || section.IsNull()) return;  // absent, or every key commented out
  if (!section.IsMap()) throw InputError(path, section.Mark().line + 1, "'" + section_ + "': expected a mapping");
  for (const auto& kv : section) {
    const std::string key = kv.first.as<std::string>();
    const std::string where = path + ":" + std::to_string(kv.first.Mark().line + 1);
    if (!kv.second.IsScalar() && !kv.second.IsNull()) {
      throw OptionError(where + ": '" + section_ + "." + key + "': expected a single value");
    }
    Set(key, kv.second.IsNull() ? "null" : kv.second.as<std::string>(), where);
  }
}

nlohmann::json OptionTable::Values() const {
  nlohmann::json j = nlohmann::json::object();
  for (const Entry& e : entries_) {
    if (auto* b = std::get_if<bool*>(&e.target)) j[e.key] = **b;
    else if (auto* i = std::get_if<int*>(&e.target)) j[e.key] = **i;
    else if (auto* d = std::get_if<double*>(&e.target)) j[e.key] = std::isnan(**d) ? nlohmann::json(nullptr) : nlohmann::json(**d);
    else j[e.key] = *std::get<std::string*>(e.target);
  }
  return j;
}

std::vector<std::pair<std::string, std::string>> OptionTable::Docs() const {
  std::vector<std::pair<std::string, std::string>> out;
  for (const Entry& e : entries_) out.emplace_back(e.key, e.doc);
  return out;
}

}  // namespace seamap
