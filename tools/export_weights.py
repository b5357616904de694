#!/usr/bin/env python3
"""Converts official checkpoints into the files wsnerf loads (SPEC section 7).

Run by a user on a machine with internet access and the official Python packages; wsnerf itself
never downloads anything. Every file lands in --out (use it as `wsnerf ... --models DIR`).

  lpips_alex.safetensors   LPIPS v0.1 AlexNet: trunk + lin layers     (pip: lpips, torchvision)
  lpips_vgg.safetensors    LPIPS v0.1 VGG16: trunk + lin layers       (pip: lpips, torchvision)
  arniqa_koniq.onnx        ARNIQA ResNet-50 encoder without fc, Identity nodes stripped
  arniqa_koniq.regressor.json  its KonIQ linear regressor and score range (torch, torchvision, onnx)
  dinov2_vits14.safetensors    DINOv2 ViT-S/14 state_dict (--dinov2 [hub|hf|PATH]): torch-hub
                               dinov2_vits14 (torch.hub) or HF facebook/dinov2-small (transformers)
  nafnet_<name>.safetensors    NAFNet state_dict from an official .pth (--nafnet NAME=PATH); 3- or
                               6-channel (DeepDeblurRF RF-guided) checkpoints
  niqe_modelparameters.mat     copy of the official NIQE model (--niqe-mat PATH), optional

Key names (what the C++ loaders expect) are the state_dict names of the official modules:
  LPIPS:  net.sliceK.<i>.{weight,bias} (torchvision features index i), linK.model.1.weight,
          scaling_layer.{shift,scale}. The duplicate `lins.K.*` aliases are dropped.
  DINOv2: kept as the source names them: torch-hub (cls_token, pos_embed, mask_token,
          patch_embed.proj.*, blocks.N.*, norm.*; 175 tensors) or HF Dinov2Model
          (embeddings.*, encoder.layer.N.*, layernorm.*; 223 tensors). wsnerf loads both.
  NAFNet: the names inside the official checkpoint's "params" dict (intro.*, encoders.*, ...),
          a "module." prefix stripped; the architecture read from the keys goes into the
          file's metadata (img_channel, width, enc_blk_nums, middle_blk_num, dec_blk_nums).

Usage:
  python3 tools/export_weights.py --out models --all
  python3 tools/export_weights.py --out models --lpips alex vgg --arniqa koniq10k
  python3 tools/export_weights.py --out models --nafnet gopro=NAFNet-GoPro-width64.pth
  python3 tools/export_weights.py --out models --nafnet single=initial_deblurring.pth \
      guided=4th_deblurring.pth                       # DeepDeblurRF N0 (3 ch) and Ng (6 ch)
  python3 tools/export_weights.py --out models --dinov2 hf     # or: --dinov2 PATH.pth|.bin|dir
"""
import argparse
import json
import os
import re
import shutil
import struct
import sys

ARNIQA_URL = "https://github.com/miccunifi/ARNIQA/releases/download/weights"
# (lo, hi, lower_better) of each regressor's training scores, as pyiqa / the official hubconf.
ARNIQA_RANGES = {
    "koniq10k": (1.0, 100.0, False), "kadid10k": (1.0, 5.0, False), "clive": (1.0, 100.0, False),
    "spaq": (1.0, 100.0, False), "flive": (1.0, 100.0, False), "tid2013": (0.0, 9.0, False),
    "live": (1.0, 100.0, True), "csiq": (0.0, 1.0, True),
}
ARNIQA_SHORT = {"koniq10k": "koniq", "kadid10k": "kadid"}


def write_safetensors(path, tensors, metadata=None):
    """Minimal safetensors writer (no dependency on the safetensors package)."""
    import torch
    dtypes = {torch.float32: "F32", torch.float16: "F16", torch.float64: "F64",
              torch.bfloat16: "BF16", torch.int64: "I64", torch.int32: "I32"}
    header, blobs, offset = {}, [], 0
    for name in sorted(tensors):
        t = tensors[name].detach().cpu().contiguous()
        data = t.numpy().tobytes() if t.dtype != torch.bfloat16 else \
            t.view(torch.int16).numpy().tobytes()
        header[name] = {"dtype": dtypes[t.dtype], "shape": list(t.shape),
                        "data_offsets": [offset, offset + len(data)]}
        blobs.append(data)
        offset += len(data)
    if metadata:
        header["__metadata__"] = {str(k): str(v) for k, v in metadata.items()}
    raw = json.dumps(header, separators=(",", ":")).encode()
    raw += b" " * ((8 - len(raw) % 8) % 8)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(raw)))
        f.write(raw)
        for b in blobs:
            f.write(b)
    os.replace(tmp, path)


