#!/usr/bin/env python3
"""bench/pytorch_ae.py: the lange2010 autoencoder epoch in PyTorch, for dfq-bench-ae.

The same net as lib/dfq_autoencoder.h's DFQ_TOPOLOGY_LANGE2010 (30x30, r9:30x30, r9:22x22,
r9:15x15, r9:11x11, 113, 57, 29, 15, 8, 2 and its mirror: 20 sigmoid layers, 324 406
connections and 4806 biases) trained the same way: full batch, sum of squared errors, iRprop- (torch.optim.Rprop
is iRprop-) with dfq's step sizes. The receptive-field layers are locally connected (one weight
per connection), windows as dfq_layer_window (centre round(o (n_in - 1) / (n_out - 1)), clipped).

Formulations (--impl), what a PyTorch user would try on a CPU:
  dense          every receptive-field layer a dense Linear whose weight is multiplied by its
                 0/1 mask in every forward pass (so the gradient is masked too);
  band           a receptive-field layer as one small dense product per output row: output row
                 oy sees the 9 input rows around its centre, which are one contiguous range of
                 9 in_w columns of the batch, so x[:, range] @ W[oy] with W[oy] the masked
                 [9 in_w][out_w] block (about 3.3x the connections in multiply-adds, against
                 8-20x for dense; a gather into a [rows][batch][9 in_w] tensor for one
                 torch.bmm was 3x slower than dense here);
  dense-compile, band-compile   the same under torch.compile (inductor, C++ code for the CPU);
  band-bf16      band under torch.autocast("cpu", torch.bfloat16), only where the CPU has
                 AVX512-BF16 or AMX (elsewhere bf16 is emulated and slower; reported as skipped).
Denormals are flushed (torch.set_flush_denormal), as dfq's engine does.

Output, one line per formulation (dfq-bench-ae parses these):
  train IMPL threads=T: s/epoch min/med/max = a/b/c (n=E) cpu/epoch med = c error/image e0 -> e1
  infer IMPL threads=T: batch1 X images/s; batch N: Y images/s
GFLOP/s are counted as 6 FLOP per connection per image, as dfq-bench-ae does.
"""
import argparse
import os
import statistics
import sys
import time

TOPOLOGY = "30x30,r9:30x30,r9:22x22,r9:15x15,r9:11x11,113,57,29,15,8,2"
IMPLS = ["dense", "band", "dense-compile", "band-compile", "band-bf16"]


def parse_units(text):
    units = []
    for part in text.split(","):
        window = 0
        if part[0] == "r":
            w, part = part[1:].split(":")
            window = int(w)
        if "x" in part:
            w, h = part.split("x")
        else:
            w, h = part, 1
        units.append((int(w), int(h), window))
    return units


def layer_specs(text=TOPOLOGY):
    """(in_w, in_h, out_w, out_h, window) of every layer, encoder then mirrored decoder."""
    u = parse_units(text)
    enc = [(u[i][0], u[i][1], u[i + 1][0], u[i + 1][1], u[i + 1][2]) for i in range(len(u) - 1)]
    dec = [(b[2], b[3], b[0], b[1], b[4]) for b in reversed(enc)]
    return enc + dec


def centre(o, n_out, n_in):
    if n_out == 1:
        return (n_in - 1) // 2
    return (2 * o * (n_in - 1) + (n_out - 1)) // (2 * (n_out - 1))


def window(o, n_out, n_in, side):
    c, r = centre(o, n_out, n_in), side // 2
    return max(c - r, 0), min(c + r, n_in - 1)


def row_windows(spec):
    in_w, in_h, out_w, out_h, side = spec
    ys = [window(oy, out_h, in_h, side) for oy in range(out_h)]
    xs = [window(ox, out_w, in_w, side) for ox in range(out_w)]
    return xs, ys


def connections(spec):
    in_w, in_h, out_w, out_h, side = spec
    if not side:
        return in_w * in_h * out_w * out_h
    xs, ys = row_windows(spec)
    return sum(hi - lo + 1 for lo, hi in xs) * sum(hi - lo + 1 for lo, hi in ys)


