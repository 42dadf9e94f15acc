// Options declared once (style.md, "Options and config"): each options struct
// has one table, a row per field with its key, unit, range or choices,
// default and doc. Validation (messages generated from the range), the
// command-line flags, the YAML reader, --help and configs/default.yaml all
// come from the rows; hand-written code remains only for rules across fields.
#pragma once

#include <functional>
#include <limits>
#include <string>
#include <type_traits>
#include <typeindex>
#include <variant>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "seamap/core/error.h"

namespace YAML {
class Node;
}

namespace seamap {

// The numbers an option accepts: bounds (closed or open; either may be
// absent), odd integers only, and 0 or null as extra values with a meaning.
class Range {
 public:
  Range() = default;                              // any number
  static Range AtLeast(double lo);                // >= lo
  static Range Above(double lo);                  // > lo
  static Range Closed(double lo, double hi);      // [lo, hi] (integers: lo..hi)
  static Range Open(double lo, double hi);        // (lo, hi)
  static Range OpenClosed(double lo, double hi);  // (lo, hi]
  Range Odd() const;                              // odd integers only
  Range OrZero(std::string meaning) const;        // 0 is accepted too, meaning `meaning` ("off")
  Range OrNull(std::string meaning) const;        // null is accepted too (stored as NaN)

  bool Contains(double value, bool integer) const;
  bool nullable() const { return !null_meaning_.empty(); }
  // The values expected, as a message says them: ">= 1", "64..8192", "in (0, 1]",
  // "odd in 3..31", "0 (off) or odd in 3..9"; "" for any number.
  std::string Describe(bool integer) const;

 private:
  double lo_ = -std::numeric_limits<double>::infinity(), hi_ = std::numeric_limits<double>::infinity();
  bool lo_open_ = false, hi_open_ = false, odd_ = false;
  std::string zero_meaning_, null_meaning_;
};

// The values a text option accepts (empty: any text).
using Choices = std::vector<std::string>;

enum class OptionType { kBool, kInt, kDouble, kText };
using OptionValue = std::variant<bool, int, double, std::string>;

// A field of a nested struct, for a row: Member(&T::sub, &Sub::field).
template <typename T, typename F>
struct MemberPath {
  std::function<F*(T*)> locate;
};
template <typename T, typename S, typename F>
MemberPath<T, F> Member(S T::*sub, F S::*field) {
  return {[sub, field](T* t) { return &((t->*sub).*field); }};
}

namespace internal {
template <typename F>
struct NonDeduced {
  using type = F;
};
template <typename F>
constexpr OptionType TypeOf() {
  if constexpr (std::is_same_v<F, bool>) return OptionType::kBool;
  else if constexpr (std::is_same_v<F, int>) return OptionType::kInt;
  else if constexpr (std::is_same_v<F, double>) return OptionType::kDouble;
  else {
    static_assert(std::is_same_v<F, std::string>, "options are bool, int, double or std::string");
    return OptionType::kText;
  }
}
}  // namespace internal

// One row of a table: {key, &T::field, unit, range or choices, default, doc}.
// `unit` is "" for a plain number or text; a number's row takes a Range, a
// text's row Choices.
struct OptionRow {
  template <typename T, typename F, typename = std::enable_if_t<std::is_arithmetic_v<F>>>
  OptionRow(std::string key, F T::*field, std::string unit, Range range,
            typename internal::NonDeduced<F>::type default_value, std::string doc)
      : OptionRow(std::move(key), MemberPath<T, F>{[field](T* t) { return &(t->*field); }}, std::move(unit),
                  std::move(range), default_value, std::move(doc)) {}
  template <typename T, typename F, typename = std::enable_if_t<std::is_arithmetic_v<F>>>
  OptionRow(std::string key, MemberPath<T, F> field, std::string unit, Range range,
            typename internal::NonDeduced<F>::type default_value, std::string doc)
      : key(std::move(key)), unit(std::move(unit)), doc(std::move(doc)), type(internal::TypeOf<F>()),
        range(std::move(range)), default_value(default_value), owner(typeid(T)),
        field([locate = std::move(field.locate)](void* t) -> void* { return locate(static_cast<T*>(t)); }) {}
  template <typename T>
  OptionRow(std::string key, std::string T::*field, std::string unit, Choices choices, std::string default_value,
            std::string doc)
      : OptionRow(std::move(key), MemberPath<T, std::string>{[field](T* t) { return &(t->*field); }},
                  std::move(unit), std::move(choices), std::move(default_value), std::move(doc)) {}
  template <typename T>
  OptionRow(std::string key, MemberPath<T, std::string> field, std::string unit, Choices choices,
            std::string default_value, std::string doc)
      : key(std::move(key)), unit(std::move(unit)), doc(std::move(doc)), type(OptionType::kText),
        choices(std::move(choices)), default_value(std::move(default_value)), owner(typeid(T)),
        field([locate = std::move(field.locate)](void* t) -> void* { return locate(static_cast<T*>(t)); }) {}

  std::string key, unit, doc;
  OptionType type;
  Range range;      // numbers
  Choices choices;  // text
  OptionValue default_value;
  std::type_index owner;              // the struct the field is in
  std::function<void*(void*)> field;  // the field in an object of `owner`

