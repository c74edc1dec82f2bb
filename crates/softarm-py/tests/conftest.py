"""Shared fixtures: the reference vectors, the reference arms, and the Rust library's own
results through the `softarm` command-line tool (which prints shortest round-trip numbers)."""

import csv
import io
import json
import math
import os
import shutil
import subprocess
from pathlib import Path

import pytest

import softarm

# tests/ -> crates/softarm-py -> crates -> repository root; the shared files sit beside it.
REPO = Path(__file__).resolve().parents[3]
VECTORS = REPO.parent / "shared" / "vectors" / "public.json"


@pytest.fixture(scope="session")
def vectors():
    if not VECTORS.is_file():
        pytest.fail(f"{VECTORS} not found: the shared project files must sit in ../shared/")
    return json.loads(VECTORS.read_text())


def reference_toml(vectors, name, section):
    """The robot description of a reference arm (as crates/softarm/tests/vectors.rs builds it)."""
    text = f'name = "{name}"\ngravity_m_s2 = [0.0, -9.81, 0.0]\nsection = "{section}"\n'
    for m in vectors["arms"][name]["modules"]:
        assert m["braid"]
        text += (
            "[[module]]\n"
            f"length_mm = {m['li'] * 1e3!r}\nouter_radius_mm = {m['rSo'] * 1e3!r}\n"
            f"passage_radius_mm = {m['rSi'] * 1e3!r}\nyoungs_modulus_kpa = {m['E'] / 1e3!r}\n"
            f"weight_n = {m['w']!r}\ntwist_deg = {math.degrees(m['phi_b'])!r}\n"
            "[module.chamber_triad]\n"
            f"axis_radius_mm = {m['rC'] * 1e3!r}\ninner_radius_mm = {m['rii'] * 1e3!r}\n"
            f"outer_radius_mm = {m['roi'] * 1e3!r}\nbraid_angle_deg = {m['gamma0_deg']!r}\n"
            "[[module.tip_body]]\n"
            f"weight_n = {m['fL']!r}\noffset_mm = [0.0, {m['lfs'] * 1e3!r}, 0.0]\n"
        )
    return text


@pytest.fixture(scope="session")
def reference_arm(vectors, tmp_path_factory):
    """(name, section) -> (Arm, path of its TOML file)."""
    cache = {}
    folder = tmp_path_factory.mktemp("robots")

    def get(name, section):
        if (name, section) not in cache:
            path = folder / f"{name}-{section}.toml"
            path.write_text(reference_toml(vectors, name, section))
            cache[name, section] = (softarm.Arm.from_file(path), path)
        return cache[name, section]

    return get


def case_section(case):
    return "chord" if case["mode"] == "exact" else "closed"


class Cli:
    """The `softarm` binary built from this repository (the Rust library's results)."""

    def __init__(self, exe):
        self.exe = exe

    def run(self, *args):
        out = subprocess.run(
            [str(self.exe), *map(str, args)], capture_output=True, text=True, check=False
        )
        if out.returncode not in (0, 1):
            raise AssertionError(f"softarm {' '.join(map(str, args))}: {out.stderr}")
        return json.loads(out.stdout)

    def batch(self, command, robot, columns, poses, tmp_path):
        """Runs `softarm inverse|forward` on poses (list of per-module triples, file units)."""
        buf = io.StringIO()
        w = csv.writer(buf)
        w.writerow(["pose", "module", *columns])
        for i, pose in enumerate(poses):
            for n, t in enumerate(pose):
                w.writerow([i + 1, n + 1, *map(repr, map(float, t))])
        path = tmp_path / f"{command}.csv"
        path.write_text(buf.getvalue())
        flag = "--poses" if command == "inverse" else "--pressures"
        rows = self.run(command, "--robot", robot, flag, path, "--json")
        return [[r for r in rows if r["pose"] == str(i + 1)] for i in range(len(poses))]


@pytest.fixture(scope="session")
def cli():
    exe = os.environ.get("SOFTARM_CLI")
    if exe is None:
        cargo = shutil.which("cargo")
        if cargo is None:
            pytest.skip("cargo not found: cannot build the softarm CLI to compare with")
        subprocess.run(
            [cargo, "build", "--release", "-q", "-p", "softarm-cli"], cwd=REPO, check=True
        )
        meta = subprocess.run(
            [cargo, "metadata", "--format-version", "1", "--no-deps"],
            cwd=REPO,
            check=True,
            capture_output=True,
            text=True,
        )
        exe = Path(json.loads(meta.stdout)["target_directory"]) / "release" / "softarm"
    return Cli(exe)