def band_function(torch):
    """A receptive-field layer as one product per output row (see the module's text), with
    its own backward pass: sliced inputs under plain autograd cost a zeroed full-size
    gradient per slice (most of the time, measured)."""

    class Band(torch.autograd.Function):
        @staticmethod
        def forward(ctx, x, wm, spans):
            out_h, _, out_w = wm.shape
            y = x.new_empty(out_h, x.shape[0], out_w)
            for oy, (a, z) in enumerate(spans):
                torch.mm(x[:, a:z], wm[oy], out=y[oy])
            ctx.save_for_backward(x, wm)
            ctx.spans = spans
            return y.permute(1, 0, 2).reshape(x.shape[0], out_h * out_w)

        @staticmethod
        def backward(ctx, gy):
            x, wm = ctx.saved_tensors
            out_h, _, out_w = wm.shape
            g = gy.view(x.shape[0], out_h, out_w)
            gx = torch.zeros_like(x) if ctx.needs_input_grad[0] else None
            gw = torch.empty_like(wm)
            for oy, (a, z) in enumerate(ctx.spans):
                go = g[:, oy, :]
                if gx is not None:
                    gx[:, a:z].addmm_(go, wm[oy].t())
                torch.mm(x[:, a:z].t(), go, out=gw[oy])
            return gx, gw, None

    return Band.apply


def build(torch, impl, x_count, seed):
    """The net's parameters and a function loss(x) -> sum of squared errors."""
    nn = torch.nn
    g = torch.Generator().manual_seed(seed)
    specs = layer_specs()
    params, layers = [], []
    band = band_function(torch)
    for spec in specs:
        in_w, in_h, out_w, out_h, side = spec
        n_in, n_out = in_w * in_h, out_w * out_h
        b = nn.Parameter(torch.zeros(n_out))
        params.append(b)
        if not side:  # dense layer
            bound = n_in ** -0.5
            w = nn.Parameter((torch.rand(n_out, n_in, generator=g) * 2 - 1) * bound)
            params.append(w)
            layers.append(("linear", w, b, None, None))
            continue
        xs, ys = row_windows(spec)
        if impl.startswith("dense"):
            mask = torch.zeros(out_h, out_w, in_h, in_w)
            for oy, (ylo, yhi) in enumerate(ys):
                for ox, (xlo, xhi) in enumerate(xs):
                    mask[oy, ox, ylo:yhi + 1, xlo:xhi + 1] = 1
            mask = mask.reshape(n_out, n_in)
            fan = mask.sum(1, keepdim=True)
            w = nn.Parameter((torch.rand(n_out, n_in, generator=g) * 2 - 1) * fan.rsqrt() * mask)
            params.append(w)
            layers.append(("masked", w, b, mask, None))
        else:  # band: output row oy reads the input rows row0[oy] .. row0[oy] + rows - 1
            rows = min(side, in_h)
            row0 = [min(max(lo, 0), in_h - rows) for lo, _ in ys]
            mask = torch.zeros(out_h, rows, in_w, out_w)
            for oy, (ylo, yhi) in enumerate(ys):
                for ox, (xlo, xhi) in enumerate(xs):
                    mask[oy, ylo - row0[oy]:yhi - row0[oy] + 1, xlo:xhi + 1, ox] = 1
            mask = mask.reshape(out_h, rows * in_w, out_w)
            fan = mask.sum(1, keepdim=True)
            w = nn.Parameter((torch.rand(out_h, rows * in_w, out_w, generator=g) * 2 - 1) * fan.rsqrt() * mask)
            params.append(w)
            # those rows are one contiguous range of columns of the batch x [batch][in_h in_w]
            spans = [(r0 * in_w, (r0 + rows) * in_w) for r0 in row0]
            layers.append(("band", w, b, mask, spans))

    def forward(x, n_layers=len(layers)):
        for kind, w, b, mask, spans in layers[:n_layers]:
            if kind == "linear":
                x = torch.sigmoid(torch.addmm(b, x, w.t()))
            elif kind == "masked":
                x = torch.sigmoid(torch.addmm(b, x, (w * mask).t()))
            else:  # one small product per output row, on a column range of x (no copy)
                x = torch.sigmoid(band(x, w * mask, spans) + b)
        return x

    def loss(x):
        y = forward(x)
        return ((y - x) ** 2).sum()

    return params, loss, forward


def cpu_has_bf16():
    try:
        with open("/proc/cpuinfo") as f:
            flags = next((line for line in f if line.startswith("flags")), "")
    except OSError:
        return False
    return "avx512_bf16" in flags.split() or "amx_bf16" in flags.split()


