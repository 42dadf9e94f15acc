#include "support/test_support.h"

#include <sys/wait.h>

#include <array>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include <gdal_priv.h>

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

namespace {

// Text: tokens between separators; a JSON string's words are not numbers.
void ExpectFiniteText(const fs::path& path) {
  auto non_finite = [](std::string token) {
    if (!token.empty() && (token[0] == '-' || token[0] == '+')) token.erase(0, 1);
    for (char& ch : token) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    return token == "nan" || token == "inf" || token == "infinity";
  };
  const std::string text = ReadTextFile(path);
  std::string token;
  long line = 1;
  bool quoted = false;
  for (const char ch : text + "\n") {
    if (ch == '"') quoted = !quoted;
    if (quoted || std::string(",:[]{}\" \t\r\n").find(ch) == std::string::npos) {
      if (!quoted) token += ch;
      line += ch == '\n';
      continue;
    }
    EXPECT_FALSE(non_finite(token)) << path << ":" << line << ": '" << token << "'";
    token.clear();
    line += ch == '\n';
  }
}

// A PLY's first element (the vertices): every float and double finite.
// Binary little endian or ASCII; scalar properties only (as vertices have).
void ExpectFinitePly(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line, format;
  long count = -1;  // of the first element
  int elements = 0;
  std::vector<std::string> types;  // of its properties
  while (std::getline(in, line) && line.rfind("end_header", 0) != 0) {
    std::istringstream words(line);
    std::string key, type;
    words >> key;
    if (key == "format") words >> format;
    if (key == "element" && elements++ == 0) words >> type >> count;
    if (key == "property" && elements == 1) {
      words >> type;
      ASSERT_NE(type, "list") << path << ": a list property in the first element";
      types.push_back(type);
    }
  }
  ASSERT_TRUE(in) << path << ": no end_header";
  ASSERT_GE(count, 0) << path << ": no element";
  auto size = [](const std::string& t) -> size_t {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "double" || t == "float64") return 8;
    return 4;
  };
  long bad = 0;
  for (long v = 0; v < count && in; ++v) {
    for (const std::string& t : types) {
      double value = 0;
      if (format == "ascii") {
        std::string word;
        in >> word;
        value = std::strtod(word.c_str(), nullptr);
      } else {
        ASSERT_EQ(format, "binary_little_endian") << path;
        char bytes[8];
        in.read(bytes, static_cast<std::streamsize>(size(t)));
        if (t == "float" || t == "float32") {
          float f;
          std::memcpy(&f, bytes, 4);
          value = f;
        } else if (t == "double" || t == "float64") {
          std::memcpy(&value, bytes, 8);
        }
      }
      bad += !std::isfinite(value);
    }
  }
  EXPECT_TRUE(in) << path << ": fewer vertices than its header says";
  EXPECT_EQ(bad, 0) << path << ": " << bad << " non-finite vertex values";
}

// A GeoTIFF: every sample finite or its band's nodata value.
void ExpectFiniteRaster(const fs::path& path) {
  GDALAllRegister();
  GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
  ASSERT_NE(ds, nullptr) << path;
  for (int b = 1; b <= ds->GetRasterCount(); ++b) {
    GDALRasterBand* band = ds->GetRasterBand(b);
    int has_nodata = 0;
    const double nodata = band->GetNoDataValue(&has_nodata);
    std::vector<double> row(ds->GetRasterXSize());
    long bad = 0;
    for (int y = 0; y < ds->GetRasterYSize(); ++y) {
      ASSERT_EQ(band->RasterIO(GF_Read, 0, y, ds->GetRasterXSize(), 1, row.data(), ds->GetRasterXSize(), 1,
                               GDT_Float64, 0, 0),
                CE_None)
          << path;
      for (const double v : row) {
        const bool is_nodata = has_nodata && (v == nodata || (std::isnan(v) && std::isnan(nodata)));
        bad += !std::isfinite(v) && !is_nodata;
      }
    }
    EXPECT_EQ(bad, 0) << path << " band " << b << ": " << bad << " non-finite samples that are not its nodata";
  }
  GDALClose(ds);
}

}  // namespace

void ExpectNoNonFinite(const fs::path& dir) {
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    const std::string ext = e.path().extension().string();
    if (ext == ".csv" || ext == ".json" || ext == ".geojson" || ext == ".yaml" || ext == ".obj" || ext == ".g2o" ||
        ext == ".txt") {
      ExpectFiniteText(e.path());
    } else if (ext == ".ply") {
      ExpectFinitePly(e.path());
    } else if (ext == ".tif") {
      ExpectFiniteRaster(e.path());
    }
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
