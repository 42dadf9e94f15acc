// `seamap run` on the tiny survey: the workflow reruns exactly what changed,
// validates its configuration with key paths, and stops before running
// anything when the mission is invalid.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "seamap/pipeline/run.h"
#include "seamap/formats/trajectory.h"
#include "support/test_support.h"

namespace seamap {
namespace {

using testing::RunCommand;
using testing::SeamapBinary;
using testing::TinySurvey;

fs::file_time_type Mtime(const fs::path& p) { return fs::last_write_time(p); }

int SeamapRun(const fs::path& mission, const fs::path& out, const std::string& extra, std::string* log) {
  return RunCommand(SeamapBinary() + " run " + mission.string() + " --out " + out.string() + " --cores 2 " + extra,
                    log);
}

TEST(SeamapRun, RerunsExactlyWhatChanged) {
  const fs::path dir = testing::FreshDir("SeamapRun.Reruns");
  const fs::path out = dir / "out";
  std::string log;
  ASSERT_EQ(SeamapRun(TinySurvey(), out, "", &log), 0) << log;
  EXPECT_NE(log.find("running ingest"), std::string::npos) << log;
  EXPECT_NE(log.find("== ingest =="), std::string::npos) << "the stage's own log lines are shown";
  const fs::path manifest = Workspace(out).Ingest().Manifest();
  const fs::path product = Workspace(out).Products().TrajectoryNavigationCsv();
  // The workflow's product equals a direct `seamap ingest`.
  ASSERT_EQ(
      RunCommand(SeamapBinary() + " -q ingest " + TinySurvey().string() + " --out " + (dir / "direct").string(), &log),
      0);
  EXPECT_EQ(ReadTextFile(product), ReadTextFile(Workspace(dir / "direct").Products().TrajectoryNavigationCsv()));
  EXPECT_TRUE(fs::exists(out / "run_config.yaml"));

  // No change: nothing runs.
  const auto first = Mtime(manifest);
  ASSERT_EQ(SeamapRun(TinySurvey(), out, "", &log), 0) << log;
  EXPECT_NE(log.find("nothing to run"), std::string::npos) << log;
  EXPECT_EQ(log.find("running ingest"), std::string::npos) << log;
  EXPECT_EQ(Mtime(manifest), first);
  // ... and -q says nothing at all.
  ASSERT_EQ(RunCommand(SeamapBinary() + " -q run " + TinySurvey().string() + " --out " + out.string(), &log), 0) << log;
  EXPECT_EQ(log, "");

  // A changed option of the stage reruns it.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  ASSERT_EQ(SeamapRun(TinySurvey(), out, "--set ingest.use_fixes=false", &log), 0) << log;
  EXPECT_NE(log.find("running ingest"), std::string::npos) << log;
  EXPECT_NE(Mtime(manifest), first);
  EXPECT_NE(ReadTextFile(product), ReadTextFile(Workspace(dir / "direct").Products().TrajectoryNavigationCsv()));
  // A config file with the same value is the same configuration: nothing reruns.
  testing::WriteText(dir, "run.yaml", "ingest:\n  use_fixes: false\n");
  ASSERT_EQ(SeamapRun(TinySurvey(), out, "--config " + (dir / "run.yaml").string(), &log), 0) << log;
  EXPECT_NE(log.find("nothing to run"), std::string::npos) << log;
  // A loop-closure option reruns loops and what follows it, not the stages before.
  ASSERT_EQ(
      SeamapRun(TinySurvey(), out, "--config " + (dir / "run.yaml").string() + " --set loops.min_inliers=30", &log), 0)
      << log;
  for (const char* stage : {"loops", "optimize", "report"}) {
    EXPECT_NE(log.find(std::string("running ") + stage), std::string::npos) << stage << "\n" << log;
  }
  for (const char* stage : {"ingest", "odometry"}) {
    EXPECT_EQ(log.find(std::string("running ") + stage), std::string::npos) << stage << "\n" << log;
  }
  // The DEM by tile: smaller tiles rebin the points and make a job per tile;
  const std::string same =
      "--config " + (dir / "run.yaml").string() + " --set loops.min_inliers=30 --set dem.tile_cells=128";
  ASSERT_EQ(SeamapRun(TinySurvey(), out, same, &log), 0) << log;
  size_t tile_jobs = 0;
  for (size_t at = log.find("running dem_tile"); at != std::string::npos; at = log.find("running dem_tile", at + 1))
    ++tile_jobs;
  EXPECT_GE(tile_jobs, 4u) << log;
  for (const char* job : {"dem_bin", "dem_plan", "dem\n", "ortho", "mesh", "report"}) {
    EXPECT_NE(log.find(std::string("running ") + job), std::string::npos) << job << "\n" << log;
  }
  EXPECT_EQ(log.find("running dense"), std::string::npos) << log;
  // an estimator option reruns the tiles and the merge, not the bins or the plan.
  ASSERT_EQ(SeamapRun(TinySurvey(), out, same + " --set dem.estimator=median", &log), 0) << log;
  for (const char* job : {"dem_tile", "dem\n", "ortho", "mesh", "report"}) {
    EXPECT_NE(log.find(std::string("running ") + job), std::string::npos) << job << "\n" << log;
  }
  for (const char* job : {"dense", "dem_bin", "dem_plan"}) {
    EXPECT_EQ(log.find(std::string("running ") + job), std::string::npos) << job << "\n" << log;
  }
  EXPECT_EQ(nlohmann::json::parse(ReadTextFile(Workspace(out).Dem().Manifest()))["summary"]["estimator"], "median");
  // The mesh by build tile: a texture option reruns the merge, not the build tiles.
  EXPECT_NE(log.find("running mesh_tile"), std::string::npos) << log;
  ASSERT_EQ(SeamapRun(TinySurvey(), out, same + " --set dem.estimator=median --set mesh.view_smoothness=2", &log), 0)
      << log;
  for (const char* job : {"mesh\n", "report"}) {
    EXPECT_NE(log.find(std::string("running ") + job), std::string::npos) << job << "\n" << log;
  }
  for (const char* job : {"dem", "ortho", "mesh_plan", "mesh_tile"}) {
    EXPECT_EQ(log.find(std::string("running ") + job), std::string::npos) << job << "\n" << log;
  }
}

TEST(SeamapRun, UntilStopsAfterTheStage) {
  const fs::path out = testing::FreshDir("SeamapRun.Until") / "out";
  std::string log;
  ASSERT_EQ(SeamapRun(TinySurvey(), out, "--until ingest", &log), 0) << log;
  EXPECT_TRUE(fs::exists(Workspace(out).Products().TrajectoryNavigationCsv()));
  EXPECT_FALSE(fs::exists(Workspace(out).Products().TrajectoryCsv()));
  EXPECT_FALSE(fs::exists(Workspace(out).Products().Report()));
  EXPECT_EQ(SeamapRun(TinySurvey(), out, "--until texture", &log), 2) << log;
  EXPECT_NE(log.find("--until 'texture'"), std::string::npos) << log;
}

TEST(SeamapRun, ChangedInputFileRerunsIngest) {
  const fs::path dir = testing::FreshDir("SeamapRun.Input");
  const fs::path mission = dir / "mission";
  fs::copy(TinySurvey(), mission, fs::copy_options::recursive);
  const fs::path out = dir / "out";
  std::string log;
  ASSERT_EQ(SeamapRun(mission, out, "", &log), 0) << log;
  ASSERT_EQ(SeamapRun(mission, out, "--dry-run", &log), 0) << log;
  EXPECT_NE(log.find("nothing to run"), std::string::npos) << log;
  // Snakemake 7.21 compares the content of small inputs: a touch alone is no
  // change, an edited file is.
  fs::last_write_time(mission / "nav" / "usbl.csv", fs::file_time_type::clock::now() + std::chrono::seconds(5));
  ASSERT_EQ(SeamapRun(mission, out, "--dry-run", &log), 0) << log;
  EXPECT_NE(log.find("nothing to run"), std::string::npos) << log;
  std::string fixes = ReadTextFile(mission / "nav" / "usbl.csv");
  fixes.replace(fixes.rfind("1.500"), 5, "1.600");
  testing::WriteText(mission / "nav", "usbl.csv", fixes);
  const std::string config_before = ReadTextFile(out / "run_config.yaml");
  ASSERT_EQ(SeamapRun(mission, out, "--dry-run --set ingest.use_fixes=false", &log), 0) << log;
  EXPECT_NE(log.find("would run ingest"), std::string::npos) << log;
  EXPECT_EQ(ReadTextFile(out / "run_config.yaml"), config_before) << "a dry run changed OUT's configuration";
  ASSERT_EQ(SeamapRun(mission, out, "", &log), 0) << log;
  EXPECT_NE(log.find("running ingest"), std::string::npos) << log;
}

TEST(SeamapRun, RejectsUnknownKeysAndBadValuesWithTheirPath) {
  const fs::path dir = testing::FreshDir("SeamapRun.Config");
  std::string log;
  EXPECT_EQ(SeamapRun(TinySurvey(), dir / "out", "--set ingest.use_fix=false", &log), 2) << log;
  EXPECT_NE(log.find("unknown key 'ingest.use_fix'"), std::string::npos) << log;
  EXPECT_EQ(SeamapRun(TinySurvey(), dir / "out", "--set ingest.use_fixes=maybe", &log), 2) << log;
  EXPECT_NE(log.find("'ingest.use_fixes': expected true or false"), std::string::npos) << log;
  EXPECT_EQ(SeamapRun(TinySurvey(), dir / "out", "--set resources.ingest.cores=0", &log), 2) << log;
  EXPECT_NE(log.find("resources.ingest.cores"), std::string::npos) << log;
  const fs::path config = testing::WriteText(dir, "bad.yaml", "ingest:\n  use_fixes: true\n  drift: 0.1\n");
  EXPECT_EQ(SeamapRun(TinySurvey(), dir / "out", "--config " + config.string(), &log), 2) << log;
  EXPECT_NE(log.find(config.string() + ":3: unknown key 'ingest.drift'"), std::string::npos) << log;
  const fs::path section = testing::WriteText(dir, "section.yaml", "ingset:\n  use_fixes: true\n");
  EXPECT_EQ(SeamapRun(TinySurvey(), dir / "out", "--config " + section.string(), &log), 2) << log;
  EXPECT_NE(log.find("unknown section 'ingset'"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(dir / "out")) << "nothing may be written for a bad configuration";
  // An empty file, or a section with every key commented out, means defaults.
  RunConfig empty;
  empty.Load(testing::WriteText(dir, "empty.yaml", "# nothing\n").string(), {});
  empty.Load(testing::WriteText(dir, "section.yaml", "ingest:\n  # use_fixes: false\n").string(), {});
  EXPECT_EQ(empty.Values(), RunConfig().Values());
  const fs::path broken = testing::WriteText(dir, "broken.yaml", "ingest: [1\n");
  testing::ExpectErrorAt([&] { RunConfig().Load(broken.string(), {}); }, broken.string(), "invalid YAML");
  // The output folder may not sit inside the mission (its files would become inputs).
  EXPECT_EQ(SeamapRun(TinySurvey(), TinySurvey() / "run", "", &log), 2) << log;
  EXPECT_NE(log.find("must not be inside the mission folder"), std::string::npos) << log;
  // Nor through a symlink to (a folder in) the mission.
  fs::create_directory_symlink(TinySurvey(), dir / "link");
  EXPECT_EQ(SeamapRun(TinySurvey(), dir / "link" / "run", "", &log), 2) << log;
  EXPECT_NE(log.find("must not be inside the mission folder"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(TinySurvey() / "run"));
}

TEST(SeamapRun, InvalidMissionStopsBeforeAnyJob) {
  const fs::path dir = testing::FreshDir("SeamapRun.BadMission");
  const fs::path mission = dir / "mission";
  fs::copy(TinySurvey(), mission, fs::copy_options::recursive);
  fs::remove(mission / "images" / "pair00002_left.png");
  std::string log;
  // A missing image stops the run when bad images are not to be skipped...
  EXPECT_EQ(SeamapRun(mission, dir / "out", "--set ingest.on_bad_image=fail", &log), 1) << log;
  EXPECT_NE(log.find((mission / "images" / "pair00002_left.png").string() + ": image missing"), std::string::npos)
      << log;
  EXPECT_FALSE(fs::exists(dir / "out")) << "the workflow must not start";
  // ... and, skipped by default, when every pair is bad (a calibration of another camera).
  std::string calib = ReadTextFile(mission / "calib" / "stereo.yaml");
  const size_t at = calib.find("image_width: ");
  ASSERT_NE(at, std::string::npos);
  calib.replace(at, calib.find('\n', at) - at, "image_width: 640");
  std::ofstream(mission / "calib" / "stereo.yaml") << calib;
  EXPECT_EQ(SeamapRun(mission, dir / "out", "", &log), 1) << log;
  EXPECT_NE(log.find("(35 of 35 pairs have a bad image, more than ingest.max_skipped_images 10 % allows"),
            std::string::npos)
      << log;
  EXPECT_FALSE(fs::exists(dir / "out")) << "the workflow must not start";
}

}  // namespace
}  // namespace seamap

namespace seamap {
namespace {

// The process `pid`'s children (from /proc).
std::vector<pid_t> Children(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/task/" + std::to_string(pid) + "/children");
  std::vector<pid_t> children;
  for (pid_t c; in >> c;) children.push_back(c);
  return children;
}

// Whether `pid` has exited (gone, or a zombie that nobody reaped yet).
bool Exited(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string stat;
  if (!std::getline(in, stat)) return true;
  const size_t paren = stat.rfind(')');
  return paren == std::string::npos || stat.compare(paren + 2, 1, "Z") == 0;
}

// Starts `command` in its own process group; reads its output until a line
// contains `marker`, then SIGKILLs the whole group (or, `group` false, the
// command's process alone; its children then are in *orphans*). The
// command starts with SIGINT ignored, as a shell starts a command in the
// background of a script. Returns the output read.
std::string KillWhen(const std::string& command, const std::string& marker, bool group = true,
                     std::vector<pid_t>* orphans = nullptr) {
  int fds[2];
  EXPECT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    setpgid(0, 0);
    signal(SIGINT, SIG_IGN);
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    close(fds[0]);
    close(fds[1]);
    execl("/bin/sh", "sh", "-c", ("exec " + command).c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  close(fds[1]);
  std::string out;
  char buf[4096];
  bool killed = false;
  while (true) {
    const ssize_t n = read(fds[0], buf, sizeof(buf));
    if (n <= 0) break;
    out.append(buf, n);
    if (!killed && out.find(marker) != std::string::npos) {
      if (orphans) *orphans = Children(pid);
      kill(group ? -pid : pid, SIGKILL);
      killed = true;
    }
  }
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(killed) << "never saw '" << marker << "' in:\n" << out;
  return out;
}

// A damaged but usable survey (two bad frames, bad records in three raw
// logs): the run completes, names every damaged item in the report, and
// its trajectory and DEM are as accurate as the undamaged survey's
// (trajectory RMS within 1.2x, DEM RMS within 1.1x), and no file it wrote
// holds a NaN where its format forbids one.
TEST(SeamapRun, ADamagedButUsableSurveyCompletesAsAccurateAsTheCleanOne) {
  const fs::path dir = testing::FreshDir("SeamapRun.Damaged");
  const fs::path mission = dir / "mission";
  fs::copy(TinySurvey(), mission, fs::copy_options::recursive);
  const fs::path images = mission / "images";
  {
    std::string bytes = ReadTextFile(images / "pair00005_right.png");
    std::ofstream(images / "pair00005_right.png", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    const cv::Mat like = cv::imread((images / "pair00017_left.png").string(), cv::IMREAD_UNCHANGED);
    cv::imwrite((images / "pair00017_left.png").string(), cv::Mat(like.size(), like.type(), cv::Scalar::all(0)));
  }
  const fs::path raw = mission / "nav" / "raw";
  std::vector<std::string> att = testing::ReadLines(raw / "attitude.nmea");
  att[30][12] = att[30][12] == '1' ? '2' : '1';  // a bad checksum
  testing::WriteLines(raw / "attitude.nmea", att);
  std::vector<std::string> depth = testing::ReadLines(raw / "depth.csv");
  depth[60] = depth[60].substr(0, depth[60].find(',')) + ",1e30";
  testing::WriteLines(raw / "depth.csv", depth);
  std::string pd0 = ReadTextFile(raw / "dvl.pd0");
  pd0[pd0.size() / 3] = static_cast<char>(pd0[pd0.size() / 3] ^ 0x5a);
  std::ofstream(raw / "dvl.pd0", std::ios::binary) << pd0;

  // Dense chunks of 17: the run plans 3 for the 35 pairs it sees before
  // ingest, which then skips two (found only by decoding): 33 pairs over 3.
  const std::string chunks = "--set dense.chunk_pairs=17";
  std::string log;
  ASSERT_EQ(SeamapRun(TinySurvey(), dir / "clean", chunks, &log), 0) << log;
  ASSERT_EQ(SeamapRun(mission, dir / "damaged", chunks, &log), 0) << log;
  EXPECT_EQ(nlohmann::json::parse(ReadTextFile(dir / "damaged" / "work" / "dense" / "manifest.json"))["summary"]["chunks"],
            3);
  const std::string report = ReadTextFile(dir / "damaged" / "products" / "report.html");
  for (const std::string& named : {(images / "index.csv").string() + ":7", (images / "index.csv").string() + ":19",
                                   (raw / "attitude.nmea").string() + ":31", (raw / "depth.csv").string() + ":61",
                                   (raw / "dvl.pd0").string() + ": byte"}) {
    EXPECT_NE(report.find(named), std::string::npos) << named << " is not in the report";
  }
  auto evaluate = [&](const fs::path& m, const fs::path& out) {
    EXPECT_EQ(RunCommand(SeamapBinary() + " -q evaluate --gt " + (m / "gt").string() + " --products " +
                             (out / "products").string() + " --output " + (out / "eval.json").string(),
                         &log),
              0)
        << log;
    return nlohmann::json::parse(ReadTextFile(out / "eval.json"));
  };
  const nlohmann::json clean = evaluate(TinySurvey(), dir / "clean"), damaged = evaluate(mission, dir / "damaged");
  EXPECT_EQ(damaged["trajectory"]["pairs"].get<int>(), clean["trajectory"]["pairs"].get<int>() - 2);
  EXPECT_LE(damaged["trajectory"]["ate"]["rms_m"].get<double>(), 1.2 * clean["trajectory"]["ate"]["rms_m"].get<double>());
  EXPECT_LE(damaged["dem"]["raw"]["rms_m"].get<double>(), 1.1 * clean["dem"]["raw"]["rms_m"].get<double>());
  EXPECT_LE(damaged["dem"]["aligned"]["rms_m"].get<double>(), 1.1 * clean["dem"]["aligned"]["rms_m"].get<double>());
  // The two skipped pairs are in the trajectory product, bridged by the
  // navigation: within 3 sigma of the ground truth, with sigmas at least
  // their neighbours'.
  const std::vector<TrajectoryRow> rows = ReadTrajectoryCsv(Workspace(dir / "damaged").Products().TrajectoryCsv().string());
  std::map<std::string, TrajectoryRow> truth;
  for (const TrajectoryRow& r : ReadTrajectoryCsv((mission / "gt" / "trajectory.csv").string())) truth[r.left] = r;
  ASSERT_EQ(rows.size(), truth.size());
  int bridged = 0;
  for (size_t k = 1; k + 1 < rows.size(); ++k) {
    if (!rows[k].bridged) continue;
    ++bridged;
    const TrajectoryRow& t = truth.at(rows[k].left);
    for (int j = 0; j < 3; ++j) {
      EXPECT_LE(std::abs(rows[k].position_ned_m[j] - t.position_ned_m[j]), 3 * rows[k].sigma[j]) << rows[k].left;
      EXPECT_GE(rows[k].sigma[j], std::min(rows[k - 1].sigma[j], rows[k + 1].sigma[j])) << rows[k].left;
    }
  }
  EXPECT_EQ(bridged, 2);
  EXPECT_EQ(damaged["trajectory"]["bridged"]["count"].get<int>(), 2);
  // evaluate matches the edges and loops (which index the pairs kept) to the truth by image.
  EXPECT_LE(damaged["odometry_edges"]["translation_rms_m"].get<double>(),
            2 * clean["odometry_edges"]["translation_rms_m"].get<double>());
  EXPECT_EQ(damaged["loops"]["false_accepted"].get<int>(), clean["loops"]["false_accepted"].get<int>());
  // Nothing non-finite where the formats forbid it, in products and work files.
  testing::ExpectNoNonFinite(dir / "damaged");
}

TEST(SeamapRun, SigkillMidRunThenRerunCompletesWithIdenticalProducts) {
  const fs::path dir = testing::FreshDir("SeamapRun.Crash");
  std::string log;
  ASSERT_EQ(SeamapRun(TinySurvey(), dir / "clean", "", &log), 0) << log;
  // Kill the run (seamap, Snakemake and the job) as soon as the report job starts.
  KillWhen(SeamapBinary() + " run " + TinySurvey().string() + " --out " + (dir / "crashed").string() + " --cores 2",
           "running report");
  const fs::path manifest = Workspace(dir / "crashed").Ingest().Manifest();
  ASSERT_TRUE(fs::exists(manifest)) << "ingest had finished before the kill";
  const auto ingest_time = fs::last_write_time(manifest);
  ASSERT_EQ(SeamapRun(TinySurvey(), dir / "crashed", "", &log), 0) << log;
  EXPECT_EQ(fs::last_write_time(manifest), ingest_time) << "the finished ingest job was redone:\n" << log;
  for (const char* f :
       {"trajectory.csv", "trajectory.geojson", "loops.csv", "graph.g2o", "report.html", "manifest.json"}) {
    EXPECT_EQ(ReadTextFile(dir / "clean" / "products" / f), ReadTextFile(dir / "crashed" / "products" / f)) << f;
  }
}

// SIGKILL of `seamap run` alone (not its group): its Snakemake stops with it
// and frees the folder's lock, so the same command then completes, with the
// products of a clean run.
TEST(SeamapRun, SigkillOfTheRunAloneLeavesNoOrphanAndTheRerunCompletes) {
  const fs::path dir = testing::FreshDir("SeamapRun.KillAlone");
  std::string log;
  ASSERT_EQ(SeamapRun(TinySurvey(), dir / "clean", "", &log), 0) << log;
  std::vector<pid_t> snakemake;
  KillWhen(SeamapBinary() + " run " + TinySurvey().string() + " --out " + (dir / "killed").string() + " --cores 2",
           "running dense", /*group=*/false, &snakemake);
  ASSERT_EQ(snakemake.size(), 1u) << "seamap run had one child, its Snakemake";
  // Snakemake stops at once (not when its jobs happen to end), then the lock is free.
  bool gone = false;
  for (int i = 0; i < 100 && !gone; ++i) {
    gone = Exited(snakemake[0]);
    if (!gone) usleep(100000);
  }
  EXPECT_TRUE(gone) << "Snakemake (pid " << snakemake[0] << ") outlived seamap run by 10 s";
  const fs::path lock = dir / "killed" / ".seamap-run.lock";
  bool free = false;
  for (int i = 0; i < 600 && !free; ++i) {
    const int fd = open(lock.c_str(), O_RDWR);
    free = fd >= 0 && flock(fd, LOCK_EX | LOCK_NB) == 0;
    if (fd >= 0) close(fd);
    if (!free) usleep(100000);
  }
  ASSERT_TRUE(free) << "an orphaned Snakemake still holds " << lock;
  ASSERT_EQ(SeamapRun(TinySurvey(), dir / "killed", "", &log), 0) << log;
  for (const char* f :
       {"trajectory.csv", "loops.csv", "graph.g2o", "dem.tif", "mesh.ply", "report.html", "manifest.json"}) {
    EXPECT_EQ(ReadTextFile(dir / "clean" / "products" / f), ReadTextFile(dir / "killed" / "products" / f)) << f;
  }
}

TEST(SeamapRun, OneRunPerOutputFolder) {
  const fs::path dir = testing::FreshDir("SeamapRun.Lock");
  fs::create_directories(dir / "out");
  const int fd = open((dir / "out" / ".seamap-run.lock").c_str(), O_CREAT | O_RDWR, 0644);
  ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);
  std::string log;
  EXPECT_EQ(SeamapRun(TinySurvey(), dir / "out", "--set cluster.lock_wait_s=1", &log), 1);
  EXPECT_NE(log.find("waiting up to 1 s for it to end"), std::string::npos) << log;
  EXPECT_NE(log.find("another seamap run, or a stage command, is using this output folder"), std::string::npos) << log;
  close(fd);
  // A lock file that cannot be opened is not another run: the message says what happened.
  fs::create_directories(dir / "other" / ".seamap-run.lock");
  EXPECT_EQ(SeamapRun(TinySurvey(), dir / "other", "", &log), 1);
  EXPECT_EQ(log.find("another seamap run"), std::string::npos) << log;
  EXPECT_NE(log.find("cannot open the run's lock file for writing: Is a directory"), std::string::npos) << log;
}

// A stage command typed by hand takes the folder's lock shared: refused while
// a run holds it, unless it is one of that run's jobs (its token); stage
// commands may run side by side, and a run waits for none of them.
TEST(SeamapRun, StageCommandsTakeTheOutputFoldersLock) {
  const fs::path dir = testing::FreshDir("SeamapRun.StageLock");
  const fs::path out = dir / "out";
  fs::create_directories(out);
  const fs::path lock = out / ".seamap-run.lock";
  const std::string ingest = SeamapBinary() + " ingest " + TinySurvey().string() + " --out " + out.string() + " -q";
  std::string log;
  {
    // A live run: exclusive, with its token in the file.
    const int fd = open(lock.c_str(), O_CREAT | O_RDWR, 0644);
    ASSERT_EQ(flock(fd, LOCK_EX | LOCK_NB), 0);
    ASSERT_EQ(write(fd, "run-token-1", 11), 11);
    EXPECT_EQ(RunCommand(ingest, &log), 1);
    EXPECT_NE(log.find("a seamap run is using this output folder"), std::string::npos) << log;
    EXPECT_FALSE(fs::exists(out / "work" / "ingest")) << "the refused stage wrote";
    EXPECT_EQ(RunCommand("SEAMAP_RUN_TOKEN=another-run " + ingest, &log), 1) << "a stale token is no pass";
    EXPECT_EQ(RunCommand("SEAMAP_RUN_TOKEN=run-token-1 " + ingest, &log), 0) << "the run's own job: " << log;
    close(fd);
  }
  {
    // A stage by hand: shared; another stage may run beside it, a run may not.
    const int fd = open(lock.c_str(), O_RDWR);
    ASSERT_EQ(flock(fd, LOCK_SH | LOCK_NB), 0);
    EXPECT_EQ(RunCommand(ingest, &log), 0) << log;
    EXPECT_EQ(SeamapRun(TinySurvey(), out, "--until ingest --set cluster.lock_wait_s=0", &log), 1);
    EXPECT_NE(log.find("another seamap run, or a stage command, is using this output folder"), std::string::npos) << log;
    close(fd);
  }
  EXPECT_EQ(SeamapRun(TinySurvey(), out, "--until ingest", &log), 0) << log;
}

}  // namespace
}  // namespace seamap
