#!/usr/bin/env bash
# AddressSanitizer + UndefinedBehaviorSanitizer run of the `unit` label (issue 14, item 2).
#
#   ci/sanitize.sh [-j N]        # default -j2; builds build-asan/ and runs `ctest -L unit` there
#
# Builds only the unit-test executables (no benchmarks, no `wsnerf` program), niced, at -O2 with
# line tables so that reports have file:line. libtorch, OpenCV and OpenImageIO come from Debian and
# are not instrumented: ASan sees their heap through its malloc, but not their internal accesses.
# container-overflow checks are off because annotated std::vector from instrumented code meets
# uninstrumented code in libtorch (a known false-positive source); leaks are not checked because
# libtorch/OpenMP keep process-lifetime allocations.
# Not part of .ci/run: on CI's 2 cores this takes longer than the budget left after the main
# build and tests (see the timing in the script's last lines and in issue 14's note).
set -euo pipefail
cd "$(dirname "$0")/.."
jobs=2
if [[ "${1:-}" == "-j" ]]; then jobs="$2"; shift 2; fi
build=${WSNERF_ASAN_BUILD_DIR:-build-asan}
start=$(date +%s)
mkdir -p "$build"
nice -n 19 cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_FLAGS_RELEASE="-O2 -g1 -DNDEBUG" \
  -DWSNERF_SANITIZE=address,undefined -DWSNERF_WITH_TESTS=ON -DWSNERF_WITH_BENCHMARKS=OFF \
  >"$build/configure.log" 2>&1 || { cat "$build/configure.log"; exit 1; }
# The test executables that carry the `unit` label (the rest of the tree is not needed).
mapfile -t targets < <(grep -rhoE 'wsnerf_test\([a-z0-9_]+' --include=CMakeLists.txt \
    core metrics datasets engine networks ws_nerf methods reports baselines_adapters 2>/dev/null |
  sed -E 's/.*\(//' | sort -u)
help=$(nice -n 19 cmake --build "$build" --target help)
unit_targets=()
for t in "${targets[@]}"; do
  case "$t" in
    *_e2e_test|*_calibration_test|*_quality_test) continue ;;
    *_test) ;;
    *) continue ;;
  esac
  if grep -qx "\.\.\. $t" <<<"$help"; then
    unit_targets+=("$t")
  fi
done
echo "sanitize: building ${unit_targets[*]}"
nice -n 19 cmake --build "$build" -j"$jobs" --target "${unit_targets[@]}"
built=$(date +%s)
echo "sanitize: build $((built - start)) s"
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:detect_container_overflow=0:abort_on_error=0:halt_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
status=0
nice -n 19 ctest --test-dir "$build" -L unit -j"$jobs" --output-on-failure --timeout 1800 || status=$?
echo "sanitize: tests $(( $(date +%s) - built )) s, total $(( $(date +%s) - start )) s"
exit $status
