"""Per-convolution speed of the demo network's block convolutions in libtorch (the library
the Rust network runs on), batch 16, channels-last: the forward pass and the weight gradient
through libtorch (oneDNN), and the weight gradient as one GEMM per kernel tap over the rows
that tap reads inside the input (taps that read only zero padding skipped), the alternative
that docs/PERFORMANCE.md measures against oneDNN's im2col path for the dilated ones.

    .venv/bin/python tools/conv_probe.py [threads]
"""

import sys
import time

import torch


def median_ms(f, reps=30):
    for _ in range(5):
        f()
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return sorted(times)[reps // 2] * 1e3


def tap_weight_grad(x, g, axis, d):
    """dW[:, k, :] = sum over pixels of g^T x shifted by (k - 1) d along `axis` (NHWC views)."""
    length = x.shape[1 + axis]
    out = x.new_zeros(g.shape[3], 3, x.shape[3])
    for k in range(3):
        s = (k - 1) * d
        lo, hi = max(0, -s), min(length, length - s)
        if hi <= lo:
            continue  # this tap reads only padding: its gradient is zero
        gs, xs = g.narrow(1 + axis, lo, hi - lo), x.narrow(1 + axis, lo + s, hi - lo)
        out[:, k] = torch.tensordot(gs, xs, dims=([0, 1, 2], [0, 1, 2]))
    return out


def main():
    threads = int(sys.argv[1]) if len(sys.argv) > 1 else 2
    torch.set_num_threads(threads)
    print(f"{threads} threads; ms, medians of 30; GFLOP/s of the weight gradient in brackets")
    print("| channels x px | kernel | dilation | forward | weight grad (libtorch) | weight grad (per tap) |")
    print("|---|---|---|---|---|---|")
    cl = torch.channels_last
    for c, px, dilations in [(32, 24, [1]), (64, 12, [1, 2, 4, 8, 16]), (8, 48, [1])]:
        for d in dilations:
            for axis, kernel in [(0, (3, 1)), (1, (1, 3))]:
                pad = (d, 0) if axis == 0 else (0, d)
                dil = (d, 1) if axis == 0 else (1, d)
                x = torch.randn(16, c, px, px).contiguous(memory_format=cl)
                w = torch.randn(c, c, *kernel).contiguous(memory_format=cl)
                g = torch.randn(16, c, px, px).contiguous(memory_format=cl)
                xn, gn = x.permute(0, 2, 3, 1), g.permute(0, 2, 3, 1)

                def libtorch():
                    return torch.ops.aten.convolution_backward(
                        g, x, w, [c], [1, 1], list(pad), list(dil), False, [0, 0], 1,
                        [False, True, False])[1]

                ours = tap_weight_grad(xn, gn, axis, d)
                reference = libtorch().reshape(c, c, 3).permute(0, 2, 1)
                err = (ours - reference).abs().max() / reference.abs().max()
                assert err < 1e-4, f"per-tap weight gradient off by {err:.1e}"
                flops = 2 * 3 * c * c * 16 * px * px / 1e6
                t_fwd = median_ms(lambda: torch.nn.functional.conv2d(x, w, None, 1, pad, dil))
                t_lib = median_ms(libtorch)
                t_tap = median_ms(lambda: tap_weight_grad(xn, gn, axis, d))
                print(f"| {c} x {px}² | {kernel[0]}x{kernel[1]} | {d} | {t_fwd:.3f} "
                      f"| {t_lib:.3f} ({flops / t_lib:.0f}) | {t_tap:.3f} ({flops / t_tap:.0f}) |")


if __name__ == "__main__":
    main()
