#!/usr/bin/env bash
# README command 1: install what is missing, build, run the main job `wsnerf quick`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash ci/build.sh
./build/wsnerf version
./build/wsnerf quick "$@"
