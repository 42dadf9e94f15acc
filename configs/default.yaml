# seamap run configuration: every option with its default, unit and range (written by
# `seamap config --defaults`; do not edit: the option tables in the source are the truth).
# `seamap run --config FILE` applies a file of the same layout (any subset of the keys;
# unknown keys are errors) and `--set section.key=value` overrides one key. The effective
# configuration is written to OUT/run_config.yaml.

ingest:                       # reading a survey: pose priors, image list, rig and origin
  use_fixes: true             # use the USBL/GPS fixes to correct dead reckoning (false: pure
                              # dead-reckoned priors)
  check_images: true          # decode every image whole: it exists, is not truncated or corrupted,
                              # has 8- or 16-bit pixels of the calibrated size, and a pair's right
                              # image is not its left one
  on_bad_image: skip          # a pair with a bad image (missing, unreadable, truncated, of the
                              # wrong size, blank, saturated, or not matching its partner): skip the
                              # pair (listed in work/ingest/skipped_images.json and the report,
                              # bridged by the navigation) or stop ingest (`seamap ingest --strict`)
                              # (skip or fail)
  max_skipped_images: 0.1     # on_bad_image skip: more pairs skipped than this fraction stops
                              # ingest (damage that widespread is a wrong calibration, index or
                              # camera, not a damaged dive) (in [0, 1])
  blank_contrast: 0.02        # an image whose 1st to 99th percentile spread is below this fraction
                              # of full scale is blank (a failed strobe, a lens cap) (in [0, 1])
  saturated_fraction: 0.5     # an image with more than this fraction of its pixels at full scale is
                              # saturated (in [0, 1])
  min_epipolar_fraction: 0.3  # a pair whose corners, tracked from the left image into the right,
                              # lie on their epipolar lines less often than this does not match (0:
                              # no epipolar check) (in [0, 1])
  epipolar_tolerance_px: 3.0  # distance from its epipolar line (rectified rows) within which a
                              # tracked corner matches (px; > 0)
  max_range_ratio: 1.5        # the stereo ranges of the epipolar check's corners (median over the
                              # survey) against the ranges that the navigation's altitude predicts
                              # for a flat seafloor: a ratio beyond this factor either way stops
                              # ingest (a baseline or focal length in another unit); no verdict
                              # without altitude (>= 1)
  on_bad_record: skip         # a damaged navigation record (unparseable, not finite, outside its
                              # physical range, time not after the previous one's, a position jump):
                              # skip it (listed in nav_diagnostics.json and the report; a log left
                              # unable to carry the solution is still an error) or stop ingest
                              # (`seamap ingest --strict`) (skip or fail)
  max_bad_records: 0.1        # on_bad_record skip: a log with more damaged records than this
                              # fraction stops ingest (it is of another format or unit, not damaged;
                              # logs of 20 records or more; DVL dropouts and NMEA before the first
                              # date do not count) (in [0, 1])
  max_speed_mps: 20.0         # logged solution (nav.csv): a position further from the last good one
                              # than this speed allows is a jump (m/s; > 0)
  threads: 0                  # images decoded in parallel (0: all cores) (>= 0)
  outside_root: ""            # mission folder layout: a folder outside the mission whose files
                              # mission.yaml and the image index may also name (images on another
                              # disk, say); empty: only files inside the mission folder, symlinks
                              # resolved
  navigation: auto            # the navigation of a mission folder: auto (the raw sensors when
                              # mission.yaml lists them, else the logged solution nav.csv), sensors
                              # or solution (auto, sensors or solution)
  fix_gate_chi2: 11.83        # reject a fix whose squared Mahalanobis distance from the filter's
                              # prediction exceeds this (chi-square, 2 dof; 11.83 = 0.9973, "3
                              # sigma") (> 0)
  max_gap_s: 5.0              # raw sensors: report gaps between samples longer than this (s; > 0)
  initial_sigma_h_m: 1.0      # 1-sigma horizontal error of the start of a logged dead-reckoned
                              # solution or of navigation.initial_position (m; > 0)
  acfr_sigma_h_m: 1.0         # ACFR layout: 1-sigma of the imported SLAM positions (m; > 0)
  acfr_sigma_depth_m: 0.1     # ACFR layout: 1-sigma of the imported SLAM depths (m; > 0)
  acfr_sigma_angle_rad: 0.01  # ACFR layout: 1-sigma of the imported SLAM angles (rad; > 0)

