#!/usr/bin/env bash
# README command 2: install what is missing, build, run the whole test suite (all labels except
# `slow`; run those with `ctest --test-dir build -L slow`).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash ci/build.sh -DWSNERF_WITH_TESTS=ON -DWSNERF_WITH_BENCHMARKS=ON
built=$(date +%s)
echo "build: $((built - start)) s"
./build/wsnerf version
ctest --test-dir build -LE slow -j"$(nproc)" --output-on-failure --timeout 900
echo "tests: $(( $(date +%s) - built )) s, total $(( $(date +%s) - start )) s"
