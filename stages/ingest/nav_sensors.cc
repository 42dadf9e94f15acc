#include "nav_sensors.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>

#include <fmt/format.h>
#include <Eigen/Geometry>

#include "seamap/core/csv.h"
#include "seamap/core/error.h"
#include "seamap/core/logging.h"
#include "seamap/geometry/rotation.h"
#include "seamap/nav/limits.h"
#include "seamap/nav/nmea.h"
#include "seamap/nav/pd0.h"

namespace seamap::ingest {
namespace {

struct Timed {
  double time_s = 0.0;
  Eigen::Vector3d value = Eigen::Vector3d::Zero();  // velocity (m/s, vehicle axes), rpy, or (depth, 0, 0)
  double extra = NAN;                               // altitude (DVL), sigma (fix)
  std::string where;
  bool world = false;  // DVL velocity already in NED (PD0 earth coordinates)
};

// Collects one sensor's samples in time order, dropping and counting the rest.
class Stream {
 public:
  // `strict`: a bad record stops ingest (ingest.on_bad_record: fail) instead of being skipped.
  // `max_bad`: the fraction of damaged records above which the log is not
  // damaged but wrong (format, units): an error.
  Stream(const NavSensor& sensor, SensorReport* report, bool strict, double max_bad)
      : sensor_(sensor), report_(report), strict_(strict), skips_(report, max_bad) {
    report->file = sensor.path.string();
    report->type = NavSensorTypeName(sensor.type);
    report->format = sensor.format;
  }
  void Add(double log_time_s, const Eigen::Vector3d& value, double extra, const std::string& where,
           bool world = false) {
    ++report_->records;
    if (std::isnan(log_time_s)) {
      ++report_->no_time;
      Skip(where, "no UNIX time (no date before this record)", /*damage=*/false);
      return;
    }
    const double t = log_time_s + sensor_.time_offset_s;
    if (!samples_.empty() && t <= samples_.back().time_s) {
      ++report_->backwards;
      Skip(where, fmt::format("time {:.3f} s is not after the previous record's {:.3f} s", t, samples_.back().time_s));
      return;
    }
    const std::string implausible = Implausible(value, extra);
    if (!implausible.empty()) {
      ++report_->implausible;
      Skip(where, implausible);
      return;
    }
    samples_.push_back({t, value, extra, where, world});
  }
  // A record without a usable measurement: damaged, or (`damage` false) one
  // that a sound log has too (a DVL dropout, a GGA without a fix).
  void Bad(const std::string& where, const std::string& what, bool damage = true) {
    ++report_->records;
    ++report_->bad;
    Skip(where, what, damage);
  }
  // Records the reader already skipped, `n` of them, with its warnings (the
  // first of them, each "FILE:LINE: why" or "FILE: byte N: why"), which are
  // logged and listed.
  void CountBad(int64_t n, const std::vector<std::string>& warnings) {
    report_->records += n;
    report_->bad += n;
    const std::string path = sensor_.path.string();
    for (const std::string& w : warnings) {
      const size_t colon = w.find(": ", std::min(w.size(), path.size() + 1));
      const SensorReport::Skip skip = colon == std::string::npos
                                          ? SensorReport::Skip{path, w}
                                          : SensorReport::Skip{w.substr(0, colon), w.substr(colon + 2)};
      if (strict_) Fail(skip.where, skip.why);
      skips_.Add(skip);
    }
    if (strict_ && n > 0) Fail(path, fmt::format("{} bad records", n));
    skips_.AddUnnamed(std::max<int64_t>(0, n - static_cast<int64_t>(warnings.size())));
  }
  // A record left out: warned about and listed.
  void Skip(const std::string& where, const std::string& why, bool damage = true) {
    if (damage && strict_) Fail(where, why);
    skips_.Add({where, why}, damage);
  }
  // Counts gaps; requires samples over [t0, t1] and damage below max_bad.
  std::vector<Timed> Finish(double max_gap_s, double t0, double t1) {
    skips_.Finish();
    for (size_t k = 1; k < samples_.size(); ++k) {
      const double gap = samples_[k].time_s - samples_[k - 1].time_s;
      report_->max_gap_s = std::max(report_->max_gap_s, gap);
      if (gap > max_gap_s) {
        ++report_->gaps;
        spdlog::warn("{}: {:.1f} s gap before this record (limit {:.1f} s)", samples_[k].where, gap, max_gap_s);
      }
    }
    report_->used = static_cast<int64_t>(samples_.size());
    const bool covers = !samples_.empty() && samples_.front().time_s <= t0 && samples_.back().time_s >= t1;
    if (sensor_.type != NavSensorType::kFix && !covers) {
      // The first skipped record says why when the log could not carry the solution.
      const std::string first =
          report_->skipped.empty()
              ? ""
              : fmt::format(" ({} of {} records skipped; the first, {}: {})", report_->records - report_->used,
                            report_->records, report_->skipped.front().where, report_->skipped.front().why);
      throw InputError(
          sensor_.path.string(), 0,
          samples_.empty()
              ? fmt::format("{} log has no usable samples{}", report_->type, first)
              : fmt::format("{} samples span [{:.3f}, {:.3f}] s but the images need [{:.3f}, {:.3f}] s{}",
                            report_->type, samples_.front().time_s, samples_.back().time_s, t0, t1, first));
    }
    return std::move(samples_);
  }

