#include "seamap/core/options.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "core/yaml_file.h"

namespace seamap {
namespace {

// "a, b or c".
std::string OrList(const std::vector<std::string>& items) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) {
    out += (i == 0 ? "" : i + 1 == items.size() ? " or " : ", ") + items[i];
  }
  return out;
}

// "a.b" -> "/a/b".
std::string JsonPointer(const std::string& key) {
  std::string p = "/" + key;
  std::replace(p.begin(), p.end(), '.', '/');
  return p;
}

size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diagonal = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

std::string Quoted(const OptionValue& v) {
  if (const auto* s = std::get_if<std::string>(&v)) return "'" + *s + "'";
  if (const auto* b = std::get_if<bool>(&v)) return *b ? "true" : "false";
  if (const auto* i = std::get_if<int>(&v)) return std::to_string(*i);
  return fmt::format("{}", std::get<double>(v));
}

// Why `value` does not fit `row` ("" when it does).
std::string Misfit(const OptionRow& row, const OptionValue& value) {
  switch (row.type) {
    case OptionType::kBool:
      return "";
    case OptionType::kInt:
      return row.range.Contains(std::get<int>(value), true) ? "" : row.range.Describe(true);
    case OptionType::kDouble:
      return row.range.Contains(std::get<double>(value), false) ? "" : row.range.Describe(false);
    case OptionType::kText: {
      const std::string& s = std::get<std::string>(value);
      if (row.choices.empty() || std::find(row.choices.begin(), row.choices.end(), s) != row.choices.end()) return "";
      return OrList(row.choices);
    }
  }
  return "";
}

OptionValue Get(const OptionRow& row, const void* options) {
  void* p = row.field(const_cast<void*>(options));
  switch (row.type) {
    case OptionType::kBool: return *static_cast<bool*>(p);
    case OptionType::kInt: return *static_cast<int*>(p);
    case OptionType::kDouble: return *static_cast<double*>(p);
    case OptionType::kText: return *static_cast<std::string*>(p);
  }
  return {};
}

void Put(const OptionRow& row, void* options, const OptionValue& value) {
  void* p = row.field(options);
  switch (row.type) {
    case OptionType::kBool: *static_cast<bool*>(p) = std::get<bool>(value); break;
    case OptionType::kInt: *static_cast<int*>(p) = std::get<int>(value); break;
    case OptionType::kDouble: *static_cast<double*>(p) = std::get<double>(value); break;
    case OptionType::kText: *static_cast<std::string*>(p) = std::get<std::string>(value); break;
  }
}

// Parses YAML scalar text for `row`; false when it is not of the row's type.
bool Parse(const OptionRow& row, const std::string& text, OptionValue* value) {
  switch (row.type) {
    case OptionType::kBool:
      if (text == "true" || text == "True" || text == "yes") return *value = true, true;
      if (text == "false" || text == "False" || text == "no") return *value = false, true;
      return false;
    case OptionType::kInt: {
      char* end = nullptr;
      errno = 0;
      const long v = std::strtol(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0' || errno == ERANGE || v < INT32_MIN || v > INT32_MAX) return false;
      return *value = static_cast<int>(v), true;
    }
    case OptionType::kDouble: {
      if (row.range.nullable() && (text == "null" || text == "~" || text.empty())) {
        return *value = std::numeric_limits<double>::quiet_NaN(), true;
      }
      char* end = nullptr;
      const double v = std::strtod(text.c_str(), &end);
      if (text.empty() || *end != '\0' || !std::isfinite(v)) return false;
      return *value = v, true;
    }
    case OptionType::kText:
      return *value = text, true;
  }
  return false;
}

std::string TypeNoun(const OptionRow& row) {
  switch (row.type) {
    case OptionType::kBool: return "true or false";
    case OptionType::kInt: return "an integer";
    case OptionType::kDouble: return row.range.nullable() ? "a number or null" : "a number";
    case OptionType::kText: return "text";
  }
  return "";
}

// Wraps `text` into lines of at most `width` characters.
std::vector<std::string> Wrap(const std::string& text, size_t width) {
  std::vector<std::string> lines;
  std::string line;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find(' ', start);
    if (end == std::string::npos) end = text.size();
    const std::string word = text.substr(start, end - start);
    if (!line.empty() && line.size() + 1 + word.size() > width) {
      lines.push_back(line);
      line.clear();
    }
    line += (line.empty() ? "" : " ") + word;
    start = end + 1;
  }
  if (!line.empty()) lines.push_back(line);
  return lines;
}

}  // namespace

