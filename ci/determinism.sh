#!/usr/bin/env bash
# Determinism check (issue 14, item 3): the same config, seed and thread count must give identical
# results.json metrics, and so must a different thread count (every sum whose order followed the
# thread count now has a fixed order: engine/field/hash_encoding.cc, networks/nafnet.cc).
#
#   ci/determinism.sh [WSNERF_BINARY] [WORK_DIR]
#
# On one tiny generated motion scene it runs, with --threads T (default 2) twice and once with
# --threads T2 (default 1):
#   * `wsnerf generate` (tiny preset, motion split): every output file compared by sha256;
#   * `wsnerf train-deblur` (shortened) once: the executors deepdeblurrf and ws-nerf load;
#   * `wsnerf train` for each native method (nerf, bad-nerf, sharp-oracle, deepdeblurrf, ws-nerf
#     when built), shortened to ITERATIONS (default 100): results.json "mean" and "per_image"
#     metrics and the sha256 of the renders compared;
#   * `wsnerf tables` over the runs: the .md, .csv and .tex outputs compared.
# Prints one line per item: identical / DIFFERENT (with the first differing metric). Exits 1 when
# any pair differs (WSNERF_DET_THREADS_LENIENT=1: a thread-count difference is only reported).
# Takes ~10 minutes on 2 cores. Not part of .ci/run (the methods e2e tests check repeatability of
# the trainer in-process).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-build/wsnerf}
work=${2:-$(mktemp -d /tmp/wsnerf_determinism.XXXXXX)}
lenient=${WSNERF_DET_THREADS_LENIENT:-0}
fail_on() {  # $1: "same" or "threads", the kind of pair that differed
  if [[ $1 == same || $lenient != 1 ]]; then failed=1; fi
}
threads=${WSNERF_DET_THREADS:-2}
threads2=${WSNERF_DET_THREADS2:-1}
iterations=${WSNERF_DET_ITERATIONS:-100}
mkdir -p "$work"
# A private copy: the build tree may be rebuilt while this runs.
cp "$bin" "$work/wsnerf"
bin=$work/wsnerf
start=$(date +%s)
failed=0
report=()

tree_sums() {  # sha256 of every file under $1 (generator.json without its timings and thread count), sorted
  (cd "$1" && find . -type f ! -name 'log.txt' ! -name 'telemetry.jsonl' ! -path './checkpoints/*' \
     ! -name generator.json -print0 | sort -z | xargs -0 sha256sum
   find . -name generator.json -print0 | sort -z | while IFS= read -r -d '' f; do
     printf '%s  %s (timings removed)\n' "$(python3 -c '
import json, sys
def strip(v):
    if isinstance(v, dict): return {k: strip(x) for k, x in v.items() if k not in ("seconds", "threads")}
    if isinstance(v, list): return [strip(x) for x in v]
    return v
print(json.dumps(strip(json.load(open(sys.argv[1]))), sort_keys=True))' "$f" | sha256sum | cut -c1-64)" "$f"
   done)
}

# --- generator ---
for run in a b c; do
  t=$threads; [[ $run == c ]] && t=$threads2
  nice -n 19 "$bin" generate --preset tiny --split motion --seed 3 --out "$work/gen_$run" \
    --no-preview --quiet --threads "$t" >"$work/gen_$run.log" 2>&1
done
for pair in "a b same" "a c threads"; do
  set -- $pair
  if diff <(tree_sums "$work/gen_$1") <(tree_sums "$work/gen_$2") >"$work/gen_$1$2.diff"; then
    report+=("generate ($3): identical ($(tree_sums "$work/gen_$1" | wc -l) files)")
  else
    report+=("generate ($3): DIFFERENT: $(head -3 "$work/gen_$1$2.diff" | tr '\n' ' ')")
    fail_on "$3"
  fi
done
scene=$work/gen_a/motion/test/scene000

# --- executors for the guided methods ---
have_guided=0
if "$bin" help 2>&1 | grep -q train-deblur; then
  nice -n 19 "$bin" train-deblur --data "$work/gen_a" --out "$work/executors" --preset tiny \
    --set n0_steps=40 --set ng_steps=40 --threads "$threads" >"$work/executors.log" 2>&1 && have_guided=1
