// The run configuration: configs/default.yaml is what the option tables
// generate, and it reads back as the defaults.
#include <algorithm>

#include <gtest/gtest.h>

#include "seamap/core/fs.h"
#include "seamap/pipeline/run.h"
#include "support/test_support.h"

namespace seamap {
namespace {

TEST(RunConfig, CommittedDefaultYamlIsTheGeneratedOne) {
  const fs::path committed = testing::SourceDir() / "configs" / "default.yaml";
  EXPECT_EQ(ReadTextFile(committed), RunConfig::DefaultsYaml())
      << committed.string() << " is stale: regenerate it with `build/seamap config --defaults > configs/default.yaml`";
}

TEST(RunConfig, DefaultYamlReadsBackAsTheDefaults) {
  const fs::path dir = testing::FreshDir("RunConfig.DefaultYaml");
  RunConfig changed;
  changed.dem.tile_cells = 128;
  changed.resources.jobs["mesh"].cores = 7;
  changed.Load(testing::WriteText(dir, "default.yaml", RunConfig::DefaultsYaml()).string(), {});
  EXPECT_EQ(changed.Values(), RunConfig().Values());
  std::string why;
  EXPECT_TRUE(RunConfig().Check(&why)) << why;
}

TEST(RunConfig, EveryDocumentedKeyIsSettable) {
  RunConfig config;
  for (const BoundOptions& section : config.Sections()) {
    for (const OptionRow& row : section.table().rows()) {
      EXPECT_FALSE(row.doc.empty()) << section.section() << "." << row.key << " has no doc";
      std::string pointer = "/" + row.key;  // a dotted key is a nested mapping
      std::replace(pointer.begin(), pointer.end(), '.', '/');
      const nlohmann::json v = section.Values().at(nlohmann::json::json_pointer(pointer));
      const std::string text = v.is_string() ? v.get<std::string>() : v.is_null() ? "null" : v.dump();
      EXPECT_NO_THROW(config.Load("", {section.section() + "." + row.key + "=" + text}))
          << section.section() << "." << row.key << "=" << text;
    }
  }
}

}  // namespace
}  // namespace seamap
