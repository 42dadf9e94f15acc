#!/usr/bin/env bash
# Installs seamap's build and test dependencies from Debian 12 packages.
# Idempotent: does nothing (and needs no network) when every package is present.
set -euo pipefail

PACKAGES=(
  cmake g++ ninja-build pkg-config
  libeigen3-dev         # linear algebra, transforms
  libceres-dev          # nonlinear least squares (SuiteSparse CHOLMOD underneath)
  libopencv-dev         # images, calibration I/O, rectification
  libopenmesh-dev       # meshes: PLY/OBJ I/O, decimation
  libpcl-dev            # point clouds: PLY I/O, thinning, outlier removal
  libgeographiclib-dev  # geodesy: WGS84 <-> local NED <-> UTM
  libgdal-dev gdal-bin  # GeoTIFF, vector products, CRS
  libyaml-cpp-dev       # mission.yaml and run configs
  libcli11-dev          # the seamap command line
  nlohmann-json3-dev    # manifests, GeoJSON, metrics
  libspdlog-dev         # logging
  libgtest-dev          # tests
  snakemake             # the workflow engine behind `seamap run`
  slurm-wlm munge       # the test suite's single-node Slurm cluster (tests/slurm)
  chromium              # the test suite renders the QA report headless
  procps python3        # the benchmarks: pgrep (bench-recovery), damage-survey.py (bench-damage)
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "seamap: installing ${#missing[@]} missing packages: ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq -o DPkg::Lock::Timeout=600
$SUDO apt-get install -y -qq --no-install-recommends -o DPkg::Lock::Timeout=600 "${missing[@]}"
