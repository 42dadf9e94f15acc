#!/usr/bin/env bash
# The demo: installs what is missing, builds Release, simulates the small demo
# survey (once), runs every stage that exists and prints where the products are.
# Usage: scripts/demo.sh [DEMO_DIR]   (default: demo/ in the repository)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
demo="${1:-$root/demo}"
preset="${SEAMAP_DEMO_PRESET:-small}"
seed="${SEAMAP_DEMO_SEED:-1}"

"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
seamap="${BUILD_DIR:-$root/build}/seamap"

mission="$demo/mission"
info="$mission/gt/simulation.yaml"
# Simulate only when the survey is missing, was made with another preset/seed,
# or is older than the seamap binary.
if [ -f "$info" ] && grep -q "^preset: $preset$" "$info" && grep -q "^seed: $seed$" "$info" \
   && [ "$info" -nt "$seamap" ]; then
  echo "seamap demo: reusing the simulated $preset survey in $mission"
else
  "$seamap" simulate --preset "$preset" --seed "$seed" --out "$mission"
fi

out="$demo/out"
"$seamap" run "$mission" --out "$out"
"$seamap" -q evaluate --gt "$mission/gt" --products "$out/products" --output "$out/evaluation.json" >/dev/null

cat <<MSG

seamap demo done.
  mission (input, simulated):   $mission
  ground truth:                 $mission/gt   (trajectory.csv, dem.tif: true DEM, EPSG from gt/simulation.yaml)
  products:                     $out/products
    report.html                 the QA report: open it in a browser first
    manifest.json               every product with its CRS, size and checksum
    trajectory.csv              the optimised trajectory, one row per image pair (vehicle and left-camera pose, sigmas)
    trajectory.geojson          WGS84 track and points: drag into QGIS, or open in any GeoJSON viewer
    trajectory_navigation.*     the navigation's trajectory (before loop closure), for comparison
    loops.csv                   every loop-closure hypothesis tested, with its decision
    graph.g2o                   the pose graph of the left cameras (g2o_viewer)
    sparse/                     the sparse model in COLMAP's text format (colmap gui --import_path ...)
    sparse_points.ply           the bundle-adjusted points (UTM minus the offset in sparse_points.georef.json):
                                open in CloudCompare or MeshLab
    dem.tif                     the DEM (COG: elevation, sigma, count, source; EPSG embedded): QGIS
    dem_hillshade.tif, .png     its hillshade (COG) and a colour-relief preview
    traversability.tif          navigable (1) / obstacle (2) / unknown (0) classes
    ortho.tif, ortho.png        the orthomosaic (RGBA COG at the ground sampling distance) and its preview
    mesh.ply                    the terrain mesh (vertex colour and sigma; UTM minus the offset in mesh.georef.json,
                                CRS also in mesh.prj): open in MeshLab or CloudCompare
    mesh.obj, .mtl              the same mesh textured from the images, one material per tile (its atlas in
                                tiles/L0/): open mesh.obj in MeshLab
    mesh_preview.png            a rendered view of the textured mesh
    tiles/                      levels of detail for paging viewers (tiles/index.json)
  stage work files:             $out/work/ (dense clouds: work/dense/cloud_*.ply), job logs: $out/logs/, effective config: $out/run_config.yaml

The report:                    chromium $out/products/report.html   (or any browser)
Open the DEM in QGIS:           qgis $out/products/ortho.tif $out/products/dem.tif $out/products/trajectory.geojson
The mesh:                       meshlab $out/products/mesh.obj   (textured; or mesh.ply in CloudCompare)
Errors (JSON):                  cat $out/evaluation.json   (trajectory, DEM and mesh against the ground truth)
MSG
