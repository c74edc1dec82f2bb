"""Per-pose cost of the Python bindings, to set beside the Rust criterion benchmark
(`cargo bench -p softarm --bench model -- inverse`), on the same two arms and the same poses: the closed-section
two-module arm of the benchmark (its CLOSED_2 description, read from benches/model.rs) and the
built-in stiff-flop-2016 (chord section).

    python crates/softarm-py/benches/batch_overhead.py [--poses 100000] [--repeat 5]

Prints, best of --repeat: a batched inverse_statics call per pose (all cores, GIL released),
wall time and CPU time summed over threads (the latter to compare with the single-thread Rust
figure); a
Python loop of single-pose calls per pose; and a Python loop of forward_kinematics calls, whose
model cost is negligible, as the binding's own per-call overhead.
"""

import argparse
import re
import time
from pathlib import Path

import numpy as np

import softarm

REPO = Path(__file__).resolve().parents[3]


def best(f, repeat, clock=time.perf_counter):
    t = np.inf
    for _ in range(repeat):
        start = clock()
        f()
        t = min(t, clock() - start)
    return t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--poses", type=int, default=100_000)
    ap.add_argument("--loop-poses", type=int, default=2_000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    bench = (REPO / "crates" / "softarm" / "benches" / "model.rs").read_text()
    closed = re.search(r'const CLOSED_2: &str = r#"(.*?)"#;', bench, re.S).group(1)
    arms = [("closed_2_modules", softarm.Arm.from_toml(closed)),
            ("chord_2_modules (stiff-flop-2016)", softarm.Arm.builtin("stiff-flop-2016"))]
    for name, arm in arms:
        n, count = arm.n_modules, args.poses
        # The benchmark's 1000 deterministic poses (benches/model.rs, fn batch), repeated.
        i = np.arange(count)[:, None] % 1000
        k = i + 0.5 * np.arange(n)[None, :]
        th = 0.25 * (1.0 + np.sin(0.37 * k))
        phi = np.pi * np.sin(0.61 * k + np.arange(n)[None, :])
        length = (1.075 + 0.125 * np.cos(0.23 * k)) * arm.lengths
        q = np.stack([th * np.cos(phi), th * np.sin(phi), length], axis=-1)
        tips = arm.forward_kinematics(q)[1]
        k = args.loop_poses
        batch = best(lambda: arm.inverse_statics(tips), args.repeat) / count
        # CPU time of all threads: the per-pose cost of the batch, less sensitive than wall
        # time to other processes on a shared machine.
        cpu = best(lambda: arm.inverse_statics(tips), args.repeat, time.process_time) / count
        loop = best(lambda: [arm.inverse_statics(tips[i]) for i in range(k)], args.repeat) / k
        fk = best(lambda: [arm.forward_kinematics(q[i]) for i in range(k)], args.repeat) / k
        print(f"{name}: batch {batch * 1e6:.2f} µs/pose wall, {cpu * 1e6:.2f} µs/pose CPU ({count} poses), "
              f"loop {loop * 1e6:.2f} µs/pose, per-call overhead (forward_kinematics loop) "
              f"{fk * 1e6:.2f} µs; loop/batch {loop / batch:.2f}×")


if __name__ == "__main__":
    main()
