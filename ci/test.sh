#!/usr/bin/env bash
# README command 2: install what is missing, build, run the whole test suite (all labels except
# `slow` and `external`; run those with `ctest --test-dir build -L slow` / `-L external`).
# Every run ends with the counts of skipped tests and of parts left out of the build. With
# CI=true a skipped test fails the run (ctest alone counts a GTEST_SKIP as passed), and a part
# left out of the build already failed the configure step (cmake/WsnerfHelpers.cmake).
set -euo pipefail
cd "$(dirname "$0")/.."
start=$(date +%s)
bash ci/build.sh -DWSNERF_WITH_TESTS=ON -DWSNERF_WITH_BENCHMARKS=ON
built=$(date +%s)
echo "build: $((built - start)) s"
./build/wsnerf version
log=build/ctest_output.log
set +e
ctest --test-dir build -LE 'slow|external' -j"$(nproc)" --output-on-failure --timeout 900 \
  2>&1 | tee "$log"
rc=${PIPESTATUS[0]}
set -e
echo "tests: $(( $(date +%s) - built )) s, total $(( $(date +%s) - start )) s"
bash ci/skip_report.sh "$log" build/not_built.txt || rc=$?
exit "$rc"
