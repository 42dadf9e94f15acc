#include "seamap/pipeline/run.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <regex>
#include <thread>

#include <yaml-cpp/yaml.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/version.h"
#include "seamap/formats/workspace.h"

namespace seamap {

bool ResourceOptions::Check(std::string* why) const {
  if (ingest_cores < 1) return *why = "resources.ingest_cores: expected >= 1", false;
  if (ingest_mem_mb < 100) return *why = "resources.ingest_mem_mb: expected >= 100 (MB)", false;
  if (ingest_time_min < 1) return *why = "resources.ingest_time_min: expected >= 1 (minutes)", false;
  if (odometry_cores < 1) return *why = "resources.odometry_cores: expected >= 1", false;
  if (odometry_mem_mb < 100) return *why = "resources.odometry_mem_mb: expected >= 100 (MB)", false;
  if (odometry_time_min < 1) return *why = "resources.odometry_time_min: expected >= 1 (minutes)", false;
  if (loops_cores < 1) return *why = "resources.loops_cores: expected >= 1", false;
  if (loops_mem_mb < 100) return *why = "resources.loops_mem_mb: expected >= 100 (MB)", false;
  if (loops_time_min < 1) return *why = "resources.loops_time_min: expected >= 1 (minutes)", false;
  if (optimize_cores < 1) return *why = "resources.optimize_cores: expected >= 1", false;
  if (optimize_mem_mb < 100) return *why = "resources.optimize_mem_mb: expected >= 100 (MB)", false;
  if (optimize_time_min < 1) return *why = "resources.optimize_time_min: expected >= 1 (minutes)", false;
  if (dense_cores < 1) return *why = "resources.dense_cores: expected >= 1", false;
  if (dense_mem_mb < 100) return *why = "resources.dense_mem_mb: expected >= 100 (MB)", false;
  if (dense_time_min < 1) return *why = "resources.dense_time_min: expected >= 1 (minutes)", false;
  if (dem_mem_mb < 100) return *why = "resources.dem_mem_mb: expected >= 100 (MB)", false;
  if (dem_time_min < 1) return *why = "resources.dem_time_min: expected >= 1 (minutes)", false;
  if (ortho_mem_mb < 100) return *why = "resources.ortho_mem_mb: expected >= 100 (MB)", false;
  if (ortho_time_min < 1) return *why = "resources.ortho_time_min: expected >= 1 (minutes)", false;
  if (mesh_cores < 1) return *why = "resources.mesh_cores: expected >= 1", false;
  if (mesh_mem_mb < 100) return *why = "resources.mesh_mem_mb: expected >= 100 (MB)", false;
  if (mesh_time_min < 1) return *why = "resources.mesh_time_min: expected >= 1 (minutes)", false;
  return true;
}

void ResourceOptions::Bind(OptionTable* t) {
  t->Add("ingest_cores", &ingest_cores, "cores of the ingest job (>= 1)");
  t->Add("ingest_mem_mb", &ingest_mem_mb, "memory of the ingest job (MB, >= 100)");
  t->Add("ingest_time_min", &ingest_time_min, "wall-time limit of the ingest job (minutes, >= 1)");
  t->Add("odometry_cores", &odometry_cores, "cores of the odometry job (>= 1)");
  t->Add("odometry_mem_mb", &odometry_mem_mb, "memory of the odometry job (MB, >= 100)");
  t->Add("odometry_time_min", &odometry_time_min, "wall-time limit of the odometry job (minutes, >= 1)");
  t->Add("loops_cores", &loops_cores, "cores of the loops job (>= 1)");
  t->Add("loops_mem_mb", &loops_mem_mb, "memory of the loops job (MB, >= 100)");
  t->Add("loops_time_min", &loops_time_min, "wall-time limit of the loops job (minutes, >= 1)");
  t->Add("optimize_cores", &optimize_cores, "cores of the optimize job (>= 1)");
  t->Add("optimize_mem_mb", &optimize_mem_mb, "memory of the optimize job (MB, >= 100)");
  t->Add("optimize_time_min", &optimize_time_min, "wall-time limit of the optimize job (minutes, >= 1)");
  t->Add("dense_cores", &dense_cores, "cores of each dense chunk job (>= 1)");
  t->Add("dense_mem_mb", &dense_mem_mb, "memory of each dense chunk job (MB, >= 100)");
  t->Add("dense_time_min", &dense_time_min, "wall-time limit of each dense chunk job (minutes, >= 1)");
  t->Add("dem_mem_mb", &dem_mem_mb, "memory of each dem job: bin, tile, merge (MB, >= 100)");
  t->Add("dem_time_min", &dem_time_min, "wall-time limit of each dem job (minutes, >= 1)");
  t->Add("ortho_mem_mb", &ortho_mem_mb, "memory of the ortho job (MB, >= 100)");
  t->Add("ortho_time_min", &ortho_time_min, "wall-time limit of the ortho job (minutes, >= 1)");
  t->Add("mesh_cores", &mesh_cores, "cores of the mesh merge job and of each points build tile job (>= 1)");
  t->Add("mesh_mem_mb", &mesh_mem_mb, "memory of each mesh job (MB, >= 100)");
  t->Add("mesh_time_min", &mesh_time_min, "wall-time limit of the mesh job (minutes, >= 1)");
}

bool ClusterOptions::Check(std::string* why) const {
  if (retries < 0 || retries > 10) return *why = "cluster.retries: expected 0..10", false;
  if (latency_wait_s < 0 || latency_wait_s > 600) return *why = "cluster.latency_wait_s: expected 0..600 (s)", false;
  if (max_jobs < 1) return *why = "cluster.max_jobs: expected >= 1", false;
  return true;
}

void ClusterOptions::Bind(OptionTable* t) {
  t->Add("retries", &retries, "resubmissions of a failed job before the run fails, [0, 10]");
  t->Add("latency_wait_s", &latency_wait_s, "seconds to wait for outputs on a shared file system, [0, 600]");
  t->Add("max_jobs", &max_jobs, "jobs submitted at once (>= 1)");
}

namespace {

struct Tables {
  OptionTable ingest{"ingest"}, odometry{"odometry"}, loops{"loops"}, optimize{"optimize"}, dense{"dense"}, dem{"dem"},
      ortho{"ortho"}, mesh{"mesh"}, report{"report"}, resources{"resources"}, cluster{"cluster"};
  explicit Tables(RunConfig* c) {
    c->ingest.Bind(&ingest);
    c->odometry.Bind(&odometry);
    c->loops.Bind(&loops);
    c->optimize.Bind(&optimize);
    c->dense.Bind(&dense);
    c->dem.Bind(&dem);
    c->ortho.Bind(&ortho);
    c->mesh.Bind(&mesh);
    c->report.Bind(&report);
    c->resources.Bind(&resources);
    c->cluster.Bind(&cluster);
  }
  std::vector<const OptionTable*> All() const {
    return {&ingest, &odometry, &loops, &optimize, &dense, &dem, &ortho, &mesh, &report, &resources, &cluster};
  }
  const OptionTable* Find(const std::string& section) const {
    for (const OptionTable* t : All()) {
      if (t->section() == section) return t;
    }
    return nullptr;
  }
  // "ingest, odometry, ...": for messages.
  std::string Names() const {
    std::string names;
    for (const OptionTable* t : All()) names += (names.empty() ? "" : ", ") + t->section();
    return names;
  }
};

// The stages `--until` accepts, in workflow order.
const char* const kStages[] = {"ingest", "odometry", "loops", "optimize", "dense", "dem", "ortho", "mesh", "report"};

void EmitYaml(const nlohmann::json& j, YAML::Emitter* out) {
  if (j.is_object()) {
    *out << YAML::BeginMap;
    for (auto it = j.begin(); it != j.end(); ++it) {
      *out << YAML::Key << it.key() << YAML::Value;
      EmitYaml(*it, out);
    }
    *out << YAML::EndMap;
  } else if (j.is_array()) {
    *out << YAML::BeginSeq;
    for (const nlohmann::json& v : j) EmitYaml(v, out);
    *out << YAML::EndSeq;
  } else if (j.is_boolean()) {
    *out << j.get<bool>();
  } else if (j.is_number_integer()) {
    *out << j.get<long>();
  } else if (j.is_number()) {
    *out << j.get<double>();
  } else if (j.is_null()) {
    *out << YAML::Null;
  } else {
    *out << j.get<std::string>();
  }
}

std::string SelfPath() {
  char buf[4096];
  const ssize_t n = readlink("/proc/self/exe", buf, sizeof(buf) - 1);
  if (n <= 0) throw IoError("/proc/self/exe", "cannot find the seamap executable");
  return std::string(buf, n);
}

fs::path PipelineDir() {
  if (const char* d = std::getenv("SEAMAP_PIPELINE_DIR")) return d;
  return SEAMAP_PIPELINE_DIR;
}

class RunLock {
 public:
  explicit RunLock(const fs::path& path) : fd_(open(path.c_str(), O_CREAT | O_RDWR, 0644)) {
    if (fd_ < 0 || flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      throw IoError(path.parent_path().string(), "another seamap run is using this output folder");
    }
  }
  ~RunLock() {
    if (fd_ >= 0) close(fd_);
  }
  RunLock(const RunLock&) = delete;
  RunLock& operator=(const RunLock&) = delete;