odometry:                     # stereo odometry of consecutive pairs (after ingest)
  features: klt               # feature front end: klt (FAST corners tracked by KLT), orb or sift
                              # (descriptor matching) (klt, orb or sift)
  rescue_features: orb        # klt: a pair whose tracking fails or is weak (a fast turn) is matched
                              # again with these rotation-invariant descriptors (none: not matched
                              # again) (sift, orb or none)
  rescue_below_fraction: 0.25 # klt: a pair whose edge has fewer inliers than this fraction of the
                              # previous pair's features (those there were to track) is matched
                              # again with rescue_features (0: failed edges only) (in [0, 1])
  objective: reprojection     # two-pair motion: reprojection (two-pair stereo bundle adjustment),
                              # ml3d (ML 3D registration of the triangulated points), spbm
                              # (point-cloud back-mapping: far features for rotation, near for
                              # translation, iterated EKF) or multicam (the camera ring's monocular
                              # motions voted on, scale from the stereo pair; needs camera_ring)
                              # (reprojection, ml3d, spbm or multicam)
  loss: huber                 # robust loss (huber, cauchy or none)
  loss_scale: 2.0             # robust loss scale (sigmas; > 0)
  max_features: 1200          # features per image (>= 20)
  bucket_px: 48               # bucketing cell size (px; >= 8)
  per_bucket: 4               # features kept per bucketing cell (>= 1)
  fast_threshold: 15          # FAST corner threshold (grey levels; 1..255)
  min_disparity_px: 0.5       # smallest stereo disparity accepted (px; > 0)
  max_disparity_px: 256.0     # largest stereo disparity accepted, above min_disparity_px (px; > 0)
  sigma_px: 0.5               # 1-sigma of a feature position (px; > 0)
  disparity_offset_px: 0.0    # added to every measured disparity (a known rectification bias) (px)
  estimate_disparity_offset: true # reprojection objective: estimate the stereo pair's disparity offset
                              # with each motion and apply the running estimate to later
                              # triangulations
  window_size: 6              # pairs in the sliding-window bundle adjustment (2: the two-pair
                              # estimates only) (>= 2)
  window_max_points: 1000     # points in the sliding-window adjustment at most (>= 10)
  window_offset_sigma_px: 0.05 # prior on the disparity offset per window about the previous window's
                              # estimate (a slow random walk) (px; > 0)
  ransac_iterations: 200      # RANSAC iterations at most (>= 10)
  inlier_chi2: 7.81           # Mahalanobis inlier gate of a 3D correspondence (chi-square, 3 dof)
                              # (> 0)
  min_inliers: 15             # an edge with fewer inliers fails (>= 3)
  use_navigation: true        # the navigation prior's motion (when the mission has one) predicts
                              # each pair's motion for tracking, gates the edges and covers failed
                              # ones; false: vision alone (constant velocity predicts, failed steps
                              # repeat the previous one)
  nav_sigma_m: 0.05           # consistency with the navigation prior's motion: 1-sigma of its
                              # relative translation, plus nav_sigma_fraction of the step length (m;
                              # > 0)
  nav_sigma_fraction: 0.05    # the fraction of the step length added to nav_sigma_m (>= 0)
  nav_sigma_rad: 0.01         # 1-sigma of the navigation prior's relative rotation per axis (rad; >
                              # 0)
  nav_gate_chi2: 22.46        # edges farther from the navigation prior's motion are flagged
                              # inconsistent (chi-square, 6 dof) (> 0)

