#!/usr/bin/env bash
# Installs missing Debian packages (ci/install_deps.sh), then configures and builds wsnerf in
# ./build (Release). Extra arguments go to the CMake configure step.
set -euo pipefail
cd "$(dirname "$0")/.."

if [ "$(id -u)" -eq 0 ]; then
  bash ci/install_deps.sh
elif command -v sudo >/dev/null 2>&1; then
  sudo bash ci/install_deps.sh
else
  bash ci/install_deps.sh  # reports what is missing and exits 2 if anything is
fi

jobs="${WSNERF_BUILD_JOBS:-$(nproc)}"
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build build -j"${jobs}"
