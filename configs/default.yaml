# seamap run configuration: every option, its unit and its range. `seamap run
# --config FILE` applies a file of the same layout (any subset of the keys;
# unknown keys are errors) and `--set section.key=value` overrides one key.
# The effective configuration is written to OUT/run_config.yaml.

ingest:
  use_fixes: true             # use USBL/GPS fixes to correct dead reckoning (true/false)
  check_images: true          # open every image to check it exists, reads and has the calibrated size
  navigation: auto            # mission folders: auto (raw sensors when mission.yaml lists them,
                              # else the logged solution nav.csv), sensors or solution
  fix_gate_chi2: 11.83        # reject a fix whose squared Mahalanobis innovation exceeds this
                              # (chi-square, 2 dof, > 0; 11.83 = 0.9973, "3 sigma")
  max_gap_s: 5.0              # raw sensors: report gaps between samples longer than this (s, > 0)
  initial_sigma_h_m: 1.0      # 1-sigma horizontal error of a logged solution's start or of
                              # navigation.initial_position (m, > 0)
  acfr_sigma_h_m: 1.0         # ACFR layout: 1-sigma of imported positions (m, > 0)
  acfr_sigma_depth_m: 0.1     # ACFR layout: 1-sigma of imported depths (m, > 0)
  acfr_sigma_angle_rad: 0.01  # ACFR layout: 1-sigma of imported angles (rad, > 0)

odometry:
  features: klt               # klt (FAST corners tracked by KLT), orb or sift (descriptor matching)
  rescue_features: orb        # klt: a pair whose tracking fails or is weak (a fast turn) is matched
                              # again with these rotation-invariant descriptors: sift, orb or none
  rescue_below_fraction: 0.25 # ... weak: fewer inliers than this fraction of the previous pair's
                              # features (0..1; 0: failed edges only)
  objective: reprojection     # two-pair motion: reprojection (stereo bundle adjustment), ml3d (ML 3D
                              # registration of the triangulated points) or spbm (point-cloud back-mapping:
                              # far features for rotation, near for translation, iterated EKF) or
                              # multicam (the camera ring's monocular motions voted on; needs camera_ring)
  loss: huber                 # robust loss: huber, cauchy or none
  loss_scale: 2.0             # robust loss scale (sigmas, > 0)
  max_features: 1200          # features per image (>= 20)
  bucket_px: 48               # bucketing cell size (px, >= 8)
  per_bucket: 4               # features kept per bucketing cell (>= 1)
  fast_threshold: 15          # FAST corner threshold (grey levels, 1..255)
  min_disparity_px: 0.5       # smallest stereo disparity accepted (px, > 0)
  max_disparity_px: 256       # largest stereo disparity accepted (px, > min)
  sigma_px: 0.5               # 1-sigma of a feature position (px, > 0)
  disparity_offset_px: 0.0    # added to every measured disparity (px; a known rectification bias)
  estimate_disparity_offset: true  # reprojection: estimate the stereo pair's disparity offset along the sequence
  window_size: 6              # pairs in the sliding-window bundle adjustment (>= 2; 2: two-pair estimates only)
  window_max_points: 1000     # points in the sliding-window adjustment at most (>= 10)
  window_offset_sigma_px: 0.05  # prior on the disparity offset per window about the previous
                              # estimate (px, > 0; a slow random walk)
  ransac_iterations: 200      # RANSAC iterations at most (>= 10)
  inlier_chi2: 7.81           # Mahalanobis inlier gate of a 3D correspondence (chi-square 3 dof, > 0)
  min_inliers: 15             # an edge with fewer inliers fails (>= 3)
  use_navigation: true        # the navigation prior predicts each pair's motion for tracking, gates the
                              # edges and covers failed ones (false: vision alone)
  nav_sigma_m: 0.05           # 1-sigma of the navigation prior's relative translation (m, > 0)
  nav_sigma_fraction: 0.05    # ... plus this fraction of the step length (>= 0)
  nav_sigma_rad: 0.01         # 1-sigma of the prior's relative rotation per axis (rad, > 0)
  nav_gate_chi2: 22.46        # edges farther from the navigation prior are flagged inconsistent
                              # (chi-square 6 dof, > 0)

