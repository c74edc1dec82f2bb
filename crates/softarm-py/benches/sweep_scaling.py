"""How much the Dask engine costs: a sweep of DESIGNS robot designs × POSES poses each, serially
in one thread and on a LocalCluster of 2 single-threaded workers.

    python crates/softarm-py/benches/sweep_scaling.py [--designs 1000] [--poses 1000]
        [--chunk 10] [--workers 2] [--repeat 2]

Each design is a variant of module 1 of stiff-flop-2016 (its Young's modulus, chamber axis
radius and braid angle vary) and its evaluation is the inverse statics of POSES bent poses
(the pressures come back to the client: POSES × 3 float64 per design). Both runs use one
thread per process (RAYON_NUM_THREADS=1, set here before softarm is imported and inherited by
the workers), so the ideal 2-worker time is the serial time / 2; the target is to stay within
1.5× of that (the engine's overhead small against the work). The workers are started and warmed
up (softarm imported) before the clock starts; the best of --repeat runs is kept, as the machine
may be shared. The two runs' results are checked equal bit for bit.
"""

import argparse
import logging
import os
import time

os.environ["RAYON_NUM_THREADS"] = "1"

import numpy as np  # noqa: E402

import softarm  # noqa: E402


def designs(count):
    base = softarm.Arm.builtin("stiff-flop-2016").to_dict()
    module = base["module"][0]
    module.pop("notes", None)
    rng = np.random.default_rng(2026)
    out = []
    for _ in range(count):
        m = dict(module, youngs_modulus_kpa=float(rng.uniform(12.0, 30.0)))
        m["chamber_triad"] = dict(
            module["chamber_triad"],
            inner_radius_mm=2.5,
            outer_radius_mm=3.5,
            axis_radius_mm=float(rng.uniform(5.0, 10.0)),
            braid_angle_deg=float(rng.uniform(60.0, 89.0)),
        )
        out.append({"name": "design", "gravity_m_s2": base["gravity_m_s2"], "module": [m]})
    return out


def configurations(poses):
    rng = np.random.default_rng(7)
    theta = rng.uniform(0.0, 0.5, poses)
    phi = rng.uniform(-np.pi, np.pi, poses)
    stretch = rng.uniform(1.0, 1.1, poses)
    return theta, phi, stretch


def make_evaluate(poses):
    theta, phi, stretch = configurations(poses)

    def evaluate(description):
        arm = softarm.Arm.from_dict(description)
        q = np.stack([theta * np.cos(phi), theta * np.sin(phi), stretch * arm.lengths[0]], axis=-1)
        tips = arm.forward_kinematics(q[:, None, :])[1]
        return arm.inverse_statics(tips, on_error="nan").pressures

    return evaluate


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--designs", type=int, default=1000)
    parser.add_argument("--poses", type=int, default=1000)
    parser.add_argument("--chunk", type=int, default=10, help="designs per Dask task")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=2)
    args = parser.parse_args()

    from distributed import Client, LocalCluster

    items = designs(args.designs)
    evaluate = make_evaluate(args.poses)

    serial_s, serial = np.inf, None
    for _ in range(args.repeat):
        start = time.perf_counter()
        serial = softarm.sweep(items, evaluate)
        serial_s = min(serial_s, time.perf_counter() - start)

    with LocalCluster(
        n_workers=args.workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.CRITICAL,
    ) as cluster, Client(cluster) as client:
        softarm.sweep(items[: 2 * args.workers], evaluate, client)  # warm-up: imports
        dask_s, remote = np.inf, None
        for _ in range(args.repeat):
            start = time.perf_counter()
            remote = softarm.sweep(items, evaluate, client, chunk=args.chunk)
            dask_s = min(dask_s, time.perf_counter() - start)

    same = all(a.tobytes() == b.tobytes() for a, b in zip(serial, remote))
    failed = sum(int(np.isnan(r).any()) for r in serial)
    ideal_s = serial_s / args.workers
    work = args.designs * args.poses
    print(f"{args.designs} designs × {args.poses} poses ({work:,} inverse statics; {failed} designs with a failed pose)")
    print(f"serial, 1 thread:               {serial_s:8.2f} s ({serial_s / work * 1e6:.2f} µs/pose)")
    print(f"LocalCluster, {args.workers} workers × 1 thread: {dask_s:8.2f} s (chunk {args.chunk} designs/task)")
    print(f"ideal (serial / {args.workers}):             {ideal_s:8.2f} s")
    print(f"cluster / ideal = {dask_s / ideal_s:.2f} (target ≤ 1.5); speed-up {serial_s / dask_s:.2f}×")
    print(f"results equal bit for bit: {same}")
    if not same:
        raise SystemExit("the cluster's results differ from the serial run")


if __name__ == "__main__":
    main()
