// Test helpers: the seamap binary, shared data, temporary folders, running commands.
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "seamap/core/fs.h"

namespace seamap::testing {

// The source tree.
fs::path SourceDir();
// $SEAMAP_DATA, else ../shared/data beside the source tree.
fs::path DataDir();
// The built seamap executable.
std::string SeamapBinary();
// A fresh, empty folder under the build tree's test area (build/tests/test_tmp,
// wherever the test runs from), named after the test.
fs::path FreshDir(const std::string& name);
// Runs a shell command; returns its exit code and captures stdout+stderr.
int RunCommand(const std::string& command, std::string* output = nullptr);
// The tiny simulated survey shared by stage tests (made by the ctest fixture).
fs::path TinySurvey();
// The same kind of survey with a five-camera ring (seed 5, --ring-cameras 5).
fs::path TinyRingSurvey();

// A private copy of the tiny mission in FreshDir(name)/mission to break: the
// images linked, everything else copied.
fs::path CopyTinyMission(const std::string& name);
// The lines of a text file (without terminators); writes lines back with '\n'.
std::vector<std::string> ReadLines(const fs::path& path);
void WriteLines(const fs::path& path, const std::vector<std::string>& lines);
// `line` with its comma-separated field `field` set to `value`.
std::string WithCsvField(const std::string& line, size_t field, const std::string& value);
// An NMEA sentence with field `field` set to `value`, its checksum made right again.
std::string WithNmeaField(const std::string& sentence, size_t field, const std::string& value);

// Writes `text` to dir/name and returns the path.
fs::path WriteText(const fs::path& dir, const std::string& name, const std::string& text);
// Expects `f` to throw a seamap::Error whose message contains `where` (the
// file, and ":LINE:" when a line is expected) and `fragment`.
void ExpectErrorAt(const std::function<void()>& f, const std::string& where, const std::string& fragment);
// The property: no file under `dir` holds a NaN or an infinity where its
// format forbids one: as text (CSV fields, JSON and YAML numbers, OBJ, g2o;
// "no value" is an empty field or null), in a PLY's vertex properties, or in a
// GeoTIFF other than as its nodata value.
void ExpectNoNonFinite(const fs::path& dir);
// "FILE:LINE:" as error messages print it.
std::string At(const fs::path& file, long line);

// One way to break an options struct, and the key its error must name.
template <typename Options>
using OptionBreak = std::pair<std::function<void(Options*)>, std::string>;
// Expects the default Options to pass Check, and each break to fail it with a
// message naming its key.
template <typename Options>
void ExpectDefaultsPassAndEachBreakFails(const std::vector<OptionBreak<Options>>& breaks) {
  std::string why;
  EXPECT_TRUE(Options{}.Check(&why)) << why;
  for (const auto& [brk, key] : breaks) {
    Options o;
    brk(&o);
    EXPECT_FALSE(o.Check(&why)) << key;
    EXPECT_NE(why.find(key), std::string::npos) << why;
  }
}

}  // namespace seamap::testing
