#!/usr/bin/env python3
"""Makes the small ARNIQA test fixture in metrics/testdata/ and its expected scores.

The real ARNIQA weights (a ResNet-50 encoder, ~94 MB, and the KonIQ regressor) cannot be fetched
here, so the C++ path (OpenCV dnn import, preprocessing, two scales, L2 normalisation,
concatenation, regressor, KonIQ scaling) is tested on a network with the same interface: a tiny
ResNet (conv-bn-relu-maxpool, two bottleneck blocks with projection shortcuts, global average
pool) whose output is N x D x 1 x 1 like torchvision's resnet50 without fc. Weights are seeded
random numbers. The expected scores are computed here with PyTorch and PIL, independently of the
C++ code:
  bilinear: F.interpolate(x, scale_factor=0.5, mode='bilinear', align_corners=False) (pyiqa)
  bicubic:  PIL Image.resize((w//2, h//2), BICUBIC) on float ('F' mode) channels (paper, without
            PIL's 8-bit rounding)

Needs Debian's python3-torch, python3-onnx, python3-pil, python3-numpy. Usage (from the repo root):
  /usr/bin/python3 tools/make_arniqa_fixture.py --out metrics/testdata \
      --calib-image ../shared/data/iqa_calibration/dist/I04.bmp
Writes arniqa_fixture.onnx, arniqa_fixture.regressor.json, arniqa_fixture_input.png,
arniqa_fixture_expected.json and identity_node.onnx (a graph with an Identity node aliasing an
initializer, which OpenCV 4.6's importer rejects).
"""
import argparse
import json
import os
import sys

import numpy as np
import onnx
import torch
import torch.nn as nn
import torch.nn.functional as F
from onnx import helper, TensorProto
from PIL import Image

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from export_weights import strip_identity_nodes  # noqa: E402

IMAGENET_MEAN = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)
IMAGENET_STD = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)