def strip_identity_nodes(src, dst):
    """Removes Identity nodes, rewiring their consumers (and graph outputs) to their inputs.

    OpenCV 4.6's ONNX importer fails on Identity nodes that alias initializers ("Node
    [Identity@ai.onnx] parse error ... inputs.size() in function 'getMemoryShapes'"); torch's
    exporter emits them when folded initializers coincide. Returns the number removed.
    """
    import onnx
    model = onnx.load(src)
    graph = model.graph
    alias = {}
    keep = []
    for node in graph.node:
        if node.op_type == "Identity":
            alias[node.output[0]] = node.input[0]
        else:
            keep.append(node)

    def resolve(name):
        while name in alias:
            name = alias[name]
        return name

    for node in keep:
        for i, name in enumerate(node.input):
            node.input[i] = resolve(name)
    # A graph output produced by an Identity: rename the producer's output instead.
    for out in graph.output:
        if out.name in alias:
            target = resolve(out.name)
            for node in keep:
                for i, name in enumerate(node.output):
                    if name == target:
                        node.output[i] = out.name
                for i, name in enumerate(node.input):
                    if name == target:
                        node.input[i] = out.name
    removed = len(graph.node) - len(keep)
    del graph.node[:]
    graph.node.extend(keep)
    onnx.checker.check_model(model)
    onnx.save(model, dst)
    return removed


def export_lpips(net, out_dir):
    import lpips  # the official package (richzhang/PerceptualSimilarity)
    model = lpips.LPIPS(net=net, version="0.1", pretrained=True, verbose=False).eval()
    sd = model.state_dict()
    tensors = {k: v for k, v in sd.items()
               if k.startswith(("net.", "lin", "scaling_layer.")) and not k.startswith("lins.")}
    path = os.path.join(out_dir, f"lpips_{net}.safetensors")
    write_safetensors(path, tensors, {"source": f"lpips {lpips.__version__} LPIPS(net={net}, "
                                                f"version=0.1)"})
    print("wrote", path, len(tensors), "tensors")


def export_arniqa(dataset, out_dir, regressor_path=None, encoder_path=None):
    import torch
    import torchvision
    if dataset not in ARNIQA_RANGES:
        sys.exit(f"unknown ARNIQA regressor dataset {dataset}; known: {sorted(ARNIQA_RANGES)}")
    # Encoder: torchvision resnet50 without fc (avgpool kept), ARNIQA.pth keys model.<i>.*.
    if encoder_path:
        sd = torch.load(encoder_path, map_location="cpu")
    else:
        sd = torch.hub.load_state_dict_from_url(f"{ARNIQA_URL}/ARNIQA.pth", map_location="cpu")
    resnet = torchvision.models.resnet50()
    encoder = torch.nn.Sequential(*list(resnet.children())[:-1])
    enc_sd = {k[len("model."):]: v for k, v in sd.items() if k.startswith("model.")}
    encoder.load_state_dict(enc_sd)
    encoder.eval()
    short = ARNIQA_SHORT.get(dataset, dataset)
    onnx_path = os.path.join(out_dir, f"arniqa_{short}.onnx")
    tmp = onnx_path + ".raw"
    torch.onnx.export(encoder, torch.rand(1, 3, 224, 224), tmp, input_names=["input"],
                      output_names=["features"], opset_version=11,
                      dynamic_axes={"input": {0: "batch", 2: "height", 3: "width"}})
    removed = strip_identity_nodes(tmp, onnx_path)
    os.remove(tmp)
    # Regressor: a TorchScript Ridge (weights [1, 4096], biases).
    if not regressor_path:
        regressor_path = os.path.join(out_dir, f"regressor_{dataset}.pth")
        torch.hub.download_url_to_file(f"{ARNIQA_URL}/regressor_{dataset}.pth", regressor_path)
    reg = torch.jit.load(regressor_path, map_location="cpu")
    rsd = reg.state_dict()
    w = [v for v in rsd.values() if v.numel() == 4096]
    b = [v for v in rsd.values() if v.numel() == 1]
    if len(w) != 1 or len(b) != 1:
        sys.exit(f"{regressor_path}: unexpected regressor state_dict {list(rsd)}")
    lo, hi, lower_better = ARNIQA_RANGES[dataset]
    reg_path = os.path.join(out_dir, f"arniqa_{short}.regressor.json")
    with open(reg_path, "w") as f:
        json.dump({"format": "wsnerf-arniqa-regressor", "dataset": dataset, "feature_dim": 2048,
                   "weights": [float(v) for v in w[0].reshape(-1)], "bias": float(b[0]),
                   "score_range": [lo, hi], "lower_better": lower_better}, f)
    print("wrote", onnx_path, f"({removed} Identity nodes stripped) and", reg_path)


