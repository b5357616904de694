#!/usr/bin/env python3
"""Writes the small seed corpora of the fuzz targets into fuzz/corpus/<target>/ (issue 14).

Run from the repository root; needs only the Python standard library. Each seed is a valid
input (a few also slightly broken ones) so that the fuzzers start from the formats' structure.
"""
import json
import os
import struct
import zlib

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus")


def put(target, name, data):
    d = os.path.join(ROOT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def npy(descr, shape, payload, fortran=False, version=1):
    shape_text = "(" + ", ".join(str(s) for s in shape) + ("," if len(shape) == 1 else "") + ")"
    header = "{'descr': '%s', 'fortran_order': %s, 'shape': %s, }" % (
        descr, "True" if fortran else "False", shape_text)
    pre = 12 if version >= 2 else 10
    header += " " * ((64 - (pre + len(header) + 1) % 64) % 64) + "\n"
    if version >= 2:
        return b"\x93NUMPY" + bytes([version, 0]) + struct.pack("<I", len(header)) + header.encode() + payload
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(header)) + header.encode() + payload


def safetensors(tensors, metadata=None):
    header, data = {}, b""
    if metadata:
        header["__metadata__"] = metadata
    for name, (dtype, shape, payload) in tensors.items():
        header[name] = {"dtype": dtype, "shape": shape, "data_offsets": [len(data), len(data) + len(payload)]}
        data += payload
    text = json.dumps(header).encode()
    text += b" " * ((8 - len(text) % 8) % 8)
    return struct.pack("<Q", len(text)) + text + data


def mat_v5(variables):
    """Uncompressed MAT v5 with real double 2-D matrices."""
    out = b"MATLAB 5.0 MAT-file, written by fuzz/make_seeds.py".ljust(116, b" ")
    out += b"\x00" * 8 + struct.pack("<H", 0x0100) + b"IM"

    def element(dtype, payload):
        pad = (8 - len(payload) % 8) % 8
        return struct.pack("<II", dtype, len(payload)) + payload + b"\x00" * pad

    for name, rows, cols, values in variables:
        body = element(6, struct.pack("<II", 6, 0))  # miUINT32 array flags: mxDOUBLE_CLASS
        body += element(5, struct.pack("<ii", rows, cols))  # miINT32 dims
        body += element(1, name.encode())  # miINT8 name
        body += element(9, struct.pack("<%dd" % len(values), *values))  # miDOUBLE real part
        out += struct.pack("<II", 14, len(body)) + body  # miMATRIX
    return out


def png(width, height, rgb_rows, color_type=2, bit_depth=8):
    def chunk(kind, payload):
        return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload) & 0xFFFFFFFF)

    raw = b"".join(b"\x00" + row for row in rgb_rows)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def bmp(width, height):
    row = bytes([10, 200, 30] * width)
    row += b"\x00" * ((4 - len(row) % 4) % 4)
    pixels = row * height
    header = b"BM" + struct.pack("<IHHI", 54 + len(pixels), 0, 0, 54)
    info = struct.pack("<IiiHHIIiiII", 40, width, height, 1, 24, 0, len(pixels), 2835, 2835, 0, 0)
    return header + info + pixels


def colmap_parts(parts):
    """wsnerf::fuzz::SplitParts framing: uint16 lengths of all parts but the last."""
    out = b"".join(struct.pack("<H", len(p)) for p in parts[:-1])
    return out + b"".join(parts)


