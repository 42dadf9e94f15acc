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

cluster:
  retries: 2                  # resubmissions of a failed job before the run fails, [0, 10]
  latency_wait_s: 10          # wait for outputs to appear on a shared file system (s, [0, 600])
  max_jobs: 50                # jobs submitted at once (>= 1)