loops:
  min_overlap: 0.3            # footprint overlap (fraction of the smaller footprint) that counts, (0, 1]
  min_probability: 0.05       # test a pair when P(overlap >= min_overlap) is at least this, (0, 1]
  min_separation: 2           # pairs apart at least (2: every non-consecutive pair), >= 2
  max_hypotheses: 20000       # hypotheses verified per round at most, the most probable first (>= 1)
  max_rounds: 4               # rounds of optimise, hypothesise, verify at most ([1, 100]); stops
                              # earlier when a round accepts no new loop
  footprint_candidates: true  # candidates from the footprints' overlap probability (false:
                              # appearance only, for navigation too poor to trust)
  appearance: auto            # appearance-only candidates (bag of visual words): auto (missions
                              # without navigation or altitude), always or never
  vocabulary_words: 256       # visual words of the vocabulary (k-means), [16, 100000]
  appearance_candidates: 5    # most similar images per image to test (>= 1)
  appearance_min_similarity: 0.05  # cosine similarity of the tf-idf word vectors to test a pair, [0, 1]
  features: sift              # wide-baseline features: sift or orb
  max_features: 1500          # features per left image at most (>= 50)
  ratio: 0.8                  # Lowe's ratio test of descriptor matches, (0, 1)
  guided: true                # match a feature only within 3 sigma of where the graph's predicted
                              # relative pose puts it (true/false; small survey: recall 99.1 -> 100 %)
  min_inliers: 25             # registration inliers to accept a loop (>= 6)
  min_spread: 0.05            # inliers' bounding box over the image area to accept a loop, [0, 1]
  gate_chi2: 35.89            # chi-square gate of the measured vs predicted relative pose
                              # (6 dof, > 0; 35.89 = 0.99999: at 0.999 the medium survey lost 85
                              # true loops at 22.5-25, and no measured loop came above 35.9)
  sigma_px: 1.0               # wide-baseline feature position noise (px, > 0)
  refine: true                # refine each loop by KLT on corners from the coarse motion into the
                              # other pair's derotated image (true/false)
  refined_sigma_px: 0.3       # position noise of the refined (KLT) correspondences (px, > 0)
  track_points: 100           # each accepted loop's inlier points kept as tracks for the bundle
                              # adjustment (evenly through the inliers), [0, 100000]
  threads: 2                  # threads of feature extraction and matching, [1, 256]
  seed: 1                     # seed of RANSAC and of the overlap probability's samples

