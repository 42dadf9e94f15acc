// CSV reading with line numbers and columns by name, so that every parse error
// names the file, the line and the column; and number formatting for writers.
#pragma once

#include <fstream>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "seamap/core/error.h"

namespace seamap {

class CsvReader {
 public:
  // Opens `path` and reads its header row. Lines that start with '#' before the
  // header are kept as the preamble (work files carry their magic there); blank
  // lines are skipped. Throws IoError if unreadable, InputError if no header.
  explicit CsvReader(const std::string& path);

  // Advances to the next record; false at end of file. A record whose field
  // count differs from the header's throws InputError.
  bool Next();

  const std::string& path() const { return path_; }
  long line() const { return line_; }
  const std::vector<std::string>& preamble() const { return preamble_; }
  const std::vector<std::string>& header() const { return header_; }

  // Index of a column, or -1 when absent.
  int Column(const std::string& name) const;
  // Index of a column; throws InputError naming the header line when absent.
  int RequireColumn(const std::string& name) const;

  const std::string& String(int column) const;
  // A finite number; throws InputError (file, line, column, text) otherwise.
  double Double(int column) const;
  // As Double, but an empty field gives nullopt.
  std::optional<double> OptionalDouble(int column) const;
  long Integer(int column) const;

  // Throws InputError at the current line with `what`.
  [[noreturn]] void Fail(const std::string& what) const;

 private:
  std::string path_;
  std::ifstream in_;
  long line_ = 0;
  long header_line_ = 0;
  std::vector<std::string> preamble_;
  std::vector<std::string> header_;
  std::vector<std::string> fields_;
};

// Each record of `csv` through `parse`, which throws InputError on a bad one
// (a wrong field count included). With `on_bad`, a bad record goes to it
// and the read goes on; without (empty), the error stops the read. Errors
// that are not a record's (line <= 0) always stop it.
template <typename Parse>
void ForEachRecord(CsvReader& csv, const std::function<void(const InputError&)>& on_bad, Parse parse) {
  for (;;) {
    try {
      if (!csv.Next()) return;
      parse();
    } catch (const InputError& e) {
      if (!on_bad || e.line() <= 0) throw;
      on_bad(e);
    }
  }
}

// Work files start with the preamble line "# seamap KIND vVERSION". Throws
// FormatError naming the file when the kind or version differs.
void CheckCsvMagic(const CsvReader& reader, const std::string& kind, int version);
std::string CsvMagic(const std::string& kind, int version);

// Splits a CSV line on commas (no quoting: seamap's files never need it) and
// trims surrounding whitespace from each field.
std::vector<std::string> SplitCsvLine(const std::string& line);

// Shortest round-trip text of `value` with at most `precision` significant
// digits; an empty string for NaN (the CSV convention for "no value").
std::string FormatNumber(double value, int precision = 17);

// `value` with a fixed number of decimals; empty for NaN.
std::string FormatFixed(double value, int decimals);

}  // namespace seamap
