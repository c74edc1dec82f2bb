#!/usr/bin/env python3
"""softarm's forward statics against PyElastica's static relaxation on one module.

    python pyelastica_vs_softarm.py [--softarm target/release/softarm] [--solves 20000]

Run it through `benches/peer/run`, which makes a throw-away virtual environment with PyElastica
1.0.0, numba and numpy. The case: one hollow silicone module (outer radius 14.1 mm, passage 2.5 mm,
length 20 mm, E = 17.3 kPa, incompressible, 1070 kg/m³), base clamped at the origin, axis +y, no
gravity, a pure tip moment about +z of θ·E·I/L for θ = 10° and 45° (E·I the beam stiffness of the
annulus). The exact answer of either model is a circular arc; softarm's section stiffness is the
plane-strain (4/3)·E·I of its model, so its arc bends 3/4 as far under the same moment, and the
script prints both arcs next to the computed tips. At 90° the E·I arc would fold softarm's section;
the script reports softarm's answer there (an equilibrium inside its domain, or the reason why not)
without timing it.

softarm: `softarm forward` on a CSV of `--solves` identical rows per bend (a batch on every core
of the machine), timed by the wall clock of the whole command, divided by the number of rows.
PyElastica: 40 Cosserat elements with the hollow section's stiffness, mass and inertia, the moment
ramped in over 10 ms on the last element, analytical linear damping at twice the first bending
frequency, position Verlet at dt = 0.3·dx/c, stopped when the tip moves less than 1e-6 m over 1 ms
of simulated time after the ramp; the relaxation loop is timed, after a first short run that lets
numba compile.
"""

import argparse
import csv
import io
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

# The module (SI).
OUTER_RADIUS = 14.1e-3
PASSAGE_RADIUS = 2.5e-3
LENGTH = 20e-3
YOUNGS_MODULUS = 17.3e3
SHEAR_MODULUS = YOUNGS_MODULUS / 3.0  # incompressible: ν = 0.5
DENSITY = 1070.0
AREA = math.pi * (OUTER_RADIUS**2 - PASSAGE_RADIUS**2)
SECOND_MOMENT = math.pi / 4.0 * (OUTER_RADIUS**4 - PASSAGE_RADIUS**4)
EI = YOUNGS_MODULUS * SECOND_MOMENT

BENDS_DEG = (10.0, 45.0)
OUT_OF_DOMAIN_DEG = 90.0
HERE = os.path.dirname(os.path.abspath(__file__))


def moment_for(bend_deg):
    """The tip moment [N·m] that bends a beam of stiffness E·I by `bend_deg` at its tip."""
    return math.radians(bend_deg) * EI / LENGTH


def arc_tip(theta):
    """The tip (x, y) [m] of an arc of length LENGTH from the origin along +y, turned by theta
    about +z (towards -x)."""
    if theta == 0.0:
        return 0.0, LENGTH
    r = LENGTH / theta
    return -r * (1.0 - math.cos(theta)), r * math.sin(theta)


