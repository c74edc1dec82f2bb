"""A design sweep on Dask: chamber axis radius × braid angle of a single STIFF-FLOP-like module,
scored by the volume of its reachable workspace and by the pressure it needs for a target bend.

    python examples/python/design_sweep.py                      # a 2-worker LocalCluster
    python examples/python/design_sweep.py --workers 4          # more local workers
    python examples/python/design_sweep.py --address tcp://SCHEDULER:8786   # a real cluster
    python examples/python/design_sweep.py --serial             # no Dask at all
    options: --radii 5:10:6 --angles 60:89:6 --samples 6 --out design_sweep.png --no-plot

Needs the `softarm` package with its Dask extra (`pip install "softarm[dask]"`, or
`pip install ./crates/softarm-py[dask]` from this repository) and matplotlib for the figure.

The design is module 1 of the built-in "stiff-flop-2016" arm with a smaller chamber triad (inner
radius 2.5 mm, outer 3.5 mm) whose axis radius r_C and braid angle γ0 are swept. Each design is
scored by two numbers:

* **workspace volume** [mm³]: the region the tracked point X(p) sweeps over the pressure box
  [0, p_max]³. Three chambers at 120° give two bending directions and an elongation, so the
  map p → X is one-to-one and the volume is that of the image of the box: the box is cut
  into samples³ cells, forward statics (`on_error="nan"`) maps their corners, and each cell's
  image is measured as six tetrahedra. Cells with a corner that failed or did not converge
  are left out.
* **pressure for a 30° bend** [kPa]: channel 1 alone is raised from 0 to p_max (forward statics
  at 41 pressures) and the pressure at which the bend angle θ = √(Θx² + Θz²) reaches 30° is
  interpolated; NaN when p_max does not reach it.

The same code runs serially, on a LocalCluster and on a real cluster: `softarm.sweep` only
needs a Client (or a scheduler address), and every design travels as a plain dict.
"""

import argparse
import logging
import copy
import sys
import time

import numpy as np

import softarm

TARGET_BEND_DEG = 30.0
BEND_STEPS = 41


def design(axis_radius_mm, braid_angle_deg):
    """The robot description (a dict of Arm.to_dict()'s form) of one design."""
    base = softarm.Arm.builtin("stiff-flop-2016").to_dict()
    module = copy.deepcopy(base["module"][0])
    module["chamber_triad"].update(
        axis_radius_mm=float(axis_radius_mm),
        braid_angle_deg=float(braid_angle_deg),
        inner_radius_mm=2.5,
        outer_radius_mm=3.5,
    )
    module.pop("notes", None)
    return {
        "name": f"r_C={axis_radius_mm:g}mm,gamma0={braid_angle_deg:g}deg",
        "gravity_m_s2": base["gravity_m_s2"],
        "section": "auto",
        "module": [module],
    }


# The six tetrahedra of a cube (corner k = 4 i + 2 j + l for offsets i, j, l), all sharing the
# diagonal from corner 0 to corner 7.
CUBE_TETRAHEDRA = [(0, 1, 3, 7), (0, 3, 2, 7), (0, 2, 6, 7), (0, 6, 4, 7), (0, 4, 5, 7), (0, 5, 1, 7)]


def image_volume(points, usable):
    """Volume [mm³] of the image of a grid of cells: the sum over cells of the volumes of the
    six tetrahedra of each cell's image (points (n+1, n+1, n+1, 3), mm). Cells with a corner
    whose solve failed or did not converge are left out."""
    n = points.shape[0] - 1
    offsets = [(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)]
    corner = [points[i : i + n, j : j + n, k : k + n] for i, j, k in offsets]
    ok = np.logical_and.reduce([usable[i : i + n, j : j + n, k : k + n] for i, j, k in offsets])
    total = np.zeros(ok.shape)
    for a, b, c, d in CUBE_TETRAHEDRA:
        edges = np.stack([corner[b] - corner[a], corner[c] - corner[a], corner[d] - corner[a]], axis=-1)
        total += np.abs(np.linalg.det(np.where(ok[..., None, None], edges, 0.0))) / 6.0
    return float(total[ok].sum()) if ok.any() else float("nan")


def evaluate(description, samples=6):
    """Scores of one design: {"volume_mm3": float, "pressure_kpa": float}."""
    arm = softarm.Arm.from_dict(description)
    p_max = float(arm.max_pressures[0])

    # Workspace volume: the images of the cells of a samples³ grid over the pressure box.
    corners = np.linspace(0.0, p_max, samples + 1)
    grid = np.stack(np.meshgrid(corners, corners, corners, indexing="ij"), axis=-1)
    fwd = arm.forward_statics(grid.reshape(-1, 1, 3), on_error="nan")
    points = fwd.tracked[:, 0, :].reshape(samples + 1, samples + 1, samples + 1, 3) * 1e3  # mm
    usable = (fwd.ok & fwd.converged).reshape(samples + 1, samples + 1, samples + 1)
    volume_mm3 = image_volume(points, usable)

    # Pressure of channel 1 for the target bend.
    p1 = np.linspace(0.0, p_max, BEND_STEPS)
    pressures = np.zeros((BEND_STEPS, 1, 3))
    pressures[:, 0, 0] = p1
    fwd = arm.forward_statics(pressures, on_error="nan")
    bend = np.degrees(np.hypot(fwd.q[:, 0, 0], fwd.q[:, 0, 1]))
    usable = fwd.ok & fwd.converged
    pressure_kpa = float("nan")
    above = np.nonzero(usable & (bend >= TARGET_BEND_DEG))[0]
    if above.size and above[0] > 0 and usable[above[0] - 1]:
        i = above[0]
        t = (TARGET_BEND_DEG - bend[i - 1]) / (bend[i] - bend[i - 1])
        pressure_kpa = float((p1[i - 1] + t * (p1[i] - p1[i - 1])) / 1e3)
    return {"volume_mm3": volume_mm3, "pressure_kpa": pressure_kpa}


