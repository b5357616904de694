#!/usr/bin/env python3
"""Runs an official NeRF program unchanged on a machine without CUDA (issue 28).

    cpu_shim.py [--device cpu|cuda] [--threads N] [--seed S] [--record FILE]
                [--require MODULE=DEBIAN_PACKAGE ...] -- REPO SCRIPT [ARGS ...]

It imports nothing of the official code itself: it prepares the interpreter and then executes
REPO/SCRIPT as __main__ (runpy), with REPO as the working folder and first on sys.path, exactly as
`cd REPO && python3 SCRIPT ARGS` would. What it changes, and only when needed:

  missing modules   tensorboardX (Deblur-NeRF imports its SummaryWriter for scalars only): a no-op
                    writer when the package is absent (Debian has none).
  CUDA -> CPU       (--device cpu) torch.set_default_tensor_type('torch.cuda.FloatTensor') selects
                    torch.FloatTensor; Tensor.cuda() and Module.cuda() return the object itself on
                    the CPU; torch.cuda.empty_cache()/synchronize() do nothing. Each is counted.
  downloads         torch.hub's download functions raise: nothing is fetched at run time.
  LPIPS             the repositories' vendored lpips builds torchvision's pretrained AlexNet, which
                    downloads its weights. LPIPS() becomes a module returning NaN: the official
                    metrics line then says LPIPS nan, and wsnerf scores the renders itself.

--require checks the modules before anything runs: a missing one exits with status 2 naming the
module and the Debian package that provides it. --record writes a JSON record (what was patched,
how often, versions, the exit status) atomically when the program ends, whatever its outcome.
"""

import argparse
import hashlib
import importlib
import json
import os
import platform
import runpy
import sys
import time
import traceback
import types

SHIM_VERSION = 1


class Record:
    def __init__(self, path):
        self.path = path
        self.data = {"shim": "baselines_adapters/cpu_shim.py", "version": SHIM_VERSION,
                     "sha256": file_sha256(os.path.abspath(__file__)),
                     "python": sys.version.split()[0], "executable": sys.executable,
                     "platform": platform.platform(), "patches": {}, "stubs": {}}

    def count(self, name):
        self.data["patches"][name] = self.data["patches"].get(name, 0) + 1

    def write(self):
        if not self.path:
            return
        os.makedirs(os.path.dirname(os.path.abspath(self.path)), exist_ok=True)
        tmp = self.path + ".partial"
        with open(tmp, "w") as f:
            json.dump(self.data, f, indent=2, sort_keys=True)
            f.write("\n")
        os.replace(tmp, self.path)


