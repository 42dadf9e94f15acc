// The stage registry: one declaration that the run configuration, the
// workflow and the command line agree with, and a tree whose stages talk only
// through core.
#include <fstream>
#include <regex>
#include <set>

#include <gtest/gtest.h>

#include "seamap/core/fs.h"
#include "seamap/pipeline/run.h"
#include "seamap/pipeline/stages.h"
#include "support/test_support.h"

namespace seamap {
namespace {

TEST(StageRegistry, EveryInputIsAnEarlierStagesOutput) {
  const Workspace w("/out");
  std::set<fs::path> written;
  for (const StageSpec& s : Stages()) {
    for (const fs::path& p : (w.*s.inputs)()) {
      EXPECT_TRUE(written.count(p)) << s.name << " reads " << p << ", which no earlier stage writes";
      const StageSpec* writer = StageWriting(w, p);
      ASSERT_NE(writer, nullptr) << p;
    }
    for (const fs::path& p : (w.*s.outputs)()) {
      EXPECT_TRUE(written.insert(p).second) << p << " is written by two stages";
    }
    if (!s.after.empty()) {
      EXPECT_NE(FindStage(s.after), nullptr) << s.name << " comes after " << s.after;
    }
  }
}

TEST(StageRegistry, ConfigSectionsAndWorkflowRulesFollowIt) {
  RunConfig config;
  const std::vector<BoundOptions> sections = config.Sections();
  ASSERT_EQ(sections.size(), Stages().size() + 2);
  for (size_t i = 0; i < Stages().size(); ++i) {
    EXPECT_EQ(sections[i].section(), Stages()[i].name);
    EXPECT_EQ(&sections[i].table(), &Stages()[i].options());
  }
  EXPECT_EQ(sections[Stages().size()].section(), "resources");
  const nlohmann::json resources = config.Values()["resources"];
  const nlohmann::json files = StageFiles(2);
  const std::string snakefile = ReadTextFile(testing::SourceDir() / "pipeline" / "Snakefile");
  for (const StageSpec& s : Stages()) {
    EXPECT_TRUE(resources.contains(s.name)) << s.name;
    EXPECT_EQ(resources[s.name].contains("cores"), s.resources.cores > 0) << s.name;
    EXPECT_TRUE(files.contains(s.name)) << s.name;
    EXPECT_TRUE(std::regex_search(snakefile, std::regex("\n(rule|checkpoint) " + s.name + ":\n"))) << s.name;
    if ((Workspace(".").*s.inputs)().empty()) continue;  // ingest reads the mission folder
    EXPECT_NE(snakefile.find("FILES[\"" + s.name + "\"][\"inputs\"]"), std::string::npos)
        << "the workflow's " << s.name << " jobs do not take the stage's declared inputs";
  }
}

// Stages talk only through the files in include/seamap/formats/: no stage
// includes another stage's header (core modules are camera, core, formats,
// geo, geometry and nav).
TEST(StageSources, NoStageIncludesAnotherStage) {
  const std::set<std::string> core = {"camera", "core", "formats", "geo", "geometry", "graph", "nav"};
  const std::regex include(R"re(#include\s+"([^"]+)")re");
  int files = 0;
  for (const auto& folder : fs::directory_iterator(testing::SourceDir() / "stages")) {
    const std::string stage = folder.path().filename().string();
    // core is below every stage; the command line and the tools (stages/tools) sit above them.
    if (!folder.is_directory() || stage == "core" || stage == "cli" || stage == "tools") continue;
    for (const auto& entry : fs::recursive_directory_iterator(folder.path())) {
      const std::string ext = entry.path().extension().string();
      if (ext != ".cc" && ext != ".h") continue;
      ++files;
      std::ifstream in(entry.path());
      std::string line;
      for (int n = 1; std::getline(in, line); ++n) {
        std::smatch m;
        if (!std::regex_search(line, m, include)) continue;
        const std::string header = m[1];
        EXPECT_EQ(header.find("../"), std::string::npos) << entry.path() << ":" << n << ": " << header;
        if (header.rfind("seamap/", 0) != 0) continue;
        const std::string module = header.substr(7, header.find('/', 7) - 7);
        EXPECT_TRUE(core.count(module) || module == stage)
            << entry.path() << ":" << n << ": stage " << stage << " includes " << header;
      }
    }
  }
  EXPECT_GT(files, 30);
}

// stages/core/ mirrors include/seamap/ module by module: each .cc is named
// after the header it implements (private headers live beside their .cc).
TEST(StageSources, CoreFilesMirrorTheirHeaders) {
  const fs::path core = testing::SourceDir() / "stages" / "core";
  int files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(core)) {
    if (entry.path().extension() != ".cc") continue;
    ++files;
    const fs::path relative = fs::relative(entry.path(), core);
    fs::path header = testing::SourceDir() / "include" / "seamap" / relative;
    header.replace_extension(".h");
    fs::path beside = entry.path();
    beside.replace_extension(".h");
    EXPECT_TRUE(fs::exists(header) || fs::exists(beside))
        << entry.path() << " implements no header: expected " << header;
    EXPECT_EQ(std::distance(relative.begin(), relative.end()), 2) << entry.path() << " is not in a module folder";
  }
  EXPECT_GT(files, 30);
}

}  // namespace
}  // namespace seamap
