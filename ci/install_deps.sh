#!/usr/bin/env bash
# Installs the Debian 12 packages wsnerf needs. Idempotent: does nothing when all are present.
# Run as root (apt). Nothing besides Debian packages is ever downloaded.
#   bash ci/install_deps.sh              what wsnerf builds, tests and runs with
#   bash ci/install_deps.sh --external   also the official Deblur-NeRF / BAD-NeRF programs' Python
#                                        packages (wsnerf adapter; baselines_adapters/cpu_shim.py)
set -euo pipefail

external=0
for arg in "$@"; do
  case "$arg" in
    --external) external=1 ;;
    *) echo "install_deps: unknown option '$arg' (known: --external)" >&2; exit 2 ;;
  esac
done

PACKAGES=(
  build-essential cmake pkg-config git
  libtorch-dev                # tensors, autograd, networks (CPU build of libtorch 1.13.1)
  libopenblas0-pthread        # makes libtorch's BLAS OpenBLAS instead of ATLAS (~4x faster GEMM)
  libopencv-dev               # image processing, resizing, demosaic, dnn (ONNX) for ARNIQA
  libopenimageio-dev          # image files: PNG/JPEG/BMP/TIFF/EXR
  colmap                      # pose preprocessing (the colmap program)
  libceres-dev                # robust Sim(3) alignment
  libeigen3-dev               # small linear algebra
  nlohmann-json3-dev          # configs, results, telemetry
  libgtest-dev libgmock-dev   # tests
  libbenchmark-dev            # micro-benchmarks
  libcli11-dev                # command-line parsing
  libmatio-dev                # MATLAB .mat files (NIQE pristine model)
  zlib1g-dev                  # the MAT reader inflates compressed variables to validate them
  libssl-dev                  # sha256 (OpenSSL libcrypto)
  libfmt-dev                  # formatted output
  libplplot-dev               # telemetry plots (`wsnerf plot`): PLplot, a plotting library
  plplot-driver-cairo         # PLplot's pngcairo driver (antialiased PNG), loaded at run time
  chromium                    # headless browser: the e2e test opens the HTML report (`wsnerf report`)
  slurm-wlm munge             # a real single-node Slurm for the e2e test of `bench --slurm` (label slurm)
)
# Debian's own builds of what the official programs import, run by /usr/bin/python3 (no PyPI):
# see baselines_adapters/README.md. tensorboardX and the LPIPS AlexNet trunk have no Debian
# package; cpu_shim.py stands in for both.
EXTERNAL_PACKAGES=(
  python3 python3-torch python3-torchvision python3-numpy python3-opencv python3-imageio
  python3-skimage python3-configargparse python3-tqdm python3-matplotlib
)
if [ "$external" -eq 1 ]; then PACKAGES+=("${EXTERNAL_PACKAGES[@]}"); fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install_deps: all ${#PACKAGES[@]} packages present"
else
  if [ "$(id -u)" -ne 0 ]; then
    echo "install_deps: missing packages: ${missing[*]}" >&2
    echo "install_deps: run as root (e.g. sudo bash ci/install_deps.sh) to install them" >&2
    exit 2
  fi
  echo "install_deps: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# libtorch resolves libblas.so.3 through Debian alternatives; pick OpenBLAS when ATLAS or the
# reference BLAS would otherwise win.
if [ "$(id -u)" -eq 0 ]; then
  arch_dir="/usr/lib/$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || echo x86_64-linux-gnu)"
  for lib in libblas.so.3 liblapack.so.3; do
    cand="${arch_dir}/openblas-pthread/${lib}"
    if [ -e "$cand" ]; then
      cur=$(update-alternatives --query "${lib}-$(basename "$arch_dir")" 2>/dev/null | awk '/^Value:/{print $2}')
      if [ "$cur" != "$cand" ]; then
        update-alternatives --set "${lib}-$(basename "$arch_dir")" "$cand" >/dev/null 2>&1 || true
      fi
    fi
  done
fi
