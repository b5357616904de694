#!/usr/bin/env bash
# Fuzzes every file reader with libFuzzer (issue 14, item 1).
#
#   ci/fuzz.sh [SECONDS]     # default 60 s per target
#
# Configures build-fuzz/ with clang (-DWSNERF_FUZZ=ON, address+undefined sanitizers, coverage
# instrumentation of all project code), builds the *_fuzz targets, then runs each for SECONDS
# from its committed seed corpus fuzz/corpus/<target>/ (new inputs go to build-fuzz/corpus/, crash
# reproducers to build-fuzz/artifacts/). Prints one summary line per target: executions, cov
# (edges) and ft (features) as libFuzzer reports them, and whether it crashed. Exits non-zero
# when any target crashed. Reproduce a crash: build-fuzz/fuzz/<target> build-fuzz/artifacts/<file>.
#
# The matrix reader (reports/) needs the whole engine below it; it is built only with
# WSNERF_FUZZ_ALL=1 (the full tree under clang: about as long as the main build).
# Environment: WSNERF_FUZZ_JOBS (default 2), WSNERF_FUZZ_TARGETS (space-separated subset),
# WSNERF_FUZZ_NICE (niceness of the build and the fuzzers, default 19: they yield to other work).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
niceness=${WSNERF_FUZZ_NICE:-19}
build=${WSNERF_FUZZ_BUILD_DIR:-build-fuzz}
jobs=${WSNERF_FUZZ_JOBS:-2}
folders="datasets"
if [[ "${WSNERF_FUZZ_ALL:-0}" == 1 ]]; then folders="metrics;datasets;engine;networks;ws_nerf;methods;reports"; fi
cxx=$(command -v clang++-14 || command -v clang++)
cc=$(command -v clang-14 || command -v clang)
mkdir -p "$build"
start=$(date +%s)
nice -n "$niceness" cmake -S . -B "$build" -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_C_COMPILER="$cc" \
  -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O1 -g1" \
  -DCMAKE_CXX_FLAGS="-fno-sanitize-recover=all" \
  -DWSNERF_FUZZ=ON -DWSNERF_SANITIZE=address,undefined \
  -DWSNERF_WITH_TESTS=OFF -DWSNERF_WITH_BENCHMARKS=OFF "-DWSNERF_FOLDERS=$folders" \
  >"$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
all_targets="npy_fuzz safetensors_fuzz mat_file_fuzz json_config_fuzz image_io_fuzz colmap_model_fuzz scene_io_fuzz"
if [[ "${WSNERF_FUZZ_ALL:-0}" == 1 ]]; then all_targets="$all_targets matrix_fuzz"; fi
targets=${WSNERF_FUZZ_TARGETS:-$all_targets}
# shellcheck disable=SC2086
nice -n "$niceness" cmake --build "$build" -j"$jobs" --target $targets
echo "fuzz: build $(( $(date +%s) - start )) s"

# libtorch and OpenMP keep process-lifetime allocations: leak checks would only report those.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:detect_container_overflow=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
mkdir -p "$build/artifacts" "$build/logs"
failed=0
summary=()
for t in $targets; do
  seeds=fuzz/corpus/$t
  work=$build/corpus/$t
  mkdir -p "$work"
  log=$build/logs/$t.log
  rc=0
  nice -n "$niceness" "$build/fuzz/$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=3072 \
    -print_final_stats=1 -artifact_prefix="$build/artifacts/$t-" "$work" "$seeds" >"$log" 2>&1 || rc=$?
  execs=$(grep -oE 'stat::number_of_executed_units: *[0-9]+' "$log" | grep -oE '[0-9]+$' | tail -1)
  last=$(grep -E '^#[0-9]+' "$log" | tail -1)
  cov=$(grep -oE 'cov: [0-9]+' <<<"$last" | grep -oE '[0-9]+' || true)
  ft=$(grep -oE 'ft: [0-9]+' <<<"$last" | grep -oE '[0-9]+' || true)
  state=ok
  if [[ $rc != 0 ]]; then
    state="CRASH (rc $rc, see $log)"
    failed=1
    grep -E 'ERROR: |runtime error|SUMMARY|uncaught|what\(\)' "$log" | head -5 || true
  fi
  summary+=("$(printf '%-18s execs %-9s cov %-6s ft %-6s %s' "$t" "${execs:-?}" "${cov:-?}" "${ft:-?}" "$state")")
done
echo "fuzz: ${seconds} s per target"
printf '%s\n' "${summary[@]}"
exit $failed
