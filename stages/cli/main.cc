// The `seamap` executable: one subcommand per stage. Exceptions from the
// stages are caught here, and only here, and turned into exit codes.
#include <malloc.h>

#include <cstdio>

#include <CLI/CLI.hpp>

#include "seamap/core/error.h"
#include "seamap/core/logging.h"
#include "seamap/core/version.h"
#include "seamap/dem/dem.h"
#include "seamap/dense/dense.h"
#include "seamap/evaluate/evaluate.h"
#include "seamap/ingest/ingest.h"
#include "seamap/nav_decode/nav_decode.h"
#include "seamap/odometry/odometry.h"
#include "seamap/optimize/bundle_adjustment.h"
#include "seamap/ortho/ortho.h"
#include "seamap/optimize/loops.h"
#include "seamap/optimize/optimize.h"
#include "seamap/optimize/pose_graph.h"
#include "seamap/pipeline/run.h"
#include "seamap/report/report.h"
#include "seamap/simulate/simulate.h"

int main(int argc, char** argv) {
  // The stages allocate and free image-sized buffers (OpenCV's matcher,
  // remaps, point tiles) pair after pair. glibc serves blocks above its
  // mmap threshold by a fresh mapping each time, and this machine's page
  // faults made half the dense matcher's time (Middlebury cones: 123 ms a
  // pair, 73 ms with the buffers kept in the heap). Blocks up to 32 MB come
  // from the heap, and freed memory goes back to the system above 256 MB.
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

  seamap::AddSimulateCommand(&app);
  seamap::AddIngestCommand(&app);
  seamap::AddEvaluateCommand(&app);
  seamap::AddReportCommand(&app);
  seamap::AddNavDecodeCommand(&app);
  seamap::AddOdometryCommand(&app);
  seamap::AddLoopsCommand(&app);
  seamap::AddOptimizeCommand(&app);
  seamap::AddOptimizeGraphCommand(&app);
  seamap::AddBundleAdjustBalCommand(&app);
  seamap::AddDenseCommand(&app);
  seamap::AddDemCommand(&app);
  seamap::AddOrthoCommand(&app);
  seamap::AddDisparityCommand(&app);
  seamap::AddRunCommand(&app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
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