def time_training(torch, impl, x, args):
    base = impl.replace("-compile", "").replace("-bf16", "")
    params, loss, _ = build(torch, base, x.shape[0], args.seed)
    opt = torch.optim.Rprop(params, lr=0.1, etas=(0.5, 1.2), step_sizes=(1e-6, 50.0))
    loss_fn = torch.compile(loss) if impl.endswith("-compile") else loss

    def epoch():
        opt.zero_grad(set_to_none=False)
        if impl.endswith("-bf16"):
            with torch.autocast("cpu", dtype=torch.bfloat16):
                e = loss_fn(x)
        else:
            e = loss_fn(x)
        e.backward()
        opt.step()
        return float(e.detach())

    e0 = epoch()
    for _ in range(max(args.warm - 1, 0)):
        epoch()
    wall, cpu = [], []
    for _ in range(args.epochs):
        t0, c0 = time.perf_counter(), time.process_time()
        e1 = epoch()
        wall.append(time.perf_counter() - t0)
        cpu.append((time.process_time() - c0) / args.threads)
    n = x.shape[0]
    print(f"train {impl} threads={args.threads}: s/epoch min/med/max = {min(wall):.4f}/"
          f"{statistics.median(wall):.4f}/{max(wall):.4f} (n={args.epochs}) cpu/epoch med = "
          f"{statistics.median(cpu):.4f} error/image {e0 / n:.1f} -> {e1 / n:.1f}", flush=True)


def time_inference(torch, impl, x, args):
    base = impl.replace("-compile", "").replace("-bf16", "")
    _, _, forward = build(torch, base, x.shape[0], args.seed)
    half = len(layer_specs()) // 2

    def encode(v):
        return forward(v, half)

    enc = torch.compile(encode) if impl.endswith("-compile") else encode
    with torch.inference_mode():
        one = [x[i:i + 1] for i in range(min(x.shape[0], 200))]
        for v in one[:20]:
            enc(v)
        reps = []
        for _ in range(5):
            t0 = time.perf_counter()
            for v in one:
                enc(v)
            reps.append(len(one) / (time.perf_counter() - t0))
        enc(x)
        big = []
        for _ in range(5):
            t0 = time.perf_counter()
            enc(x)
            big.append(x.shape[0] / (time.perf_counter() - t0))
    print(f"infer {impl} threads={args.threads}: batch1 {statistics.median(reps):.0f} images/s; "
          f"batch {x.shape[0]}: {statistics.median(big):.0f} images/s", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--mode", choices=["train", "infer", "all"], default="all")
    ap.add_argument("--impl", default="all", help="comma-separated of " + ", ".join(IMPLS) + ", or all")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--epochs", type=int, default=10)
    ap.add_argument("--warm", type=int, default=2)
    ap.add_argument("--batch", type=int, default=3100)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    impls = IMPLS if args.impl == "all" else args.impl.split(",")
    for impl in impls:
        if impl not in IMPLS:
            ap.error(f"unknown --impl {impl}")
    import torch

    torch.set_num_threads(args.threads)
    try:
        torch.set_num_interop_threads(1)
    except RuntimeError:
        pass
    torch.set_flush_denormal(True)
    # dfq-bench-ae counts the biases as connections too
    assert sum(connections(s) + s[2] * s[3] for s in layer_specs()) == 329212
    bf16 = cpu_has_bf16()
    print(f"torch {torch.__version__} threads={args.threads} cpu capability "
          f"{torch.backends.cpu.get_cpu_capability()} avx512_bf16/amx={'yes' if bf16 else 'no'}", flush=True)
    g = torch.Generator().manual_seed(args.seed)
    x = torch.rand(args.batch, 900, generator=g)
    for impl in impls:
        if impl.endswith("-bf16") and not bf16 and args.impl == "all":
            print(f"torch: {impl} skipped: this CPU has no AVX512-BF16 or AMX, bf16 would be emulated", flush=True)
            continue
        if args.mode in ("train", "all"):
            time_training(torch, impl, x, args)
        if args.mode in ("infer", "all") and not impl.endswith("-bf16"):
            time_inference(torch, impl, x, args)
    import resource

    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"torch peak memory (ru_maxrss): {rss:.1f} MB", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