loops:                        # loop closures (after odometry): hypotheses from the pose
                              # uncertainty, verified by stereo matching
  min_overlap: 0.3            # footprint overlap (fraction of the smaller footprint) that counts as
                              # overlapping (in (0, 1])
  min_probability: 0.05       # test a pair when its probability of overlapping, P(overlap >=
                              # min_overlap), is at least this (from the joint distribution of the
                              # two poses) (in (0, 1])
  min_separation: 2           # pairs apart at least (2: every non-consecutive pair) (>= 2)
  max_hypotheses: 20000       # hypotheses verified per round at most, the most probable first (>=
                              # 1)
  max_rounds: 4               # rounds of optimise, hypothesise and verify at most; stops earlier
                              # when a round accepts no new loop (1..100)
  appearance: auto            # appearance-only candidates (a bag of visual words over the features:
                              # OpenCV's k-means vocabulary, tf-idf weighted, cosine similarity):
                              # auto (for missions without navigation or altitude), always or never
                              # (auto, always or never)
  footprint_candidates: true  # candidates from the footprints' overlap probability (false:
                              # appearance only, for navigation too poor to trust)
  vocabulary_words: 256       # visual words of the vocabulary (k-means) (16..100000)
  appearance_candidates: 5    # most similar images per image to test (>= 1)
  appearance_min_similarity: 0.05 # cosine similarity of the tf-idf word vectors to test a pair (in [0,
                              # 1])
  features: sift              # wide-baseline features (sift or orb)
  max_features: 1500          # features per left image at most (>= 50)
  ratio: 0.8                  # Lowe's ratio test of descriptor matches (in (0, 1))
  guided: true                # guided matching: a feature's match is sought only within 3 sigma of
                              # where the graph's predicted relative pose puts it, the ratio test
                              # among those (small survey: recall 99.1 -> 100 %)
  min_inliers: 25             # registration inliers to accept a loop (>= 6)
  min_spread: 0.05            # inliers' bounding box over the image area to accept a loop (in [0,
                              # 1])
  gate_chi2: 35.89            # chi-square gate of the measured vs predicted relative pose (6 dof;
                              # 35.89 = 0.99999: at 0.999 the medium survey lost 85 true loops at
                              # 22.5-25, and no measured loop came above 35.9) (> 0)
  sigma_px: 1.0               # wide-baseline feature position noise (px; > 0)
  refine: true                # refine each loop: corners tracked by KLT from the coarse
                              # (wide-baseline) motion into the other pair's derotated image, and
                              # the motion estimated again from them
  refined_sigma_px: 0.3       # position noise of the refined (KLT) correspondences (px; > 0)
  track_points: 100           # each accepted loop's inlier points kept as tracks for the bundle
                              # adjustment (evenly through the inliers) (0..100000)
  threads: 2                  # threads of feature extraction and matching (1..256)
  seed: 1                     # seed of RANSAC and of the overlap probability's samples