optimize:                     # the mission pose graph (also used inside the loops stage)
  dr_sigma_fraction: 0.02     # dead-reckoning increment: per-axis translation sigma per metre
                              # travelled, [0.001, 1]
  dr_sigma_floor_m: 0.005     # ... at least this (m, (0, 10])
  dr_heading_sigma_deg: 0.2   # dead-reckoning increment: rotation sigma per increment (deg, (0, 90])
  heading_sigma_floor_deg: 1  # absolute heading: white noise (deg, (0, 180]) on top of a compass
                              # bias shared by every pair (prior: the median heading sigma)
  attitude_sigma_floor_deg: 0.1  # absolute roll and pitch: sigma at least (deg, (0, 90])
  depth_sigma_floor_m: 0.01   # absolute depth: sigma at least (m, (0, 100])
  use_fixes: true             # the accepted USBL/GPS fixes as absolute horizontal positions
  dcs_phi: 12                 # dynamic covariance scaling of loop closures: chi-square (6 dof)
                              # above which a loop is scaled down, (0, 1e6]
  max_iterations: 100         # Levenberg-Marquardt iterations per reweighting round, [1, 10000]
  threads: 1                  # threads of the solver and the covariance recovery, [1, 256]
  bundle_adjustment: true     # bundle-adjust the feature tracks (their observations replace the
                              # odometry edges, the loops' points their loop edges)
  ba_sigma_px: 0.2            # bundle adjustment: pixel noise of a track observation (px, (0, 100])
  ba_huber_sigmas: 2          # bundle adjustment: Huber loss beyond this many sigmas, (0, 100]
  ba_outlier_chi2: 16.27      # bundle adjustment: observations beyond this chi-square (4 dof)
                              # after the first solve are dropped (> 0; 16.27 = 0.997)
  ba_solver: sparse_schur     # bundle adjustment: sparse_schur, or iterative_schur (Schur-Jacobi
                              # preconditioner) for large problems
  ba_loop_sigma_px: 0.6       # bundle adjustment: pixel noise of a loop point's observation (KLT
                              # across views; (0, 100]; small survey 1.06 mm at 0.3, 1.00 at 0.6 and 1.0)
  ba_min_loop_points: 10      # bundle adjustment: a loop's points that replace its edge (fewer:
                              # the edge stays, under DCS), [1, 100000]
  ba_refine_rig: false        # bundle adjustment: refine the rig's right-from-left rotation and
                              # baseline direction (its length holds the scale); for a rig whose
                              # calibration is in doubt: toe-in is weakly observable over a level
                              # seafloor (tiny survey: 0.1 deg off -> 0.01 deg)

dense:                        # dense stereo of every pair (after optimize)
  min_disparity: 0            # smallest disparity searched (px)
  num_disparities: 64         # disparities searched (px), a multiple of 16 in [16, 1024]
  block_size: 3               # matching window (px, odd, 1..11)
  mode: 3way                  # semi-global paths: sgbm (5), hh (8) or 3way
  p1: 8                       # smoothness penalty of 1 px jumps per channel and window pixel, > 0
  p2: 32                      # smoothness penalty of larger jumps per channel and window pixel, > p1
  uniqueness: 30              # margin (%) of the best matching cost over the second best, [0, 100]
  lr_check: sgbm              # left-right consistency: sgbm (SGBM's own check in its one pass, whole
                              # px) or full (a second pass on the mirrored pair, subpixel: twice the
                              # time; Middlebury cones bad-2 1.69 -> 1.26 %, density 95.1 -> 92.7 %)
  lr_max_diff_px: 1           # left-right disagreement allowed (px, > 0; sgbm rounds it up)
  speckle_window: 400         # connected regions smaller than this are removed (px; 0: off)
  speckle_range_px: 1         # disparity variation within a connected region (px), > 0
  fill_gaps_px: 0             # row gaps up to this wide take the smaller disparity at their ends (px; 0: off)
  subpixel_iterations: 1      # Lucas-Kanade subpixel refinement of each disparity (0..20; 0: SGBM's
                              # parabola only; tiny survey DEM: RMS 16.6 -> 12.5 mm, 2 and 3
                              # iterations 13.7 and 15.0 mm)
  subpixel_window: 11         # subpixel refinement window (px, odd, 3..21)
  preset: seamap              # seamap (these options) or opencv (OpenCV's stereo_match settings)
  min_range_m: 0.3            # points nearer the left camera are dropped (m, > 0)
  max_range_m: 30             # points farther from the left camera are dropped (m, > min_range_m)
  disparity_sigma_floor_px: 0.05  # added in quadrature to the refinement's disparity sigma (px, > 0)
  disparity_sigma_px: 0.25    # disparity 1-sigma without subpixel refinement (px, > 0)
  border_px: 4                # rectified image margin without points (px, >= 0)
  voxel_gsd: 2                # PCL thinning: one point per voxel of this many ground sampling
                              # distances (>= 0; 0: every matched pixel)
  outlier_neighbours: 0       # PCL statistical outlier removal: neighbours (0: off, else >= 2; small
                              # survey: 8 costs 3x the time for 2 % lower DEM RMS)
  outlier_sigma: 3            # ... standard deviations above the mean neighbour distance (> 0)
  chunk_pairs: 50             # pairs per chunk: one cloud file and one workflow job each (>= 1)
  threads: 0                  # pairs matched in parallel (0: all cores)

