"""Loads an ipp-seg safetensors checkpoint into the PyTorch ERFNet (same module tree), runs a
deterministic (eval-mode) forward pass on a fixed input and compares it with ipp-seg's output.

Usage: python tools/erfnet_roundtrip.py CHECKPOINT INPUT.npy EXPECTED.npy [--atol 1e-4]
Exit status 0 when the outputs agree, 1 otherwise; prints one JSON line either way."""

import argparse
import json
import pathlib
import sys

import numpy as np
import torch
from safetensors import safe_open
from safetensors.torch import load_file

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from erfnet_torch import ERFNet  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("checkpoint")
    ap.add_argument("input")
    ap.add_argument("expected")
    ap.add_argument("--atol", type=float, default=1e-4)
    args = ap.parse_args()
    with safe_open(args.checkpoint, "pt") as f:
        arch = json.loads(f.metadata()["ipp_seg.architecture"])
    net = ERFNet(**arch)
    net.load_state_dict(load_file(args.checkpoint), strict=True)
    net.eval()
    x = torch.from_numpy(np.load(args.input))
    with torch.no_grad():
        y = net(x).numpy()
    expected = np.load(args.expected)
    diff = float(np.abs(y - expected).max()) if y.shape == expected.shape else float("inf")
    ok = diff <= args.atol
    params = sum(p.numel() for p in net.parameters())
    print(json.dumps({"ok": ok, "max_abs_diff": diff, "shape": list(y.shape), "parameters": params}))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