def file_sha256(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def check_requirements(requirements):
    missing = []
    for item in requirements:
        module, _, package = item.partition("=")
        try:
            importlib.import_module(module)
        except ImportError as e:
            missing.append((module, package or "?", str(e)))
    for module, package, why in missing:
        print(f"cpu_shim: Python module '{module}' is missing for {sys.executable} ({why}); "
              f"Debian package: {package} (bash ci/install_deps.sh --external installs it)",
              file=sys.stderr)
    if missing:
        sys.exit(2)


def stub_tensorboardx(record):
    try:
        import tensorboardX  # noqa: F401
        record.data["stubs"]["tensorboardX"] = "installed"
        return
    except ImportError:
        pass

    class SummaryWriter:
        """Accepts every call and writes nothing (the official code logs scalars only)."""

        def __init__(self, *args, **kwargs):
            pass

        def __getattr__(self, name):
            return lambda *args, **kwargs: None

    module = types.ModuleType("tensorboardX")
    module.SummaryWriter = SummaryWriter
    sys.modules["tensorboardX"] = module
    record.data["stubs"]["tensorboardX"] = "no-op SummaryWriter (package absent)"


def block_downloads(torch, record):
    import torch.hub

    def refuse(*args, **kwargs):
        raise RuntimeError("cpu_shim: downloads are blocked (nothing is fetched at run time)")

    torch.hub.load_state_dict_from_url = refuse
    torch.hub.download_url_to_file = refuse
    record.data["stubs"]["torch.hub downloads"] = "raise"


def cuda_to_cpu(torch, record):
    original = torch.set_default_tensor_type

    def set_default_tensor_type(t):
        name = t if isinstance(t, str) else f"{t.__module__}.{t.__name__}"
        if "cuda" in name:
            record.count("set_default_tensor_type(cuda)")
            return original(name.replace("torch.cuda.", "torch."))
        return original(t)

    def tensor_cuda(self, *args, **kwargs):
        record.count("Tensor.cuda")
        return self

    def module_cuda(self, *args, **kwargs):
        record.count("Module.cuda")
        return self

    def nothing(name):
        def call(*args, **kwargs):
            record.count(name)
        return call

    torch.set_default_tensor_type = set_default_tensor_type
    torch.Tensor.cuda = tensor_cuda
    torch.nn.Module.cuda = module_cuda
    torch.cuda.empty_cache = nothing("cuda.empty_cache")
    torch.cuda.synchronize = nothing("cuda.synchronize")


def stub_lpips(torch, repo, record):
    if not os.path.isdir(os.path.join(repo, "lpips")):
        return
    import lpips
    import lpips.lpips

    class NoLpips(torch.nn.Module):
        """Stands for LPIPS(): no pretrained AlexNet without a download; scored by wsnerf."""

        def __init__(self, *args, **kwargs):
            super().__init__()
            record.count("LPIPS() -> nan")

        def forward(self, *args, **kwargs):
            return torch.tensor(float("nan"))  # the callers call .item() on it

    lpips.lpips.LPIPS = NoLpips
    lpips.LPIPS = NoLpips
    record.data["stubs"]["lpips.LPIPS"] = "returns nan (pretrained AlexNet needs a download)"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--device", choices=["cpu", "cuda"], default="cpu")
    parser.add_argument("--threads", type=int, default=0, help="torch threads (0: torch's default)")
    parser.add_argument("--seed", type=int, default=None, help="torch.manual_seed before the run")
    parser.add_argument("--record", default="", help="JSON record of the run, written at the end")
    parser.add_argument("--require", action="append", default=[], metavar="MODULE=PACKAGE")
    parser.add_argument("repo")
    parser.add_argument("script")
    parser.add_argument("args", nargs=argparse.REMAINDER)
    args = parser.parse_args()

    repo = os.path.abspath(args.repo)
    script = os.path.join(repo, args.script)
    if not os.path.isfile(script):
        print(f"cpu_shim: {script}: no such file (is {repo} the repository?)", file=sys.stderr)
        sys.exit(2)
    check_requirements(args.require)

    record = Record(args.record)
    record.data.update({"device": args.device, "repo": repo, "script": args.script,
                        "argv": args.args, "threads": args.threads, "seed": args.seed})
    os.environ.setdefault("MPLBACKEND", "Agg")
    stub_tensorboardx(record)
    import torch
    record.data["torch"] = torch.__version__
    record.data["cuda_available"] = torch.cuda.is_available()
    if args.threads > 0:
        torch.set_num_threads(args.threads)
    if args.seed is not None:
        torch.manual_seed(args.seed)
    block_downloads(torch, record)
    if args.device == "cpu":
        cuda_to_cpu(torch, record)
    sys.path.insert(0, repo)  # runpy.run_path does not put the script's folder there
    os.chdir(repo)
    stub_lpips(torch, repo, record)

    sys.argv = [script] + args.args
    start = time.time()
    status = 0
    try:
        runpy.run_path(script, run_name="__main__")
    except SystemExit as e:
        status = e.code if isinstance(e.code, int) else (0 if e.code is None else 1)
    except BaseException:
        traceback.print_exc()
        status = 3
    record.data["seconds"] = round(time.time() - start, 3)
    record.data["exit_status"] = status
    record.write()
    sys.exit(status)


if __name__ == "__main__":
    main()
