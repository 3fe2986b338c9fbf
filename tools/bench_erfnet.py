"""PyTorch twin of ipp-bench's bench_net: the same ERFNet, shapes and cases, printed as the same
JSON (BenchReport) so `ipp bench net` can time both engines in one run and print the ratio.

Cases: fwd_mc_8x3x128x128 (BN eval, dropout sampling, no_grad), fwd_eval_1x3x400x400
(eval, no_grad), train_step_8x3x128x128 (train mode, cross-entropy ignoring class 0,
fused AdamW lr 1e-4 wd 1e-3, as ipp_seg::AdamW), then the demo's demo_fwd_mc_10x3x96x96 and demo_train_step_32x3x96x96
at the demo's width (DEMO_WIDTH); --paper-scale adds fwd_mc_50x3x400x400 (T = 50 samples of one
400 px image) and train_step_8x3x400x400.

--bf16 runs every forward under torch.autocast(device, torch.bfloat16) (the loss on the
f32-cast logits), as ipp-seg's `network.precision: bf16`. --device cuda runs on the first GPU
and waits for its kernels after every repetition.

Usage: python tools/bench_erfnet.py [--reps 7] [--warmup 2] [--threads N] [--channels-last]
                                    [--bf16] [--classes 7] [--width 1.0] [--device cpu|cuda]
                                    [--paper-scale]"""

import argparse
import json
import pathlib
import sys
import time

import torch
import torch.nn.functional as F

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from erfnet_torch import ERFNet  # noqa: E402

# (work, batch, pixels, demo width), in ipp-bench's order (net::CASES, DEMO_CASES, PAPER_CASES).
CASES = [("fwd_mc", 8, 128, False), ("fwd_eval", 1, 400, False), ("train_step", 8, 128, False)]
DEMO_CASES = [("fwd_mc", 10, 96, True), ("train_step", 32, 96, True)]
PAPER_CASES = [("fwd_mc", 50, 400, False), ("train_step", 8, 400, False)]
DEMO_WIDTH = 0.5  # ipp_bench::net::DEMO_WIDTH, configs/demo.yaml's network.width_multiplier


def timed(fn, reps, warmup, sync):
    def run():
        fn()
        sync()

    for _ in range(warmup):
        run()
    ms = []
    for _ in range(max(1, reps)):
        start = time.perf_counter()
        run()
        ms.append((time.perf_counter() - start) * 1e3)
    ms.sort()
    return {"median_ms": ms[len(ms) // 2], "min_ms": ms[0], "max_ms": ms[-1]}


def mc_mode(net):
    """BatchNorm in eval, dropout sampling."""
    net.eval()
    for m in net.modules():
        if isinstance(m, torch.nn.Dropout2d):
            m.train()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--warmup", type=int, default=2)
    ap.add_argument("--threads", type=int)
    ap.add_argument("--channels-last", action="store_true")
    ap.add_argument("--bf16", action="store_true")
    ap.add_argument("--classes", type=int, default=7)
    ap.add_argument("--width", type=float, default=1.0)
    ap.add_argument("--device", choices=["cpu", "cuda"], default="cpu")
    ap.add_argument("--paper-scale", action="store_true")
    args = ap.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    device = torch.device(args.device)
    sync = torch.cuda.synchronize if device.type == "cuda" else (lambda: None)
    fmt = torch.channels_last if args.channels_last else torch.contiguous_format
    nets = {}

    def net_for(width):
        # One network and optimiser per width, built when a case first needs it (as ours).
        if width not in nets:
            torch.manual_seed(0)
            net = ERFNet(num_classes=args.classes, width_multiplier=width).to(device, memory_format=fmt)
            nets[width] = (net, torch.optim.AdamW(net.parameters(), lr=1e-4, weight_decay=1e-3, fused=True))
        return nets[width]

    def autocast():
        return torch.autocast(device.type, dtype=torch.bfloat16, enabled=args.bf16)

    def case_fn(work, batch, px, demo):
        net, opt = net_for(DEMO_WIDTH if demo else args.width)
        x = torch.rand(batch, 3, px, px, device=device).contiguous(memory_format=fmt)
        if work == "train_step":
            labels = torch.randint(0, args.classes, (batch, px, px), device=device)

            def train_step():
                net.train()
                with autocast():
                    logits = net(x).float()
                loss = F.cross_entropy(logits, labels, ignore_index=0)
                opt.zero_grad()
                loss.backward()
                opt.step()

            return train_step

        def forward():
            if work == "fwd_mc":
                mc_mode(net)
            else:
                net.eval()
            with torch.no_grad(), autocast():
                net(x).float()

        return forward

    specs = CASES + DEMO_CASES + (PAPER_CASES if args.paper_scale else [])
    cases = [
        dict(
            name=f"{'demo_' if demo else ''}{work}_{batch}x3x{px}x{px}",
            **timed(case_fn(work, batch, px, demo), args.reps, args.warmup, sync),
        )
        for work, batch, px, demo in specs
    ]
    print(json.dumps({
        "engine": "pytorch",
        "torch_version": torch.__version__.split("+")[0],
        "device": device.type,
        "num_threads": torch.get_num_threads(),
        "channels_last": args.channels_last,
        "bf16": args.bf16,
        "cases": cases,
    }))


if __name__ == "__main__":
    main()