DINOV2_HUB_TENSORS = 175   # dinov2_vits14: cls, pos, mask, patch conv (2), 12 x 12 per block, norm (2)
DINOV2_HF_TENSORS = 223    # the same with query/key/value split (+4 per block)
NAFNET_CHANNELS = {"single": 3, "gopro": 3, "guided": 6}  # file names wsnerf looks for


def strip_prefix(sd, prefix):
    if sd and all(k.startswith(prefix) for k in sd):
        return {k[len(prefix):]: v for k, v in sd.items()}
    return sd


def check_dinov2(sd, where):
    """Checks a ViT-S/14 state_dict in either naming; returns "torch-hub" or "hf"."""
    hub = "pos_embed" in sd or any(k.startswith("blocks.") for k in sd)
    hf = any(k.startswith(("embeddings.", "encoder.layer.")) for k in sd)
    if hub == hf:
        sys.exit(f"{where}: not a DINOv2 state_dict (torch-hub or HF names), keys {sorted(sd)[:5]}")
    pos = sd.get("pos_embed" if hub else "embeddings.position_embeddings")
    if pos is None or tuple(pos.shape) != (1, 1370, 384):
        sys.exit(f"{where}: expected a ViT-S/14 position embedding [1, 1370, 384], got "
                 f"{None if pos is None else tuple(pos.shape)}")
    if any(k.startswith("register_tokens") for k in sd):
        sys.exit(f"{where}: a register variant (dinov2_vits14_reg); wsnerf builds dinov2_vits14")
    want = DINOV2_HUB_TENSORS if hub else DINOV2_HF_TENSORS
    mask = "mask_token" if hub else "embeddings.mask_token"
    if len(sd) not in (want, want - 1) or (len(sd) == want - 1 and mask in sd):
        sys.exit(f"{where}: {len(sd)} tensors, expected {want} ({'torch-hub' if hub else 'HF'} "
                 f"names; mask_token may be absent)")
    return "torch-hub" if hub else "hf"


def export_dinov2(source, out_dir):
    """source: "hub" (torch.hub dinov2_vits14), "hf" (transformers facebook/dinov2-small), or a
    local file/folder: a hub .pth (dinov2_vits14_pretrain.pth), an HF pytorch_model.bin or
    model.safetensors, or an HF model folder."""
    import torch
    if source == "hub":
        model = torch.hub.load("facebookresearch/dinov2", "dinov2_vits14").eval()
        sd, origin = dict(model.state_dict()), "torch.hub facebookresearch/dinov2 dinov2_vits14"
    elif source == "hf" or os.path.isdir(source):
        from transformers import Dinov2Model
        name = "facebook/dinov2-small" if source == "hf" else source
        model = Dinov2Model.from_pretrained(name).eval()
        sd, origin = dict(model.state_dict()), f"transformers Dinov2Model {name}"
    elif source.endswith(".safetensors"):
        from safetensors.torch import load_file
        sd, origin = load_file(source), os.path.basename(source)
    else:
        ckpt = torch.load(source, map_location="cpu")
        sd = ckpt.get("model", ckpt.get("state_dict", ckpt)) if isinstance(ckpt, dict) else ckpt
        origin = os.path.basename(source)
    sd = {k: v for k, v in sd.items() if hasattr(v, "shape")}
    sd = strip_prefix(strip_prefix(sd, "module."), "dinov2.")  # DDP / Dinov2For* wrappers
    names = check_dinov2(sd, source)
    path = os.path.join(out_dir, "dinov2_vits14.safetensors")
    write_safetensors(path, {k: v.float() for k, v in sd.items()},
                      {"source": origin, "key_names": names})
    print("wrote", path, len(sd), "tensors,", names, "key names")


