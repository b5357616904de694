#!/usr/bin/env python3
"""Stand-in "external method" for the adapter tests: no radiance field, no GPU, no third-party
packages. For every test pose of a scene exported in the BlurRF layout (blur/, nv/, hold=<k>,
transforms.json), it copies the sharpest of the k training views whose camera centres are nearest
to the test camera (sharpness = variance of a 4-neighbour Laplacian of the luminance), and writes it
as <out>/<test file name>. It never opens the sharp test images in nv/: only their poses.

Usage: nearest_sharpest_view.py --data DIR --out DIR [--k 3] [--write-nothing] [--fail]
"""

import argparse
import json
import math
import os
import shutil
import struct
import sys
import zlib


def read_png_luminance(path):
    """Decodes an 8-bit, non-interlaced PNG (gray, gray+alpha, RGB, RGBA) into rows of luminance."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG file")
    pos, idat, header = 8, [], None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    width, height, depth, color, _, _, interlace = header
    channels = {0: 1, 2: 3, 4: 2, 6: 4}.get(color)
    if depth != 8 or channels is None or interlace != 0:
        raise ValueError(f"{path}: only 8-bit non-interlaced gray/RGB(A) PNGs are supported")
    raw = zlib.decompress(b"".join(idat))
    stride = width * channels
    rows, prev = [], bytearray(stride)
    for y in range(height):
        start = y * (stride + 1)
        kind, line = raw[start], bytearray(raw[start + 1:start + 1 + stride])
        for x in range(stride):
            a = line[x - channels] if x >= channels else 0
            b = prev[x]
            c = prev[x - channels] if x >= channels else 0
            if kind == 1:
                line[x] = (line[x] + a) & 255
            elif kind == 2:
                line[x] = (line[x] + b) & 255
            elif kind == 3:
                line[x] = (line[x] + ((a + b) >> 1)) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        prev = line
        if channels >= 3:
            rows.append([0.299 * line[i] + 0.587 * line[i + 1] + 0.114 * line[i + 2]
                         for i in range(0, stride, channels)])
        else:
            rows.append([float(line[i]) for i in range(0, stride, channels)])
    return rows


def sharpness(path):
    """Variance of the 4-neighbour Laplacian over the interior pixels."""
    rows = read_png_luminance(path)
    values = []
    for y in range(1, len(rows) - 1):
        up, row, down = rows[y - 1], rows[y], rows[y + 1]
        for x in range(1, len(row) - 1):
            values.append(up[x] + down[x] + row[x - 1] + row[x + 1] - 4.0 * row[x])
    if not values:
        return 0.0
    mean = sum(values) / len(values)
    return sum((v - mean) ** 2 for v in values) / len(values)


def centre(frame):
    m = frame["transform_matrix"]
    return (m[0][3], m[1][3], m[2][3])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", required=True, help="exported scene (BlurRF layout)")
    parser.add_argument("--out", required=True, help="folder for the test renders")
    parser.add_argument("--k", type=int, default=3, help="nearest training views considered")
    parser.add_argument("--write-nothing", action="store_true", help="(tests) write no render")
    parser.add_argument("--fail", action="store_true", help="(tests) exit with status 5")
    args = parser.parse_args()
    if args.fail:
        print("stand-in: failing on purpose (--fail)", file=sys.stderr)
        return 5
    with open(os.path.join(args.data, "transforms.json")) as f:
        frames = json.load(f)["frames"]
    train = [fr for fr in frames if fr["file_path"].startswith("blur/")]
    test = [fr for fr in frames if fr["file_path"].startswith("nv/")]
    if not train or not test:
        print(f"stand-in: {args.data}/transforms.json needs blur/ and nv/ frames", file=sys.stderr)
        return 4
    os.makedirs(args.out, exist_ok=True)
    scores = {}
    for fr in test:
        c = centre(fr)
        nearest = sorted(train, key=lambda t: math.dist(centre(t), c))[:max(1, args.k)]
        for t in nearest:
            if t["file_path"] not in scores:
                scores[t["file_path"]] = sharpness(os.path.join(args.data, t["file_path"]))
        best = max(nearest, key=lambda t: scores[t["file_path"]])
        name = os.path.basename(fr["file_path"])
        print(f"{name}: {os.path.basename(best['file_path'])} (sharpness "
              f"{scores[best['file_path']]:.1f} of {len(nearest)} nearest)")
        if not args.write_nothing:
            shutil.copyfile(os.path.join(args.data, best["file_path"]), os.path.join(args.out, name))
    return 0


if __name__ == "__main__":
    sys.exit(main())