dem:                          # the DEM, hillshade and traversability (after dense)
  cell_size_m: 0              # grid cell (m, >= 0; 0: cell_gsd times the median ground sampling distance)
  cell_gsd: 3                 # cell in ground sampling distances when cell_size_m is 0 (> 0)
  estimator: weighted         # per-cell elevation: weighted (1/sigma^2), median, mean, min or max
  min_points: 3               # points a cell needs (>= 1)
  sources: stereo             # elevation sources by priority, comma-separated: stereo (the dense
                              # clouds), PATH@SIGMA_M (PLY/XYZ clouds in the mission's UTM CRS,
                              # GeoTIFF DEMs in any CRS; SIGMA_M their 1-sigma in metres)
  fusion: priority            # priority (the first source valid in a cell wins) or weighted
                              # (inverse-variance mean of the valid sources)
  median_filter_cells: 0      # salt-and-pepper: a cell more than 3 sigma from its window's median
                              # takes the median (0: off, else odd 3..9)
  fill_holes_cells: 0         # fill holes up to this many cells across from their rim (0: off, <= 100)
  tile_cells: 1024            # tile edge (cells, 64..8192): one workflow job per tile (seamap run);
                              # memory is bounded by one tile with its halo
  buffer_mb: 1024             # points a bin job holds in memory between appends to its tiles' files
                              # (MB, 16..65536; 20 bytes a point; one bin job per dense chunk)
  max_slope_deg: 20           # traversability: steeper cells are obstacles (deg, (0, 90))
  max_roughness_m: 0.05       # traversability: rougher cells (residual RMS to the window's plane)
                              # are obstacles (m, > 0)
  window_cells: 5             # traversability: slope and roughness window (cells, odd 3..31)
  preview_px: 2048            # longer side of the PNG preview (px, >= 64)

ortho:                        # the orthomosaic (after dem)
  oversample: 3               # output cells per DEM cell along each axis (1..8; 3: the ground sampling
                              # distance, the DEM cell being 3 of them by default)
  views: 3                    # images blended per cell, the best first (1..16)
  nadir_power: 8              # view weight: cos(off-nadir angle) to this power (>= 0), times the
                              # image's sharpness (Laplacian), 1/range^2 and the border feathering
  feather: 0.15               # weights ramp up from the image border over this fraction of its size ((0, 0.5])
  colour_correction: none     # none, or attenuation: each channel times exp(beta * (range - median
                              # range)), beta fitted to log intensity against range over the survey
  tile_cells: 1024            # tile edge (output cells, 64..8192)
  cache_images: 128           # decoded images kept in memory (>= 4)
  preview_px: 2048            # longer side of the PNG preview (px, >= 64)

