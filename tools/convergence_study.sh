#!/usr/bin/env bash
# Reruns the sampler and kernel-start comparisons of docs/convergence_study.md (sections 2, 3
# and 5): the quick motion test scene of the given generator seeds, the main job's configuration
# with the old sampler (4 patches of 16 px) and the new one (1 patch + 768 scatter pixels), and
# deblur-nerf with its kernel from step 4 and from 25% of the run. Two one-thread runs at a time;
# about 25 min per seed on 2 cores. A finished run is kept when this runs again. Prints one line
# per run: seed, method, variant, test PSNR, SSIM, train seconds.
#   bash tools/convergence_study.sh OUT_DIR [SEED ...]      (default seeds: 100 101, for tuning)
# ws-nerf and deepdeblurrf need executors: set WSNERF_EXECUTORS to a train-deblur folder (e.g.
# runs/quick/executors/quick of a main job); without it they are left out.
set -euo pipefail
src="$(cd "$(dirname "$0")/.." && pwd)"
exe="${WSNERF_EXE:-${src}/build/wsnerf}"
out="${1:?usage: convergence_study.sh OUT_DIR [SEED ...]}"
shift
if [ $# -eq 0 ]; then seeds=(100 101); else seeds=("$@"); fi
mkdir -p "${out}"
old=(--set sampler.num_patches=4 --set sampler.scatter_patches=0 --set render.max_samples_per_ray=32)
new=(--set sampler.num_patches=1 --set sampler.scatter_patches=768 --set render.max_samples_per_ray=32)
methods=(sharp-oracle nerf bad-nerf)
if [ -n "${WSNERF_EXECUTORS:-}" ]; then methods+=(ws-nerf deepdeblurrf); fi

run() {  # seed method variant overrides...
  local seed=$1 method=$2 variant=$3
  shift 3
  local dir="${out}/seed${seed}/${method}/${variant}"
  local extra=()
  [ -n "${WSNERF_EXECUTORS:-}" ] && extra=(--set "method_options.executors=${WSNERF_EXECUTORS}")
  case "${method}" in ws-nerf|deepdeblurrf) ;; *) extra=() ;; esac
  [ -f "${dir}/results.json" ] || "${exe}" train --method "${method}" --preset quick \
    --scene "${out}/data${seed}/motion/test/scene000" --out "${dir}" --threads 1 "$@" \
    "${extra[@]}" > "${dir}.log" 2>&1
}

for seed in "${seeds[@]}"; do
  [ -f "${out}/data${seed}/generator.json" ] ||
    "${exe}" generate --preset quick --seed "${seed}" --out "${out}/data${seed}" \
      > "${out}/generate${seed}.log" 2>&1
  for method in "${methods[@]}"; do
    mkdir -p "${out}/seed${seed}/${method}"
    run "${seed}" "${method}" old "${old[@]}" &
    run "${seed}" "${method}" new "${new[@]}"
    wait
  done
  mkdir -p "${out}/seed${seed}/deblur-nerf"
  run "${seed}" deblur-nerf kernel_step4 "${new[@]}" --set kernel.start_fraction=0.006 &
  run "${seed}" deblur-nerf kernel_25pct "${new[@]}" --set kernel.start_fraction=0.25
  wait
done

for f in "${out}"/seed*/*/*/results.json; do
  python3 - "$f" <<'EOF'
import json, sys
r = json.load(open(sys.argv[1]))
parts = sys.argv[1].split('/')
print(f"{parts[-4]:>8} {parts[-3]:>13} {parts[-2]:>13}  PSNR {r['mean']['psnr']:.2f}  "
      f"SSIM {r['mean'].get('ssim_deblurnerf', float('nan')):.3f}  "
      f"train {r['timings']['train_seconds']:.0f} s")
EOF
done
