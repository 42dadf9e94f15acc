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

resources:                    # per job; threads locally, the request on a cluster
  ingest_cores: 1             # cores (>= 1)
  ingest_mem_mb: 2000         # memory (MB, >= 100)
  ingest_time_min: 30         # wall-time limit (minutes, >= 1)

cluster:
  retries: 2                  # resubmissions of a failed job before the run fails, [0, 10]
  latency_wait_s: 10          # wait for outputs to appear on a shared file system (s, [0, 600])
  max_jobs: 50                # jobs submitted at once (>= 1)