optimize:                     # the mission pose graph (also used inside the loops stage)
  dr_sigma_fraction: 0.02     # dead-reckoning increment between consecutive pairs: per-axis
                              # translation sigma per metre travelled (in [0.001, 1])
  dr_sigma_floor_m: 0.005     # dead-reckoning increment: translation sigma at least (m; in (0, 10])
  dr_heading_sigma_deg: 0.2   # dead-reckoning increment: rotation (heading change) sigma per
                              # increment (deg; in (0, 90])
  heading_sigma_floor_deg: 1.0 # absolute heading from the navigation: white noise on top of a
                              # compass bias shared by every pair (prior: the navigation's median
                              # heading sigma) (deg; in (0, 180])
  attitude_sigma_floor_deg: 0.1 # absolute roll and pitch from the navigation: sigma at least (deg; in
                              # (0, 90])
  depth_sigma_floor_m: 0.01   # absolute depth from the navigation: sigma at least (m; in (0, 100])
  use_fixes: true             # the accepted USBL/GPS fixes as absolute horizontal positions
  dcs_phi: 12.0               # dynamic covariance scaling of loop closures: chi-square (6 dof)
                              # above which a loop is scaled down (by s^2, s = 2 phi / (phi + chi2))
                              # (in (0, 1000000])
  max_iterations: 100         # Levenberg-Marquardt iterations per reweighting round (1..10000)
  threads: 1                  # threads of the solver and of the covariance recovery (1..256)
  bundle_adjustment: true     # bundle-adjust the feature tracks: their stereo observations (and a
                              # 3D point per track) replace the odometry edges, the loops' inlier
                              # points their loop edges; the points are eliminated first (Schur
                              # complement)
  ba_sigma_px: 0.2            # bundle adjustment: pixel noise of a track observation (px; in (0,
                              # 100])
  ba_huber_sigmas: 2.0        # bundle adjustment: Huber loss beyond this many sigmas (in (0, 100])
  ba_outlier_chi2: 16.27      # bundle adjustment: observations beyond this chi-square (4 dof) after
                              # the first solve are dropped (16.27 = 0.997) (> 0)
  ba_solver: sparse_schur     # bundle adjustment: sparse_schur, or iterative_schur (Schur-Jacobi
                              # preconditioner) for large problems (sparse_schur or iterative_schur)
  ba_loop_sigma_px: 0.6       # bundle adjustment: pixel noise of a loop point's observation (the
                              # loops' KLT across views; small survey 1.06 mm at 0.3, 1.00 at 0.6
                              # and 1.0) (px; in (0, 100])
  ba_min_loop_points: 10      # bundle adjustment: a loop's inlier points that replace its edge
                              # (fewer: the edge stays, under DCS) (1..100000)
  ba_refine_rig: false        # bundle adjustment: refine the rig's right-from-left rotation and
                              # baseline direction (its length stays: it holds the scale); for a rig
                              # whose calibration is in doubt: toe-in is weakly observable over a
                              # level seafloor (tiny survey: 0.1 deg off -> 0.01 deg)