def main():
    f8 = lambda *v: struct.pack("<%dd" % len(v), *v)
    # npy
    put("npy_fuzz", "f8_2x3", npy("<f8", (2, 3), f8(1, 2, 3, 4, 5, 6)))
    put("npy_fuzz", "f4_fortran", npy("<f4", (2, 2), struct.pack("<4f", 1, 2, 3, 4), fortran=True))
    put("npy_fuzz", "u1_v2", npy("|u1", (4,), bytes([1, 2, 3, 4]), version=2))
    put("npy_fuzz", "i8_scalar", npy("<i8", (), struct.pack("<q", 7)))
    # safetensors
    put("safetensors_fuzz", "two", safetensors({"a": ("F32", [2, 3], struct.pack("<6f", *range(6))),
                                                "b": ("I64", [1], struct.pack("<q", 3))}, {"format": "pt"}))
    put("safetensors_fuzz", "bf16", safetensors({"w": ("BF16", [2], b"\x80\x3f\x00\x40")}))
    # MAT v5
    put("mat_file_fuzz", "mu_cov", mat_v5([("mu_prisparam", 1, 3, [1.0, 2.0, 3.0]),
                                           ("cov_prisparam", 2, 2, [1.0, 0.5, 0.5, 2.0])]))
    # config JSON: first line is an override
    put("json_config_fuzz", "config", "trainer.lr=0.01\n" + json.dumps(
        {"bool": True, "int": 3, "int64": 1 << 40, "double": 0.5, "float": 1.5, "string": "x",
         "doubles": [1.0, 2.5], "ints": [1, 2], "strings": ["a"], "trainer": {"iterations": 10, "lr": 1e-3, "name": "t"}}))
    put("json_config_fuzz", "nested", "a.b=[1,2]\n{\"a\": {\"b\": [3]}, \"trainer\": {\"name\": \"n\"}}")
    # images: byte 0 picks the extension (0 png, 2 bmp, 3 tif, 4 exr, 5 ppm)
    rows = [bytes([(x * 60 + y * 30) % 256 for x in range(4) for _ in range(3)]) for y in range(3)]
    put("image_io_fuzz", "png_rgb", b"\x00" + png(4, 3, rows))
    put("image_io_fuzz", "png_gray_alpha", b"\x00" + png(2, 2, [b"\x10\xff\x80\x7f", b"\x00\x00\xff\xff"], color_type=4))
    put("image_io_fuzz", "bmp", b"\x02" + bmp(3, 2))
    put("image_io_fuzz", "ppm", b"\x05" + b"P6\n2 2\n255\n" + bytes(range(12)))
    # COLMAP: byte 0 even = .bin, odd = .txt
    cam_bin = struct.pack("<Q", 1) + struct.pack("<IiQQ", 1, 1, 8, 6) + f8(5, 5, 4, 3)
    im_bin = struct.pack("<Q", 1) + struct.pack("<I", 1) + f8(1, 0, 0, 0, 0.1, 0.2, 0.3) + struct.pack("<I", 1)
    im_bin += b"a.png\x00" + struct.pack("<Q", 2) + f8(1, 2) + struct.pack("<q", 5) + f8(3, 4) + struct.pack("<q", -1)
    pt_bin = struct.pack("<Q", 1) + struct.pack("<Q", 5) + f8(0, 0, 2) + bytes([1, 2, 3]) + f8(0.5)
    pt_bin += struct.pack("<Q", 1) + struct.pack("<II", 1, 0)
    put("colmap_model_fuzz", "bin", b"\x00" + colmap_parts([cam_bin, im_bin, pt_bin]))
    put("colmap_model_fuzz", "bin_no_points", b"\x00" + colmap_parts([cam_bin, im_bin, b""]))
    cam_txt = b"# Camera list\n1 PINHOLE 8 6 5 5 4 3\n2 OPENCV 8 6 5 5 4 3 0.1 0 0 0\n"
    im_txt = b"# Image list\n1 1 0 0 0 0.1 0.2 0.3 1 a.png\n1 2 5 3 4 -1\n2 1 0 0 0 0 0 1 2 b.png\n\n"
    pt_txt = b"# 3D points\n5 0 0 2 1 2 3 0.5 1 0\n"
    put("colmap_model_fuzz", "txt", b"\x01" + colmap_parts([cam_txt, im_txt, pt_txt]))
    # poses_bounds.npy (even) and transforms.json (odd)
    row = [0, 1, 0, 0, 6, 1, 0, 0, 0, 8, 0, 0, 1, 0, 5, 1.0, 10.0]  # [down,right,back] | t | hwf
    put("scene_io_fuzz", "poses_bounds", b"\x00" + npy("<f8", (2, 17), f8(*(row + row))))
    tj = {"camera_model": "OPENCV", "w": 8, "h": 6, "fl_x": 5, "fl_y": 5, "cx": 4, "cy": 3, "llffhold": 8,
          "wsnerf_near": 0.5, "wsnerf_far": 9.0,
          "frames": [{"file_path": "./blur/000.png", "transform_matrix": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]},
                     {"file_path": "nv/001.png", "camera_angle_x": 0.9, "k1": 0.01,
                      "transform_matrix": [[1, 0, 0, 1], [0, 1, 0, 0], [0, 0, 1, 0]]}]}
    put("scene_io_fuzz", "transforms", b"\x01" + json.dumps(tj).encode())
    # matrix JSON
    with open(os.path.join(os.path.dirname(ROOT), "..", "configs", "matrices", "tiny.json"), "rb") as f:
        put("matrix_fuzz", "tiny", f.read())
    put("matrix_fuzz", "small", json.dumps({"name": "m", "datasets": [{"name": "motion", "root": "d", "scenes": ["s"]}],
                                             "methods": ["nerf"], "seeds": [0, 1], "protocol": "blurrf"}))


if __name__ == "__main__":
    main()