def softarm_forward(exe, moment_nm, solves):
    """Runs `softarm forward` on `solves` identical rows; returns the tip [m], the status of the
    first row and the wall time per solve [s]."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "pressures.csv")
        with open(path, "w") as f:
            f.write("pose,module,p1_kpa,p2_kpa,p3_kpa,mz_nmm\n")
            row = f",1,0,0,0,{moment_nm * 1e3!r}\n"
            for k in range(solves):
                f.write(f"{k + 1}{row}")
        t0 = time.perf_counter()
        run = subprocess.run(
            [exe, "forward", "--robot", os.path.join(HERE, "module.toml"), "--pressures", path],
            capture_output=True,
            text=True,
        )
        wall = time.perf_counter() - t0
    rows = list(csv.DictReader(io.StringIO(run.stdout)))
    if len(rows) != solves:
        sys.exit(f"softarm forward failed (exit {run.returncode}):\n{run.stderr}")
    first = rows[0]
    if first["x_mm"] == "":
        return None, first["status"], wall / solves
    tip = (float(first["x_mm"]) / 1e3, float(first["y_mm"]) / 1e3)
    return tip, first["status"] or "converged", wall / solves


def pyelastica_relax(moment_nm, n_elements=40, ramp_s=0.01, tolerance_m=1e-6, window_s=1e-3):
    """Relaxes the rod under the ramped tip moment; returns the tip [m], the simulated time [s]
    and the wall time of the relaxation loop [s]."""
    import elastica as ea

    class Simulator(ea.BaseSystemCollection, ea.Constraints, ea.Forcing, ea.Damping):
        pass

    class RampedTipCouple(ea.NoForces):
        """A couple about world +z on the last element, ramped linearly from 0 over ramp_s."""

        def __init__(self, moment, ramp):
            super().__init__()
            self.moment = moment
            self.ramp = ramp

        def apply_torques(self, system, time=np.float64(0.0)):
            scale = min(1.0, float(time) / self.ramp)
            world = np.array([0.0, 0.0, self.moment * scale])
            system.external_torques[:, -1] += system.director_collection[..., -1] @ world

    sim = Simulator()
    rod = ea.CosseratRod.straight_rod(
        n_elements,
        np.zeros(3),
        np.array([0.0, 1.0, 0.0]),
        np.array([0.0, 0.0, 1.0]),
        LENGTH,
        OUTER_RADIUS,
        DENSITY,
        youngs_modulus=YOUNGS_MODULUS,
        shear_modulus=SHEAR_MODULUS,
    )
    # straight_rod builds solid discs: give every element the hollow section's values.
    dl = LENGTH / n_elements
    alpha_c = 27.0 / 28.0  # PyElastica's shear correction for ν = 0.5
    shear = np.diag([alpha_c * SHEAR_MODULUS * AREA, alpha_c * SHEAR_MODULUS * AREA, YOUNGS_MODULUS * AREA])
    bend = np.diag([EI, EI, SHEAR_MODULUS * 2.0 * SECOND_MOMENT])
    inertia = DENSITY * dl * np.diag([SECOND_MOMENT, SECOND_MOMENT, 2.0 * SECOND_MOMENT])
    rod.shear_matrix[:] = shear[..., None]
    rod.bend_matrix[:] = bend[..., None]
    rod.mass_second_moment_of_inertia[:] = inertia[..., None]
    rod.inv_mass_second_moment_of_inertia[:] = np.linalg.inv(inertia)[..., None]
    rod.volume[:] = AREA * dl
    rod.radius[:] = math.sqrt(AREA / math.pi)
    element_mass = DENSITY * AREA * dl
    rod.mass[:] = element_mass
    rod.mass[0] = rod.mass[-1] = 0.5 * element_mass

    wave_speed = math.sqrt(YOUNGS_MODULUS / DENSITY)
    dt = 0.3 * dl / wave_speed
    # First bending frequency of a clamped-free beam (β₁L = 1.875) of this section.
    omega1 = 1.875**2 * math.sqrt(EI / (DENSITY * AREA * LENGTH**4))
    sim.append(rod)
    sim.constrain(rod).using(
        ea.OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,)
    )
    sim.add_forcing_to(rod).using(RampedTipCouple, moment=moment_nm, ramp=ramp_s)
    sim.dampen(rod).using(
        ea.AnalyticalLinearDamper, uniform_damping_constant=2.0 * omega1, time_step=dt
    )
    sim.finalize()
    stepper = ea.PositionVerlet()

    steps_per_window = max(1, round(window_s / dt))
    t = np.float64(0.0)
    last = rod.position_collection[:, -1].copy()
    t0 = time.perf_counter()
    while True:
        for _ in range(steps_per_window):
            t = stepper.step(sim, t, dt)
        tip = rod.position_collection[:, -1].copy()
        if not np.all(np.isfinite(tip)):
            sys.exit("PyElastica diverged")
        moved = np.linalg.norm(tip - last)
        last = tip
        if t > ramp_s and moved < tolerance_m:
            break
        if t > 10.0:
            sys.exit("PyElastica did not come to rest in 10 s of simulated time")
    wall = time.perf_counter() - t0
    return (float(tip[0]), float(tip[1])), float(t), wall


def mm(p):
    return f"({p[0] * 1e3:8.4f}, {p[1] * 1e3:8.4f}) mm"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--softarm", default="target/release/softarm")
    ap.add_argument("--solves", type=int, default=20000)
    args = ap.parse_args()

    from importlib.metadata import version

    print(f"PyElastica {version('pyelastica')}, numba {version('numba')}, numpy {np.__version__};"
          f" {os.cpu_count()} cores, load average "
          + " ".join(f"{x:.2f}" for x in os.getloadavg()))
    print("numba compile (a short first run) ...", flush=True)
    t0 = time.perf_counter()
    pyelastica_relax(moment_for(1.0), ramp_s=1e-3, tolerance_m=1.0)
    print(f"  {time.perf_counter() - t0:.1f} s")

    results = []
    for bend in BENDS_DEG:
        m = moment_for(bend)
        print(f"\n{bend:g}° bend (E·I): tip moment {m * 1e3:.4f} N·mm")
        s_tip, s_status, s_time = softarm_forward(args.softarm, m, args.solves)
        print(f"  softarm    tip {mm(s_tip) if s_tip else '-':<28} {s_time * 1e6:10.2f} µs per solve"
              f"  ({args.solves} solves; {s_status})")
        p_tip, p_sim, p_time = pyelastica_relax(m)
        print(f"  PyElastica tip {mm(p_tip):<28} {p_time * 1e3:10.2f} ms per solve"
              f"  ({p_sim * 1e3:.0f} ms simulated)")
        print(f"  arcs: E·I {mm(arc_tip(math.radians(bend)))}, (4/3)·E·I {mm(arc_tip(0.75 * math.radians(bend)))}")
        print(f"  ratio (PyElastica / softarm time): {p_time / s_time:,.0f}×")
        results.append((bend, s_time, p_time))

    m = moment_for(OUT_OF_DOMAIN_DEG)
    s_tip, s_status, _ = softarm_forward(args.softarm, m, 1)
    if s_status == "converged":
        # The plane-strain stiffness and the lengthening body keep softarm's equilibrium inside its
        # domain at this moment, although the E·I arc of 90° would fold the section.
        print(f"\n{OUT_OF_DOMAIN_DEG:g}° bend (E·I): tip moment {m * 1e3:.4f} N·mm: softarm converged, "
              f"tip {mm(s_tip)} (an equilibrium inside its domain: the plane-strain"
              f" stiffness bends it less than the E·I arc); not timed")
    else:
        print(f"\n{OUT_OF_DOMAIN_DEG:g}° bend (E·I): tip moment {m * 1e3:.4f} N·mm: outside softarm's domain "
              f"(κ·r_So > λ1/2: the section would fold), not timed; softarm says: {s_status}")

    print("\n| bend (E·I) | softarm forward, per solve | PyElastica, per static solve | ratio |")
    print("|---|---|---|---|")
    for bend, s_time, p_time in results:
        print(f"| {bend:g}° | {s_time * 1e6:.1f} µs | {p_time * 1e3:.1f} ms | {p_time / s_time:,.0f}× |")


if __name__ == "__main__":
    main()