fi

# --- methods ---
methods="nerf bad-nerf sharp-oracle"
if [[ $have_guided == 1 ]]; then methods="$methods deepdeblurrf ws-nerf"; fi
compare_results() {  # prints "identical" or the first difference of metrics and render hashes
  python3 - "$1" "$2" <<'PY'
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
def flat(prefix, v, out):
    if isinstance(v, dict):
        for k in sorted(v): flat(f"{prefix}.{k}", v[k], out)
    elif isinstance(v, list):
        for i, x in enumerate(v): flat(f"{prefix}[{i}]", x, out)
    else:
        out[prefix] = v
fa, fb = {}, {}
for key in ("mean", "per_image"):
    flat(key, a.get(key), fa); flat(key, b.get(key), fb)
fa["sha256.renders"] = a.get("sha256", {}).get("renders"); fb["sha256.renders"] = b.get("sha256", {}).get("renders")
diffs = [k for k in sorted(set(fa) | set(fb)) if fa.get(k) != fb.get(k)]
if not diffs:
    print(f"identical ({len(fa)} values)")
else:
    k = diffs[0]
    print(f"DIFFERENT in {len(diffs)} of {len(fa)} values, e.g. {k}: {fa.get(k)} vs {fb.get(k)}")
PY
}
for m in $methods; do
  safe=${m//\//_}
  for run in a b c; do
    t=$threads; [[ $run == c ]] && t=$threads2
    sets=(--set "iterations=$iterations" --set "checkpoint_every=$iterations")
    if [[ $m == deepdeblurrf || $m == ws-nerf* ]]; then
      sets+=(--set "method_options.executors=$work/executors" --set "method_options.cycles.cycles=2"
             --set "method_options.cycles.cycle_weights=[1,1]")
      [[ $m == ws-nerf* ]] && sets+=(--set "method_options.control_every=20" --set "method_options.reward_views=2")
    fi
    nice -n 19 "$bin" train --method "$m" --scene "$scene" --out "$work/runs_$run/tiny/motion/scene000/$safe/seed0" \
      --preset tiny --seed 0 --threads "$t" --dataset motion "${sets[@]}" >"$work/train_${safe}_$run.log" 2>&1 || {
        report+=("train $m ($run): FAILED, see $work/train_${safe}_$run.log"); failed=1; continue; }
  done
  ra=$work/runs_a/tiny/motion/scene000/$safe/seed0/results.json
  for pair in "b same" "c threads"; do
    set -- $pair
    rb=$work/runs_$1/tiny/motion/scene000/$safe/seed0/results.json
    [[ -f $ra && -f $rb ]] || continue
    verdict=$(compare_results "$ra" "$rb")
    report+=("train $m ($2): $verdict")
    [[ $verdict == DIFFERENT* ]] && fail_on "$2"
  done
done

# --- tables ---
for run in a b c; do
  nice -n 19 "$bin" tables "$work/runs_$run" --out "$work/tables_$run" >"$work/tables_$run.log" 2>&1 || true
done
table_sums() { (cd "$1" && find . -type f \( -name '*.md' -o -name '*.csv' -o -name '*.tex' \) -print0 | sort -z | xargs -0 -r sha256sum); }
for pair in "a b same" "a c threads"; do
  set -- $pair
  if [[ -z "$(table_sums "$work/tables_$1")" ]]; then
    report+=("tables: none written (see $work/tables_$1.log)"); failed=1; break
  fi
  if diff <(table_sums "$work/tables_$1") <(table_sums "$work/tables_$2") >/dev/null; then
    report+=("tables ($3): identical ($(table_sums "$work/tables_$1" | wc -l) files)")
  else
    report+=("tables ($3): DIFFERENT")
    fail_on "$3"
  fi
done

echo "determinism: threads $threads twice, and $threads2; $iterations iterations; work dir $work"
printf '  %s\n' "${report[@]}"
echo "determinism: $(( $(date +%s) - start )) s"
exit $failed
