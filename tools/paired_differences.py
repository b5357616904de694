#!/usr/bin/env python3
"""Paired test-PSNR differences between methods of a matrix, with exact sign-flip p-values.

`wsnerf tables` marks each cell against its column's best (Table I) or the full model
(Table II). This prints the comparisons a reader asks next (every method against nerf, ws-nerf
against bad-nerf and DeepDeblurRF, each ablation against the full model): over the (scene,
seed) pairs both methods ran, the mean, min and max difference, each pair's difference, and the
two-sided paired sign-flip permutation p-value, exact over all 2^n sign patterns (the same test
as the tables; with n pairs no p can be below 2 / 2^n).

    python3 tools/paired_differences.py RUNS_ROOT DATASET
    e.g. python3 tools/paired_differences.py runs/reference/runs/reference motion
"""
import argparse
import glob
import itertools
import json
import os

COMPARISONS = [
    ("sharp-oracle", "nerf"), ("bad-nerf", "nerf"), ("deblur-nerf", "nerf"),
    ("deepdeblurrf", "nerf"), ("ws-nerf", "nerf"), ("ws-nerf", "bad-nerf"),
    ("ws-nerf", "deepdeblurrf"), ("deepdeblurrf", "bad-nerf"),
    ("ws-nerf/no-world-state", "ws-nerf"), ("ws-nerf/no-mamba", "ws-nerf"),
    ("ws-nerf/no-fusion", "ws-nerf"),
]


def read_psnrs(root, dataset):
    """{(method, scene, seed): test PSNR} from ROOT/DATASET/SCENE/METHOD/SEED/results.json."""
    psnrs = {}
    for path in glob.glob(os.path.join(root, dataset, "*", "*", "seed*", "results.json")):
        seed_dir = os.path.dirname(path)
        method_dir = os.path.dirname(seed_dir)
        scene = os.path.basename(os.path.dirname(method_dir))
        # Run folders spell an ablation's slash as '+' (ws-nerf+no-mamba).
        method = os.path.basename(method_dir).replace("+", "/")
        with open(path) as f:
            psnrs[(method, scene, os.path.basename(seed_dir))] = json.load(f)["mean"]["psnr"]
    return psnrs


def sign_flip_p(diffs):
    observed = abs(sum(diffs))
    hits = sum(1 for signs in itertools.product((1, -1), repeat=len(diffs))
               if abs(sum(s * d for s, d in zip(signs, diffs))) >= observed - 1e-12)
    return hits / 2 ** len(diffs)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("root", help="folder holding DATASET/SCENE/METHOD/seedN/results.json")
    parser.add_argument("dataset", help="e.g. motion or defocus")
    args = parser.parse_args()
    psnrs = read_psnrs(args.root, args.dataset)
    if not psnrs:
        raise SystemExit(f"{args.root}/{args.dataset}: no results.json found")
    for method in sorted({m for m, _, _ in psnrs}):
        values = [v for (m, _, _), v in psnrs.items() if m == method]
        print(f"{method:24s} n={len(values)} mean {sum(values) / len(values):.3f}")
    for a, b in COMPARISONS:
        keys = sorted({(s, d) for m, s, d in psnrs if m == a} & {(s, d) for m, s, d in psnrs if m == b})
        if not keys:
            continue
        diffs = [psnrs[(a, s, d)] - psnrs[(b, s, d)] for s, d in keys]
        print(f"{a:24s} - {b:14s} n={len(diffs)} mean {sum(diffs) / len(diffs):+.3f} "
              f"min {min(diffs):+.3f} max {max(diffs):+.3f} p={sign_flip_p(diffs):.4f}  " +
              " ".join(f"{d:+.2f}" for d in diffs))


if __name__ == "__main__":
    main()
