// seamap's error types: bad data and I/O failures throw an Error whose message
// names the file, the line or record, and what was expected (style.md, "Errors").
#pragma once

#include <stdexcept>
#include <string>

namespace seamap {

// Base of every error seamap reports to the user (exit code 1).
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

// Bad content in an input file. `line` is 1-based; 0 means "the whole file",
// a negative value is not printed. The message reads "FILE:LINE: WHAT".
class InputError : public Error {
 public:
  InputError(const std::string& file, long line, const std::string& what);
  const std::string& file() const { return file_; }
  long line() const { return line_; }
  const std::string& detail() const { return detail_; }  // WHAT alone

 private:
  std::string file_;
  long line_;
  std::string detail_;
};

// A file that cannot be opened, read or written.
class IoError : public Error {
 public:
  IoError(const std::string& file, const std::string& what);
};

// An inter-stage file of the wrong kind or format version.
class FormatError : public Error {
 public:
  FormatError(const std::string& file, const std::string& what);
};

// A bad option or configuration value (exit code 2).
class OptionError : public Error {
 public:
  explicit OptionError(const std::string& what) : Error(what) {}
};

}  // namespace seamap

// Internal invariant: aborts with file:line on a bug (never for bad input).
#define SEAMAP_CHECK(cond)                                                   \
  do {                                                                       \
    if (!(cond)) ::seamap::internal::CheckFailed(__FILE__, __LINE__, #cond); \
  } while (0)

namespace seamap::internal {
[[noreturn]] void CheckFailed(const char* file, int line, const char* cond);
}  // namespace seamap::internal