dense:                        # dense stereo of every pair (after optimize)
  min_range_m: 0.3            # points nearer the left camera are dropped (m; > 0)
  max_range_m: 30.0           # points farther from the left camera are dropped; above min_range_m
                              # (m; > 0)
  disparity_sigma_floor_px: 0.05 # added in quadrature to the subpixel refinement's disparity 1-sigma
                              # (its window's residual over its gradient energy) (px; > 0)
  disparity_sigma_px: 0.25    # disparity 1-sigma without subpixel refinement (px; > 0)
  border_px: 4                # rectified image margin without points (px; >= 0)
  voxel_gsd: 2.0              # PCL thinning: one point per voxel of this many ground sampling
                              # distances of the pair (median range / focal length; 0: off, every
                              # matched pixel) (>= 0)
  outlier_neighbours: 0       # PCL statistical outlier removal: neighbours (small survey: 8 costs
                              # 3x the time for 2 % lower DEM RMS) (0 (off) or >= 2)
  outlier_sigma: 3.0          # statistical outlier removal: a point whose mean neighbour distance
                              # exceeds the cloud's mean by this many standard deviations is removed
                              # (> 0)
  chunk_pairs: 50             # pairs per chunk: one cloud file and one workflow job each (>= 1)
  threads: 0                  # pairs matched in parallel (0: all cores) (>= 0)
  min_disparity: 0            # smallest disparity searched (px)
  num_disparities: 64         # disparities searched, a multiple of 16 (px; 16..1024)
  block_size: 3               # matching window (px; odd in 1..11)
  mode: 3way                  # semi-global paths: sgbm (5), hh (8) or 3way (sgbm, hh or 3way)
  p1: 8.0                     # smoothness penalty of 1 px jumps per channel and window pixel (P1 =
                              # p1 * cn * block^2) (> 0)
  p2: 32.0                    # smoothness penalty of larger jumps per channel and window pixel,
                              # above p1 (> 0)
  uniqueness: 30              # margin of the best matching cost over the second best (%; 0..100)
  lr_check: sgbm              # left-right consistency: sgbm (SGBM's own check in its one pass: the
                              # right view's disparities from the same costs, whole px,
                              # lr_max_diff_px rounded up and at least 1) or full (a second SGBM
                              # pass on the mirrored pair, subpixel: twice the time; Middlebury
                              # cones bad-2 1.69 -> 1.26 %, density 95.1 -> 92.7 %) (sgbm or full)
  lr_max_diff_px: 1.0         # left-right disagreement allowed (sgbm rounds it up) (px; > 0)
  speckle_window: 400         # connected regions smaller than this are removed (0: off) (px; >= 0)
  speckle_range_px: 1.0       # disparity variation within a connected region (px; > 0)
  fill_gaps_px: 0             # row gaps up to this wide (after the checks) take the smaller
                              # disparity at their ends, the background's as an occlusion's would be
                              # (0: off) (px; >= 0)
  subpixel_iterations: 1      # Lucas-Kanade subpixel refinement iterations of each disparity along
                              # the row, brightness offset removed; a disparity moved more than 1 px
                              # from SGBM's is dropped (0: SGBM's parabola fit only; more iterations
                              # add noise, each pixel following its window's mean; tiny survey DEM:
                              # RMS 16.6 -> 12.5 mm, 2 and 3 iterations 13.7 and 15.0 mm) (0..20)
  subpixel_window: 11         # subpixel refinement window (px; odd in 3..21)
  preset: seamap              # seamap (these options) or opencv (OpenCV's StereoSGBM as its
                              # stereo_match sample sets it: block 3, P1 8 cn 9, P2 32 cn 9,
                              # pre-filter cap 63, uniqueness 10, speckle 100 / 32 px, disp12MaxDiff
                              # 1, 5 paths; the benchmarks' reference) (seamap or opencv)

dem:                          # the DEM, hillshade and traversability (after dense)
  cell_size_m: 0.0            # grid cell (0: cell_gsd times the median ground sampling distance)
                              # (m; >= 0)
  cell_gsd: 3.0               # cell in ground sampling distances when cell_size_m is 0 (> 0)
  estimator: weighted         # per-cell elevation: weighted (mean weighted by 1/sigma^2), median
                              # (the rover paper's), mean, min or max (weighted, median, mean, min
                              # or max)
  min_points: 3               # points a cell needs (>= 1)
  sources: stereo             # elevation sources by priority, comma-separated: stereo (the dense
                              # clouds), PATH@SIGMA_M (PLY/XYZ clouds in the mission's UTM CRS,
                              # GeoTIFF DEMs in any CRS GDAL can reproject from; SIGMA_M their
                              # 1-sigma in metres)
  fusion: priority            # how sources combine per cell: priority (the first source valid in a
                              # cell wins) or weighted (inverse-variance mean of the valid sources)
                              # (priority or weighted)
  median_filter_cells: 0      # salt-and-pepper: a cell more than 3 sigma from its window's median
                              # takes the median (cells; 0 (off) or odd in 3..9)
  fill_holes_cells: 0         # fill holes up to this many cells across from their rim (0: off)
                              # (cells; 0..100)
  tile_cells: 1024            # tile edge: one workflow job per tile (seamap run); memory is bounded
                              # by one tile with its halo (cells; 64..8192)
  buffer_mb: 1024             # points a bin job holds in memory between appends to its tiles' files
                              # (20 bytes a point; one bin job per dense chunk) (MB; 16..65536)
  max_slope_deg: 20.0         # traversability (1 navigable, 2 obstacle, 0 unknown): steeper cells
                              # are obstacles (deg; in (0, 90))
  max_roughness_m: 0.05       # traversability: rougher cells (residual RMS to the window's plane)
                              # are obstacles (m; > 0)
  window_cells: 5             # traversability: slope and roughness window (cells; odd in 3..31)
  preview_px: 2048            # longer side of the PNG preview (px; >= 64)

