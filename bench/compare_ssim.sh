#!/usr/bin/env bash
# Times our SSIM and scikit-image's on the same 600x400 pair in one run and prints the ratios.
# Needs a build with benchmarks (BUILD=build by default) and Debian's python3-skimage and
# python3-opencv (not needed to build or test wsnerf). Usage: bash bench/compare_ssim.sh [BUILD]
set -euo pipefail
build=${1:-build}
here=$(cd "$(dirname "$0")" && pwd)
ours=$("$build/bench/wsnerf_metrics_bench" --benchmark_filter='BM_Ssim' --benchmark_color=false \
       --benchmark_min_time=1 2>/dev/null | sed 's/\x1b\[[0-9;]*m//g' | grep '^{')
theirs=$(/usr/bin/python3 "$here/ssim_skimage.py")
echo "$ours"
echo "$theirs"
OURS="$ours" THEIRS="$theirs" /usr/bin/python3 - <<'PY'
import json, os
ours = [json.loads(l) for l in os.environ["OURS"].splitlines()]
theirs = {json.loads(l)["bench"]: json.loads(l) for l in os.environ["THEIRS"].splitlines()}
# BM_Ssim/<convention>/<threads>: convention 0 = ssim_deblurnerf, 1 = ssim_gauss.
for conv, name in ((0, "ssim_deblurnerf"), (1, "ssim_gauss")):
    sk = theirs[f"skimage_{name}"]["ms_per_iter"]
    for threads in (0, 1):
        key = f"BM_Ssim/{conv}/{threads}/real_time"
        mine = next(o["ms_per_iter"] for o in ours if o["bench"] == key)
        print(json.dumps({"bench": f"ssim_ratio_{name}", "threads": "default" if threads == 0 else 1,
                          "ours_ms": mine, "skimage_ms": sk, "speedup": round(sk / mine, 3)}))
PY
