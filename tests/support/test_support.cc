#include "support/test_support.h"

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>

#include <gtest/gtest.h>

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/nav/nmea.h"

namespace seamap::testing {

fs::path DataDir() {
  if (const char* d = std::getenv("SEAMAP_DATA")) return d;
  return (fs::path(SEAMAP_SOURCE_DIR) / ".." / "shared" / "data").lexically_normal();
}

std::string SeamapBinary() { return SEAMAP_BIN_PATH; }

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::path(SEAMAP_TEST_TMP_DIR) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

int RunCommand(const std::string& command, std::string* output) {
  std::string text;
  FILE* pipe = popen((command + " 2>&1").c_str(), "r");
  if (!pipe) return -1;
  std::array<char, 4096> buf;
  while (size_t n = fread(buf.data(), 1, buf.size(), pipe)) text.append(buf.data(), n);
  const int status = pclose(pipe);
  if (output) *output = text;
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

fs::path TinySurvey() { return SEAMAP_TINY_DIR; }

fs::path TinyRingSurvey() { return SEAMAP_TINY_RING_DIR; }

fs::path SourceDir() { return SEAMAP_SOURCE_DIR; }

fs::path WriteText(const fs::path& dir, const std::string& name, const std::string& text) {
  std::ofstream(dir / name) << text;
  return dir / name;
}

void ExpectErrorAt(const std::function<void()>& f, const std::string& where, const std::string& fragment) {
  try {
    f();
    ADD_FAILURE() << "no error; expected '" << fragment << "' at " << where;
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(where), std::string::npos) << what << "\n(expected at " << where << ")";
    EXPECT_NE(what.find(fragment), std::string::npos) << what;
  }
}

std::string At(const fs::path& file, long line) { return file.string() + ":" + std::to_string(line) + ":"; }

fs::path CopyTinyMission(const std::string& name) {
  const fs::path dir = FreshDir(name) / "mission";
  // Copies, not symlinks: ingest refuses files that resolve outside the
  // mission, and a test that damages an image must not reach the shared survey.
  fs::create_directories(dir);
  for (const char* part : {"calib", "nav", "images"}) fs::copy(TinySurvey() / part, dir / part, fs::copy_options::recursive);
  fs::copy(TinySurvey() / "mission.yaml", dir / "mission.yaml");
  return dir;
}

std::vector<std::string> ReadLines(const fs::path& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

void WriteLines(const fs::path& path, const std::vector<std::string>& lines) {
  std::ofstream out(path);
  for (const auto& l : lines) out << l << '\n';
}

namespace {
std::string Joined(const std::vector<std::string>& fields) {
  std::string out;
  for (size_t i = 0; i < fields.size(); ++i) out += (i ? "," : "") + fields[i];
  return out;
}
}  // namespace

std::string WithCsvField(const std::string& line, size_t field, const std::string& value) {
  std::vector<std::string> fields = SplitCsvLine(line);
  fields.at(field) = value;
  return Joined(fields);
}

std::string WithNmeaField(const std::string& sentence, size_t field, const std::string& value) {
  std::vector<std::string> fields = SplitCsvLine(sentence.substr(0, sentence.rfind('*')));
  fields.at(field) = value;
  return NmeaWithChecksum(Joined(fields));
}

}  // namespace seamap::testing
