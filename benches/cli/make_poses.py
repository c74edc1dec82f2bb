#!/usr/bin/env python3
"""Writes a large `softarm inverse` input for the CLI speed figures of the README.

    python3 benches/cli/make_poses.py ROBOT POSES OUT.csv [--distinct 1000] [--max-kpa 3]
        [--softarm target/release/softarm]

ROBOT is a built-in name or a TOML file (e.g. benches/cli/arm-g.toml). The script draws
`--distinct` pressure sets uniformly in [0, --max-kpa] kPa per channel (fixed seed), computes
their equilibria with `softarm forward`, and writes POSES poses (pose ids 1..POSES) that cycle
through those tip positions, so that every pose is reachable and the file is the same on every
run. Only the Python standard library is used.
"""

import argparse
import csv
import io
import random
import subprocess
import sys
import tempfile


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("robot")
    ap.add_argument("poses", type=int)
    ap.add_argument("out")
    ap.add_argument("--distinct", type=int, default=1000)
    ap.add_argument("--max-kpa", type=float, default=3.0)
    ap.add_argument("--softarm", default="target/release/softarm")
    args = ap.parse_args()

    modules = int(
        subprocess.run(
            [args.softarm, "robot", "show", args.robot],
            check=True,
            capture_output=True,
            text=True,
        ).stdout.count("[[module]]")
    )
    rng = random.Random(14)
    with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False) as f:
        f.write("pose,module,p1_kpa,p2_kpa,p3_kpa\n")
        for k in range(args.distinct):
            for m in range(modules):
                p = [rng.uniform(0.0, args.max_kpa) for _ in range(3)]
                f.write(f"{k + 1},{m + 1},{p[0]!r},{p[1]!r},{p[2]!r}\n")
        pressures = f.name
    fwd = subprocess.run(
        [args.softarm, "forward", "--robot", args.robot, "--pressures", pressures],
        capture_output=True,
        text=True,
    )
    if fwd.returncode != 0:
        sys.exit(f"softarm forward failed:\n{fwd.stderr}")
    tips = [
        (row["x_mm"], row["y_mm"], row["z_mm"])
        for row in csv.DictReader(io.StringIO(fwd.stdout))
    ]
    assert len(tips) == args.distinct * modules
    with open(args.out, "w") as out:
        out.write("pose,module,x_mm,y_mm,z_mm\n")
        for pose in range(args.poses):
            k = pose % args.distinct
            for m in range(modules):
                x, y, z = tips[k * modules + m]
                out.write(f"{pose + 1},{m + 1},{x},{y},{z}\n")


if __name__ == "__main__":
    main()
