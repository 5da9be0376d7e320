"""Where f's training spends its time in Atari, and what makes it cheaper: one training step
of the paper's torso on 84 x 84 frames (32 8x8/4, 64 4x4/2, 400 units), forward and backward
over a GDO minibatch of 4 x 64 frames, side by side in one process, taking turns:

    eager             as `train_eigenfunction` runs it (NCHW)
    channels-last     the network and the frames in channels-last memory format
    compiled          `torch.compile` of the eager network
    channels-last, compiled

Then the frozen trunk's features for 1024 frames (the option policy's inputs), both formats.

    python benchmarks/atari_cnn_speed.py [--threads 1] [--json]
        [--out docs/results/atari_cnn_speed.json]
"""

from __future__ import annotations

import argparse
import copy
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch  # noqa: E402
from common import per_call_ms, report  # noqa: E402

from covering.nets import cnn  # noqa: E402


def training_step(base: torch.nn.Module, frames: torch.Tensor, *, channels_last: bool,
                  compiled: bool):
    """One Adam step of a copy of `base` on `frames`, as the chosen variant runs it."""
    net = copy.deepcopy(base)
    if channels_last:
        net = net.to(memory_format=torch.channels_last)
        frames = frames.contiguous(memory_format=torch.channels_last)
    run = torch.compile(net) if compiled else net
    optimiser = torch.optim.Adam(net.parameters(), lr=1e-3)

    def step():
        loss = run(frames).square().mean()
        optimiser.zero_grad(set_to_none=True)
        loss.backward()
        optimiser.step()

    return step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--n", type=int, default=5, help="calls per timing")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--out")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    base = cnn((84, 84, 1), (400,), 2)
    frames = torch.rand(256, 1, 84, 84)
    variants = {"eager": (False, False), "channels-last": (True, False),
                "compiled": (False, True), "channels-last, compiled": (True, True)}
    steps, compile_seconds = {}, {}
    for name, (last, compiled) in variants.items():
        started = time.perf_counter()
        steps[name] = training_step(base, frames, channels_last=last, compiled=compiled)
        steps[name]()   # the first call compiles
        compile_seconds[name] = time.perf_counter() - started
    results = dict(zip(variants, per_call_ms(*steps.values(), n=args.n), strict=True))
    torso = base[0]
    many = torch.rand(1024, 1, 84, 84)
    last_torso = copy.deepcopy(torso).to(memory_format=torch.channels_last)
    last_many = many.contiguous(memory_format=torch.channels_last)
    with torch.no_grad():
        results["trunk, 1024 frames, eager"], results["trunk, 1024 frames, channels-last"] = (
            per_call_ms(lambda: torso(many), lambda: last_torso(last_many), n=2))
    lines = ["| call | ms per call | against eager | first call (s) |", "|---|---:|---:|---:|"]
    for name, ms in results.items():
        eager = results["eager" if name in variants else "trunk, 1024 frames, eager"]
        first = f"{compile_seconds[name]:.1f}" if name in compile_seconds else ""
        lines.append(f"| {name} | {ms:.1f} | {eager / ms:.2f}x | {first} |")
    report(args.out, args.json, results,
           {"threads": args.threads, "torch": torch.__version__, "batch": 256,
            "compile_seconds": compile_seconds}, "\n".join(lines))


if __name__ == "__main__":
    main()