ortho:                        # the orthomosaic (after dem)
  oversample: 3               # output cells per DEM cell along each axis (3: the ground sampling
                              # distance, the DEM cell being 3 of them by default) (1..8)
  views: 3                    # images blended per cell, the best first (1..16)
  nadir_power: 8.0            # view weight: cos(off-nadir angle) to this power, times the image's
                              # sharpness (Laplacian), 1/range^2 and the border feathering (>= 0)
  feather: 0.15               # weights ramp up from 0 at the image border over this fraction of its
                              # size, so that seams blend (in (0, 0.5])
  colour_correction: none     # underwater colour correction: none, or attenuation (each channel
                              # times exp(beta_c * (range - median range)), beta_c fitted to log
                              # intensity against range over the survey's samples: light lost over
                              # the water path) (none or attenuation)
  tile_cells: 1024            # tile edge in output cells: memory is bounded by a tile and the image
                              # cache (cells; 64..8192)
  cache_images: 128           # decoded images kept in memory (>= 4)
  preview_px: 2048            # longer side of the PNG preview (px; >= 64)

mesh:                         # the terrain mesh (after dem and ortho): PLY, textured OBJ, preview
  surface: dem                # dem (the DEM's grid mesh, decimated: a height field) or points
                              # (PCL's Poisson reconstruction of the dense clouds, tile by tile,
                              # trimmed to where points are: full 3-D, for overhangs and steep
                              # structure) (dem or points)
  points_voxel_m: 0.0         # surface points: the clouds thinned to one point per voxel (0: the
                              # DEM's cell) (m; >= 0)
  points_trim_m: 0.0          # surface points: faces with a corner farther than this from every
                              # point are dropped (0: twice the voxel) (m; >= 0)
  poisson_depth: 0            # surface points: Poisson octree depth (0 (from the voxel and the
                              # tile) or 5..14)
  max_error_m: 0.0            # decimation bound: distance of any full-resolution vertex from the
                              # mesh (0: max_error_sigma times the DEM's median sigma) (m; >= 0)
  max_error_sigma: 1.5        # the bound in DEM median sigmas when max_error_m is 0 (small survey:
                              # 1 -> 6.1x fewer faces than the grid, mesh RMS 8.3 mm; 1.5 -> 10.2x,
                              # 9.1 mm; 2 -> 15.1x, 9.8 mm) (> 0)
  max_normal_change_deg: 60.0 # a collapse may turn a face's normal by at most this (deg; in (0,
                              # 180])
  tile_cells: 512             # build tile edge in DEM cells, rounded up to lod_tile_cells times a
                              # power of two: the grid (or the points' Poisson surface) is built and
                              # decimated a tile at a time, one workflow job each (seamap run);
                              # memory is bounded by four such tiles (cells; 16..8192)
  threads: 0                  # tiles decimated and views textured in parallel (0: all cores; the
                              # mesh is the same) (>= 0)
  texel_scale: 1.0            # texels per image pixel at most; smaller when a tile's charts would
                              # not fit its atlas (in (0, 1])
  atlas_max_px: 4096          # longest side of a tile's texture atlas: each face from its best
                              # unoccluded view, charts packed into one atlas per tile of the finest
                              # level of detail (small survey: 2048 x 1084 at most, at 1 texel per
                              # pixel) (px; 256..16384)
  view_smoothness: 1.0        # label smoothing: cost of a neighbour textured from another view,
                              # against -log(score ratio): fewer, larger charts (0: every face its
                              # best view, more charts) (>= 0)
  level_seams: true           # level colours at chart seams: a gain per chart, then per-vertex
                              # blending
  colour_correction: ortho    # ortho (the orthomosaic's fitted underwater attenuation, from
                              # work/ortho/manifest.json) or none (ortho or none)
  preview_px: 1600            # width of the rendered preview PNG (px; 64..8192)
  lod_tile_cells: 256         # levels of detail (products/tiles/): the finest level's tile edge in
                              # DEM cells, also the texture's tile; each coarser level doubles it
                              # and the geometric error (cells; 16..8192)