def nafnet_architecture(sd, where):
    """Reads img_channel, width and the block counts of a NAFNet state_dict from its keys."""
    if "intro.weight" not in sd or "ending.weight" not in sd:
        sys.exit(f"{where}: not a NAFNet state_dict (no intro.weight / ending.weight), keys "
                 f"{sorted(sd)[:5]}")
    width, img_channel = sd["intro.weight"].shape[:2]
    if tuple(sd["ending.weight"].shape[:2]) != (3, width):
        sys.exit(f"{where}: ending.weight has shape {tuple(sd['ending.weight'].shape)}, "
                 f"expected [3, {width}, 3, 3]")

    def count(prefix):
        levels = {}
        for k in sd:
            m = re.match(re.escape(prefix) + r"\.(\d+)\.(\d+)\.", k)
            if m:
                levels.setdefault(int(m.group(1)), set()).add(int(m.group(2)))
        return [len(levels[i]) for i in sorted(levels)]

    middle = {int(m.group(1)) for k in sd for m in [re.match(r"middle_blks\.(\d+)\.", k)] if m}
    return {"img_channel": int(img_channel), "width": int(width),
            "enc_blk_nums": count("encoders"), "middle_blk_num": len(middle),
            "dec_blk_nums": count("decoders")}


def export_nafnet(spec, out_dir):
    """NAME=PATH of an official NAFNet / DeepDeblurRF checkpoint (basicsr saves
    {"params": state_dict}); the 6-channel RF-guided networks ([blurry, render] in) of
    DeepDeblurRF have the same keys with intro.weight [64, 6, 3, 3]."""
    import torch
    name, _, pth = spec.partition("=")
    if not pth:
        sys.exit("--nafnet expects NAME=PATH, e.g. gopro=NAFNet-GoPro-width64.pth")
    ckpt = torch.load(pth, map_location="cpu")
    if isinstance(ckpt, dict) and "params" in ckpt:
        sd = ckpt["params"]  # basicsr load_network's default param_key
    elif isinstance(ckpt, dict):
        sd = ckpt.get("params_ema", ckpt.get("state_dict", ckpt))
    else:
        sd = ckpt
    sd = strip_prefix({k: v for k, v in sd.items() if hasattr(v, "shape")}, "module.")
    arch = nafnet_architecture(sd, pth)
    want = NAFNET_CHANNELS.get(name)
    if want is not None and arch["img_channel"] != want:
        sys.exit(f"{pth}: {arch['img_channel']} input channels, but nafnet_{name} is loaded as a "
                 f"{want}-channel network")
    path = os.path.join(out_dir, f"nafnet_{name}.safetensors")
    meta = {"source": os.path.basename(pth)}
    meta.update({k: json.dumps(v) for k, v in arch.items()})
    write_safetensors(path, {k: v.float() for k, v in sd.items()}, meta)
    print("wrote", path, len(sd), "tensors,", arch)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="models folder to write")
    ap.add_argument("--all", action="store_true", help="lpips alex+vgg, arniqa koniq10k, dinov2")
    ap.add_argument("--lpips", nargs="*", default=[], choices=["alex", "vgg"])
    ap.add_argument("--arniqa", nargs="*", default=[], help="regressor datasets, e.g. koniq10k")
    ap.add_argument("--arniqa-encoder", help="local ARNIQA.pth instead of downloading")
    ap.add_argument("--arniqa-regressor", help="local regressor_<dataset>.pth (one dataset)")
    ap.add_argument("--dinov2", nargs="?", const="hub", metavar="SOURCE",
                    help="hub (default: torch.hub dinov2_vits14), hf (facebook/dinov2-small) or a "
                         "local .pth / .bin / .safetensors / HF folder")
    ap.add_argument("--nafnet", nargs="*", default=[],
                    help="NAME=PATH of official .pth files (single, guided, gopro, ...)")
    ap.add_argument("--niqe-mat", help="official modelparameters.mat to copy")
    ap.add_argument("--strip-identity", nargs=2, metavar=("SRC", "DST"),
                    help="only strip Identity nodes from an ONNX file")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    if args.strip_identity:
        print(strip_identity_nodes(*args.strip_identity), "Identity nodes removed")
        return
    lp = set(args.lpips) | ({"alex", "vgg"} if args.all else set())
    ar = list(args.arniqa) or (["koniq10k"] if args.all else [])
    for net in sorted(lp):
        export_lpips(net, args.out)
    for ds in ar:
        export_arniqa(ds, args.out, args.arniqa_regressor, args.arniqa_encoder)
    if args.dinov2 or args.all:
        export_dinov2(args.dinov2 or "hub", args.out)
    for spec in args.nafnet:
        export_nafnet(spec, args.out)
    if args.niqe_mat:
        shutil.copyfile(args.niqe_mat, os.path.join(args.out, "niqe_modelparameters.mat"))
        print("copied", args.niqe_mat)


if __name__ == "__main__":
    main()
