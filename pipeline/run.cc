#include "seamap/pipeline/run.h"

#include <fcntl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <regex>
#include <thread>

#include <yaml-cpp/yaml.h>

#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/core/version.h"
#include "seamap/formats/workspace.h"
#include "seamap/pipeline/lock.h"

namespace seamap {

const OptionTable& ResourceOptions::Table() {
  static const OptionTable table = [] {
    std::vector<OptionRow> rows;
    for (const StageSpec& s : Stages()) {
      const std::string name = s.name, job = " of each " + s.name + " job";
      auto field = [name](int JobResources::*f) {
        return MemberPath<ResourceOptions, int>{[name, f](ResourceOptions* r) { return &(r->jobs[name].*f); }};
      };
      if (s.resources.cores > 0) {
        rows.push_back(
            {name + ".cores", field(&JobResources::cores), "", Range::AtLeast(1), s.resources.cores, "cores" + job});
      }
      rows.push_back({name + ".mem_mb", field(&JobResources::mem_mb), "MB", Range::AtLeast(100), s.resources.mem_mb,
                      "memory" + job + ": " + s.resources_doc});
      rows.push_back({name + ".time_min", field(&JobResources::time_min), "minutes", Range::AtLeast(1),
                      s.resources.time_min, "wall-time limit" + job});
    }
    return OptionTable("resources", "per job; threads locally, the request on a cluster", std::move(rows));
  }();
  return table;
}

ResourceOptions::ResourceOptions() { Table().SetDefaults(this); }
bool ResourceOptions::Check(std::string* why) const { return Table().Check(*this, why); }

const OptionTable& ClusterOptions::Table() {
  static const OptionTable table =
      OptionTable("cluster", "job submission of the workflow",
                  {
                      {"retries", &ClusterOptions::retries, "", Range::Closed(0, 10), 2,
                       "resubmissions of a failed job before the run fails"},
                      {"latency_wait_s", &ClusterOptions::latency_wait_s, "s", Range::Closed(0, 600), 10,
                       "wait for outputs to appear on a shared file system"},
                      {"max_jobs", &ClusterOptions::max_jobs, "", Range::AtLeast(1), 50, "jobs submitted at once"},
                      {"lock_wait_s", &ClusterOptions::lock_wait_s, "s", Range::Closed(0, 3600), 60,
                       "wait this long for the output folder's lock before refusing the run (the workflow of a run "
                       "that was killed may still be stopping its jobs)"},
                  });
  return table;
}

ClusterOptions::ClusterOptions() { Table().SetDefaults(this); }
bool ClusterOptions::Check(std::string* why) const { return Table().Check(*this, why); }

namespace {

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

// The workflow as a child whose output this process reads: `/bin/sh -c
// "exec COMMAND 2>&1"`, so that the child is the command itself, which the
// kernel sends SIGINT when this process dies (even by SIGKILL): Snakemake
// then kills its jobs (local ones, and Slurm's through the profile's
// cluster-cancel) and exits, freeing the output folder's lock, instead of
// living on as an orphan. (On SIGTERM Snakemake 7 waits for its jobs.)
// SIGINT is reset to its default first: a run started in the background of
// a script inherits it ignored, and Python then never installs its handler.
class Workflow {
 public:
  explicit Workflow(const std::string& command) {
    const std::string script = "exec " + command + " 2>&1";
    int fds[2];
    if (pipe(fds) != 0) throw IoError("snakemake", std::string("cannot make a pipe: ") + std::strerror(errno));
    const pid_t parent = getpid();
    pid_ = fork();
    if (pid_ < 0) {
      const int e = errno;
      close(fds[0]);
      close(fds[1]);
      throw IoError("snakemake", std::string("cannot start: ") + std::strerror(e));
    }
    if (pid_ == 0) {
      prctl(PR_SET_PDEATHSIG, SIGINT);
      if (getppid() != parent) _exit(1);  // the run died before prctl
      signal(SIGINT, SIG_DFL);
      signal(SIGQUIT, SIG_DFL);
      sigset_t none;
      sigemptyset(&none);
      sigprocmask(SIG_SETMASK, &none, nullptr);
      dup2(fds[1], 1);
      dup2(fds[1], 2);
      close(fds[0]);
      close(fds[1]);
      execl("/bin/sh", "sh", "-c", script.c_str(), static_cast<char*>(nullptr));
      _exit(127);
    }
    close(fds[1]);
    out_ = fdopen(fds[0], "r");
    if (!out_) {
      close(fds[0]);
      Stop();
      throw IoError("snakemake", "cannot read its output");
    }
  }
  // An exception while reading: the workflow is stopped as if the run had died.
  ~Workflow() {
    if (out_) {
      std::fclose(out_);
      Stop();
    }
  }
  Workflow(const Workflow&) = delete;
  Workflow& operator=(const Workflow&) = delete;

