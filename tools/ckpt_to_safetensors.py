"""Converts a PyTorch Lightning checkpoint of the reference network (dmar-bonn/bayesian_erfnet,
whose released weights are `.ckpt` files: a pickled dict whose `state_dict` keys carry the
LightningModule's `model.` prefix) into an ipp-seg safetensors checkpoint: the tensor names of
the ERFNet state_dict of erfnet_torch.py, the architecture as JSON in the `ipp_seg.architecture`
metadata. erfnet_torch.py was written with the reference's module tree, so the names are
assumed to match bayesian_erfnet's once the prefix is stripped; every expected tensor is
checked for presence and shape.

Usage: python tools/ckpt_to_safetensors.py IN.ckpt OUT.safetensors [--width 1.0]
       [--epistemic-version all] [--dropout-prob 0.5] [--allow-pickle]

The class count is read from the output layer. The width changes every shape, so it is checked
against every tensor; the dropout settings change no tensor and are recorded as given. The file
is read with torch's weights-only unpickler; `--allow-pickle` runs its pickle code instead (only
for files you trust: Lightning checkpoints of some versions store objects it refuses). The
output is written atomically (temporary file, fsync, rename). Exit status 0 with one JSON line
on stdout, or 1 with `error: ...` on stderr and no output file."""

import argparse
import json
import os
import pathlib
import pickle
import sys
import zipfile

import torch
from safetensors.torch import save_file

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from erfnet_torch import ERFNet  # noqa: E402

PREFIX = "model."
OUTPUT_WEIGHT = "decoder.output_conv.weight"
ARCHITECTURE_KEY = "ipp_seg.architecture"
BATCH_COUNTER = "num_batches_tracked"
# Longest list of tensor names in one message.
MAX_LISTED = 20


class ConversionError(Exception):
    pass


def listed(names):
    names = sorted(names)
    more = len(names) - MAX_LISTED
    return ", ".join(names[:MAX_LISTED]) + (f" and {more} more" if more > 0 else "")


def container(path):
    """What `path` holds on disk, refusing what no PyTorch checkpoint is: `zip` for
    torch.save's archive (a zip with a `data.pkl`), `pickle` for the legacy format."""
    try:
        with open(path, "rb") as f:
            head = f.read(4)
    except FileNotFoundError:
        raise ConversionError(f"{path}: no such file")
    if head == b"PK\x03\x04":
        try:
            names = zipfile.ZipFile(path).namelist()
        except zipfile.BadZipFile as e:
            raise ConversionError(f"{path}: a broken zip archive ({e}), not a PyTorch checkpoint")
        if not any(n == "data.pkl" or n.endswith("/data.pkl") for n in names):
            raise ConversionError(f"{path}: a zip archive without data.pkl, not a PyTorch checkpoint")
        return "zip"
    # Pickle protocol 2 and later start with the PROTO opcode.
    if head[:1] == b"\x80":
        return "pickle"
    raise ConversionError(f"{path}: neither a zip archive nor a pickle, so not a PyTorch checkpoint")


def load(path, allow_pickle):
    """The checkpoint's `state_dict` and the whole dict."""
    container(path)
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=not allow_pickle)
    except pickle.UnpicklingError as e:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        if allow_pickle:
            raise ConversionError(f"{path}: its pickle cannot be read ({first}): not a PyTorch checkpoint")
        # Only here is the flag the answer: a real checkpoint whose pickle holds objects
        # beyond tensors and containers.
        raise ConversionError(
            f"{path}: torch's weights-only loader refuses it ({first}); pass --allow-pickle if you trust the file"
        )
    except Exception as e:  # torch raises many types for a file that is not a checkpoint
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise ConversionError(f"{path}: not a PyTorch checkpoint: {first}")
    if not isinstance(ckpt, dict) or not isinstance(ckpt.get("state_dict"), dict):
        raise ConversionError(f"{path}: a PyTorch file without a `state_dict` entry: not a PyTorch Lightning checkpoint")
    return ckpt


def convert(args):
    ckpt = load(args.input, args.allow_pickle)
    state = ckpt["state_dict"]
    model = {k[len(PREFIX):]: v for k, v in state.items() if k.startswith(PREFIX)}
    # Tensors of the LightningModule outside the network (e.g. a loss's class weights).
    skipped = sorted(k for k in state if not k.startswith(PREFIX))
    not_tensors = [k for k, v in model.items() if not isinstance(v, torch.Tensor)]
    if not_tensors:
        raise ConversionError(f"{args.input}: state_dict entries that are not tensors: {listed(not_tensors)}")
    if OUTPUT_WEIGHT not in model:
        raise ConversionError(
            f"{args.input}: no tensor {PREFIX}{OUTPUT_WEIGHT}, so no class count: not an ERFNet checkpoint"
        )
    # ConvTranspose2d weights are (in, out, kh, kw).
    num_classes = int(model[OUTPUT_WEIGHT].shape[1])
    arch = {
        "num_classes": num_classes,
        "epistemic_version": args.epistemic_version,
        "dropout_prob": args.dropout_prob,
        "width_multiplier": args.width,
    }
    expected = ERFNet(**arch).state_dict()
    missing = expected.keys() - model.keys()
    unexpected = model.keys() - expected.keys()
    wrong = [
        f"{k} {tuple(model[k].shape)} (expected {tuple(expected[k].shape)})"
        for k in sorted(expected.keys() & model.keys())
        if tuple(model[k].shape) != tuple(expected[k].shape)
    ]
    problems = []
    if missing:
        problems.append(f"{len(missing)} tensor(s) missing: {listed(missing)}")
    if unexpected:
        problems.append(f"{len(unexpected)} unexpected tensor(s) under `{PREFIX}`: {listed(unexpected)}")
    if wrong:
        problems.append(f"{len(wrong)} tensor(s) of another shape: {listed(wrong)}")
    if problems:
        raise ConversionError(
            f"{args.input}: does not match the ERFNet with {num_classes} classes at width {args.width}: "
            + "; ".join(problems)
        )
    tensors = {
        k: model[k].detach().to(torch.int64 if k.endswith(BATCH_COUNTER) else torch.float32).contiguous()
        for k in expected
    }
    write_atomic(args.output, tensors, {"format": "pt", ARCHITECTURE_KEY: json.dumps(arch)})
    return {
        "ok": True,
        "num_classes": num_classes,
        "tensors": len(tensors),
        "skipped": skipped,
        "epoch": ckpt.get("epoch"),
        "lightning_version": ckpt.get("pytorch-lightning_version"),
    }


def write_atomic(path, tensors, metadata):
    out = pathlib.Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".{out.name}.tmp{os.getpid()}"
    try:
        save_file(tensors, str(tmp), metadata=metadata)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("input")
    ap.add_argument("output")
    ap.add_argument("--width", type=float, default=1.0, help="channel multiplier (1.0 = the paper's ERFNet)")
    ap.add_argument(
        "--epistemic-version", default="all", choices=["standard", "center", "classifier", "all"]
    )
    ap.add_argument("--dropout-prob", type=float, default=0.5)
    ap.add_argument("--allow-pickle", action="store_true", help="run the file's pickle code (trusted files only)")
    args = ap.parse_args()
    try:
        report = convert(args)
    except (ConversionError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(json.dumps(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
