// The documented mission folder: mission.yaml, the navigation (raw sensor logs
// or a logged DR solution, plus fixes) and the image index.
#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nav_fusion.h"
#include "nav_sensors.h"
#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/core/fs.h"
#include "seamap/core/logging.h"
#include "seamap/formats/mission.h"
#include "seamap/nav/navigation.h"
#include "sources.h"

namespace seamap::ingest {
namespace {

PosePrior PriorAt(const FusionResult& nav, double t, int index) {
  const auto& s = nav.samples;
  auto it = std::lower_bound(s.begin(), s.end(), t, [](const FusedSample& a, double v) { return a.time_s < v; });
  size_t k = std::clamp<size_t>(it - s.begin(), 1, s.size() - 1);
  const FusedSample &a = s[k - 1], &b = s[k];
  const double u = std::clamp((t - a.time_s) / (b.time_s - a.time_s), 0.0, 1.0);
  const NavSample m = InterpolateNav({a, b}, t);
  PosePrior p;
  p.index = index;
  p.time_s = t;
  p.position_ned_m = m.position_ned_m;
  p.rpy_rad = m.rpy_rad;
  p.altitude_m = m.altitude_m;
  p.covariance = (1 - u) * a.covariance + u * b.covariance;
  return p;
}

nlohmann::json Diagnostics(const FusionResult& nav, const std::vector<SensorReport>& sensors, const std::string& mode,
                           double gate_chi2) {
  nlohmann::json j;
  j["navigation"] = mode;
  nlohmann::json list = nlohmann::json::array();
  for (const SensorReport& s : sensors) {
    nlohmann::json skipped = nlohmann::json::array();
    for (const SensorReport::Skip& k : s.skipped) skipped.push_back({{"where", k.where}, {"why", k.why}});
    list.push_back({{"file", s.file},
                    {"type", s.type},
                    {"format", s.format},
                    {"records", s.records},
                    {"used", s.used},
                    {"bad", s.bad},
                    {"backwards", s.backwards},
                    {"no_time", s.no_time},
                    {"implausible", s.implausible},
                    {"gaps", s.gaps},
                    {"max_gap_s", s.max_gap_s},
                    {"skipped", skipped}});
  }
  j["sensors"] = list;
  const int n = nav.num_accepted + nav.num_rejected;
  j["fixes"] = {{"tested", n},
                {"accepted", nav.num_accepted},
                {"rejected", nav.num_rejected},
                {"gate_chi2", gate_chi2},
                {"expected_false_rejections", n * std::exp(-gate_chi2 / 2)}};
  // Dead reckoning alone vs the smoothed solution.
  double max_d = 0, final_d = 0;
  for (size_t k = 0; k < nav.samples.size(); ++k) {
    final_d = (nav.samples[k].position_ned_m.head<2>() - nav.dr_ne_m[k]).norm();
    max_d = std::max(max_d, final_d);
  }
  j["drift"] = {{"distance_m", nav.distance_m},
                {"dr_minus_smoothed_max_m", max_d},
                {"dr_minus_smoothed_final_m", final_d},
                {"dr_drift_percent", nav.distance_m > 0 ? 100.0 * final_d / nav.distance_m : 0.0}};
  const Eigen::Vector4d& e = nav.error_model;
  const Eigen::Vector4d& s = nav.error_model_sigma;
  j["error_model"] = {{"heading_bias_rad", e[0]},  {"heading_bias_sigma_rad", s[0]},
                      {"deviation_cos_rad", e[1]}, {"deviation_cos_sigma_rad", s[1]},
                      {"deviation_sin_rad", e[2]}, {"deviation_sin_sigma_rad", s[2]},
                      {"dvl_scale", e[3]},         {"dvl_scale_sigma", s[3]}};
  return j;
}

// Joint angles of the pan/tilt log at each image time.
std::vector<Rigid3> PanTiltMounts(const PanTiltMount& unit, const std::vector<IndexRecord>& index,
                                  const fs::path& index_file) {
  CsvReader csv(unit.log.string());
  const int ct = csv.RequireColumn("time_s"), cp = csv.RequireColumn("pan_rad"), ctl = csv.RequireColumn("tilt_rad");
  std::vector<double> t;
  std::vector<Eigen::Vector2d> angle;
  while (csv.Next()) {
    const double time = csv.Double(ct) + unit.time_offset_s;
    if (!t.empty() && time <= t.back()) csv.Fail(fmt::format("time_s {:.6f} is not after the previous record's", time));
    t.push_back(time);
    angle.emplace_back(csv.Double(cp), csv.Double(ctl));
  }
  if (t.size() < 2) throw InputError(unit.log.string(), csv.line(), "expected at least 2 pan/tilt records");
  std::vector<Rigid3> mounts;
  for (const IndexRecord& r : index) {
    if (r.time_s < t.front() || r.time_s > t.back()) {
      throw InputError(index_file.string(), r.line,
                       fmt::format("image time {:.6f} is outside the pan/tilt log's span [{:.6f}, {:.6f}] of {}",
                                   r.time_s, t.front(), t.back(), unit.log.string()));
    }
    const size_t k = std::clamp<size_t>(std::upper_bound(t.begin(), t.end(), r.time_s) - t.begin(), 1, t.size() - 1);
    const double u = (r.time_s - t[k - 1]) / (t[k] - t[k - 1]);
    Eigen::Vector2d a;
    for (int j = 0; j < 2; ++j) a[j] = angle[k - 1][j] + u * std::remainder(angle[k][j] - angle[k - 1][j], 2 * M_PI);
    mounts.push_back(unit.VehicleFromCamera(a.x(), a.y()));
  }
  return mounts;
}

// Where the mission may read: its folder and the options' outside_root, as
// they resolve (symlinks included).
class Containment {
 public:
  Containment(const fs::path& folder, const std::string& outside_root) : outside_root_(outside_root) {
    roots_.push_back(ResolvedFolder(folder));
    if (!outside_root.empty()) roots_.push_back(ResolvedFolder(outside_root));
  }
  // InputError (at `file`:`line`, which names `path`) when `path` resolves outside every root.
  void Check(const fs::path& path, const fs::path& file, long line) const {
    const std::string p = ResolvedFolder(path);
    for (const std::string& root : roots_) {
      if (p.rfind(root, 0) == 0) return;
    }
    throw InputError(file.string(), line,
                     fmt::format("'{}' resolves to {}, outside the mission folder {}{} (a '..', an absolute path or a "
                                 "symlink leaving it): set ingest.outside_root to a folder that holds it to read it",
                                 path.string(), p, roots_.front(),
                                 outside_root_.empty() ? "" : " and ingest.outside_root " + roots_.back()));
  }

