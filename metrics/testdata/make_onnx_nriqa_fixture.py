#!/usr/bin/env python3
"""Writes metrics/testdata/onnx_nriqa_fixture.onnx, the test model of the generic ONNX NR-IQA metric.

Python's onnx package is not installed here (and need not be), so the ModelProto is encoded by
hand with the standard library: protobuf wire format (varints, length-delimited fields) with the
field numbers of onnx/onnx.proto (ONNX 1.12, IR version 6, opset 11). OpenCV's importer parsing
the file and the tests' hand-checked outputs are what validate it.

The graph (input "image", float N x 3 x height x width, dynamic spatial sides):
  lap      = Conv(image, W)           W: 1x3x3x3, each channel [[0,1,0],[1,-4,1],[0,1,0]] / 3,
                                      no padding (valid), no bias: the Laplacian of the channel mean
  lap2     = Mul(lap, lap)
  output 0 "sharpness"    = GlobalAveragePool(lap2)   (1x1x1x1; higher = sharper)
  output 1 "channel_mean" = GlobalAveragePool(image)  (1x3x1x1; the normalised input's means)
Hand-checkable: on a one-pixel checkerboard of 0/1 (grey) every valid Laplacian is +-4, so
sharpness = 16 * (scale / std)^2; on a constant image sharpness = 0 and channel_mean[c] is the
normalised constant of input channel c (which tells RGB from BGR).

Usage (from the repo root): python3 metrics/testdata/make_onnx_nriqa_fixture.py metrics/testdata
"""
import os
import struct
import sys


def varint(n):
    out = bytearray()
    if n < 0:
        n += 1 << 64
    while True:
        b = n & 0x7F
        n >>= 7
        if n:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def key(field, wire):
    return varint((field << 3) | wire)


def f_int(field, n):          # int32 / int64 / enum
    return key(field, 0) + varint(n)


def f_bytes(field, data):     # string / bytes / embedded message
    if isinstance(data, str):
        data = data.encode()
    return key(field, 2) + varint(len(data)) + data


def f_float(field, x):
    return key(field, 5) + struct.pack("<f", x)


# onnx.proto field numbers.
def dim(value=None, param=None):            # TensorShapeProto.Dimension
    return f_int(1, value) if value is not None else f_bytes(2, param)


def value_info(name, dims):                 # ValueInfoProto with a float tensor type
    shape = b"".join(f_bytes(1, d) for d in dims)            # TensorShapeProto.dim = 1
    tensor = f_int(1, 1) + f_bytes(2, shape)                 # elem_type FLOAT, shape
    return f_bytes(1, name) + f_bytes(2, f_bytes(1, tensor))  # name, type.tensor_type


def tensor(name, dims, values):             # TensorProto, FLOAT, raw little-endian data
    return (b"".join(f_int(1, d) for d in dims) + f_int(2, 1) + f_bytes(8, name) +
            f_bytes(9, struct.pack("<%df" % len(values), *values)))


def attr_ints(name, ints):                  # AttributeProto INTS (type 7)
    return f_bytes(1, name) + b"".join(f_int(8, i) for i in ints) + f_int(20, 7)


def node(op, inputs, outputs, name, attrs=()):
    return (b"".join(f_bytes(1, i) for i in inputs) + b"".join(f_bytes(2, o) for o in outputs) +
            f_bytes(3, name) + f_bytes(4, op) + b"".join(f_bytes(5, a) for a in attrs))


def model():
    lap = [0, 1, 0, 1, -4, 1, 0, 1, 0]
    weights = [v / 3.0 for _ in range(3) for v in lap]
    nodes = [
        node("Conv", ["image", "lap_w"], ["lap"], "laplacian",
             [attr_ints("kernel_shape", [3, 3]), attr_ints("pads", [0, 0, 0, 0]),
              attr_ints("strides", [1, 1])]),
        node("Mul", ["lap", "lap"], ["lap2"], "square"),
        node("GlobalAveragePool", ["lap2"], ["sharpness"], "energy"),
        node("GlobalAveragePool", ["image"], ["channel_mean"], "means"),
    ]
    graph = (b"".join(f_bytes(1, n) for n in nodes) + f_bytes(2, "onnx_nriqa_fixture") +
             f_bytes(5, tensor("lap_w", [1, 3, 3, 3], weights)) +
             f_bytes(11, value_info("image", [dim(1), dim(3), dim(param="height"),
                                              dim(param="width")])) +
             f_bytes(12, value_info("sharpness", [dim(1), dim(1), dim(1), dim(1)])) +
             f_bytes(12, value_info("channel_mean", [dim(1), dim(3), dim(1), dim(1)])))
    opset = f_bytes(1, "") + f_int(2, 11)
    return (f_int(1, 6) + f_bytes(2, "wsnerf make_onnx_nriqa_fixture.py") + f_bytes(7, graph) +
            f_bytes(8, opset))


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    path = os.path.join(out_dir, "onnx_nriqa_fixture.onnx")
    with open(path, "wb") as f:
        f.write(model())
    print(path)


if __name__ == "__main__":
    main()