 private:
  int fd_;
};

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

void RunConfig::Load(const std::string& config_file, const std::vector<std::string>& overrides) {
  Tables tables(this);
  if (!config_file.empty()) {
    YAML::Node root;
    try {
      root = YAML::LoadFile(config_file);
    } catch (const YAML::BadFile&) {
      throw IoError(config_file, "cannot open for reading");
    } catch (const YAML::Exception& e) {
      throw InputError(config_file, e.mark.line + 1, "invalid YAML: " + e.msg);
    }
    if (root && !root.IsNull()) {
      if (!root.IsMap()) throw InputError(config_file, 1, "expected a mapping of sections (" + tables.Names() + ")");
      for (const auto& kv : root) {
        const std::string section = kv.first.as<std::string>();
        if (!tables.Find(section)) {
          throw OptionError(config_file + ":" + std::to_string(kv.first.Mark().line + 1) + ": unknown section '" +
                            section + "' (known: " + tables.Names() + ")");
        }
      }
    }
    for (const OptionTable* t : tables.All()) t->ApplyYamlFile(config_file);
  }
  for (const std::string& o : overrides) {
    const size_t eq = o.find('='), dot = o.find('.');
    if (eq == std::string::npos || dot == std::string::npos || dot > eq) {
      throw OptionError("--set '" + o + "': expected section.key=value");
    }
    const std::string section = o.substr(0, dot), key = o.substr(dot + 1, eq - dot - 1);
    const OptionTable* t = tables.Find(section);
    if (!t) throw OptionError("--set '" + o + "': unknown section '" + section + "' (known: " + tables.Names() + ")");
    t->Set(key, o.substr(eq + 1), "--set");
  }
}

nlohmann::json RunConfig::Values() {
  Tables tables(this);
  nlohmann::json values = nlohmann::json::object();
  for (const OptionTable* t : tables.All()) values[t->section()] = t->Values();
  return values;
}

bool RunConfig::Check(std::string* why) const {
  IngestOptions ingest_check = ingest;
  ingest_check.mission = "-";  // the mission is checked separately
  if (!ingest_check.Check(why)) return *why = "ingest." + *why, false;
  if (!odometry.Check(why)) return *why = "odometry." + *why, false;
  if (!loops.Check(why)) return *why = "loops." + *why, false;
  if (!optimize.Check(why)) return *why = "optimize." + *why, false;
  if (!dense.Check(why)) return *why = "dense." + *why, false;
  if (!dem.Check(why)) return *why = "dem." + *why, false;
  if (!ortho.Check(why)) return *why = "ortho." + *why, false;
  if (!mesh.Check(why)) return *why = "mesh." + *why, false;
  if (!report.Check(why)) return *why = "report." + *why, false;
  return resources.Check(why) && cluster.Check(why);
}

bool RunOptions::Check(std::string* why) const {
  if (mission.empty()) return *why = "MISSION: a mission, ACFR or KITTI folder is required", false;
  if (out.empty()) return *why = "--out: an output folder is required", false;
  if (cores < 0) return *why = "--cores: expected 0 (all) or a positive count", false;
  {
    const std::string m = NormalizedPath(mission).string() + "/", o = NormalizedPath(out).string() + "/";
    if (o.rfind(m, 0) == 0) return *why = "--out: the output folder must not be inside the mission folder", false;
  }
  if (profile != "local" && profile != "slurm") return *why = "--profile '" + profile + "': expected local or slurm", false;
  if (!until.empty() && std::find(std::begin(kStages), std::end(kStages), until) == std::end(kStages)) {
    return *why = "--until '" + until + "': expected a stage (ingest, odometry, loops, optimize, dense, dem, ortho, mesh, report)", false;
  }
  return true;
}

nlohmann::json StageFiles(int dense_chunks) {
  // Relative to OUT (the workflow runs with --directory OUT).
  const Workspace relative(".");
  nlohmann::json chunks = nlohmann::json::array();
  for (int k = 0; k < dense_chunks; ++k) chunks.push_back(DenseFiles::ChunkId(k));
  auto list = [&](const std::vector<fs::path>& paths) {
    nlohmann::json out = nlohmann::json::array();
    for (const fs::path& p : paths) out.push_back(fs::relative(p, relative.root()).string());
    return out;
  };
  return {{"ingest", {{"outputs", list(relative.IngestOutputs())}}},
          {"odometry", {{"outputs", list(relative.OdometryOutputs())}}},
          {"loops", {{"outputs", list(relative.LoopsOutputs())}}},
          {"optimize", {{"outputs", list(relative.OptimizeOutputs())}}},
          {"dense", {{"outputs", list({relative.Dense().Manifest()})},
                     {"chunk_outputs", list({relative.Dense().dir / DenseFiles::CloudName("{chunk}"),
                                             relative.Dense().dir / DenseFiles::CloudInfoName("{chunk}")})},
                     {"chunks", chunks}}},
          {"dem", {{"outputs", list(relative.DemOutputs())},
                   {"bin_output", list({relative.Dem().Bin("{bin}")})},
                   {"plan", list({relative.Dem().Plan()})},
                   {"tile_outputs", list({relative.Dem().Tile("{tile}"), relative.Dem().TileInfo("{tile}")})}}},
          {"ortho", {{"outputs", list(relative.OrthoOutputs())}}},
          {"mesh", {{"outputs", list(relative.MeshOutputs())},
                    {"plan", list({relative.Mesh().Plan()})},
                    {"points", list({relative.Mesh().PointsDir()})},
                    {"tile_output", list({relative.Mesh().Tile("{tile}")})}}},
          {"report", {{"outputs", list(relative.ReportOutputs())}}}};
}

void RunPipeline(const RunOptions& options) {
  std::string why;
  if (!options.Check(&why)) throw OptionError(why);
  RunConfig config;
  config.Load(options.config, options.overrides);
  if (!config.Check(&why)) throw OptionError(why);

  // Validate the survey before anything runs or is submitted.
  IngestOptions ingest = config.ingest;
  ingest.mission = NormalizedPath(options.mission).string();
  const int pairs = CheckIngestInput(ingest);

  const Workspace workspace(options.out);
  workspace.CreateDirectories();
  // One run per output folder. The kernel drops this lock when seamap run and
  // its Snakemake (which inherits the descriptor) are gone, even after
  // SIGKILL; holding it means no other run drives this folder, so Snakemake's
  // own lock (which a killed run leaves behind) is skipped with --nolock.
  // Jobs do not hold it (Snakemake closes descriptors; Slurm jobs run
  // elsewhere): a job orphaned by a killed run may still be finishing.
  const RunLock lock(workspace.root() / ".seamap-run.lock");
  nlohmann::json effective = config.Values();
  const int dense_chunks = DenseChunkCount(pairs, config.dense);
  // The DEM's bins (one job each) and the files each reads, relative to OUT
  // as the workflow runs there; external sources as configured.
  nlohmann::json dem_bins = nlohmann::json::object();
  for (const auto& [id, files] : DemBins(config.dem, workspace, dense_chunks)) {
    nlohmann::json inputs = nlohmann::json::array();
    for (const fs::path& f : files) {
      const fs::path relative = f.lexically_relative(workspace.root());
      inputs.push_back(!relative.empty() && *relative.begin() != ".." ? relative.string() : f.string());
    }
    dem_bins[id] = inputs;
  }
  effective["run"] = {{"mission", ingest.mission},
                      {"seamap", SelfPath()},
                      {"seamap_version", SeamapVersion()},
                      {"profile", options.profile},
                      {"dense_chunks", dense_chunks},
                      {"dem_bins", dem_bins}};
  YAML::Emitter yaml;
  yaml.SetDoublePrecision(17);
  EmitYaml(effective, &yaml);
  // A dry run leaves OUT's configuration alone: its config goes to a temporary file.
  const fs::path config_path =
      options.dry_run ? fs::temp_directory_path() / ("seamap-dry-run-" + std::to_string(getpid()) + ".yaml")
                      : workspace.RunConfig();
  WriteFileAtomic(config_path, "# seamap run: the effective configuration of this output folder\n" +
                                   std::string(yaml.c_str()) + "\n");
  struct RemoveTemporary {
    fs::path path;
    ~RemoveTemporary() {
      std::error_code ec;
      if (!path.empty()) fs::remove(path, ec);
    }
  } remove_dry_run_config{options.dry_run ? config_path : fs::path()};

  const fs::path pipeline = PipelineDir();
  const int cores = options.cores > 0 ? options.cores : static_cast<int>(std::thread::hardware_concurrency());
  std::string cmd = "snakemake --snakefile " + Quote((pipeline / "Snakefile").string()) + " --directory " +
                    Quote(workspace.root().string()) + " --configfile " + Quote(config_path.string()) +
                    " --profile " + Quote((pipeline / "profiles" / options.profile).string()) + " --latency-wait " +
                    std::to_string(config.cluster.latency_wait_s) + " --retries " +
                    std::to_string(config.cluster.retries) + " --nolock";
  if (options.profile == "slurm") {
    fs::create_directories(workspace.root() / "logs" / "slurm");
    cmd += " --jobs " + std::to_string(config.cluster.max_jobs) + " --cluster-status " +
           Quote((pipeline / "profiles" / "slurm" / "status.sh").string());
  } else {
    cmd += " --cores " + std::to_string(cores);
  }
  if (!options.until.empty()) cmd += " --until " + options.until;
  if (options.dry_run) cmd += " --dry-run";
  spdlog::info("seamap run: {} ({} pairs) -> {}, profile {}{}{}", ingest.mission, pairs, workspace.root().string(),
               options.profile,
               options.profile == "local" ? ", " + std::to_string(cores) + " cores"
                                          : ", up to " + std::to_string(config.cluster.max_jobs) + " jobs",
               options.dry_run ? " (dry run)" : "");
  spdlog::debug("{}", cmd);

  // Stream the workflow: stage log lines pass through; Snakemake's own lines
  // become short progress reports (stages done/total, running job, failures).
  FILE* pipe = popen((cmd + " 2>&1").c_str(), "r");
  if (!pipe) throw IoError("snakemake", "cannot start (is Debian's snakemake installed?)");
  const std::regex steps(R"((\d+) of (\d+) steps \(([\d.]+)%\) done)");
  const std::regex rule(R"(^(local)?(rule|checkpoint) (\w+):)");
  const std::regex error_rule(R"(^Error in rule (\w+):)");
  const std::regex log_line(R"(^\s+log: (\S+))");
  const std::regex stage_line(R"(^\[\d\d:\d\d:\d\d )");
  const std::regex cluster_job(R"(cluster_jobid: (\d+))");
  std::string failed_rule;
  bool in_error = false;  // inside Snakemake's "Error in rule" block
  char buf[1 << 16];
  while (fgets(buf, sizeof(buf), pipe)) {
    std::string line(buf);
    if (!line.empty() && line.back() == '\n') line.pop_back();
    std::smatch m;
    if (std::regex_search(line, m, steps)) {
      spdlog::info("seamap run: {}/{} jobs done", m[1].str(), m[2].str());
    } else if (std::regex_search(line, m, rule)) {
      in_error = false;
      if (m[3] != "all") spdlog::info("seamap run: {} {}", options.dry_run ? "would run" : "running", m[3].str());
    } else if (std::regex_search(line, m, error_rule)) {
      failed_rule = m[1];
      in_error = true;
      spdlog::error("seamap run: job '{}' failed", failed_rule);
    } else if (in_error && std::regex_search(line, m, log_line)) {
      spdlog::error("seamap run: its log: {}", (workspace.root() / m[1].str()).string());
    } else if (in_error && std::regex_search(line, m, cluster_job)) {
      spdlog::error("seamap run: its Slurm log: {}",
                    (workspace.root() / "logs" / "slurm" / (failed_rule + "-" + m[1].str() + ".out")).string());
    } else if (line.find("Nothing to be done") != std::string::npos) {
      spdlog::info("seamap run: everything is up to date, nothing to run");
    } else if (std::regex_search(line, stage_line) || line.find("Error") != std::string::npos ||
               line.find("error") != std::string::npos || spdlog::get_level() <= spdlog::level::debug) {
      std::fprintf(stderr, "%s\n", line.c_str());  // a stage's own log line, or a workflow error
    }
  }
  const int status = pclose(pipe);
  const int code = WIFEXITED(status) ? WEXITSTATUS(status) : 1;
  if (code != 0) {
    throw Error("seamap run: the workflow failed (exit " + std::to_string(code) + ")" +
                (failed_rule.empty() ? "" : " in job '" + failed_rule + "'") +
                "; completed jobs are kept: rerun the same command to continue");
  }
  if (!options.dry_run) spdlog::info("seamap run: products in {}", workspace.ProductsDir().string());
}

}  // namespace seamap