 private:
  std::string outside_root_;
  std::vector<std::string> roots_;
};

// Every file mission.yaml names, inside the mission (or the outside root).
void CheckContained(const MissionDescription& m, const Containment& inside, const fs::path& yaml) {
  inside.Check(m.calibration, yaml, 0);
  inside.Check(m.index, yaml, 0);
  if (!m.nav_solution.empty()) inside.Check(m.nav_solution, yaml, 0);
  if (m.fixes) inside.Check(*m.fixes, yaml, 0);
  for (const NavSensor& s : m.sensors) inside.Check(s.path, yaml, s.line);
  if (m.pan_tilt) inside.Check(m.pan_tilt->log, yaml, 0);
  if (m.ring) {
    inside.Check(m.ring->calibration, yaml, 0);
    inside.Check(m.ring->index, yaml, 0);
  }
}

// The report of a CSV log that ReadNavCsv or ReadFixesCsv read, `used`
// records kept: its skipped records logged (the first few) and listed; more
// than `max_bad` of them make the log wrong rather than damaged (an error
// naming the first).
SensorReport CsvLogReport(const fs::path& path, const char* type, size_t used,
                          const std::vector<SkippedRecord>& skipped, double max_bad) {
  SensorReport r;
  r.file = path.string();
  r.type = type;
  r.format = "csv";
  r.used = static_cast<int64_t>(used);
  r.bad = static_cast<int64_t>(skipped.size());
  r.records = r.used + r.bad;
  SkipLog log(&r, max_bad);
  for (const SkippedRecord& s : skipped) log.Add(s);
  log.Finish();
  return r;
}

// The fixes of a fix CSV (navigation.fixes), merged into `fixes` in time
// order; its bad records skipped (listed in its report) unless `strict`.
SensorReport AddFixCsv(const fs::path& path, const LocalNedFrame& frame, bool strict, double max_bad,
                       std::vector<NavFix>* fixes) {
  std::vector<SkippedRecord> skipped;
  const std::vector<FixRecord> records = ReadFixesCsv(path, strict ? nullptr : &skipped);
  for (const FixRecord& r : records) {
    NavFix f;
    f.time_s = r.time_s;
    f.position_ne_m = frame.ToNed({r.latitude_deg, r.longitude_deg, 0.0}).head<2>();
    f.depth_m = r.depth_m;
    f.sigma_h_m = r.sigma_h_m;
    f.where = fmt::format("{}:{}", path.string(), r.line);
    fixes->push_back(f);
  }
  std::stable_sort(fixes->begin(), fixes->end(), [](const NavFix& a, const NavFix& b) { return a.time_s < b.time_s; });
  return CsvLogReport(path, "fix", records.size(), skipped, max_bad);
}

// A logged solution's samples, its position jumps removed: a sample whose
// position is further from the last good one than `max_speed_mps` allows in
// the time between them is skipped (a glitch; `skipped` lists it), or with
// `strict` stops ingest. A jump that does not come back within a few samples
// is a step, which no skip mends (which side is wrong?): an error.
std::vector<NavSample> WithoutJumps(const std::vector<NavSample>& samples, const std::vector<NavRecord>& records,
                                    const fs::path& path, double max_speed_mps, bool strict,
                                    std::vector<SkippedRecord>* skipped) {
  constexpr size_t kMaxRun = 10;  // consecutive jumped samples that make a step
  std::vector<NavSample> good;
  size_t run = 0, first_good = 0;  // first_good: the record of good.front()
  const size_t listed = skipped->size();
  for (size_t k = 0; k < samples.size(); ++k) {
    const double d = good.empty() ? 0 : (samples[k].position_ned_m - good.back().position_ned_m).norm();
    const double dt = good.empty() ? 1 : samples[k].time_s - good.back().time_s;
    if (d <= max_speed_mps * dt) {
      run = 0;
      if (good.empty()) first_good = k;
      good.push_back(samples[k]);
      continue;
    }
    const std::string why = fmt::format(
        "position jumps {:.1f} m in {:.3f} s since the last good record ({:.3g} m/s, more than ingest.max_speed_mps {} "
        "m/s)",
        d, dt, d / dt, max_speed_mps);
    if (strict) throw InputError(path.string(), records[k].line, why + " (ingest.on_bad_record: fail)");
    if (++run < kMaxRun) {
      skipped->push_back({fmt::format("{}:{}", path.string(), records[k].line), why});
      continue;
    }
    if (good.size() > 1) {
      throw InputError(path.string(), records[k - run + 1].line,
                       why + fmt::format(", and the next {} records stay there: a step in the logged position, not a "
                                         "glitch that skipping mends (a solution reset by an aiding fix needs a "
                                         "larger ingest.max_speed_mps)",
                                         run - 1));
    }
    // Every record jumps from the first: the first is the glitch. Start again after it.
    skipped->resize(listed);
    skipped->push_back({fmt::format("{}:{}", path.string(), records[first_good].line),
                        fmt::format("position {:.1f} m from the records after it: the first record is wrong", d)});
    good.clear();
    k = first_good;
    run = 0;
  }
  if (good.size() < 2) {
    throw InputError(path.string(), 0, "fewer than 2 records left once the position jumps are skipped");
  }
  return good;
}

// The samples of a logged solution (nav.csv) in the local frame, its bad
// records and jumps skipped (listed in `report`) unless `strict`.
std::vector<NavSample> ReadSolution(const fs::path& path, const LocalNedFrame& frame, const IngestOptions& options,
                                    SensorReport* report) {
  const bool strict = options.on_bad_record == "fail";
  std::vector<SkippedRecord> skipped;
  const std::vector<NavRecord> nav = ReadNavCsv(path, strict ? nullptr : &skipped);
  std::vector<NavSample> samples(nav.size());
  for (size_t k = 0; k < nav.size(); ++k) {
    samples[k].time_s = nav[k].time_s;
    samples[k].position_ned_m = frame.ToNed({nav[k].latitude_deg, nav[k].longitude_deg, 0.0});
    samples[k].position_ned_m.z() = nav[k].depth_m;
    samples[k].rpy_rad = nav[k].rpy_rad;
    samples[k].altitude_m = nav[k].altitude_m;
  }
  samples = WithoutJumps(samples, nav, path, options.max_speed_mps, strict, &skipped);
  *report = CsvLogReport(path, "solution", samples.size(), skipped, options.max_bad_records);
  return samples;
}

}  // namespace

Survey LoadMission(const fs::path& folder, const IngestOptions& options) {
  const fs::path yaml = folder / "mission.yaml";
  const MissionDescription m = ReadMissionYaml(yaml);
  const Containment inside(folder, options.outside_root);
  CheckContained(m, inside, yaml);
  Survey survey;
  survey.info = GeoreferencedInfo(m.name, MissionSource::kMission, folder, m.origin, yaml);
  survey.rig.stereo = ReadStereoRigYaml(m.calibration.string());
  survey.rig_source = m.calibration;
  survey.rig.vehicle_from_camera = m.VehicleFromCamera();
  survey.inputs = {yaml, m.calibration, m.index};
  const LocalNedFrame frame(m.origin);
  const std::vector<IndexRecord> index = ReadImageIndex(m.index);
  for (const IndexRecord& r : index) {
    for (const std::string& image : {r.left, r.right}) {
      inside.Check(m.index.parent_path() / image, m.index, r.line);
    }
  }
  const double t0 = index.front().time_s, t1 = index.back().time_s;

  bool raw = !m.sensors.empty();
  if (options.navigation == "solution") {
    if (m.nav_solution.empty())
      throw InputError(yaml.string(), 0, "navigation: solution asked, but mission.yaml has no navigation.solution");
    raw = false;
  } else if (options.navigation == "sensors") {
    if (!raw)
      throw InputError(yaml.string(), 0, "navigation: sensors asked, but mission.yaml has no navigation.sensors");
  }
  const bool strict = options.on_bad_record == "fail";
  FusionOptions fo;
  fo.sigma = m.sigma;
  fo.use_fixes = options.use_fixes;
  fo.gate_chi2 = options.fix_gate_chi2;
  fo.initial_sigma_h_m = options.initial_sigma_h_m;
  DeadReckoning dr;
  std::vector<NavFix> fixes;
  std::vector<SensorReport> reports;
  std::string source;
  if (raw) {
    RawNavOptions ro;
    ro.max_gap_s = options.max_gap_s;
    ro.strict = strict;
    ro.max_bad_fraction = options.max_bad_records;
    RawNavigation r = LoadRawNavigation(m, frame, ro, t0, t1);
    dr = std::move(r.dr);
    fixes = std::move(r.fixes);
    reports = std::move(r.sensors);
    for (const NavSensor& s : m.sensors) survey.inputs.push_back(s.path);
    if (m.initial_position) {
      dr.start_ne_m = frame.ToNed({m.initial_position->latitude_deg, m.initial_position->longitude_deg, 0.0}).head<2>();
      dr.has_start = true;
    }
    source = yaml.string();
  } else {
    survey.inputs.push_back(m.nav_solution);
    reports.emplace_back();
    dr = DeadReckoningFromSolution(ReadSolution(m.nav_solution, frame, options, &reports.back()),
                                   m.sigma.velocity_mps);
    source = m.nav_solution.string();
  }
  if (m.fixes) {  // navigation.fixes: a fix CSV besides (or instead of) fix sensors
    survey.inputs.push_back(*m.fixes);
    reports.push_back(AddFixCsv(*m.fixes, frame, strict, options.max_bad_records, &fixes));
  }
  for (const IndexRecord& r : index) {
    if (r.time_s < dr.time_s.front() || r.time_s > dr.time_s.back()) {
      throw InputError(m.index.string(), r.line,
                       fmt::format("image time {:.6f} is outside the navigation span [{:.6f}, {:.6f}] of {}", r.time_s,
                                   dr.time_s.front(), dr.time_s.back(), source));
    }
  }
  const FusionResult nav = FuseNavigation(dr, fixes, fo, source);
  survey.num_fixes_used = nav.num_accepted;
  survey.num_fixes_rejected = nav.num_rejected;
  for (const FixDecision& d : nav.fixes) {
    PositionFix fix;
    fix.time_s = d.fix.time_s;
    fix.position_ned_m << d.fix.position_ne_m, d.fix.depth_m;
    fix.sigma_h_m = d.fix.sigma_h_m;
    fix.accepted = d.accepted;
    fix.innovation_ne_m = d.innovation_ne_m;
    fix.mahalanobis2 = d.mahalanobis2;
    survey.fixes.push_back(fix);
  }
  survey.navigation.reserve(nav.samples.size());
  for (size_t k = 0; k < nav.samples.size(); ++k) {
    PosePrior p;
    p.index = static_cast<int>(k);
    p.time_s = nav.samples[k].time_s;
    p.position_ned_m = nav.samples[k].position_ned_m;
    p.rpy_rad = nav.samples[k].rpy_rad;
    p.altitude_m = nav.samples[k].altitude_m;
    p.covariance = nav.samples[k].covariance;
    survey.navigation.push_back(p);
  }
  survey.nav_diagnostics = Diagnostics(nav, reports, raw ? "sensors" : "solution", fo.gate_chi2);
  const fs::path image_dir = m.index.parent_path();
  for (size_t i = 0; i < index.size(); ++i) {
    survey.priors.push_back(PriorAt(nav, index[i].time_s, static_cast<int>(i)));
    survey.pairs.push_back({static_cast<int>(i), index[i].time_s, (image_dir / index[i].left).string(),
                            (image_dir / index[i].right).string(), std::nullopt});
    survey.pair_lines.push_back(index[i].line);
  }
  if (m.pan_tilt) {
    survey.inputs.push_back(m.pan_tilt->log);
    const std::vector<Rigid3> mounts = PanTiltMounts(*m.pan_tilt, index, m.index);
    for (size_t i = 0; i < mounts.size(); ++i) survey.pairs[i].vehicle_from_camera = mounts[i];
  }
  survey.pair_source = m.index.string();
  if (m.ring) {
    // Each pair's ring images: the ring's row at the pair's time (1 ms).
    survey.inputs.push_back(m.ring->calibration);
    survey.inputs.push_back(m.ring->index);
    survey.ring = ReadCameraRingYaml(m.ring->calibration.string());
    if (survey.ring.empty()) throw InputError(m.ring->calibration.string(), 0, "camera_count: expected at least 1");
    for (RingCamera& c : survey.ring) c.rig_from_camera = m.ring->vehicle_T_ring * c.rig_from_camera;
    const std::vector<RingIndexRecord> rows = ReadRingIndex(m.ring->index, static_cast<int>(survey.ring.size()));
    const fs::path ring_dir = m.ring->index.parent_path();
    size_t k = 0;
    for (size_t i = 0; i < index.size(); ++i) {
      while (k < rows.size() && rows[k].time_s < index[i].time_s - 1e-3) ++k;
      if (k == rows.size() || std::abs(rows[k].time_s - index[i].time_s) > 1e-3) {
        throw InputError(m.ring->index.string(), 0,
                         fmt::format("no ring images within 1 ms of the stereo pair at {:.6f} s ({}:{}); the ring "
                                     "must be synchronised with the pair",
                                     index[i].time_s, m.index.string(), index[i].line));
      }
      RingFrame f;
      f.index = static_cast<int>(i);
      f.time_s = index[i].time_s;
      for (const std::string& image : rows[k].images) {
        inside.Check(ring_dir / image, m.ring->index, rows[k].line);
        f.images.push_back((ring_dir / image).string());
      }
      survey.ring_frames.push_back(f);
      survey.ring_lines.push_back(rows[k].line);
    }
    survey.ring_source = m.ring->index.string();
  }
  for (size_t i = 1; i < survey.priors.size(); ++i) {
    survey.distance_m += (survey.priors[i].position_ned_m - survey.priors[i - 1].position_ned_m).head<2>().norm();
  }
  return survey;
}

}  // namespace seamap::ingest