  FILE* output() const { return out_; }
  // Waits for the workflow; its exit code (1 when it did not exit normally,
  // 127 when it could not start).
  int Wait() {
    std::fclose(out_);
    out_ = nullptr;
    return Reap();
  }

 private:
  void Stop() {
    kill(pid_, SIGINT);
    Reap();
  }
  int Reap() {
    int status = 0;
    while (waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
  }

  pid_t pid_ = -1;
  FILE* out_ = nullptr;
};

// A dry run's temporary file or folder, removed when the run returns or throws.
struct RemoveOnExit {
  fs::path path;
  ~RemoveOnExit() {
    std::error_code ec;
    if (!path.empty()) fs::remove_all(path, ec);
  }
};

std::string Quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

}  // namespace

std::vector<BoundOptions> RunConfig::Sections() {
  std::vector<BoundOptions> sections;
  for (const StageSpec& s : Stages()) sections.push_back(s.bind(this));
  sections.push_back(ResourceOptions::Table().Bind(&resources));
  sections.push_back(ClusterOptions::Table().Bind(&cluster));
  return sections;
}

void RunConfig::Load(const std::string& config_file, const std::vector<std::string>& overrides) {
  const std::vector<BoundOptions> sections = Sections();
  auto find = [&](const std::string& name) -> const BoundOptions* {
    for (const BoundOptions& s : sections) {
      if (s.section() == name) return &s;
    }
    return nullptr;
  };
  std::string names;
  for (const BoundOptions& s : sections) names += (names.empty() ? "" : ", ") + s.section();
  if (!config_file.empty()) ApplyConfigFile(config_file, sections);
  for (const std::string& o : overrides) {
    const size_t eq = o.find('='), dot = o.find('.');
    if (eq == std::string::npos || dot == std::string::npos || dot > eq) {
      throw OptionError("--set '" + o + "': expected section.key=value");
    }
    const std::string section = o.substr(0, dot), key = o.substr(dot + 1, eq - dot - 1);
    const BoundOptions* s = find(section);
    if (!s) {
      std::vector<std::string> known;
      for (const BoundOptions& b : sections) known.push_back(b.section());
      const std::string close = ClosestName(section, known);
      throw OptionError("--set '" + o + "': unknown section '" + section + "'" +
                        (close.empty() ? "" : " (did you mean '" + close + "'?)") + "; known: " + names);
    }
    s->Set(key, o.substr(eq + 1), "--set");
  }
}

nlohmann::json RunConfig::Values() {
  nlohmann::json values = nlohmann::json::object();
  for (const BoundOptions& s : Sections()) values[s.section()] = s.Values();
  return values;
}

bool RunConfig::Check(std::string* why) const {
  RunConfig copy = *this;  // Sections() binds; the mission is not an option (CheckIngestInput checks it)
  for (const BoundOptions& s : copy.Sections()) {
    if (!s.Check(why)) return false;
  }
  return true;
}

std::string RunConfig::DefaultsYaml() {
  std::string out =
      "# seamap run configuration: every option with its default, unit and range (written by\n"
      "# `seamap config --defaults`; do not edit: the option tables in the source are the truth).\n"
      "# `seamap run --config FILE` applies a file of the same layout (any subset of the keys;\n"
      "# unknown keys are errors) and `--set section.key=value` overrides one key. The effective\n"
      "# configuration is written to OUT/run_config.yaml.\n";
  RunConfig defaults;
  for (const BoundOptions& s : defaults.Sections()) out += "\n" + s.table().DefaultsYaml();
  return out;
}

bool RunOptions::Check(std::string* why) const {
  if (mission.empty()) return *why = "MISSION: a mission, ACFR or KITTI folder is required", false;
  if (out.empty()) return *why = "--out: an output folder is required", false;
  if (cores < 0) return *why = "--cores: expected 0 (all) or a positive count", false;
  // Through symlinks too: the folders as they resolve (OUT need not exist yet).
  if (ResolvedFolder(out).rfind(ResolvedFolder(mission), 0) == 0) {
    return *why = "--out: the output folder must not be inside the mission folder", false;
  }
  if (profile != "local" && profile != "slurm")
    return *why = "--profile '" + profile + "': expected local or slurm", false;
  if (!until.empty() && !FindStage(until)) {
    std::vector<std::string> names;
    for (const StageSpec& s : Stages()) names.push_back(s.name);
    std::string list;
    for (const std::string& n : names) list += (list.empty() ? "" : ", ") + n;
    const std::string close = ClosestName(until, names);
    return *why = "--until '" + until + "': expected a stage (" + list + ")" +
                  (close.empty() ? "" : "; did you mean '" + close + "'?"),
           false;
  }
  return true;
}

nlohmann::json StageFiles(int dense_chunks) {
  // Relative to OUT (the workflow runs with --directory OUT).
  const Workspace relative(".");
  auto list = [&](const std::vector<fs::path>& paths) {
    nlohmann::json out = nlohmann::json::array();
    for (const fs::path& p : paths) out.push_back(fs::relative(p, relative.root()).string());
    return out;
  };
  nlohmann::json files = nlohmann::json::object();
  for (const StageSpec& s : Stages()) {
    files[s.name] = {{"inputs", list((relative.*s.inputs)())}, {"outputs", list((relative.*s.outputs)())}};
  }
  // The steps' files, with the wildcards the workflow's rules fill in.
  nlohmann::json chunks = nlohmann::json::array();
  for (int k = 0; k < dense_chunks; ++k) chunks.push_back(DenseFiles::ChunkId(k));
  files["dense"]["chunk_outputs"] = list({relative.Dense().dir / DenseFiles::CloudName("{chunk}"),
                                          relative.Dense().dir / DenseFiles::CloudInfoName("{chunk}")});
  files["dense"]["chunks"] = chunks;
  files["dem"]["bin_output"] = list({relative.Dem().Bin("{bin}")});
  files["dem"]["plan"] = list({relative.Dem().Plan()});
  files["dem"]["tile_outputs"] = list({relative.Dem().Tile("{tile}"), relative.Dem().TileInfo("{tile}")});
  files["mesh"]["plan"] = list({relative.Mesh().Plan()});
  files["mesh"]["points"] = list({relative.Mesh().PointsDir()});
  files["mesh"]["tile_output"] = list({relative.Mesh().Tile("{tile}")});
  return files;
}

void RunPipeline(const RunOptions& options) {
  CheckOptionsOrThrow(options);
  RunConfig config;
  config.Load(options.config, options.overrides);
  CheckOptionsOrThrow(config);

  // Validate the survey before anything runs or is submitted.
  IngestOptions ingest = config.ingest;
  ingest.mission = NormalizedPath(options.mission).string();
  const int pairs = CheckIngestInput(ingest);

  const Workspace workspace(options.out);
  // A dry run creates nothing: an output folder that does not exist yet is
  // planned in an empty temporary one.
  const bool planned_elsewhere = options.dry_run && !fs::exists(workspace.root());
  const fs::path directory =
      planned_elsewhere ? fs::temp_directory_path() / ("seamap-dry-run-" + std::to_string(getpid())) : workspace.root();
  const RemoveOnExit remove_dry_run_dir{planned_elsewhere ? directory : fs::path()};
  if (planned_elsewhere) fs::create_directories(directory);
  if (!options.dry_run) workspace.CreateDirectories();
  // One run per output folder. The kernel drops this lock when seamap run and
  // its Snakemake (which inherits the descriptor) are gone, even after
  // SIGKILL; Snakemake goes when seamap run does (Workflow). Holding it means
  // no other run drives this folder, so Snakemake's own lock (which a killed
  // run leaves behind) is skipped with --nolock.
  // Jobs do not hold it (Snakemake closes descriptors; Slurm jobs run
  // elsewhere) but carry its token (--config seamap_run_token, which
  // Snakemake passes on to cluster jobs), so that a stage command typed by hand is
  // refused while they may run; a job orphaned by a killed run may still be
  // finishing.
  const OutputLock lock = OutputLock::ForRun(directory, config.cluster.lock_wait_s);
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
  effective["run"] = {{"mission", ingest.mission},  {"seamap", SelfPath()},         {"seamap_version", SeamapVersion()},
                      {"profile", options.profile}, {"dense_chunks", dense_chunks}, {"dem_bins", dem_bins}};
  YAML::Emitter yaml;
  yaml.SetDoublePrecision(17);
  EmitYaml(effective, &yaml);
  // A dry run leaves OUT's configuration alone: its config goes to a temporary file.
  const fs::path config_path =
      options.dry_run ? fs::temp_directory_path() / ("seamap-dry-run-" + std::to_string(getpid()) + ".yaml")
                      : workspace.RunConfig();
  WriteFileAtomic(config_path, "# seamap run: the effective configuration of this output folder\n" +
                                   std::string(yaml.c_str()) + "\n");
  const RemoveOnExit remove_dry_run_config{options.dry_run ? config_path : fs::path()};

  const fs::path pipeline = PipelineDir();
  const int cores = options.cores > 0 ? options.cores : static_cast<int>(std::thread::hardware_concurrency());
  std::string cmd = "snakemake --snakefile " + Quote((pipeline / "Snakefile").string()) + " --directory " +
                    Quote(directory.string()) + " --configfile " + Quote(config_path.string()) + " --profile " +
                    Quote((pipeline / "profiles" / options.profile).string()) + " --latency-wait " +
                    std::to_string(config.cluster.latency_wait_s) + " --retries " +
                    std::to_string(config.cluster.retries) + " --nolock --config seamap_run_token=" +
                    Quote(lock.token());
  if (options.profile == "slurm") {
    if (!options.dry_run) fs::create_directories(workspace.root() / "logs" / "slurm");
    cmd += " --jobs " + std::to_string(config.cluster.max_jobs) + " --cluster-status " +
           Quote((pipeline / "profiles" / "slurm" / "status.sh").string());
  } else {
    cmd += " --cores " + std::to_string(cores);
  }
  // The stage as the target (its rule and what it needs): `--until` fails in
  // Snakemake 7.21 when nothing is left to do ("min() arg is an empty sequence").
  if (!options.until.empty()) cmd += " " + options.until;
  if (options.dry_run) cmd += " --dry-run";
  spdlog::info("seamap run: {} ({} pairs) -> {}, profile {}{}{}", ingest.mission, pairs, workspace.root().string(),
               options.profile,
               options.profile == "local" ? ", " + std::to_string(cores) + " cores"
                                          : ", up to " + std::to_string(config.cluster.max_jobs) + " jobs",
               options.dry_run ? " (dry run)" : "");
  spdlog::debug("{}", cmd);

  // Stream the workflow: stage log lines pass through; Snakemake's own lines
  // become short progress reports (stages done/total, running job, failures).
  Workflow workflow(cmd);
  FILE* pipe = workflow.output();
  const std::regex steps(R"((\d+) of (\d+) steps \(([\d.]+)%\) done)");
  const std::regex rule(R"(^(local)?(rule|checkpoint) (\w+):)");
  const std::regex error_rule(R"(^Error in rule (\w+):)");
  const std::regex log_line(R"(^\s+log: (\S+))");
  const std::regex stage_line(R"(^\[\d\d:\d\d:\d\d ([A-Z])\])");  // a job's log line and its level
  const std::regex cluster_job(R"(cluster_jobid: (\d+))");
  const std::regex reason(R"(^\s+reason: (.*))");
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
    } else if (options.dry_run && std::regex_search(line, m, reason)) {
      std::string why = m[1];
      if (why.size() > 160) why = why.substr(0, 157) + "...";
      spdlog::info("seamap run:   because: {}", why);
    } else if (in_error && std::regex_search(line, m, log_line)) {
      spdlog::error("seamap run: its log: {}", (workspace.root() / m[1].str()).string());
    } else if (in_error && std::regex_search(line, m, cluster_job)) {
      spdlog::error("seamap run: its Slurm log: {}",
                    (workspace.root() / "logs" / "slurm" / (failed_rule + "-" + m[1].str() + ".out")).string());
    } else if (line.find("Nothing to be done") != std::string::npos) {
      spdlog::info("seamap run: everything is up to date, nothing to run");
    } else if (std::regex_search(line, m, stage_line)) {
      // A job's own log line, shown at the run's verbosity (-q: warnings and errors).
      const bool detail = m[1] == "I" || m[1] == "D" || m[1] == "T";
      if (!detail || spdlog::get_level() <= spdlog::level::info) std::fprintf(stderr, "%s\n", line.c_str());
    } else if (line.find("Error") != std::string::npos || line.find("error") != std::string::npos ||
               spdlog::get_level() <= spdlog::level::debug) {
      std::fprintf(stderr, "%s\n", line.c_str());  // a workflow error (or everything, with -v)
    }
  }
  const int code = workflow.Wait();
  if (code == 127) throw IoError("snakemake", "cannot start (is Debian's snakemake installed?)");
  if (code != 0) {
    throw Error("seamap run: the workflow failed (exit " + std::to_string(code) + ")" +
                (failed_rule.empty() ? "" : " in job '" + failed_rule + "'") +
                "; completed jobs are kept: rerun the same command to continue");
  }
  if (!options.dry_run) spdlog::info("seamap run: products in {}", workspace.ProductsDir().string());
}

}  // namespace seamap
