// THE place that builds paths. A run's output folder OUT holds final
// deliverables in OUT/products/ and stage work files in OUT/work/<stage>/;
// every file name that passes between stages is spelled here once.
#pragma once

#include <string>
#include <vector>

#include "seamap/core/fs.h"

namespace seamap {

// Files of `seamap ingest` (in OUT/work/ingest, or in a staging copy of it).
struct IngestFiles {
  fs::path dir;
  fs::path MissionInfo() const { return dir / "mission_info.yaml"; }  // formats/mission_info.h
  fs::path Rig() const { return dir / "rig.yaml"; }                   // formats/rig.h
  fs::path Images() const { return dir / "images.csv"; }              // formats/image_list.h
  // The camera ring (no cameras and no rows when the mission has none).
  fs::path Ring() const { return dir / "ring.yaml"; }              // camera/stereo_rig.h (vehicle frame)
  fs::path RingImages() const { return dir / "ring_images.csv"; }  // formats/image_list.h
  fs::path PosePriors() const { return dir / "pose_priors.csv"; }  // formats/pose_priors.h
  fs::path Fixes() const { return dir / "fixes.csv"; }             // formats/fixes.h
  // The fused navigation at the sensor rate (pose_priors format, one row per sample).
  fs::path Navigation() const { return dir / "navigation.csv"; }            // formats/pose_priors.h
  fs::path NavDiagnostics() const { return dir / "nav_diagnostics.json"; }  // sensors, fixes, drift (JSON)
  fs::path SkippedImages() const { return dir / "skipped_images.json"; }    // formats/image_list.h
  fs::path Manifest() const { return dir / "manifest.json"; }               // formats/manifest.h
};

// Files of `seamap odometry` (OUT/work/odometry).
struct OdometryFiles {
  fs::path dir;
  fs::path Edges() const { return dir / "edges.csv"; }         // formats/odometry.h
  fs::path Tracks() const { return dir / "tracks.csv"; }       // formats/odometry.h
  fs::path Manifest() const { return dir / "manifest.json"; }  // formats/manifest.h
};

// Files of `seamap loops` (OUT/work/loops; the table is a product).
struct LoopsFiles {
  fs::path dir;
  // Each accepted loop's inlier points as two-observation tracks in its two
  // pairs (raw pixels), for the bundle adjustment.
  fs::path Tracks() const { return dir / "tracks.csv"; }       // formats/odometry.h
  fs::path Manifest() const { return dir / "manifest.json"; }  // formats/manifest.h
};

// Files of `seamap optimize` (OUT/work/optimize).
struct OptimizeFiles {
  fs::path dir;
  // Per pair: the vehicle pose's full 6x6 covariance (pose_priors format).
  fs::path Poses() const { return dir / "poses.csv"; }  // formats/pose_priors.h
  // The rig as the bundle adjustment left it (refined with ba_refine_rig,
  // else ingest's), for the stages after optimize.
  fs::path Rig() const { return dir / "rig.yaml"; }            // formats/rig.h
  fs::path Manifest() const { return dir / "manifest.json"; }  // formats/manifest.h
};

// Files of `seamap dense` (OUT/work/dense): one cloud per chunk of pairs.
struct DenseFiles {
  fs::path dir;
  // Chunk k's points (formats/dense_cloud.h) and sidecar: cloud_KKKK.ply, .json.
  fs::path Cloud(int chunk) const { return dir / CloudName(ChunkId(chunk)); }
  fs::path CloudInfo(int chunk) const { return dir / CloudInfoName(ChunkId(chunk)); }
  // The names for a chunk id ("0007", or a workflow's "{chunk}" wildcard).
  static std::string ChunkId(int chunk);
  static std::string CloudName(const std::string& id) { return "cloud_" + id + ".ply"; }
  static std::string CloudInfoName(const std::string& id) { return "cloud_" + id + ".json"; }
  fs::path Manifest() const { return dir / "manifest.json"; }  // formats/manifest.h
};

// Files of `seamap dem` (OUT/work/dem). The stage runs in three steps, each
// a workflow job per chunk: points binned by DEM tile (one bin per dense
// chunk or external point file), each tile estimated and filtered, and the
// tiles merged into the products. The plan lists the grid and its tiles.
struct DemFiles {
  fs::path dir;
  // A bin's folder: <tx>_<ty>.bin per tile it has points for, and index.json.
  fs::path BinsDir() const { return dir / "bins"; }
  fs::path Bin(const std::string& id) const { return BinsDir() / id; }
  fs::path Plan() const { return dir / "plan.json"; }
  // A tile's bands (GeoTIFF: elevation, sigma, count, source, class) and its figures (JSON).
  fs::path TilesDir() const { return dir / "tiles"; }
  fs::path Tile(const std::string& id) const { return TilesDir() / TileName(id); }
  fs::path TileInfo(const std::string& id) const { return TilesDir() / TileInfoName(id); }
  static std::string TileName(const std::string& id) { return id + ".tif"; }
  static std::string TileInfoName(const std::string& id) { return id + ".json"; }
  fs::path Manifest() const { return dir / "manifest.json"; }  // formats/manifest.h
};

// Files of `seamap ortho` (OUT/work/ortho).
struct OrthoFiles {
  fs::path dir;
  fs::path Manifest() const { return dir / "manifest.json"; }  // formats/manifest.h
};

// Files of `seamap mesh` (OUT/work/mesh). The stage runs in steps, each a
// workflow job: the plan (its build tiles; for surface points, the points
// sorted into them), one job per build tile (its surface), and the merge
// (texture, levels of detail, the products).
struct MeshFiles {
  fs::path dir;
  fs::path Plan() const { return dir / "plan.json"; }
  fs::path PointsDir() const { return dir / "points"; }  // surface points: <bi>_<bj>'s points
  fs::path TilesDir() const { return dir / "tiles"; }
  fs::path Tile(const std::string& id) const { return TilesDir() / TileName(id); }  // its surface (mesh/patch_file.h)
  static std::string TileName(const std::string& id) { return id + ".patch"; }
  fs::path Manifest() const { return dir / "manifest.json"; }  // formats/manifest.h
};

// Final deliverables (OUT/products).
struct ProductFiles {
  fs::path dir;
  // The navigation's trajectory (seamap ingest), and the optimised one (seamap optimize).
  fs::path TrajectoryNavigationCsv() const { return dir / "trajectory_navigation.csv"; }  // formats/trajectory.h
  fs::path TrajectoryNavigationGeojson() const {
    return dir / "trajectory_navigation.geojson";
  }                                                                          // formats/trajectory.h
  fs::path TrajectoryCsv() const { return dir / "trajectory.csv"; }          // formats/trajectory.h
  fs::path TrajectoryGeojson() const { return dir / "trajectory.geojson"; }  // formats/trajectory.h
  fs::path Loops() const { return dir / "loops.csv"; }                       // formats/loops.h
  fs::path Graph() const { return dir / "graph.g2o"; }                       // formats/pose_graph.h (left cameras)
  // The sparse reconstruction (formats/sparse_model.h): COLMAP's text model and a PLY.
  fs::path SparseDir() const { return dir / "sparse"; }
  fs::path SparsePly() const { return dir / "sparse_points.ply"; }
  fs::path SparseGeoref() const { return dir / "sparse_points.georef.json"; }
  // Odometry alone (anchored at the first prior pose), for comparison.
  fs::path TrajectoryOdometry() const { return dir / "trajectory_odometry.csv"; }  // formats/trajectory.h
  // The DEM (seamap dem): COG, bands elevation_m, sigma_m, count, source; its
  // hillshade (COG and PNG preview) and traversability classes (COG).
  fs::path Dem() const { return dir / "dem.tif"; }
  fs::path DemHillshade() const { return dir / "dem_hillshade.tif"; }
  fs::path DemPreview() const { return dir / "dem_hillshade.png"; }
  fs::path Traversability() const { return dir / "traversability.tif"; }
  // The orthomosaic (seamap ortho): RGBA COG on the DEM's grid, and a PNG preview.
  fs::path Ortho() const { return dir / "ortho.tif"; }
  fs::path OrthoPreview() const { return dir / "ortho.png"; }
  // The terrain mesh (seamap mesh): binary PLY (vertex colour and sigma), its
  // georeferencing (CRS, WKT, offset) and the CRS as an ESRI .prj.
  fs::path Mesh() const { return dir / "mesh.ply"; }
  fs::path MeshGeoref() const { return dir / "mesh.georef.json"; }
  fs::path MeshPrj() const { return dir / "mesh.prj"; }
  // The textured mesh: OBJ and its materials (the finest tiles' atlases); a rendered preview.
  fs::path MeshObj() const { return dir / "mesh.obj"; }
  fs::path MeshMtl() const { return dir / "mesh.mtl"; }
  fs::path MeshPreview() const { return dir / "mesh_preview.png"; }
  // Levels of detail: tiles/L<level>/<i>_<j>.obj (+ .mtl, .png) listed in tiles/index.json.
  fs::path Tiles() const { return dir / "tiles"; }
  fs::path TilesIndex() const { return dir / "tiles" / "index.json"; }
  fs::path Report() const { return dir / "report.html"; }      // the QA report (seamap report)
  fs::path Manifest() const { return dir / "manifest.json"; }  // every product: CRS, size, checksum
};

// Ground truth written by `seamap simulate` (DIR/gt).
struct GroundTruthFiles {
  fs::path dir;
  fs::path Trajectory() const { return dir / "trajectory.csv"; }  // trajectory format, exact poses
  fs::path Dem() const { return dir / "dem.tif"; }                // true DEM, UTM GeoTIFF
  fs::path Info() const { return dir / "simulation.yaml"; }       // preset, seed, drift statistics
};

// A mission folder in the documented input format (../docs/mission-format.md):
// where the simulator writes each part. Readers follow the paths in mission.yaml.
struct MissionFiles {
  fs::path dir;
  fs::path Description() const { return dir / "mission.yaml"; }
  fs::path Calibration() const { return dir / "calib" / "stereo.yaml"; }
  fs::path Nav() const { return dir / "nav" / "nav.csv"; }
  fs::path Fixes() const { return dir / "nav" / "usbl.csv"; }
  fs::path RawDir() const { return dir / "nav" / "raw"; }
  fs::path ImagesDir() const { return dir / "images"; }
  fs::path ImageIndex() const { return dir / "images" / "index.csv"; }
};

class Workspace {
 public:
  explicit Workspace(fs::path root);

