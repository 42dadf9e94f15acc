#include "seamap/core/error.h"

#include <cstdio>
#include <cstdlib>

namespace seamap {
namespace {
std::string Located(const std::string& file, long line, const std::string& what) {
  if (line > 0) return file + ":" + std::to_string(line) + ": " + what;
  return file + ": " + what;
}
}  // namespace

InputError::InputError(const std::string& file, long line, const std::string& what)
    : Error(Located(file, line, what)), file_(file), line_(line), detail_(what) {}

IoError::IoError(const std::string& file, const std::string& what) : Error(file + ": " + what) {}

FormatError::FormatError(const std::string& file, const std::string& what) : Error(file + ": " + what) {}

namespace internal {
void CheckFailed(const char* file, int line, const char* cond) {
  std::fprintf(stderr, "seamap: internal error at %s:%d: check failed: %s\n", file, line, cond);
  std::abort();
}
}  // namespace internal
}  // namespace seamap