Range Range::AtLeast(double lo) {
  Range r;
  r.lo_ = lo;
  return r;
}
Range Range::Above(double lo) {
  Range r = AtLeast(lo);
  r.lo_open_ = true;
  return r;
}
Range Range::Closed(double lo, double hi) {
  Range r = AtLeast(lo);
  r.hi_ = hi;
  return r;
}
Range Range::Open(double lo, double hi) {
  Range r = Closed(lo, hi);
  r.lo_open_ = r.hi_open_ = true;
  return r;
}
Range Range::OpenClosed(double lo, double hi) {
  Range r = Closed(lo, hi);
  r.lo_open_ = true;
  return r;
}
Range Range::Odd() const {
  Range r = *this;
  r.odd_ = true;
  return r;
}
Range Range::OrZero(std::string meaning) const {
  Range r = *this;
  r.zero_meaning_ = std::move(meaning);
  return r;
}
Range Range::OrNull(std::string meaning) const {
  Range r = *this;
  r.null_meaning_ = std::move(meaning);
  return r;
}

bool Range::Contains(double v, bool integer) const {
  if (std::isnan(v)) return nullable();
  if (!zero_meaning_.empty() && v == 0) return true;
  if (lo_open_ ? !(v > lo_) : !(v >= lo_)) return false;
  if (hi_open_ ? !(v < hi_) : !(v <= hi_)) return false;
  if (odd_ && integer && std::fmod(std::fabs(v), 2.0) != 1.0) return false;
  return true;
}

std::string Range::Describe(bool integer) const {
  const bool has_lo = std::isfinite(lo_), has_hi = std::isfinite(hi_);
  auto num = [](double v) { return fmt::format("{}", v); };
  std::string core;
  if (has_lo && has_hi) {
    if (integer && !lo_open_ && !hi_open_) core = num(lo_) + ".." + num(hi_);
    else core = std::string("in ") + (lo_open_ ? "(" : "[") + num(lo_) + ", " + num(hi_) + (hi_open_ ? ")" : "]");
  } else if (has_lo) {
    core = (lo_open_ ? "> " : ">= ") + num(lo_);
  } else if (has_hi) {
    core = (hi_open_ ? "< " : "<= ") + num(hi_);
  }
  if (odd_) core = core.empty() ? "odd" : (core.rfind("in ", 0) == 0 || has_lo != has_hi ? "odd, " : "odd in ") + core;
  if (!zero_meaning_.empty()) core = "0 (" + zero_meaning_ + ")" + (core.empty() ? "" : " or " + core);
  if (!null_meaning_.empty()) core = "null (" + null_meaning_ + ")" + (core.empty() ? "" : " or " + core);
  return core;
}

