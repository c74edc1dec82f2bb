"""Measured against modelled pressures, trial by trial: the kind of figure of the STIFF-FLOP
paper's Fig. 4 ("inverse full map to find input pressures to reach certain tip positions in
comparison to actual pressures"), here for the real single module of ../shared/data/ at its
nine published equilibria (examples/stiff-flop-noload-dataset.csv).

    python examples/python/pressures_vs_measured.py [--out FIGURE.png] [--no-plot]

Needs the `softarm` package (`pip install ./crates/softarm-py`) and NumPy; draws the figure
with matplotlib when it is installed (otherwise only prints the table). The robot is the
built-in, not yet identified "stiff-flop-module" (E = 120 kPa is a starting value), so the
errors are those of the unfitted model.
"""

import argparse
import csv
from pathlib import Path

import numpy as np

import softarm

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "examples" / "stiff-flop-noload-dataset.csv"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="pressures_vs_measured.png", help="figure file")
    parser.add_argument("--no-plot", action="store_true", help="print the table only")
    args = parser.parse_args()

    with DATA.open() as f:
        rows = list(csv.DictReader(f))
    trials = [int(r["trial"]) for r in rows]
    # One module: tips (n_trials, 1, 3) in mm, measured gauge pressures in kPa.
    tips_mm = np.array([[[float(r[k]) for k in ("x_mm", "y_mm", "z_mm")]] for r in rows])
    measured_kpa = np.array([[float(r[k]) for k in ("p1_kpa", "p2_kpa", "p3_kpa")] for r in rows])

    arm = softarm.Arm.builtin("stiff-flop-module")
    inverse = arm.inverse_statics(tips_mm, units="mm")
    model_kpa = inverse.pressures[:, 0, :] / 1e3
    # And the other way: where the measured pressures put the tracked point.
    forward = arm.forward_statics(measured_kpa[:, None, :] * 1e3, units="mm")
    tip_error_mm = np.linalg.norm(forward.tracked[:, 0, :] - tips_mm[:, 0, :], axis=1)

    print("trial  measured p1 p2 p3 [kPa]      model p1 p2 p3 [kPa]        forward tip error [mm]")
    for i, t in enumerate(trials):
        m, p = measured_kpa[i], model_kpa[i]
        print(f"{t:5d}  {m[0]:7.2f} {m[1]:7.2f} {m[2]:7.2f}    {p[0]:7.2f} {p[1]:7.2f} {p[2]:7.2f}    {tip_error_mm[i]:8.2f}")
    print(f"mean |Δp| = {np.abs(model_kpa - measured_kpa).mean():.2f} kPa, "
          f"mean tip error = {tip_error_mm.mean():.2f} mm (unfitted model)")

    if args.no_plot:
        return
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure (pip install matplotlib)")
        return
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), sharex=True)
    x = np.arange(len(trials))
    for k, ax in enumerate(axes):
        ax.bar(x - 0.2, measured_kpa[:, k], 0.4, label="measured")
        ax.bar(x + 0.2, model_kpa[:, k], 0.4, label="model (inverse statics)")
        ax.set_ylabel(f"p{k + 1} [kPa]")
        ax.axhline(0.0, color="black", linewidth=0.5)
    axes[0].legend(loc="lower left", fontsize="small")
    axes[0].set_title("stiff-flop-module: pressures to reach the measured tip positions")
    axes[-1].set_xticks(x, [str(t) for t in trials])
    axes[-1].set_xlabel("trial")
    fig.tight_layout()
    fig.savefig(args.out, dpi=120)
    print(f"figure written to {args.out}")


if __name__ == "__main__":
    main()