report:                       # the QA report (products/report.html) and manifest
  reference_dem: ""           # reference elevation (GeoTIFF, any CRS; empty: none): the report maps
                              # the DEM's difference to it and gives its statistics (e.g. a
                              # multibeam survey of the same site)

resources:                    # per job; threads locally, the request on a cluster
  ingest:
    cores: 2                  # cores of each ingest job (>= 1)
    mem_mb: 4000              # memory of each ingest job: the survey's navigation and image list
                              # (its images decoded on the cores) (MB; >= 100)
    time_min: 30              # wall-time limit of each ingest job (minutes; >= 1)
  odometry:
    cores: 2                  # cores of each odometry job (>= 1)
    mem_mb: 4000              # memory of each odometry job: two pairs, their features and the
                              # sliding window (MB; >= 100)
    time_min: 120             # wall-time limit of each odometry job (minutes; >= 1)
  loops:
    cores: 2                  # cores of each loops job (>= 1)
    mem_mb: 4000              # memory of each loops job: the features of the pairs under test (MB;
                              # >= 100)
    time_min: 240             # wall-time limit of each loops job (minutes; >= 1)
  optimize:
    cores: 1                  # cores of each optimize job (>= 1)
    mem_mb: 4000              # memory of each optimize job: the graph and its bundle adjustment
                              # (optimize.threads uses the cores) (MB; >= 100)
    time_min: 120             # wall-time limit of each optimize job (minutes; >= 1)
  dense:
    cores: 2                  # cores of each dense job (>= 1)
    mem_mb: 4000              # memory of each dense job: a chunk's pairs, dense.threads of them at
                              # once (MB; >= 100)
    time_min: 120             # wall-time limit of each dense job (minutes; >= 1)
  dem:
    mem_mb: 4000              # memory of each dem job: bounded by dem.buffer_mb (bin jobs) and
                              # dem.tile_cells (tile jobs) (MB; >= 100)
    time_min: 120             # wall-time limit of each dem job (minutes; >= 1)
  ortho:
    mem_mb: 4000              # memory of each ortho job: a tile and the image cache (MB; >= 100)
    time_min: 120             # wall-time limit of each ortho job (minutes; >= 1)
  mesh:
    cores: 2                  # cores of each mesh job (>= 1)
    mem_mb: 4000              # memory of each mesh job: four build tiles, not the survey (measured
                              # peaks, seamap mesh alone: small survey 373 MB, medium 440 MB;
                              # surface points, small survey, 2 threads: 2.0 GB); the merge and each
                              # surface-points build tile job use the cores, a DEM-surface build
                              # tile job one (MB; >= 100)
    time_min: 120             # wall-time limit of each mesh job (minutes; >= 1)
  report:
    mem_mb: 1000              # memory of each report job: the products' checksums and the report's
                              # figures (MB; >= 100)
    time_min: 10              # wall-time limit of each report job (minutes; >= 1)

cluster:                      # job submission of the workflow
  retries: 2                  # resubmissions of a failed job before the run fails (0..10)
  latency_wait_s: 10          # wait for outputs to appear on a shared file system (s; 0..600)
  max_jobs: 50                # jobs submitted at once (>= 1)
  lock_wait_s: 60             # wait this long for the output folder's lock before refusing the run
                              # (the workflow of a run that was killed may still be stopping its
                              # jobs) (s; 0..3600)
