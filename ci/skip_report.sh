#!/usr/bin/env bash
# Reads a ctest log and build/not_built.txt; prints how many tests were skipped (GTEST_SKIP,
# through SKIP_REGULAR_EXPRESSION), disabled (DISABLED_ cases) and which parts of the build were
# left out, each listed by name. Exits 1 when CI=true and a test was skipped or a part was left
# out: on CI every test is meant to run (ci/install_deps.sh installs what they need).
set -euo pipefail
log=${1:?usage: skip_report.sh CTEST_LOG [NOT_BUILT_FILE]}
not_built_file=${2:-}
mapfile -t skipped < <(grep -E '^[[:space:]]*[0-9]+ - .* \(Skipped\)$' "$log" | sed -E 's/^[[:space:]]*[0-9]+ - //; s/ \(Skipped\)$//' || true)
mapfile -t disabled < <(grep -E '^[[:space:]]*[0-9]+ - .* \(Disabled\)$' "$log" | sed -E 's/^[[:space:]]*[0-9]+ - //; s/ \(Disabled\)$//' || true)
not_built=()
if [[ -n "$not_built_file" && -s "$not_built_file" ]]; then
  mapfile -t not_built < <(grep -v '^$' "$not_built_file")
fi
for t in "${skipped[@]}"; do echo "skipped: $t"; done
for t in "${disabled[@]}"; do echo "disabled: $t"; done
for t in "${not_built[@]}"; do echo "not built: $t"; done
echo "${#skipped[@]} skipped, ${#disabled[@]} disabled, ${#not_built[@]} not built"
if [[ "${CI:-}" == "true" ]] && (( ${#skipped[@]} + ${#not_built[@]} > 0 )); then
  echo "CI=true: every test must run; install what the skipped tests name (ci/install_deps.sh)" >&2
  exit 1
fi
