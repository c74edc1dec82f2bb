"""Conformance: the bindings on ../shared/vectors/public.json, against the reference values
(independent implementation, 1e-9 relative as the file prescribes) and against the Rust
library's own results through the CLI (1e-12 relative: the same code, so only the unit
conversions of the CLI's mm/kPa/deg columns may differ, by a few ulp)."""

import math

import numpy as np
import pytest

from conftest import case_section

REF = 1e-9
RUST = 1e-12


def close(got, want, rel, scale, what):
    got, want = np.asarray(got, float), np.asarray(want, float)
    tol = rel * np.maximum(np.abs(want), 1e-3 * scale)
    bad = np.abs(got - want) > tol
    assert not bad.any(), f"{what}: got {got[bad]}, want {want[bad]}"


def case_q(case):
    return np.array([[*m["Theta"], m["l"]] for m in case["modules"]])


def inverse_runs(case):
    runs = [(case_section(case), case["pressures"])]
    if "pressures_exact_section" in case:
        runs.append(("chord", case["pressures_exact_section"]))
    return runs


def test_inverse_statics_matches_reference_and_rust(vectors, reference_arm, cli, tmp_path):
    checked = 0
    for case in vectors["cases"]:
        tips = case["input"].get("world_tip_positions")
        if tips is None:
            continue
        for section, want in inverse_runs(case):
            arm, path = reference_arm(case["arm"], section)
            tag = f"{case['arm']} {case['name']} ({section})"
            res = arm.inverse_statics(np.array(tips))
            np.testing.assert_allclose(res.q, case_q(case), rtol=0, atol=1e-12, err_msg=tag)
            want = np.array(want)
            scale = np.abs(want).max(axis=1, keepdims=True)
            close(res.pressures, want, REF, scale, f"{tag} pressures vs reference")
            # The same pose through the Rust CLI (mm in, kPa out).
            mm = np.array(tips) * 1e3
            rust = cli.batch("inverse", path, ["x_mm", "y_mm", "z_mm"], [mm], tmp_path)[0]
            mm_res = arm.inverse_statics(mm, units="mm")
            p_rust = np.array([[r["p1_kpa"], r["p2_kpa"], r["p3_kpa"]] for r in rust]) * 1e3
            close(mm_res.pressures, p_rust, RUST, scale, f"{tag} pressures vs Rust")
            assert list(mm_res.feasible) == [r["feasible"] for r in rust], tag
            l_rust = np.array([r["length_mm"] for r in rust]) / 1e3
            close(mm_res.q[:, 2], l_rust, RUST, 0.02, f"{tag} l vs Rust")
            kappa = np.hypot(mm_res.q[:, 0], mm_res.q[:, 1]) / mm_res.q[:, 2]
            k_rust = np.array([r["kappa_per_m"] for r in rust])
            # κ scale 1/l ≈ 50 1/m: a straight module's κ is rounding (~1e-14 1/m) in both.
            close(kappa, k_rust, RUST, 50.0, f"{tag} kappa vs Rust")
            checked += 1
    assert checked >= 9, f"only {checked} inverse cases"