  const fs::path& root() const { return root_; }
  fs::path WorkDir() const { return root_ / "work"; }
  fs::path ProductsDir() const { return root_ / "products"; }
  fs::path StageDir(const std::string& stage) const { return WorkDir() / stage; }

  IngestFiles Ingest() const { return {StageDir("ingest")}; }
  ProductFiles Products() const { return {ProductsDir()}; }
  OdometryFiles Odometry() const { return {StageDir("odometry")}; }
  LoopsFiles Loops() const { return {StageDir("loops")}; }
  OptimizeFiles Optimize() const { return {StageDir("optimize")}; }
  DenseFiles Dense() const { return {StageDir("dense")}; }
  DemFiles Dem() const { return {StageDir("dem")}; }
  OrthoFiles Ortho() const { return {StageDir("ortho")}; }
  MeshFiles Mesh() const { return {StageDir("mesh")}; }

  // Per stage, the files it reads of earlier stages (XInputs: the workflow's
  // inputs and the manifest's) and the files it writes (XOutputs), per-chunk
  // and per-tile step files aside. The stage registry (pipeline/stages.h)
  // points at these; ingest reads the mission folder.
  std::vector<fs::path> IngestInputs() const { return {}; }
  // Every file `seamap ingest` writes (its work files and products).
  std::vector<fs::path> IngestOutputs() const;
  std::vector<fs::path> OdometryInputs() const;
  // Every file `seamap odometry` writes.
  std::vector<fs::path> OdometryOutputs() const {
    return {Odometry().Edges(), Odometry().Tracks(), Odometry().Manifest(), Products().TrajectoryOdometry()};
  }
  std::vector<fs::path> LoopsInputs() const;
  // Every file `seamap loops` writes.
  std::vector<fs::path> LoopsOutputs() const { return {Loops().Tracks(), Loops().Manifest(), Products().Loops()}; }
  std::vector<fs::path> OptimizeInputs() const;
  // Every file `seamap optimize` writes.
  std::vector<fs::path> OptimizeOutputs() const {
    return {Optimize().Poses(),
            Optimize().Rig(),
            Optimize().Manifest(),
            Products().TrajectoryCsv(),
            Products().TrajectoryGeojson(),
            Products().Graph(),
            Products().SparseDir() / "cameras.txt",
            Products().SparseDir() / "images.txt",
            Products().SparseDir() / "points3D.txt",
            Products().SparsePly(),
            Products().SparseGeoref()};
  }
  std::vector<fs::path> DenseInputs() const;
  // The file `seamap dense` (its merge) writes over the chunks'.
  std::vector<fs::path> DenseOutputs() const { return {Dense().Manifest()}; }
  // Every file `seamap dense --chunk K` writes.
  std::vector<fs::path> DenseChunkOutputs(int chunk) const { return {Dense().Cloud(chunk), Dense().CloudInfo(chunk)}; }
  // Besides the dense chunks' clouds and sidecars (the dense manifest lists them).
  std::vector<fs::path> DemInputs() const;
  // Every file `seamap dem` writes.
  std::vector<fs::path> DemOutputs() const {
    return {Dem().Manifest(), Products().Dem(), Products().DemHillshade(), Products().DemPreview(),
            Products().Traversability()};
  }
  std::vector<fs::path> OrthoInputs() const;
  // Every file `seamap ortho` writes.
  std::vector<fs::path> OrthoOutputs() const {
    return {Ortho().Manifest(), Products().Ortho(), Products().OrthoPreview()};
  }
  std::vector<fs::path> MeshInputs() const;
  // Every file `seamap mesh` writes.
  std::vector<fs::path> MeshOutputs() const {
    return {Mesh().Manifest(),    Products().Mesh(),    Products().MeshGeoref(),  Products().MeshPrj(),
            Products().MeshObj(), Products().MeshMtl(), Products().MeshPreview(), Products().TilesIndex()};
  }
  // Every other stage's outputs (it checksums every product).
  std::vector<fs::path> ReportInputs() const;
  // Every file `seamap report` writes.
  std::vector<fs::path> ReportOutputs() const { return {Products().Report(), Products().Manifest()}; }
  // The effective run configuration `seamap run` writes.
  fs::path RunConfig() const { return root_ / "run_config.yaml"; }

  // Creates OUT, OUT/work and OUT/products; throws IoError.
  void CreateDirectories() const;

 private:
  fs::path root_;
};

}  // namespace seamap