class Bottleneck(nn.Module):
    """torchvision.models.resnet.Bottleneck (stride on the 3x3 conv, ResNet v1.5)."""

    def __init__(self, inplanes, planes, stride):
        super().__init__()
        width = planes
        self.conv1 = nn.Conv2d(inplanes, width, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(width)
        self.conv2 = nn.Conv2d(width, width, 3, stride=stride, padding=1, bias=False)
        self.bn2 = nn.BatchNorm2d(width)
        self.conv3 = nn.Conv2d(width, planes * 4, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(planes * 4)
        self.relu = nn.ReLU(inplace=True)
        self.downsample = nn.Sequential(
            nn.Conv2d(inplanes, planes * 4, 1, stride=stride, bias=False),
            nn.BatchNorm2d(planes * 4))

    def forward(self, x):
        identity = self.downsample(x)
        out = self.relu(self.bn1(self.conv1(x)))
        out = self.relu(self.bn2(self.conv2(out)))
        out = self.bn3(self.conv3(out))
        return self.relu(out + identity)


class TinyResNetEncoder(nn.Module):
    """The ResNet-50-without-fc interface in miniature: N x 3 x H x W -> N x D x 1 x 1."""

    def __init__(self):
        super().__init__()
        self.conv1 = nn.Conv2d(3, 8, 7, stride=2, padding=3, bias=False)
        self.bn1 = nn.BatchNorm2d(8)
        self.relu = nn.ReLU(inplace=True)
        self.maxpool = nn.MaxPool2d(3, stride=2, padding=1)
        self.layer1 = Bottleneck(8, 4, 1)    # -> 16 channels
        self.layer2 = Bottleneck(16, 8, 2)   # -> 32 channels
        self.avgpool = nn.AdaptiveAvgPool2d((1, 1))

    def forward(self, x):
        x = self.maxpool(self.relu(self.bn1(self.conv1(x))))
        return self.avgpool(self.layer2(self.layer1(x)))


def randomize(model, gen):
    for m in model.modules():
        if isinstance(m, nn.Conv2d):
            fan_in = m.weight[0].numel()
            m.weight.data = torch.randn(m.weight.shape, generator=gen) * (2.0 / fan_in) ** 0.5
        elif isinstance(m, nn.BatchNorm2d):
            n = m.num_features
            m.weight.data = 0.5 + torch.rand(n, generator=gen)
            m.bias.data = 0.2 * torch.randn(n, generator=gen)
            m.running_mean = 0.1 * torch.randn(n, generator=gen)
            m.running_var = 0.5 + torch.rand(n, generator=gen)


def pil_bicubic_half(x):
    """x: 1x3xHxW float in [0,1] -> PIL bicubic resize to (W//2, H//2) per float channel."""
    _, _, h, w = x.shape
    chans = []
    for c in range(3):
        im = Image.fromarray(x[0, c].numpy().astype(np.float32), mode="F")
        chans.append(np.asarray(im.resize((w // 2, h // 2), Image.BICUBIC), dtype=np.float32))
    return torch.from_numpy(np.stack(chans)[None])


def features(model, x01):
    with torch.no_grad():
        return model((x01 - IMAGENET_MEAN) / IMAGENET_STD).view(-1)


def score(model, w, b, x01, method):
    if method == "bilinear":
        x_ds = F.interpolate(x01, scale_factor=0.5, mode="bilinear", align_corners=False)
    else:
        x_ds = pil_bicubic_half(x01)
    f = F.normalize(features(model, x01).view(1, -1), dim=1)
    f_ds = F.normalize(features(model, x_ds).view(1, -1), dim=1)
    s = (torch.hstack((f, f_ds)).double() @ w.double() + b).item()
    return s, (s - 1.0) / 99.0


def load_rgb01(path):
    arr = np.asarray(Image.open(path).convert("RGB"), dtype=np.float32) / 255.0
    return torch.from_numpy(arr).permute(2, 0, 1)[None].contiguous()


def make_identity_onnx(path):
    """A graph y = x + Identity(c) whose Identity aliases an initializer."""
    c = helper.make_tensor("c", TensorProto.FLOAT, [1, 3, 1, 1], [0.1, 0.2, 0.3])
    nodes = [helper.make_node("Identity", ["c"], ["c_alias"]),
             helper.make_node("Add", ["x", "c_alias"], ["y"])]
    graph = helper.make_graph(
        nodes, "identity_alias",
        [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1, 3, 8, 8])],
        [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1, 3, 8, 8])], [c])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 11)])
    onnx.checker.check_model(model)
    onnx.save(model, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="metrics/testdata")
    ap.add_argument("--calib-image", default=None, help="an extra image to score (e.g. I04.bmp)")
    ap.add_argument("--seed", type=int, default=20240301)
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    gen = torch.Generator().manual_seed(args.seed)

    model = TinyResNetEncoder().eval()
    randomize(model, gen)
    dim = 32
    onnx_path = os.path.join(args.out, "arniqa_fixture.onnx")
    torch.onnx.export(model, torch.rand(1, 3, 64, 64, generator=gen), onnx_path,
                      input_names=["input"], output_names=["features"], opset_version=11,
                      dynamic_axes={"input": {2: "height", 3: "width"}})
    removed = strip_identity_nodes(onnx_path, onnx_path)

    # Regressor: random weights, bias chosen so that KonIQ-scaled scores land mid-range.
    w = torch.randn(2 * dim, generator=gen) * 20.0
    b = 50.0
    with open(os.path.join(args.out, "arniqa_fixture.regressor.json"), "w") as f:
        json.dump({"format": "wsnerf-arniqa-regressor", "dataset": "koniq10k",
                   "feature_dim": dim, "weights": [float(v) for v in w], "bias": b,
                   "score_range": [1.0, 100.0], "lower_better": False,
                   "note": "TEST FIXTURE: seeded random weights, not a trained regressor"},
                  f, indent=1)

    # A small seeded input with odd sides (exercises the floor(H/2) half-scale path).
    rng = np.random.default_rng(args.seed)
    h, w_px = 53, 75
    yy, xx = np.mgrid[0:h, 0:w_px]
    base = np.stack([xx / w_px, yy / h, 0.5 + 0.5 * np.sin(xx / 5.0 + yy / 7.0)], axis=-1)
    img = np.clip(base * 200 + rng.normal(0, 25, size=(h, w_px, 3)), 0, 255).astype(np.uint8)
    input_path = os.path.join(args.out, "arniqa_fixture_input.png")
    Image.fromarray(img, mode="RGB").save(input_path)

    expected = {"seed": args.seed, "feature_dim": dim, "identity_nodes_removed": removed,
                "images": {}}
    inputs = {"arniqa_fixture_input.png": load_rgb01(input_path)}
    if args.calib_image:
        inputs["iqa_calibration/dist/" + os.path.basename(args.calib_image)] = \
            load_rgb01(args.calib_image)
    for name, x in inputs.items():
        entry = {"height": x.shape[2], "width": x.shape[3],
                 "feature_full": [float(v) for v in features(model, x)]}
        for method in ("bilinear", "bicubic"):
            raw, scaled = score(model, w, b, x, method)
            entry[method] = {"raw": raw, "score": scaled}
        expected["images"][name] = entry
    with open(os.path.join(args.out, "arniqa_fixture_expected.json"), "w") as f:
        json.dump(expected, f, indent=1)

    make_identity_onnx(os.path.join(args.out, "identity_node.onnx"))
    print(json.dumps({k: {m: v[m] for m in ("bilinear", "bicubic")}
                      for k, v in expected["images"].items()}, indent=1))


if __name__ == "__main__":
    main()