def test_forward_statics_matches_reference_and_rust(vectors, reference_arm, cli, tmp_path):
    checked = 0
    for case in vectors["cases"]:
        fwd = case.get("forward", {})
        if "q" not in fwd:
            continue
        arm, path = reference_arm(case["arm"], case_section(case))
        tag = f"{case['arm']} {case['name']}"
        p = np.array(fwd.get("input_pressures", case["input"].get("pressures")))
        res = arm.forward_statics(p)
        assert res.converged, f"{tag}: {res.termination}"
        close(res.tips, fwd["world_tip_positions"], REF, 0.05, f"{tag} tips vs reference")
        rust = cli.batch("forward", path, ["p1_kpa", "p2_kpa", "p3_kpa"], [p / 1e3], tmp_path)[0]
        res_mm = arm.forward_statics((p / 1e3) * 1e3, units="mm")
        tips_rust = np.array([[r["x_mm"], r["y_mm"], r["z_mm"]] for r in rust])
        close(res_mm.tracked, tips_rust, RUST, 50.0, f"{tag} tips vs Rust")
        assert int(res_mm.iterations) == rust[0]["iterations"], tag
        assert bool(res_mm.converged) == rust[0]["converged"], tag
        close(res_mm.min_eigenvalue, rust[0]["min_eigenvalue"], RUST, 1.0, f"{tag} eig vs Rust")
        close(res_mm.q[:, 2], [r["length_mm"] / 1e3 for r in rust], RUST, 0.02, f"{tag} l")
        # The reference Hessian is taken at the case's pose, where forward statics lands; it is
        # a finite-difference one (~1e-8 relative).
        eig = np.sort(case["hessian_eigs"])
        assert abs(float(res.min_eigenvalue) - eig[0]) <= 1e-7 * eig[-1], tag
        checked += 1
    assert checked >= 7, f"only {checked} forward cases"


def test_energies_match_reference_and_rust(vectors, reference_arm, cli):
    checked = 0
    for case in vectors["cases"]:
        modes = [("chord", "W_S_exact")]
        if "W_S_closed" in case["modules"][0]:
            modes.append(("closed", "W_S_closed"))
        for section, key in modes:
            arm, path = reference_arm(case["arm"], section)
            tag = f"{case['arm']} {case['name']} ({section})"
            q = case_q(case)
            e = arm.energy(q)
            assert e.body.shape == (arm.n_modules,)
            assert e.chambers.shape == e.volumes.shape == (arm.n_modules, 3)
            if "potential_loads" in case:
                close(e.loads, case["potential_loads"], REF, 0.0, f"{tag} V")
            for n, m in enumerate(case["modules"]):
                wscale = 17e3 * 0.02 * 1.4e-2**2
                close(e.body[n], m[key], REF, wscale, f"{tag} W_S{n + 1}")
                close(e.chambers[n], m["W_C"], REF, wscale * 0.05, f"{tag} W_C{n + 1}")
                close(e.volumes[n], m["v_C"], REF, 0.0, f"{tag} v_C{n + 1}")
                kappa = math.hypot(q[n, 0], q[n, 1]) / q[n, 2]
                phi = math.degrees(math.atan2(q[n, 1], q[n, 0]))
                rust = cli.run(
                    "energy", "--robot", path, "--module", n + 1, "--kappa-per-m", repr(float(kappa)),
                    "--phi-deg", repr(phi), "--length-mm", repr(float(q[n, 2] * 1e3)), "--json",
                )
                close(e.body[n], rust["w_s_j"], RUST, wscale, f"{tag} W_S{n + 1} vs Rust")
                close(e.chambers[n], rust["w_c_j"], RUST, wscale * 0.05, f"{tag} W_C vs Rust")
                close(e.volumes[n], rust["v_c_m3"], RUST, 0.0, f"{tag} v_C vs Rust")
                checked += 1
    assert checked >= 20, f"only {checked} module cases"


@pytest.mark.parametrize("section", ["chord", "closed"])
def test_total_potential_is_energies_minus_gas_work_plus_loads(vectors, reference_arm, section):
    arm, _ = reference_arm("G", section)
    case = next(c for c in vectors["cases"] if c["arm"] == "G" and c["name"] == "large_bend_m1")
    q = case_q(case)
    p = np.array(case["pressures"])
    e = arm.energy(q, pressures=p)
    e0 = arm.energy(q)
    gas = np.sum(p * e.volumes)  # one chamber per channel in a triad
    want = e.body.sum() + e.chambers.sum() - gas + e.loads
    assert abs(float(e.potential) - float(want)) <= 1e-12 * abs(float(want))
    assert abs(float(e0.potential) - float(e0.body.sum() + e0.chambers.sum() + e0.loads)) <= 1e-15