def _evaluate_with(samples):
    # A closure over `samples`: cloudpickle sends it (and this module's functions) by value.
    return lambda description: evaluate(description, samples)


def run_sweep(radii_mm, angles_deg, samples=6, client=None, chunk=1):
    """The scores over the grid radii × angles: {"volume_mm3", "pressure_kpa"}, each an array
    (len(radii_mm), len(angles_deg)). client: None (serial), a dask Client or an address."""
    if client is not None and __name__ != "__main__":
        # Imported as a module (not run as a script): the workers cannot import it by name.
        import cloudpickle

        cloudpickle.register_pickle_by_value(sys.modules[__name__])
    designs = [design(r, g) for r in radii_mm for g in angles_deg]
    scores = softarm.sweep(designs, _evaluate_with(samples), client, chunk=chunk)
    shape = (len(radii_mm), len(angles_deg))
    return {
        key: np.array([s[key] for s in scores]).reshape(shape)
        for key in ("volume_mm3", "pressure_kpa")
    }


def grid(text):
    """'start:stop:count' → a linspace."""
    start, stop, count = text.split(":")
    return np.linspace(float(start), float(stop), int(count))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--radii", type=grid, default=grid("5:10:6"), help="r_C grid, mm (start:stop:count)")
    parser.add_argument("--angles", type=grid, default=grid("60:89:6"), help="γ0 grid, deg (start:stop:count)")
    parser.add_argument("--samples", type=int, default=6, help="pressure grid per axis for the volume")
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--serial", action="store_true", help="run in this process, without Dask")
    where.add_argument("--address", help="scheduler address of a running Dask cluster")
    parser.add_argument("--workers", type=int, default=2, help="LocalCluster workers (default 2)")
    parser.add_argument("--out", default="design_sweep.png", help="figure file")
    parser.add_argument("--no-plot", action="store_true", help="print the table only")
    args = parser.parse_args()

    client = cluster = None
    if args.address:
        from distributed import Client

        client = Client(args.address)
    elif not args.serial:
        from distributed import Client, LocalCluster

        cluster = LocalCluster(
            n_workers=args.workers,
            threads_per_worker=1,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        )
        client = Client(cluster)
    start = time.perf_counter()
    try:
        scores = run_sweep(args.radii, args.angles, args.samples, client)
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    elapsed = time.perf_counter() - start
    where = "serially" if client is None else (args.address or f"on a {args.workers}-worker LocalCluster")

    print(f"{len(args.radii) * len(args.angles)} designs {where} in {elapsed:.2f} s")
    print("r_C [mm]  γ0 [deg]   workspace [mm³]   p for a 30° bend [kPa]")
    for i, r in enumerate(args.radii):
        for j, g in enumerate(args.angles):
            print(f"{r:8.2f}  {g:8.2f}   {scores['volume_mm3'][i, j]:15.1f}   {scores['pressure_kpa'][i, j]:10.2f}")

    if args.no_plot:
        return
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure (pip install matplotlib)")
        return
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), constrained_layout=True)
    def edges(values):  # cell edges around grid values (for imshow's extent)
        step = values[1] - values[0] if len(values) > 1 else 1.0
        return values[0] - step / 2, values[-1] + step / 2

    extent = [*edges(args.angles), *edges(args.radii)]
    from matplotlib.colors import LogNorm

    panels = [
        ("volume_mm3", "reachable workspace volume [mm³] (log scale)", "viridis", LogNorm()),
        ("pressure_kpa", f"channel-1 pressure for a {TARGET_BEND_DEG:g}° bend [kPa] (blank: > p_max)", "magma_r", None),
    ]
    for ax, (key, title, cmap, norm) in zip(axes, panels):
        image = ax.imshow(
            scores[key], origin="lower", aspect="auto", extent=extent, cmap=cmap, norm=norm,
            interpolation="nearest",
        )
        fig.colorbar(image, ax=ax)
        ax.set_xlabel("braid angle γ0 [deg]")
        ax.set_ylabel("chamber axis radius r_C [mm]")
        ax.set_title(title)
    fig.suptitle("softarm design sweep: module 1 of stiff-flop-2016 with a 2.5/3.5 mm chamber triad")
    fig.savefig(args.out, dpi=120)
    print(f"figure: {args.out}")


if __name__ == "__main__":
    main()
