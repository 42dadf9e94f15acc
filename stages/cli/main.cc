// The `seamap` executable: one subcommand per stage. Exceptions from the
// stages are caught here, and only here, and turned into exit codes.
#include <malloc.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include <CLI/CLI.hpp>

#include "seamap/core/error.h"
#include "seamap/core/logging.h"
#include "seamap/core/options.h"
#include "seamap/core/version.h"
#include "seamap/evaluate/evaluate.h"
#include "seamap/nav_decode/nav_decode.h"
#include "seamap/pipeline/run.h"
#include "seamap/pipeline/stages.h"
#include "seamap/simulate/simulate.h"
#include "seamap/tools/bench.h"

namespace {

// The subcommand's index in argv: the first argument that is not a flag (argc: none).
int CommandIndex(int argc, char** argv) {
  int command = 1;
  while (command < argc && argv[command][0] == '-') ++command;
  return command;
}

// The stages allocate and free image- and tile-sized buffers (OpenCV's
// matcher, remaps, point tiles) pair after pair, and on virtual machines a
// page fault is dear: they made half the dense matcher's time and most of
// the DEM's gridding (seamap dem on the small survey: 824 000 faults).
// glibc's malloc asks for transparent huge pages when its tunable
// glibc.malloc.hugetlb=1 is set, which is read at start-up only: seamap
// sets it and runs itself again, once (gridding 3.0 -> 12 M points/s, 14 000
// faults). Only the stages that handle images and point clouds do it (a
// start-up costs 0.3 s); where the re-run fails, seamap goes on as it is.
void UseHugePages(int argc, char** argv) {
  const int command = CommandIndex(argc, argv);
  if (command == argc) return;
  const std::string name = argv[command];
  const seamap::StageSpec* stage = seamap::FindStage(name);
  if (!(stage && stage->huge_pages) && name != "disparity") return;
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (tunables && std::strstr(tunables, "glibc.malloc.hugetlb")) return;
  std::string value = tunables && *tunables ? std::string(tunables) + ":" : std::string();
  value += "glibc.malloc.hugetlb=1";
  if (setenv("GLIBC_TUNABLES", value.c_str(), 1) != 0) return;
  execv("/proc/self/exe", argv);
}

}  // namespace

int main(int argc, char** argv) {
  UseHugePages(argc, argv);
  // Blocks up to 32 MB come from the heap (not a fresh mapping each time),
  // and freed memory goes back to the system above 256 MB (Middlebury cones:
  // 123 ms a pair, 73 ms with the buffers kept in the heap).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  seamap::InitLogging(0);
  CLI::App app("seamap: offline post-mission reconstruction from stereo imagery and navigation", "seamap");
  app.set_version_flag("--version", seamap::SeamapVersion());
  app.require_subcommand(1);
  app.fallthrough();
  int verbosity = 0;
  bool quiet = false;
  app.add_flag_function(
      "-v,--verbose", [&](int64_t n) { verbosity = static_cast<int>(n); seamap::InitLogging(verbosity, quiet); },
      "More detail in the log (-vv: trace)");
  app.add_flag_function(
      "-q,--quiet", [&](int64_t) { quiet = true; seamap::InitLogging(verbosity, quiet); }, "Warnings and errors only");

  // The pipeline's stages (the registry), the whole pipeline, then the tools.
  seamap::AddStageCommands(&app);
  seamap::AddRunCommand(&app);
  seamap::AddSimulateCommand(&app);
  seamap::AddEvaluateCommand(&app);
  seamap::AddNavDecodeCommand(&app);
  seamap::AddOptimizeGraphCommand(&app);
  seamap::AddBundleAdjustBalCommand(&app);
  seamap::AddDisparityCommand(&app);

  // An unknown command, said as such with the closest known one (CLI11 would
  // call it an unexpected argument).
  const int command = CommandIndex(argc, argv);
  if (command < argc) {
    std::vector<std::string> names;
    for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) names.push_back(sub->get_name());
    if (std::find(names.begin(), names.end(), argv[command]) == names.end()) {
      const std::string close = seamap::ClosestName(argv[command], names);
      spdlog::error("unknown command '{}'{}; `seamap --help` lists them", argv[command],
                    close.empty() ? "" : " (did you mean '" + close + "'?)");
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every other command-line error is a bad
    // option: exit 2, as the README says (not CLI11's own codes).
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  } catch (const seamap::OptionError& e) {
    spdlog::error("invalid option: {}", e.what());
    return 2;
  } catch (const seamap::Error& e) {
    spdlog::error("{}", e.what());
    return 1;
  } catch (const std::exception& e) {
    spdlog::error("unexpected failure: {}", e.what());
    return 1;
  }
  return 0;
}
