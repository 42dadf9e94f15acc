#include "seamap/core/fs.h"
#include "seamap/core/csv.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

#include <fmt/format.h>

#include "seamap/core/error.h"

namespace seamap {
namespace {
std::string Trim(const std::string& s) {
  size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return s.substr(b, e - b);
}
bool Blank(const std::string& s) { return Trim(s).empty(); }
}  // namespace

std::vector<std::string> SplitCsvLine(const std::string& line) {
  std::vector<std::string> fields;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    fields.push_back(Trim(line.substr(start, comma == std::string::npos ? std::string::npos : comma - start)));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return fields;
}

CsvReader::CsvReader(const std::string& path) : path_(path), in_(OpenInput(path)) {
  std::string text;
  while (std::getline(in_, text)) {
    ++line_;
    if (Blank(text)) continue;
    if (text[0] == '#') {
      preamble_.push_back(Trim(text));
      continue;
    }
    header_ = SplitCsvLine(text);
    header_line_ = line_;
    for (size_t i = 0; i < header_.size(); ++i) {
      if (header_[i].empty()) throw InputError(path_, line_, fmt::format("empty column name at position {}", i + 1));
      for (size_t j = 0; j < i; ++j) {
        if (header_[j] == header_[i]) throw InputError(path_, line_, "duplicate column '" + header_[i] + "'");
      }
    }
    return;
  }
  throw InputError(path_, 0, "empty file: expected a CSV header row");
}

bool CsvReader::Next() {
  std::string text;
  while (std::getline(in_, text)) {
    ++line_;
    if (Blank(text) || text[0] == '#') continue;
    fields_ = SplitCsvLine(text);
    if (fields_.size() != header_.size()) {
      Fail(fmt::format("expected {} fields as in the header (line {}), found {}", header_.size(), header_line_,
                       fields_.size()));
    }
    return true;
  }
  if (in_.bad()) throw IoError(path_, "read error");
  return false;
}

int CsvReader::Column(const std::string& name) const {
  for (size_t i = 0; i < header_.size(); ++i) {
    if (header_[i] == name) return static_cast<int>(i);
  }
  return -1;
}

int CsvReader::RequireColumn(const std::string& name) const {
  const int c = Column(name);
  if (c < 0) throw InputError(path_, header_line_, "missing required column '" + name + "'");
  return c;
}

const std::string& CsvReader::String(int column) const {
  SEAMAP_CHECK(column >= 0 && column < static_cast<int>(fields_.size()));
  return fields_[column];
}

std::optional<double> CsvReader::OptionalDouble(int column) const {
  const std::string& text = String(column);
  if (text.empty()) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || errno == ERANGE) {
    Fail(fmt::format("column '{}': expected a number, found '{}'", header_[column], text));
  }
  if (!std::isfinite(v)) Fail(fmt::format("column '{}': expected a finite number, found '{}'", header_[column], text));
  return v;
}

double CsvReader::Double(int column) const {
  const auto v = OptionalDouble(column);
  if (!v) Fail(fmt::format("column '{}': expected a number, found an empty field", header_[column]));
  return *v;
}

long CsvReader::Integer(int column) const {
  const std::string& text = String(column);
  char* end = nullptr;
  errno = 0;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0' || errno == ERANGE) {
    Fail(fmt::format("column '{}': expected an integer, found '{}'", header_[column], text));
  }
  return v;
}

void CsvReader::Fail(const std::string& what) const { throw InputError(path_, line_, what); }

std::string CsvMagic(const std::string& kind, int version) {
  return "# seamap " + kind + " v" + std::to_string(version);
}

void CheckCsvMagic(const CsvReader& reader, const std::string& kind, int version) {
  const std::string expected = CsvMagic(kind, version);
  if (reader.preamble().empty() || reader.preamble().front() != expected) {
    throw FormatError(reader.path(), "expected a seamap " + kind + " file, format version " + std::to_string(version) +
                                         " (first line '" + expected + "'), found '" +
                                         (reader.preamble().empty() ? std::string("no preamble") : reader.preamble().front()) + "'");
  }
}

std::string FormatNumber(double value, int precision) {
  if (std::isnan(value)) return "";
  return fmt::format("{:.{}g}", value, precision);
}

std::string FormatFixed(double value, int decimals) {
  if (std::isnan(value)) return "";
  return fmt::format("{:.{}f}", value, decimals);
}

}  // namespace seamap
