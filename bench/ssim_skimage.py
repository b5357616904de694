#!/usr/bin/env python3
"""Times scikit-image's SSIM (and the reference-style NIQE is not available in skimage) on the
600x400 pair written by build/bench/wsnerf_metrics_bench, for comparison with our C++ timings.

Needs Debian's python3-skimage (0.19) and python3-opencv. Usage:
  build/bench/wsnerf_metrics_bench --benchmark_filter=Ssim      # writes the pair to $TMPDIR
  /usr/bin/python3 bench/ssim_skimage.py [PRED GT] [--repeat N]
Prints one JSON line per variant: {"bench": "skimage_ssim_<variant>", "ms_per_iter": ..., "value": ...}
"""
import argparse
import json
import os
import tempfile
import time
import warnings

import cv2
import numpy as np
from skimage.metrics import structural_similarity


def read_rgb01(path):
    return cv2.cvtColor(cv2.imread(path, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB).astype(np.float32) / 255.0


def main():
    warnings.simplefilter("ignore", FutureWarning)  # multichannel= is what Deblur-NeRF calls
    tmp = tempfile.gettempdir()
    ap = argparse.ArgumentParser()
    ap.add_argument("pred", nargs="?", default=os.path.join(tmp, "wsnerf_metrics_bench_pred.png"))
    ap.add_argument("gt", nargs="?", default=os.path.join(tmp, "wsnerf_metrics_bench_gt.png"))
    ap.add_argument("--repeat", type=int, default=20)
    args = ap.parse_args()
    pred, gt = read_rgb01(args.pred), read_rgb01(args.gt)
    variants = {
        # Deblur-NeRF metrics.py: [-1,1], multichannel defaults (skimage <= 0.19).
        "ssim_deblurnerf": lambda: structural_similarity(pred * 2 - 1, gt * 2 - 1, multichannel=True),
        # Wang et al. settings: Gaussian 11/1.5, population covariance, data range 1.
        "ssim_gauss": lambda: structural_similarity(pred, gt, multichannel=True, gaussian_weights=True,
                                                    sigma=1.5, use_sample_covariance=False,
                                                    data_range=1.0),
    }
    for name, fn in variants.items():
        value = fn()  # warm-up
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(args.repeat):
            fn()
        ms = (time.perf_counter() - t0) / args.repeat * 1e3
        cpu_ms = (time.process_time() - c0) / args.repeat * 1e3
        print(json.dumps({"bench": f"skimage_{name}", "ms_per_iter": round(ms, 4),
                          "cpu_ms_per_iter": round(cpu_ms, 4), "value": float(value),
                          "shape": list(pred.shape)}))


if __name__ == "__main__":
    main()