  // "(m; >= 0)", "(klt, orb or sift)", "(true or false)", "" for free text.
  std::string Expected() const;
  // The row's doc with what it expects: the --help text and the YAML comment.
  std::string Help() const;
  // "BOOL", "INT", "NUMBER", "TEXT", "CHOICE": the --help type.
  std::string TypeName() const;
  // The default as YAML says it (configs/default.yaml, --help): "0.05", "256.0", "null", "\"\"".
  std::string DefaultText() const;
};

class BoundOptions;

// The table of one options struct: its rows, the config section it reads
// (e.g. "dem"), the section's one-line doc, and a check of the rules across
// fields. Tables of nested structs are included under a key prefix.
class OptionTable {
 public:
  OptionTable(std::string section, std::string doc, std::vector<OptionRow> rows);

  // The rules across fields: returns false with *why (the keys involved, what is expected).
  template <typename T>
  OptionTable& CrossCheck(bool (*check)(const T& options, std::string* why)) {
    cross_owner_ = typeid(T);
    cross_ = [check](const void* o, std::string* why) { return check(*static_cast<const T*>(o), why); };
    return *this;
  }

  // The rows (and rules) of `sub`, the table of the nested struct T::*member,
  // as rows of this table under keys `prefix` + its keys.
  template <typename T, typename S>
  OptionTable& Include(const std::string& prefix, S T::*member, const OptionTable& sub) {
    sub.RequireOwner(typeid(S));
    auto locate = [member](void* t) -> void* { return &(static_cast<T*>(t)->*member); };
    Include(prefix, typeid(T), locate, sub);
    return *this;
  }

  const std::string& section() const { return section_; }
  const std::string& doc() const { return doc_; }
  const std::vector<OptionRow>& rows() const { return rows_; }
  const OptionRow* Find(const std::string& key) const;
  // The known key closest to `key` (for "did you mean"), "" when none is close.
  std::string Closest(const std::string& key) const;

  template <typename T>
  void SetDefaults(T* options) const {
    RequireOwner(typeid(T));
    SetDefaultsOf(options);
  }
  // Every row's range or choices, then the rules across fields; *why names
  // "section.key", what is expected and what was found.
  template <typename T>
  bool Check(const T& options, std::string* why) const {
    RequireOwner(typeid(T));
    return CheckOf(&options, why);
  }
  // {key: value}; a null nullable number (NaN) is null. (Json is a template
  // parameter only so that this header needs no more than json_fwd.hpp.)
  template <typename T, typename Json = nlohmann::json>
  Json Values(const T& options) const {
    RequireOwner(typeid(T));
    return ValuesOf(&options);
  }
  template <typename T>
  BoundOptions Bind(T* options) const;

  // The section with its defaults as commented YAML (configs/default.yaml).
  std::string DefaultsYaml() const;

 private:
  friend class BoundOptions;
  void RequireOwner(const std::type_index& type) const;
  void Include(const std::string& prefix, const std::type_index& owner, const std::function<void*(void*)>& locate,
               const OptionTable& sub);
  void AddRow(OptionRow row);
  void SetDefaultsOf(void* options) const;
  bool CheckOf(const void* options, std::string* why) const;
  nlohmann::json ValuesOf(const void* options) const;

  std::string section_, doc_;
  std::vector<OptionRow> rows_;
  std::type_index owner_;
  std::type_index cross_owner_;
  std::function<bool(const void*, std::string*)> cross_;
  // Included tables' rules, each with where its struct is.
  std::vector<std::pair<std::function<void*(void*)>, const OptionTable*>> included_;
};

// A table bound to one options object: values set by key from text (the
// command line, --set) or from a YAML file's section, with errors that name
// where, the key path and what is expected.
class BoundOptions {
 public:
  BoundOptions(const OptionTable* table, void* options) : table_(table), options_(options) {}

  const OptionTable& table() const { return *table_; }
  const std::string& section() const { return table_->section(); }
  // Parses `text` (YAML scalar text: true, 3, 0.5, null, words) for `key` and
  // checks it against the row; throws OptionError "WHERE: 'section.key':
  // expected ..., found '...'" (or an unknown key, with the closest known one).
  void Set(const std::string& key, const std::string& text, const std::string& where) const;
  // Applies the section of a YAML file (absent: nothing); unknown keys and
  // bad values are errors that name the file, line and key path.
  void ApplyYamlFile(const std::string& path) const;
  nlohmann::json Values() const;
  bool Check(std::string* why) const { return table_->CheckOf(options_, why); }

 private:
  friend void ApplyConfigFile(const std::string& path, const std::vector<BoundOptions>& sections);
  // Applies this section of `root`, the parsed file `path`.
  void ApplySection(const YAML::Node& root, const std::string& path) const;

  const OptionTable* table_;
  void* options_;
};

// Applies a whole run configuration file (parsed once) to `sections`: a
// top-level key that is none of theirs is an OptionError naming the file and
// line; IoError/InputError when the file is unreadable or not YAML.
void ApplyConfigFile(const std::string& path, const std::vector<BoundOptions>& sections);

template <typename T>
BoundOptions OptionTable::Bind(T* options) const {
  RequireOwner(typeid(T));
  return BoundOptions(this, options);
}

// The name among `names` closest to `name` by edit distance, "" when none is
// close enough to be a likely typo (for "did you mean").
std::string ClosestName(const std::string& name, const std::vector<std::string>& names);

// The number as configs and messages print it: the shortest text that reads
// back as the same double ("0.05", "1e-06", "256.0" for a real number).
std::string FormatOptionNumber(double value, bool integer);

// Throws OptionError (exit code 2) when `options.Check()` fails.
template <typename Options>
void CheckOptionsOrThrow(const Options& options) {
  std::string why;
  if (!options.Check(&why)) throw OptionError(why);
}

}  // namespace seamap