std::string FormatOptionNumber(double v, bool integer) {
  if (integer) return fmt::format("{}", static_cast<long long>(v));
  std::string s = fmt::format("{}", v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // a real number, not an integer
  return s;
}

std::string OptionRow::Expected() const {
  std::vector<std::string> parts;
  if (!unit.empty()) parts.push_back(unit);
  switch (type) {
    case OptionType::kBool: break;  // its type says it
    case OptionType::kInt:
    case OptionType::kDouble: {
      const std::string r = range.Describe(type == OptionType::kInt);
      if (!r.empty()) parts.push_back(r);
      break;
    }
    case OptionType::kText:
      if (!choices.empty()) parts.push_back(OrList(choices));
      break;
  }
  if (parts.empty()) return "";
  std::string out = "(";
  for (size_t i = 0; i < parts.size(); ++i) out += (i ? "; " : "") + parts[i];
  return out + ")";
}

std::string OptionRow::Help() const {
  const std::string e = Expected();
  return e.empty() ? doc : doc + " " + e;
}

std::string OptionRow::DefaultText() const {
  if (type == OptionType::kText) {
    const std::string& s = std::get<std::string>(default_value);
    YAML::Emitter e;
    e << s;
    return s.empty() ? "\"\"" : e.c_str();
  }
  if (type == OptionType::kDouble) {
    const double d = std::get<double>(default_value);
    return std::isnan(d) ? "null" : FormatOptionNumber(d, false);
  }
  return Quoted(default_value);
}

std::string OptionRow::TypeName() const {
  switch (type) {
    case OptionType::kBool: return "BOOL";
    case OptionType::kInt: return "INT";
    case OptionType::kDouble: return "NUMBER";
    case OptionType::kText: return choices.empty() ? "TEXT" : "CHOICE";
  }
  return "";
}

OptionTable::OptionTable(std::string section, std::string doc, std::vector<OptionRow> rows)
    : section_(std::move(section)), doc_(std::move(doc)),
      owner_(rows.empty() ? typeid(void) : rows.front().owner), cross_owner_(typeid(void)) {
  for (OptionRow& r : rows) AddRow(std::move(r));
}

void OptionTable::AddRow(OptionRow row) {
  SEAMAP_CHECK(row.owner == owner_);
  SEAMAP_CHECK(Misfit(row, row.default_value).empty());  // a default its own row refuses is a bug
  SEAMAP_CHECK(Find(row.key) == nullptr);                // a key twice is a bug
  rows_.push_back(std::move(row));
}

void OptionTable::Include(const std::string& prefix, const std::type_index& owner,
                          const std::function<void*(void*)>& locate, const OptionTable& sub) {
  if (rows_.empty()) owner_ = owner;
  for (const OptionRow& r : sub.rows_) {
    OptionRow row = r;
    row.key = prefix + r.key;
    row.owner = owner;
    row.field = [locate, field = r.field](void* t) { return field(locate(t)); };
    AddRow(std::move(row));
  }
  included_.emplace_back(locate, &sub);
}

void OptionTable::RequireOwner(const std::type_index& type) const { SEAMAP_CHECK(type == owner_); }

const OptionRow* OptionTable::Find(const std::string& key) const {
  for (const OptionRow& r : rows_) {
    if (r.key == key) return &r;
  }
  return nullptr;
}

std::string ClosestName(const std::string& name, const std::vector<std::string>& names) {
  std::string best;
  size_t best_distance = std::max<size_t>(2, name.size() / 3) + 1;
  for (const std::string& n : names) {
    const size_t d = EditDistance(name, n);
    if (d < best_distance) best_distance = d, best = n;
  }
  return best;
}

std::string OptionTable::Closest(const std::string& key) const {
  std::vector<std::string> keys;
  for (const OptionRow& r : rows_) keys.push_back(r.key);
  return ClosestName(key, keys);
}

void OptionTable::SetDefaultsOf(void* options) const {
  for (const OptionRow& r : rows_) Put(r, options, r.default_value);
}

bool OptionTable::CheckOf(const void* options, std::string* why) const {
  for (const OptionRow& r : rows_) {
    const OptionValue v = Get(r, options);
    const std::string misfit = Misfit(r, v);
    if (!misfit.empty()) {
      *why = section_ + "." + r.key + ": expected " + misfit + ", found " + Quoted(v);
      return false;
    }
  }
  for (const auto& [locate, sub] : included_) {
    if (sub->cross_ && !sub->cross_(locate(const_cast<void*>(options)), why)) {
      *why = section_ + "." + *why;
      return false;
    }
  }
  if (cross_) {
    SEAMAP_CHECK(cross_owner_ == owner_);
    if (!cross_(options, why)) {
      *why = section_ + "." + *why;
      return false;
    }
  }
  return true;
}

nlohmann::json OptionTable::ValuesOf(const void* options) const {
  nlohmann::json j = nlohmann::json::object();
  for (const OptionRow& r : rows_) {
    const OptionValue v = Get(r, options);
    nlohmann::json& slot = j[nlohmann::json::json_pointer(JsonPointer(r.key))];  // "a.b": {"a": {"b": ...}}
    switch (r.type) {
      case OptionType::kBool: slot = std::get<bool>(v); break;
      case OptionType::kInt: slot = std::get<int>(v); break;
      case OptionType::kDouble: {
        const double d = std::get<double>(v);
        slot = std::isnan(d) ? nlohmann::json(nullptr) : nlohmann::json(d);
        break;
      }
      case OptionType::kText: slot = std::get<std::string>(v); break;
    }
  }
  return j;
}

std::string OptionTable::DefaultsYaml() const {
  constexpr size_t kCommentColumn = 30, kWidth = 100;
  std::string out;
  auto line = [&](const std::string& head, const std::string& comment) {
    const std::vector<std::string> lines = Wrap(comment, kWidth - kCommentColumn - 2);
    if (lines.empty()) out += head + "\n";
    for (size_t i = 0; i < lines.size(); ++i) {
      std::string h = i == 0 ? head : "";
      h.resize(std::max(h.size() + 1, kCommentColumn), ' ');
      out += h + "# " + lines[i] + "\n";
    }
  };
  line(section_ + ":", doc_);
  std::vector<std::string> open;  // the nested mappings the previous row was in
  for (const OptionRow& r : rows_) {
    std::vector<std::string> parts;
    for (size_t start = 0, dot; start <= r.key.size(); start = dot + 1) {
      dot = r.key.find('.', start);
      if (dot == std::string::npos) dot = r.key.size();
      parts.push_back(r.key.substr(start, dot - start));
    }
    const std::vector<std::string> groups(parts.begin(), parts.end() - 1);
    size_t same = 0;
    while (same < groups.size() && same < open.size() && groups[same] == open[same]) ++same;
    for (size_t g = same; g < groups.size(); ++g) out += std::string(2 * (g + 1), ' ') + groups[g] + ":\n";
    open = groups;
    line(std::string(2 * parts.size(), ' ') + parts.back() + ": " + r.DefaultText(), r.Help());
  }
  return out;
}

nlohmann::json BoundOptions::Values() const { return table_->ValuesOf(options_); }

void BoundOptions::Set(const std::string& key, const std::string& text, const std::string& where) const {
  const std::string& section = table_->section();
  const std::string prefix = where.empty() ? "" : where + ": ";
  const OptionRow* row = table_->Find(key);
  if (!row) {
    const std::string close = table_->Closest(key);
    std::string known;
    for (const OptionRow& r : table_->rows()) known += (known.empty() ? "" : ", ") + r.key;
    throw OptionError(prefix + "unknown key '" + section + "." + key + "'" +
                      (close.empty() ? "" : " (did you mean '" + section + "." + close + "'?)") + "; known in '" +
                      section + "': " + known);
  }
  const std::string path = "'" + section + "." + key + "'";
  OptionValue value;
  if (!Parse(*row, text, &value)) {
    const std::string e = row->type == OptionType::kBool ? "" : row->Expected();
    throw OptionError(prefix + path + ": expected " + TypeNoun(*row) + (e.empty() ? "" : " " + e) + ", found '" +
                      text + "'");
  }
  const std::string misfit = Misfit(*row, value);
  if (!misfit.empty()) throw OptionError(prefix + path + ": expected " + misfit + ", found '" + text + "'");
  Put(*row, options_, value);
}

void BoundOptions::ApplyYamlFile(const std::string& path) const {
  const YAML::Node root = internal::LoadYamlFile(path);
  if (!root || root.IsNull()) return;  // empty or comments only: defaults
  if (!root.IsMap()) throw InputError(path, 1, "expected a YAML mapping of sections");
  ApplySection(root, path);
}

void ApplyConfigFile(const std::string& path, const std::vector<BoundOptions>& sections) {
  std::string names;
  for (const BoundOptions& s : sections) names += (names.empty() ? "" : ", ") + s.section();
  const YAML::Node root = internal::LoadYamlFile(path);
  if (!root || root.IsNull()) return;  // empty or comments only: defaults
  if (!root.IsMap()) throw InputError(path, 1, "expected a mapping of sections (" + names + ")");
  for (const auto& kv : root) {
    const std::string section = kv.first.as<std::string>();
    if (std::none_of(sections.begin(), sections.end(), [&](const BoundOptions& s) { return s.section() == section; })) {
      throw OptionError(path + ":" + std::to_string(kv.first.Mark().line + 1) + ": unknown section '" + section +
                        "' (known: " + names + ")");
    }
  }
  for (const BoundOptions& s : sections) s.ApplySection(root, path);
}

void BoundOptions::ApplySection(const YAML::Node& root, const std::string& path) const {
  const std::string& section = table_->section();
  const YAML::Node node = root[section];
  if (!node || node.IsNull()) return;  // absent, or every key commented out
  if (!node.IsMap()) throw InputError(path, node.Mark().line + 1, "'" + section + "': expected a mapping");
  // Nested mappings are dotted keys: {dense: {cores: 2}} sets "dense.cores".
  std::function<void(const YAML::Node&, const std::string&)> apply = [&](const YAML::Node& map,
                                                                         const std::string& prefix) {
    for (const auto& kv : map) {
      const std::string key = prefix + kv.first.as<std::string>();
      const std::string where = path + ":" + std::to_string(kv.first.Mark().line + 1);
      const bool group = std::any_of(table_->rows().begin(), table_->rows().end(),
                                     [&](const OptionRow& r) { return r.key.rfind(key + ".", 0) == 0; });
      if (group && kv.second.IsMap()) {
        apply(kv.second, key + ".");
      } else if (!kv.second.IsScalar() && !kv.second.IsNull()) {
        throw OptionError(where + ": '" + section + "." + key + "': expected a single value");
      } else {
        Set(key, kv.second.IsNull() ? "null" : kv.second.as<std::string>(), where);
      }
    }
  };
  apply(node, "");
}

}  // namespace seamap
