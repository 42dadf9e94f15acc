// The option tables: messages generated from each kind of range, parsing,
// unknown keys with the closest known one, YAML sections, nested tables and
// the generated defaults.
#include "seamap/core/options.h"

#include <cmath>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "seamap/core/error.h"
#include "support/test_support.h"

namespace seamap {
namespace {

struct Inner {
  double gain;
  std::string mode;
  Inner() { Table().SetDefaults(this); }
  static const OptionTable& Table() {
    static const OptionTable t = OptionTable("", "inner", {
        {"gain", &Inner::gain, "", Range::Above(0), 1.5, "a gain"},
        {"mode", &Inner::mode, "", Choices{"fast", "slow"}, "fast", "how"},
    });
    return t;
  }
};

struct Sample {
  int count, window, filter, tile;
  double fraction, sigma_m, angle_deg, limit;
  bool on;
  std::string features, path;
  Inner inner;

  Sample() { Table().SetDefaults(this); }
  static bool Cross(const Sample& s, std::string* why) {
    if (s.window <= s.count) return true;
    *why = "window: expected <= count (" + std::to_string(s.count) + "), found " + std::to_string(s.window);
    return false;
  }
  static const OptionTable& Table() {
    static const OptionTable t =
        OptionTable("sample", "a test section", {
            {"count", &Sample::count, "", Range::AtLeast(1), 10, "how many"},
            {"window", &Sample::window, "cells", Range::Closed(3, 31).Odd(), 5, "a window"},
            {"filter", &Sample::filter, "cells", Range::Closed(3, 9).Odd().OrZero("off"), 0, "a filter"},
            {"tile", &Sample::tile, "cells", Range::Closed(64, 8192), 1024, "a tile"},
            {"fraction", &Sample::fraction, "", Range::OpenClosed(0, 1), 0.3, "a fraction"},
            {"sigma_m", &Sample::sigma_m, "m", Range::Above(0), 0.05, "a sigma"},
            {"angle_deg", &Sample::angle_deg, "deg", Range::Open(0, 90), 20.0, "an angle"},
            {"limit", &Sample::limit, "m", Range::AtLeast(0).OrNull("none"),
             std::numeric_limits<double>::quiet_NaN(), "a limit"},
            {"on", &Sample::on, "", Range(), true, "a switch"},
            {"features", &Sample::features, "", Choices{"klt", "orb", "sift"}, "klt", "a front end"},
            {"path", &Sample::path, "", Choices{}, "", "a file"},
        })
            .Include("inner_", &Sample::inner, Inner::Table())
            .CrossCheck(Cross);
    return t;
  }
};

std::string Why(const Sample& s) {
  std::string why;
  EXPECT_FALSE(Sample::Table().Check(s, &why));
  return why;
}

TEST(OptionTable, DefaultsComeFromTheRowsAndPass) {
  Sample s;
  EXPECT_EQ(s.count, 10);
  EXPECT_EQ(s.tile, 1024);
  EXPECT_EQ(s.features, "klt");
  EXPECT_TRUE(std::isnan(s.limit));
  EXPECT_DOUBLE_EQ(s.inner.gain, 1.5);
  std::string why;
  EXPECT_TRUE(Sample::Table().Check(s, &why)) << why;
}

TEST(OptionTable, EachRangeKindGivesItsMessage) {
  const std::vector<std::pair<std::function<void(Sample*)>, std::string>> cases = {
      {[](Sample* s) { s->count = 0; }, "sample.count: expected >= 1, found 0"},
      {[](Sample* s) { s->window = 4; }, "sample.window: expected odd in 3..31, found 4"},
      {[](Sample* s) { s->window = 33; }, "sample.window: expected odd in 3..31, found 33"},
      {[](Sample* s) { s->filter = 2; }, "sample.filter: expected 0 (off) or odd in 3..9, found 2"},
      {[](Sample* s) { s->tile = 10; }, "sample.tile: expected 64..8192, found 10"},
      {[](Sample* s) { s->fraction = 0; }, "sample.fraction: expected in (0, 1], found 0"},
      {[](Sample* s) { s->sigma_m = -0.5; }, "sample.sigma_m: expected > 0, found -0.5"},
      {[](Sample* s) { s->angle_deg = 90; }, "sample.angle_deg: expected in (0, 90), found 90"},
      {[](Sample* s) { s->limit = -1; }, "sample.limit: expected null (none) or >= 0, found -1"},
      {[](Sample* s) { s->features = "surf"; }, "sample.features: expected klt, orb or sift, found 'surf'"},
      {[](Sample* s) { s->inner.gain = 0; }, "sample.inner_gain: expected > 0, found 0"},
      {[](Sample* s) { s->inner.mode = "x"; }, "sample.inner_mode: expected fast or slow, found 'x'"},
      {[](Sample* s) { s->count = 3; }, "sample.window: expected <= count (3), found 5"},
  };
  for (const auto& [change, message] : cases) {
    Sample s;
    change(&s);
    EXPECT_EQ(Why(s), message);
  }
  Sample ok;
  ok.filter = 7;
  ok.limit = 0;
  ok.fraction = 1;
  std::string why;
  EXPECT_TRUE(Sample::Table().Check(ok, &why)) << why;
}

TEST(OptionTable, SetParsesChecksAndNamesWhere) {
  Sample s;
  const BoundOptions b = Sample::Table().Bind(&s);
  b.Set("tile", "128", "--set");
  b.Set("limit", "null", "--set");
  b.Set("inner_mode", "slow", "--set");
  b.Set("on", "false", "--set");
  EXPECT_EQ(s.tile, 128);
  EXPECT_TRUE(std::isnan(s.limit));
  EXPECT_EQ(s.inner.mode, "slow");
  EXPECT_FALSE(s.on);
  auto message = [&](const std::string& key, const std::string& text) {
    try {
      b.Set(key, text, "run.yaml:7");
    } catch (const OptionError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(message("tile", "abc"), "run.yaml:7: 'sample.tile': expected an integer (cells; 64..8192), found 'abc'");
  EXPECT_EQ(message("tile", "32"), "run.yaml:7: 'sample.tile': expected 64..8192, found '32'");
  EXPECT_EQ(message("on", "maybe"), "run.yaml:7: 'sample.on': expected true or false, found 'maybe'");
  EXPECT_EQ(message("features", "surf"), "run.yaml:7: 'sample.features': expected klt, orb or sift, found 'surf'");
  EXPECT_EQ(message("sigma_m", "nan"), "run.yaml:7: 'sample.sigma_m': expected a number (m; > 0), found 'nan'");
  const std::string unknown = message("tiles", "3");
  EXPECT_NE(unknown.find("run.yaml:7: unknown key 'sample.tiles' (did you mean 'sample.tile'?)"), std::string::npos)
      << unknown;
  EXPECT_EQ(message("zzzzzzzz", "3").find("did you mean"), std::string::npos);
}

TEST(OptionTable, YamlSectionAppliesWithFileAndLine) {
  const fs::path dir = testing::FreshDir("OptionTable.Yaml");
  Sample s;
  const BoundOptions b = Sample::Table().Bind(&s);
  b.ApplyYamlFile(testing::WriteText(dir, "a.yaml", "other:\n  x: 1\nsample:\n  count: 20\n  inner_gain: 2.5\n").string());
  EXPECT_EQ(s.count, 20);
  EXPECT_DOUBLE_EQ(s.inner.gain, 2.5);
  const fs::path bad = testing::WriteText(dir, "b.yaml", "sample:\n  count: 20\n  window: 8\n");
  try {
    b.ApplyYamlFile(bad.string());
    ADD_FAILURE() << "no error";
  } catch (const OptionError& e) {
    EXPECT_EQ(std::string(e.what()), bad.string() + ":3: 'sample.window': expected odd in 3..31, found '8'");
  }
}

TEST(OptionTable, DefaultsYamlReadsBackAsTheDefaults) {
  const std::string yaml = Sample::Table().DefaultsYaml();
  EXPECT_NE(yaml.find("sample:                       # a test section\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("  window: 5                   # a window (cells; odd in 3..31)\n"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("  limit: null"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("  path: \"\""), std::string::npos) << yaml;
  const fs::path dir = testing::FreshDir("OptionTable.DefaultsYaml");
  Sample changed;
  changed.count = 99;
  changed.inner.gain = 7;
  changed.path = "x";
  const BoundOptions b = Sample::Table().Bind(&changed);
  b.ApplyYamlFile(testing::WriteText(dir, "d.yaml", yaml).string());
  EXPECT_EQ(b.Values(), Sample::Table().Values(Sample()));
}

struct Jobs {
  int a_cores, a_mem_mb, b_cores;
  Jobs() { Table().SetDefaults(this); }
  static const OptionTable& Table() {
    static const OptionTable t = OptionTable("jobs", "nested keys", {
        {"a.cores", &Jobs::a_cores, "", Range::AtLeast(1), 1, "cores of a"},
        {"a.mem_mb", &Jobs::a_mem_mb, "MB", Range::AtLeast(100), 2000, "memory of a"},
        {"b.cores", &Jobs::b_cores, "", Range::AtLeast(1), 2, "cores of b"},
    });
    return t;
  }
};

TEST(OptionTable, DottedKeysAreNestedMappings) {
  const std::string yaml = Jobs::Table().DefaultsYaml();
  EXPECT_NE(yaml.find("jobs:                         # nested keys\n  a:\n    cores: 1"), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("    mem_mb: 2000              # memory of a (MB; >= 100)\n  b:\n    cores: 2"), std::string::npos)
      << yaml;
  const nlohmann::json expected = {{"a", {{"cores", 1}, {"mem_mb", 2000}}}, {"b", {{"cores", 2}}}};
  EXPECT_EQ(Jobs::Table().Values(Jobs()), expected);
  const fs::path dir = testing::FreshDir("OptionTable.Dotted");
  Jobs j;
  const BoundOptions b = Jobs::Table().Bind(&j);
  b.ApplyYamlFile(testing::WriteText(dir, "j.yaml", "jobs:\n  b:\n    cores: 5\n").string());
  b.Set("a.mem_mb", "300", "--set");
  EXPECT_EQ(j.b_cores, 5);
  EXPECT_EQ(j.a_mem_mb, 300);
  const fs::path bad = testing::WriteText(dir, "bad.yaml", "jobs:\n  a:\n    core: 5\n");
  try {
    b.ApplyYamlFile(bad.string());
    ADD_FAILURE() << "no error";
  } catch (const OptionError& e) {
    EXPECT_NE(std::string(e.what()).find(bad.string() + ":3: unknown key 'jobs.a.core' (did you mean 'jobs.a.cores'?)"),
              std::string::npos)
        << e.what();
  }
  b.ApplyYamlFile(testing::WriteText(dir, "d.yaml", yaml).string());
  EXPECT_EQ(b.Values(), expected);
}

TEST(OptionTable, NumbersPrintAsTheyReadBack) {
  EXPECT_EQ(FormatOptionNumber(0.05, false), "0.05");
  EXPECT_EQ(FormatOptionNumber(256, false), "256.0");
  EXPECT_EQ(FormatOptionNumber(1e-6, false), "1e-06");
  EXPECT_EQ(FormatOptionNumber(1.0 / 12.0, false), "0.08333333333333333");
  EXPECT_EQ(FormatOptionNumber(64, true), "64");
}

}  // namespace
}  // namespace seamap