mesh:                         # the terrain mesh (after dem and ortho): PLY, textured OBJ, preview
  surface: dem                # dem (the DEM's grid mesh, decimated: a height field) or points (PCL
                              # Poisson surface of the dense clouds, tile by tile, trimmed: full 3-D,
                              # for overhangs and steep structure)
  points_voxel_m: 0           # surface points: one point per voxel (m, >= 0; 0: the DEM's cell)
  points_trim_m: 0            # surface points: faces with a corner farther than this from every
                              # point are dropped (m, >= 0; 0: twice the voxel)
  poisson_depth: 0            # surface points: Poisson octree depth (0: from the voxel and the tile;
                              # 5..14)
  max_error_m: 0              # decimation bound: distance of any full-resolution vertex from the mesh
                              # (m, >= 0; 0: max_error_sigma times the DEM's median sigma)
  max_error_sigma: 1.5        # the bound in DEM median sigmas when max_error_m is 0 (> 0; small
                              # survey: 1 -> 6.1x fewer faces than the grid, RMS 8.3 mm; 1.5 ->
                              # 10.2x, 9.1 mm; 2 -> 15.1x, 9.8 mm)
  max_normal_change_deg: 60   # a collapse may turn a face's normal by at most this (deg, (0, 180])
  tile_cells: 512             # build tile edge (DEM cells, 16..8192; rounded up to lod_tile_cells
                              # times a power of two): the grid (or the points' Poisson surface)
                              # is built and decimated a tile at a time, one workflow job each
                              # (seamap run); memory is bounded by four such tiles
  threads: 0                  # tiles decimated and views textured in parallel (0: all cores; the
                              # mesh is the same)
  texel_scale: 1              # texels per image pixel at most ((0, 1]; smaller when a tile's charts
                              # would not fit its atlas)
  atlas_max_px: 4096          # longest side of a tile's texture atlas (px, 256..16384; one atlas per
                              # tile of the finest level of detail; small survey: 2048 x 1084 at most,
                              # at 1 texel per pixel)
  view_smoothness: 1          # label smoothing: cost of a neighbour textured from another view, against
                              # -log(score ratio) (>= 0; 0: every face its best view, more charts)
  level_seams: true           # level colours at chart seams: a gain per chart, then per-vertex blending
  colour_correction: ortho    # ortho (the orthomosaic's fitted underwater attenuation) or none
  preview_px: 1600            # width of the rendered preview PNG (px, 64..8192)
  lod_tile_cells: 256         # levels of detail (products/tiles/): the finest level's tile edge (DEM
                              # cells, 16..8192), also the texture's tile; each coarser level doubles
                              # it and the geometric error

report:                       # the QA report (products/report.html) and manifest
  reference_dem: ""           # reference elevation (GeoTIFF, any CRS; "": none): the report maps the
                              # DEM's difference to it (e.g. a multibeam survey of the same site)

resources:                    # per job; threads locally, the request on a cluster
  ingest_cores: 1             # cores (>= 1)
  ingest_mem_mb: 2000         # memory (MB, >= 100)
  ingest_time_min: 30         # wall-time limit (minutes, >= 1)
  odometry_cores: 2           # cores (>= 1)
  odometry_mem_mb: 4000       # memory (MB, >= 100)
  odometry_time_min: 120      # wall-time limit (minutes, >= 1)
  loops_cores: 2              # cores (>= 1)
  loops_mem_mb: 4000          # memory (MB, >= 100)
  loops_time_min: 240         # wall-time limit (minutes, >= 1)
  optimize_cores: 1           # cores (>= 1; optimize.threads uses them)
  optimize_mem_mb: 4000       # memory (MB, >= 100)
  optimize_time_min: 120      # wall-time limit (minutes, >= 1)
  dense_cores: 2              # cores of each dense chunk job (>= 1; dense.threads uses them)
  dense_mem_mb: 4000          # memory (MB, >= 100)
  dense_time_min: 120         # wall-time limit (minutes, >= 1)
  dem_mem_mb: 4000            # memory of each dem job: bin, tile, merge (MB, >= 100; bounded by
                              # dem.buffer_mb and dem.tile_cells)
  dem_time_min: 120           # wall-time limit of each dem job (minutes, >= 1)
  ortho_mem_mb: 4000          # memory (MB, >= 100; a tile and the image cache)
  ortho_time_min: 120         # wall-time limit (minutes, >= 1)
  mesh_cores: 2               # cores of the mesh merge job and of each surface-points build tile job
                              # (>= 1; a DEM-surface build tile job uses one)
  mesh_mem_mb: 4000           # memory of each mesh job (MB, >= 100; four build tiles, not the
                              # survey; measured peaks, seamap mesh alone: small survey 373 MB,
                              # medium 440 MB; surface points, small survey, 2 threads: 2.0 GB)
  mesh_time_min: 120          # wall-time limit (minutes, >= 1)

cluster:
  retries: 2                  # resubmissions of a failed job before the run fails, [0, 10]
  latency_wait_s: 10          # wait for outputs to appear on a shared file system (s, [0, 600])
  max_jobs: 50                # jobs submitted at once (>= 1)