 private:
  [[noreturn]] static void Fail(const std::string& where, const std::string& why) {
    throw InputError(where, -1, why + " (ingest.on_bad_record: fail)");
  }
  // What makes a sample implausible for this sensor (nav/limits.h), "" when nothing does.
  std::string Implausible(const Eigen::Vector3d& value, double extra) const {
    using namespace nav_limits;
    std::string why;
    auto check = [&](const NavLimit& limit, double v) {
      if (why.empty()) why = limit.Violation(v);
    };
    const double deg = 180.0 / M_PI;
    switch (sensor_.type) {
      case NavSensorType::kDvl:
        for (int k = 0; k < 3; ++k) check(kVelocity, value[k]);
        if (!std::isnan(extra)) check(kAltitude, extra);  // no bottom lock: no altitude
        break;
      case NavSensorType::kAttitude:
        check(kRoll, value.x() * deg);
        check(kPitch, value.y() * deg);
        check(kHeading, value.z() * deg);
        break;
      case NavSensorType::kDepth:
        check(kDepth, value.x());
        break;
      case NavSensorType::kFix:
        check(kLatitude, value.x());
        check(kLongitude, value.y());
        check(kFixSigma, extra);
        break;
    }
    return why;
  }

  const NavSensor& sensor_;
  SensorReport* report_;
  bool strict_;
  SkipLog skips_;
  std::vector<Timed> samples_;
};

std::string Where(const fs::path& path, long line) { return fmt::format("{}:{}", path.string(), line); }
std::string WhereByte(const fs::path& path, int64_t offset) {
  return fmt::format("{}: byte {}", path.string(), offset);
}

void ReadPd0(const NavSensor& s, Stream* stream) {
  Pd0Reader reader(s.path);
  Pd0Ensemble e;
  while (reader.Next(&e)) {
    const std::string where = WhereByte(s.path, e.byte_offset);
    const double t = e.TimeS();
    const Pd0VariableLeader& v = e.variable;
    if (s.type == NavSensorType::kAttitude) {
      const double deg = M_PI / 180.0;
      stream->Add(t, Eigen::Vector3d(v.roll_cdeg * 0.01 * deg, v.pitch_cdeg * 0.01 * deg, v.heading_cdeg * 0.01 * deg),
                  NAN, where);
      continue;
    }
    if (s.type == NavSensorType::kDepth) {
      stream->Add(t, Eigen::Vector3d(v.transducer_depth_dm * 0.1, 0, 0), NAN, where);
      continue;
    }
    const Pd0BottomTrack& bt = e.bottom_track;
    const Pd0Frame frame = e.fixed.Frame();
    if (frame == Pd0Frame::kBeam) {
      throw InputError(s.path.string(), 0,
                       fmt::format("byte {}: bottom track in beam coordinates; configure the DVL for instrument, ship "
                                   "or earth coordinates",
                                   e.byte_offset));
    }
    if (!bt.present || bt.velocity_mmps[0] == -32768 || bt.velocity_mmps[1] == -32768 ||
        bt.velocity_mmps[2] == -32768) {
      stream->Bad(where, bt.present ? "no valid bottom-track velocity (dropout)" : "no bottom-track data",
                  /*damage=*/false);
      continue;
    }
    // RDI reports the seabed's velocity relative to the instrument: the vehicle's is its negative.
    const Eigen::Vector3d bottom(bt.velocity_mmps[0] / 1000.0, bt.velocity_mmps[1] / 1000.0,
                                 bt.velocity_mmps[2] / 1000.0);
    Eigen::Vector3d velocity;
    switch (frame) {
      case Pd0Frame::kShip:  // x starboard, y forward, z up -> forward, starboard, down
        velocity = -Eigen::Vector3d(bottom.y(), bottom.x(), -bottom.z());
        break;
      case Pd0Frame::kInstrument:  // the mounting rotation maps the instrument axes
        velocity = -bottom;
        break;
      default:  // earth: east, north, up -> north, east, down (world frame)
        velocity = -Eigen::Vector3d(bottom.y(), bottom.x(), -bottom.z());
        break;
    }
    double range = 0.0;
    int beams = 0;
    for (int i = 0; i < 4; ++i) {
      if (bt.range_cm[i] > 0) {
        range += bt.range_cm[i] / 100.0;
        ++beams;
      }
    }
    static const double kBeamAngle[4] = {15, 20, 30, 30};
    const double altitude =
        beams > 0 ? range / beams * std::cos(kBeamAngle[e.fixed.BeamAngleCode()] * M_PI / 180) : NAN;
    stream->Add(t, velocity, altitude, where, frame == Pd0Frame::kEarth);
  }
  stream->CountBad(reader.num_bad(), reader.warnings());
}

void ReadNmea(const NavSensor& s, Stream* stream, bool* heading_only) {
  NmeaReader reader(s.path);
  NmeaRecord r;
  bool pashr = false;
  std::vector<std::pair<NmeaRecord, std::string>> hdt;
  while (reader.Next(&r)) {
    const std::string where = Where(s.path, r.line);
    if (s.type == NavSensorType::kAttitude) {
      const double deg = M_PI / 180.0;
      if (r.sentence == NmeaSentence::kPashr) {
        pashr = true;
        stream->Add(r.time_s, Eigen::Vector3d(r.roll_deg * deg, r.pitch_deg * deg, r.heading_deg * deg), NAN, where);
      } else if (r.sentence == NmeaSentence::kHdt) {
        hdt.emplace_back(r, where);
      }
    } else if (s.type == NavSensorType::kFix && r.sentence == NmeaSentence::kGga) {
      if (!r.valid || std::isnan(r.latitude_deg)) {
        stream->Bad(where, "GGA without a valid fix", /*damage=*/false);
        continue;
      }
      stream->Add(r.time_s, Eigen::Vector3d(r.latitude_deg, r.longitude_deg, NAN), s.sigma_h_m, where);
    }
  }
  // A heading-only compass (HDT): roll and pitch unknown, taken as zero.
  if (s.type == NavSensorType::kAttitude && !pashr) {
    *heading_only = true;
    for (const auto& [rec, where] : hdt)
      stream->Add(rec.time_s, Eigen::Vector3d(0, 0, rec.heading_deg * M_PI / 180.0), NAN, where);
  }
  stream->CountBad(reader.num_bad_checksum() + reader.num_malformed(), reader.warnings());
}

void ReadCsv(const NavSensor& s, Stream* stream) {
  CsvReader csv(s.path.string());
  const int ct = csv.RequireColumn("time_s");
  std::vector<int> cols;
  int extra = -1;
  switch (s.type) {
    case NavSensorType::kDvl:
      cols = {csv.RequireColumn("vx_mps"), csv.RequireColumn("vy_mps"), csv.RequireColumn("vz_mps")};
      extra = csv.Column("altitude_m");
      break;
    case NavSensorType::kAttitude:
      cols = {csv.RequireColumn("roll_rad"), csv.RequireColumn("pitch_rad"), csv.RequireColumn("heading_rad")};
      break;
    case NavSensorType::kDepth:
      cols = {csv.RequireColumn("depth_m")};
      break;
    case NavSensorType::kFix:
      cols = {csv.RequireColumn("latitude_deg"), csv.RequireColumn("longitude_deg")};
      extra = csv.Column("sigma_h_m");
      if (extra < 0 && std::isnan(s.sigma_h_m)) {
        throw InputError(s.path.string(), 1, "no sigma_h_m column and no sigma_h_m for this sensor in mission.yaml");
      }
      break;
  }
  // A record that does not parse is skipped like an implausible one (or stops ingest with --strict).
  auto bad = [&](const InputError& e) { stream->Bad(Where(e.file(), e.line()), e.detail()); };
  ForEachRecord(csv, bad, [&] {
    Eigen::Vector3d v(NAN, NAN, NAN);
    for (size_t i = 0; i < cols.size(); ++i) v[i] = csv.Double(cols[i]);
    double x = extra >= 0 ? csv.OptionalDouble(extra).value_or(NAN) : NAN;
    if (s.type == NavSensorType::kFix) {
      if (!std::isnan(s.sigma_h_m)) x = s.sigma_h_m;
      if (!(x > 0)) csv.Fail("sigma_h_m: expected a positive 1-sigma in metres");
    }
    stream->Add(csv.Double(ct), v, x, Where(s.path, csv.line()));
  });
}

// Linear interpolation of a time series at t (inside its span); attitude angles via quaternion slerp.
struct Series {
  std::vector<Timed> s;
  size_t Locate(double t) const {
    const size_t k =
        std::upper_bound(s.begin(), s.end(), t, [](double v, const Timed& a) { return v < a.time_s; }) - s.begin();
    return std::clamp<size_t>(k, 1, s.size() - 1);
  }
  double Gap(double t) const {
    const size_t k = Locate(t);
    return s[k].time_s - s[k - 1].time_s;
  }
  Eigen::Vector3d Linear(double t) const {
    if (s.size() == 1) return s[0].value;
    const size_t k = Locate(t);
    const double u = std::clamp((t - s[k - 1].time_s) / (s[k].time_s - s[k - 1].time_s), 0.0, 1.0);
    return (1 - u) * s[k - 1].value + u * s[k].value;
  }
  Eigen::Matrix3d Rotation(double t) const {
    if (s.size() == 1) return RotationFromRollPitchHeading(s[0].value);
    const size_t k = Locate(t);
    const double u = std::clamp((t - s[k - 1].time_s) / (s[k].time_s - s[k - 1].time_s), 0.0, 1.0);
    const Eigen::Quaterniond a(RotationFromRollPitchHeading(s[k - 1].value)),
        b(RotationFromRollPitchHeading(s[k].value));
    return a.slerp(u, b).toRotationMatrix();
  }
};

}  // namespace

void SkipLog::Add(const SkippedRecord& skip, bool damage) {
  if (damage && damaged_++ == 0) first_damage_ = skip;
  if (warnings_++ < kMaxWarnings) spdlog::warn("{}: {}: skipped", skip.where, skip.why);
  if (report_->skipped.size() < SensorReport::kMaxListedSkips) report_->skipped.push_back(skip);
}

void SkipLog::Finish() const {
  if (warnings_ > kMaxWarnings) spdlog::warn("{}: {} more records skipped", report_->file, warnings_ - kMaxWarnings);
  if (report_->records >= kMinRecordsForTheBadCap && damaged_ > max_bad_ * report_->records) {
    throw InputError(report_->file, 0,
                     fmt::format("{} of its {} records are damaged, more than ingest.max_bad_records {:.0f} % allows: "
                                 "the log is of another format or unit rather than damaged; the first, {}: {}",
                                 damaged_, report_->records, 100 * max_bad_, first_damage_.where, first_damage_.why));
  }
}

RawNavigation LoadRawNavigation(const MissionDescription& m, const LocalNedFrame& frame, const RawNavOptions& o,
                                double t0, double t1) {
  RawNavigation out;
  const NavSensor* dvl = nullptr;
  const NavSensor* attitude = nullptr;
  const NavSensor* depth = nullptr;
  for (const NavSensor& s : m.sensors) {
    const NavSensor** slot = s.type == NavSensorType::kDvl        ? &dvl
                             : s.type == NavSensorType::kAttitude ? &attitude
                             : s.type == NavSensorType::kDepth    ? &depth
                                                                  : nullptr;
    if (slot != nullptr && *slot != nullptr) {
      throw InputError(s.path.string(), 0,
                       fmt::format("a second {} sensor: one of each is supported (mission.yaml line {})",
                                   NavSensorTypeName(s.type), s.line));
    }
    if (slot != nullptr) *slot = &s;
  }
  out.sensors.reserve(m.sensors.size());
  std::vector<std::vector<Timed>> series(m.sensors.size());
  bool heading_only = false;
  for (size_t i = 0; i < m.sensors.size(); ++i) {
    const NavSensor& s = m.sensors[i];
    out.sensors.emplace_back();
    Stream stream(s, &out.sensors.back(), o.strict, o.max_bad_fraction);
    if (s.format == "pd0") {
      ReadPd0(s, &stream);
    } else if (s.format == "nmea") {
      ReadNmea(s, &stream, &heading_only);
    } else {
      ReadCsv(s, &stream);
    }
    series[i] = stream.Finish(o.max_gap_s, t0, t1);
  }
  if (heading_only)
    spdlog::warn("{}: heading-only attitude (HDT): roll and pitch taken as zero", attitude->path.string());
  auto of = [&](const NavSensor* s) { return Series{series[s - m.sensors.data()]}; };
  const Series att = of(attitude), vel = of(dvl);
  const std::optional<Series> dep = depth ? std::optional<Series>(of(depth)) : std::nullopt;
  const Eigen::Matrix3d vehicle_from_attitude = RotationFromRollPitchHeading(attitude->rpy_rad);
  const Eigen::Matrix3d vehicle_from_dvl = RotationFromRollPitchHeading(dvl->rpy_rad);
  auto world_from_vehicle = [&](double t) {
    return Eigen::Matrix3d(att.Rotation(t) * vehicle_from_attitude.transpose());
  };
  const double att_span0 = att.s.front().time_s, att_span1 = att.s.back().time_s;

  // The DR grid: DVL samples inside the attitude span.
  DeadReckoning& dr = out.dr;
  std::vector<Eigen::Vector3d> velocity;  // of the vehicle origin, vehicle axes
  for (const Timed& v : vel.s) {
    if (v.time_s < att_span0 || v.time_s > att_span1) continue;
    const Eigen::Matrix3d r = world_from_vehicle(v.time_s);
    // Earth-frame velocities are rotated back with the attitude sensor, so that one compass is modelled.
    Eigen::Vector3d v_vehicle =
        v.world ? Eigen::Vector3d(r.transpose() * v.value) : Eigen::Vector3d(vehicle_from_dvl * v.value);
    const double altitude = v.extra;
    // Lever arm: the DVL sees v + w x r; w from the attitude rate.
    const double h = 0.05;
    const Eigen::Matrix3d ra = world_from_vehicle(std::max(v.time_s - h, att_span0));
    const Eigen::Matrix3d rb = world_from_vehicle(std::min(v.time_s + h, att_span1));
    const Eigen::Vector3d omega = RotationVector(Eigen::Matrix3d(ra.transpose() * rb)) / (2 * h);
    v_vehicle -= omega.cross(dvl->xyz_m);
    dr.time_s.push_back(v.time_s);
    dr.rpy_rad.push_back(RollPitchHeadingFromRotation(r));
    dr.altitude_m.push_back(altitude);
    velocity.push_back(r * v_vehicle);
  }
  if (dr.time_s.size() < 2 || dr.time_s.front() > t0 || dr.time_s.back() < t1) {
    throw InputError(dvl->path.string(), 0,
                     fmt::format("DVL samples with attitude do not cover the images' span [{:.3f}, {:.3f}] s", t0, t1));
  }
  const NavSigma& sigma = m.sigma;
  for (size_t k = 0; k + 1 < dr.time_s.size(); ++k) {
    const double dt = dr.time_s[k + 1] - dr.time_s[k];
    // Rectangle rule, as a DVL-aided DR integrates; a long gap adds the unknown motion's noise.
    dr.increment_ne_m.push_back(velocity[k].head<2>() * dt);
    double sv = sigma.velocity_mps * dt;
    if (dt > o.max_gap_s) sv = std::hypot(sv, o.gap_speed_sigma_mps * dt);
    dr.increment_sigma_m.push_back(sv);
  }
  for (size_t k = 0; k < dr.time_s.size(); ++k) {
    double d = NAN;
    if (dep) {
      const Eigen::Matrix3d r = RotationFromRollPitchHeading(dr.rpy_rad[k]);
      d = dep->Linear(dr.time_s[k]).x() - (r * depth->xyz_m).z();
    }
    dr.depth_m.push_back(d);
  }
  if (!dep) spdlog::warn("no depth sensor: depth unknown (NaN) in the solution");

  for (size_t i = 0; i < m.sensors.size(); ++i) {
    if (m.sensors[i].type != NavSensorType::kFix) continue;
    for (const Timed& f : series[i]) {
      if (f.time_s < att_span0 || f.time_s > att_span1) continue;
      NavFix fix;
      fix.time_s = f.time_s;
      const Eigen::Vector3d ned = frame.ToNed({f.value.x(), f.value.y(), 0.0});
      const Eigen::Vector3d lever = world_from_vehicle(f.time_s) * m.sensors[i].xyz_m;
      fix.position_ne_m = ned.head<2>() - lever.head<2>();
      fix.depth_m = NAN;
      fix.sigma_h_m = f.extra;
      fix.where = f.where;
      out.fixes.push_back(fix);
    }
  }
  std::sort(out.fixes.begin(), out.fixes.end(), [](const NavFix& a, const NavFix& b) { return a.time_s < b.time_s; });
  return out;
}

DeadReckoning DeadReckoningFromSolution(const std::vector<NavSample>& samples, double velocity_sigma_mps) {
  DeadReckoning dr;
  for (size_t k = 0; k < samples.size(); ++k) {
    const NavSample& s = samples[k];
    dr.time_s.push_back(s.time_s);
    dr.rpy_rad.push_back(s.rpy_rad);
    dr.depth_m.push_back(s.position_ned_m.z());
    dr.altitude_m.push_back(s.altitude_m);
    if (k + 1 < samples.size()) {
      dr.increment_ne_m.push_back((samples[k + 1].position_ned_m - s.position_ned_m).head<2>());
      dr.increment_sigma_m.push_back(velocity_sigma_mps * (samples[k + 1].time_s - s.time_s));
    }
  }
  dr.start_ne_m = samples.front().position_ned_m.head<2>();
  dr.has_start = true;
  return dr;
}

}  // namespace seamap::ingest
