#include "seamap/pipeline/stages.h"

#include <CLI/CLI.hpp>

#include "seamap/core/command.h"
#include "seamap/dem/dem.h"
#include "seamap/dense/dense.h"
#include "seamap/ingest/ingest.h"
#include "seamap/loops/loops.h"
#include "seamap/mesh/mesh.h"
#include "seamap/odometry/odometry.h"
#include "seamap/optimize/optimize.h"
#include "seamap/ortho/ortho.h"
#include "seamap/pipeline/lock.h"
#include "seamap/pipeline/run.h"
#include "seamap/report/report.h"

namespace seamap {
namespace {

// One step of a stage, as the workflow's jobs run it: `--flag` or `--flag VALUE`.
template <typename O>
struct Step {
  std::string flag, value, help;  // value: the value's name ("ID"); "" for a plain flag
  std::function<void(const O&, const Workspace&, const std::string& value)> run;
};

// What a stage's command adds to the generic one: its own arguments, and what
// they do before the option table is applied (e.g. Force a key).
template <typename O>
using Extra = std::function<std::function<void(O*, TableFlags*)>(CLI::App*, O*)>;

// A stage run alone needs every declared input: name the first one missing
// and the stage that writes it.
void RequireInputs(const StageSpec& spec, const Workspace& workspace) {
  for (const fs::path& p : (workspace.*spec.inputs)()) {
    if (fs::exists(p)) continue;
    const StageSpec* writer = StageWriting(workspace, p);
    throw IoError(p.string(), "missing" + (writer ? "; run seamap " + writer->name + " first" : std::string()));
  }
}

// The generic `seamap <stage>`: --out, the option table's flags (and --config),
// the steps (mutually exclusive), then the stage or one step.
template <typename O, typename R>
std::function<void(CLI::App*, const StageSpec&)> Command(R (*run)(const O&, const Workspace&),
                                                         std::vector<Step<O>> steps = {}, Extra<O> extra = nullptr) {
  return [run, steps, extra](CLI::App* app, const StageSpec& spec) {
    struct State {
      O options;
      std::string out;
      std::vector<std::string> values;
      std::vector<CLI::Option*> step_options;
      std::unique_ptr<TableFlags> flags;
      std::function<void(O*, TableFlags*)> before;
    };
    auto s = std::make_shared<State>();
    CLI::App* sub = app->add_subcommand(spec.name, spec.help);
    const std::string reads = spec.after.empty() ? std::string() : " of seamap " + spec.after;
    sub->add_option("--out", s->out, "Output folder OUT" + reads + " (writes OUT/work/" + spec.name + ")")->required();
    if (extra) s->before = extra(sub, &s->options);
    s->values.resize(steps.size());
    for (size_t i = 0; i < steps.size(); ++i) {
      CLI::Option* o = steps[i].value.empty()
                           ? sub->add_flag(steps[i].flag, steps[i].help)
                           : sub->add_option(steps[i].flag, s->values[i], steps[i].help)->type_name(steps[i].value);
      for (CLI::Option* earlier : s->step_options) o->excludes(earlier);
      s->step_options.push_back(o);
    }
    s->flags = std::make_unique<TableFlags>(sub, spec.options().Bind(&s->options));
    sub->callback([s, run, steps, &spec] {
      if (s->before) s->before(&s->options, s->flags.get());
      s->flags->Apply();
      CheckOptionsOrThrow(s->options);
      const Workspace workspace(s->out);
      int step = -1;
      for (size_t i = 0; i < steps.size(); ++i) {
        if (s->step_options[i]->count() > 0) step = static_cast<int>(i);
      }
      // A stage refused for its inputs writes nothing, not even the lock file.
      if (step < 0 && !spec.partial_inputs) RequireInputs(spec, workspace);
      const OutputLock lock = OutputLock::ForStage(workspace.root());
      if (step >= 0) return steps[step].run(s->options, workspace, s->values[step]);
      run(s->options, workspace);
    });
  };
}

StageSpec Ingest() {
  Extra<IngestOptions> extra = [](CLI::App* sub, IngestOptions* o) {
    auto no_fixes = std::make_shared<bool>(false), no_check = std::make_shared<bool>(false),
         strict = std::make_shared<bool>(false);
    sub->add_option("MISSION", o->mission, "Mission folder, ACFR folder or KITTI odometry sequence folder")->required();
    sub->add_flag("--no-fixes", *no_fixes, "Same as --use-fixes false");
    sub->add_flag("--no-check-images", *no_check, "Same as --check-images false");
    sub->add_flag("--strict", *strict,
                  "Stop at the first bad image or navigation record (same as --on-bad-image fail "
                  "--on-bad-record fail)");
    return [no_fixes, no_check, strict](IngestOptions*, TableFlags* flags) {
      if (*no_fixes) flags->Force("use_fixes", "false");
      if (*no_check) flags->Force("check_images", "false");
      if (*strict) {
        flags->Force("on_bad_image", "fail");
        flags->Force("on_bad_record", "fail");
      }
    };
  };
  return {"ingest",
          "Read and validate a survey (mission folder, ACFR folder or KITTI sequence); write pose priors",
          "",
          &Workspace::IngestInputs,
          &Workspace::IngestOutputs,
          {2, 4000, 30},
          "the survey's navigation and image list (its images decoded on the cores)",
          false,
          false,
          &IngestOptions::Table,
          [](RunConfig* c) { return IngestOptions::Table().Bind(&c->ingest); },
          Command<IngestOptions>(RunIngest, {}, extra)};
}

StageSpec Odometry() {
  return {"odometry",
          "Stereo visual odometry between consecutive pairs (after ingest): edges with covariance, tracks",
          "ingest",
          &Workspace::OdometryInputs,
          &Workspace::OdometryOutputs,
          {2, 4000, 120},
          "two pairs, their features and the sliding window",
          false,
          false,
          &OdometryOptions::Table,
          [](RunConfig* c) { return OdometryOptions::Table().Bind(&c->odometry); },
          Command<OdometryOptions>(RunOdometry)};
}

StageSpec Loops() {
  // The mission graph's options are the `optimize` section of the same file.
  Extra<LoopOptions> extra = [](CLI::App*, LoopOptions*) {
    return [](LoopOptions* o, TableFlags* flags) {
      if (!flags->config().empty()) OptimizeOptions::Table().Bind(&o->graph).ApplyYamlFile(flags->config());
    };
  };
  return {"loops",
          "Loop closures (after odometry): hypotheses from the pose uncertainty, verified by stereo matching",
          "odometry",
          &Workspace::LoopsInputs,
          &Workspace::LoopsOutputs,
          {2, 4000, 240},
          "the features of the pairs under test",
          false,
          false,
          &LoopOptions::Table,
          [](RunConfig* c) { return LoopOptions::Table().Bind(&c->loops); },
          Command<LoopOptions>(RunLoops, {}, extra)};
}

StageSpec Optimize() {
  return {"optimize",
          "The mission pose graph (navigation, odometry, loops) with covariances: the trajectory product",
          "loops",
          &Workspace::OptimizeInputs,
          &Workspace::OptimizeOutputs,
          {1, 4000, 120},
          "the graph and its bundle adjustment (optimize.threads uses the cores)",
          false,
          false,
          &OptimizeOptions::Table,
          [](RunConfig* c) { return OptimizeOptions::Table().Bind(&c->optimize); },
          Command<OptimizeOptions>(RunOptimize)};
}

StageSpec Dense() {
  auto whole = [](const DenseOptions& o, const Workspace& w) { return RunDense(o, w); };
  Extra<DenseOptions> extra = [](CLI::App* sub, DenseOptions* o) {
    sub->add_option("--chunks", o->planned_chunks,
                    "The run's planned chunk count: the pairs are spread over at least this many chunks (when ingest "
                    "skipped pairs after the plan)")
        ->check(CLI::NonNegativeNumber);
    return std::function<void(DenseOptions*, TableFlags*)>();
  };
  std::vector<Step<DenseOptions>> steps = {
      {"--chunk", "K", "Only chunk K (pairs K*chunk_pairs ..), for parallel jobs",
       [](const DenseOptions& o, const Workspace& w, const std::string& k) {
         int chunk = -1;
         try {
           size_t used = 0;
           chunk = std::stoi(k, &used);
           if (used != k.size()) chunk = -1;
         } catch (const std::exception&) {
         }
         if (chunk < 0) throw OptionError("--chunk: expected an integer >= 0, found '" + k + "'");
         RunDense(o, w, chunk);
       }},
      {"--merge", "", "Only write the stage manifest over the chunks already written",
       [](const DenseOptions& o, const Workspace& w, const std::string&) { MergeDense(o, w); }}};
  return {"dense",
          "Dense stereo of every pair (after optimize): georeferenced point clouds with per-point height sigma",
          "optimize",
          &Workspace::DenseInputs,
          &Workspace::DenseOutputs,
          {2, 4000, 120},
          "a chunk's pairs, dense.threads of them at once",
          true,
          false,
          &DenseOptions::Table,
          [](RunConfig* c) { return DenseOptions::Table().Bind(&c->dense); },
          Command<DenseOptions>(+whole, steps, extra)};
}

StageSpec Dem() {
  std::vector<Step<DemOptions>> steps = {
      {"--bin", "ID", "Only bin one source by tile: chunk_<dense chunk id> or source_<index>", RunDemBin},
      {"--plan", "", "Only plan the grid and its tiles over the bins",
       [](const DemOptions& o, const Workspace& w, const std::string&) { RunDemPlan(o, w); }},
      {"--tile", "ID", "Only estimate one tile of the plan (<tx>_<ty>)", RunDemTile},
      {"--merge", "", "Only merge the planned tiles into the products",
       [](const DemOptions& o, const Workspace& w, const std::string&) { MergeDem(o, w); }}};
  return {"dem",
          "The DEM (after dense): fused elevation, sigma, count and source as a COG; hillshade, traversability",
          "dense",
          &Workspace::DemInputs,
          &Workspace::DemOutputs,
          {0, 4000, 120},
          "bounded by dem.buffer_mb (bin jobs) and dem.tile_cells (tile jobs)",
          true,
          false,
          &DemOptions::Table,
          [](RunConfig* c) { return DemOptions::Table().Bind(&c->dem); },
          Command<DemOptions>(RunDem, steps)};
}

StageSpec Ortho() {
  return {"ortho",
          "The orthomosaic (after dem): every DEM cell coloured from the best views, blended; an RGBA COG",
          "dem",
          &Workspace::OrthoInputs,
          &Workspace::OrthoOutputs,
          {0, 4000, 120},
          "a tile and the image cache",
          true,
          false,
          &OrthoOptions::Table,
          [](RunConfig* c) { return OrthoOptions::Table().Bind(&c->ortho); },
          Command<OrthoOptions>(RunOrtho)};
}

StageSpec Mesh() {
  std::vector<Step<MeshOptions>> steps = {
      {"--plan", "", "Only plan the build tiles (and sort surface points into them)",
       [](const MeshOptions& o, const Workspace& w, const std::string&) { RunMeshPlan(o, w); }},
      {"--tile", "ID", "Only build one build tile's surface (<bi>_<bj>)", RunMeshTile},
      {"--merge", "", "Only texture the built tiles and write the products",
       [](const MeshOptions& o, const Workspace& w, const std::string&) { MergeMesh(o, w); }}};
  return {"mesh",
          "The terrain mesh (after ortho): the DEM's grid (or the dense clouds' Poisson surface) decimated to a "
          "bound; georeferenced PLY, textured OBJ, levels of detail, preview",
          "ortho",
          &Workspace::MeshInputs,
          &Workspace::MeshOutputs,
          {2, 4000, 120},
          "four build tiles, not the survey (measured peaks, seamap mesh alone: small survey 373 MB, medium "
          "440 MB; surface points, small survey, 2 threads: 2.0 GB); the merge and each surface-points build "
          "tile job use the cores, a DEM-surface build tile job one",
          true,
          false,
          &MeshOptions::Table,
          [](RunConfig* c) { return MeshOptions::Table().Bind(&c->mesh); },
          Command<MeshOptions>(RunMesh, steps)};
}

StageSpec Report() {
  return {"report",
          "Write the QA report (products/report.html) and the product manifest",
          "mesh",
          &Workspace::ReportInputs,
          &Workspace::ReportOutputs,
          {0, 1000, 10},
          "the products' checksums and the report's figures",
          false,
          true,
          &ReportOptions::Table,
          [](RunConfig* c) { return ReportOptions::Table().Bind(&c->report); },
          Command<ReportOptions>(RunReport)};
}

}  // namespace

const std::vector<StageSpec>& Stages() {
  static const std::vector<StageSpec> stages = {Ingest(), Odometry(), Loops(), Optimize(), Dense(),
                                                Dem(),    Ortho(),    Mesh(),  Report()};
  return stages;
}

const StageSpec* FindStage(const std::string& name) {
  for (const StageSpec& s : Stages()) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

const StageSpec* StageWriting(const Workspace& workspace, const fs::path& file) {
  for (const StageSpec& s : Stages()) {
    for (const fs::path& p : (workspace.*s.outputs)()) {
      if (p == file) return &s;
    }
  }
  return nullptr;
}

void AddStageCommands(CLI::App* app) {
  for (const StageSpec& s : Stages()) s.add_command(app, s);
}

}  // namespace seamap
