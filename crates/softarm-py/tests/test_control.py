"""Bounded inverse statics, path tracking, equilibrium Jacobians and the workspace from Python:
the results equal the library's through the `softarm` CLI bit for bit (the CLI prints
shortest round-trip numbers; unit conversions are done here with the CLI's own operations), and
bad input raises ValueError with the library's message."""

import csv
import io
import subprocess

import numpy as np
import pytest

import softarm

ROBOT = "stiff-flop-2016"


def write_csv(path, columns, poses):
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["pose", "module", *columns])
    for i, pose in enumerate(poses):
        for n, t in enumerate(pose):
            w.writerow([i + 1, n + 1, *map(repr, map(float, t))])
    path.write_text(buf.getvalue())
    return path


def csv_rows(text):
    return list(csv.DictReader(io.StringIO(text)))


@pytest.fixture(scope="module")
def arm():
    return softarm.Arm.builtin(ROBOT)


# Targets [mm]: reachable, and one far outside the workspace (answered with the nearest point).
TARGETS_MM = [
    [[0.0, 21.0, 0.0], [0.0, 49.0, 0.0]],
    [[2.0, 20.5, 1.0], [6.0, 47.0, 2.0]],
    [[0.0, 21.0, 0.0], [150.0, 10.0, 0.0]],
]


def test_inverse_statics_bounded_equals_the_cli_bit_for_bit(arm, cli, tmp_path):
    path = write_csv(tmp_path / "t.csv", ["x_mm", "y_mm", "z_mm"], TARGETS_MM)
    rows = cli.run("inverse", "--bounded", "--robot", ROBOT, "--poses", path, "--json")
    targets = np.array(TARGETS_MM) / 1e3
    res = arm.inverse_statics_bounded(targets)
    assert res.pressures.shape == (3, 2, 3)
    assert res.residual.shape == (3, 2)
    assert res.active.dtype == np.int8
    for i in range(3):
        for n in range(2):
            r = next(r for r in rows if r["pose"] == str(i + 1) and r["module"] == n + 1)
            for k in range(3):
                assert res.pressures[i, n, k] / 1e3 == r[f"p{k + 1}_kpa"]
                assert res.achieved[i, n, k] * 1e3 == r[f"achieved_{'xyz'[k]}_mm"]
            assert res.residual[i, n] * 1e3 == r["residual_mm"]
            active = " ".join(
                f"p{k + 1}={'min' if a < 0 else 'max'}"
                for k, a in enumerate(res.active[i, n])
                if a != 0
            )
            assert active == r["active_bounds"]
            assert bool(res.converged[i]) == r["converged"]
            assert res.termination[i] == r["status"]
    # Within the bounds everywhere; the far target is not reached but answered.
    lo, hi = 0.0, arm.max_pressures[:, None]
    assert (res.pressures >= lo).all() and (res.pressures <= hi).all()
    assert res.residual[2, 1] > 10e-3
    assert res.converged[:2].all()
    # A single pose drops the pose axis and gives the same numbers.
    one = arm.inverse_statics_bounded(targets[1])
    assert one.pressures.shape == (2, 3)
    assert (one.pressures == res.pressures[1]).all()
    assert one.termination == res.termination[1]
    # Millimetres in and out: the same solution to rounding of the unit conversion.
    mm = arm.inverse_statics_bounded(np.array(TARGETS_MM), units="mm")
    np.testing.assert_allclose(mm.pressures, res.pressures, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(mm.residual, res.residual * 1e3, rtol=1e-9, atol=1e-9)


def test_a_feasible_target_gives_the_exact_inverse(arm):
    # The tracked points of pressures well inside the bounds.
    targets = arm.forward_statics(np.array([[10e3, 4e3, 5e3], [6e3, 20e3, 3e3]])).tracked
    exact = arm.inverse_statics(targets)
    assert exact.feasible.all()
    res = arm.inverse_statics_bounded(targets)
    np.testing.assert_allclose(res.pressures, exact.pressures, rtol=0, atol=1e-9 * arm.max_pressures.max())
    assert (res.active == 0).all()
    assert res.residual.max() < 1e-9
    # The achieved points are an equilibrium of the returned pressures.
    fwd = arm.forward_statics(res.pressures)
    np.testing.assert_allclose(fwd.tracked, res.achieved, rtol=0, atol=1e-9)


def test_a_subset_of_modules_with_weights_and_a_reference(arm):
    tip = np.array([[0.004, 0.047, 0.001]])
    res = arm.inverse_statics_bounded(
        tip, modules=[1], weights=[2.0], reference=np.zeros((2, 3)), regularization=1e-9
    )
    assert res.residual.shape == (1,)
    assert res.achieved.shape == (2, 3)
    assert abs(np.linalg.norm(res.achieved[1] - tip[0]) - res.residual[0]) < 1e-15
    assert res.converged


def test_track_equals_the_cli_and_keeps_the_step_limit(arm, cli, tmp_path):
    t = np.linspace(0.0, 2.0 * np.pi, 12)
    path_mm = [
        [[3.0 * np.cos(s), 21.0, 3.0 * np.sin(s)], [12.0 * np.cos(s), 47.0, 12.0 * np.sin(s)]]
        for s in t
    ]
    path = write_csv(tmp_path / "path.csv", ["x_mm", "y_mm", "z_mm"], path_mm)
    out = tmp_path / "track.csv"
    cli_args = ["track", "--robot", ROBOT, "--path", path, "--max-step-kpa", "5", "--out", out]
    done = subprocess.run([str(cli.exe), *map(str, cli_args)], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    rows = csv_rows(out.read_text())
    res = arm.track(np.array(path_mm) / 1e3, max_step=5e3)
    assert res.pressures.shape == (12, 2, 3)
    for i in range(12):
        for n in range(2):
            r = rows[2 * i + n]
            for k in range(3):
                assert float(r[f"p{k + 1}_kpa"]) == res.pressures[i, n, k] / 1e3
                assert float(r[f"achieved_{'xyz'[k]}_mm"]) == res.achieved[i, n, k] * 1e3
            assert float(r["residual_mm"]) == res.residual[i, n] * 1e3
    steps = np.abs(np.diff(res.pressures, axis=0))
    assert steps.max() <= 5e3 * (1 + 1e-12)


def test_jacobian_equals_the_cli_and_finite_differences(arm, cli, tmp_path):
    p_kpa = [[[10.0, 0.0, 5.0], [0.0, 20.0, 0.0]], [[0.0, 0.0, 0.0], [30.0, 0.0, 10.0]]]
    path = write_csv(tmp_path / "p.csv", ["p1_kpa", "p2_kpa", "p3_kpa"], p_kpa)
    rows = cli.run("jacobian", "--robot", ROBOT, "--pressures", path)
    p = np.array(p_kpa) * 1e3
    res = arm.jacobian(p)
    assert res.dx_dp.shape == (2, 6, 6) and res.dx_df.shape == (2, 6, 3)
    assert res.force_module == 1
    for i in range(2):
        assert (res.dx_dp[i] * 1e6 == np.array(rows[i]["dx_dp_mm_per_kpa"])).all()
        assert (res.dx_df[i] * 1e3 == np.array(rows[i]["dx_df_mm_per_n"])).all()
        assert (res.tracked[i] * 1e3 == np.array(rows[i]["tracked_mm"])).all()
    # Central differences of forward statics over one channel (relative 1e-6).
    h = 1.0
    for col in range(6):
        n, k = divmod(col, 3)
        up, down = p[0].copy(), p[0].copy()
        up[n, k] += h
        down[n, k] -= h
        fd = (arm.forward_statics(up).tracked - arm.forward_statics(down).tracked).ravel() / (2 * h)
        scale = np.abs(res.dx_dp[0]).max()
        np.testing.assert_allclose(res.dx_dp[0][:, col], fd, rtol=0, atol=1e-6 * scale)


def test_workspace_samples_are_equilibria_within_the_bounds(arm, tmp_path, cli):
    ws = arm.workspace(40)
    # Samples whose forward statics does not converge are left out (as in the CLI's output).
    kept = ws.tracked.shape[0]
    assert 1 <= kept <= 40
    assert ws.pressures.shape == ws.tracked.shape == (kept, 2, 3)
    assert (ws.pressures >= 0).all() and (ws.pressures <= arm.max_pressures[:, None]).all()
    fwd = arm.forward_statics(ws.pressures)
    np.testing.assert_allclose(fwd.tracked, ws.tracked, rtol=0, atol=1e-9)
    done = subprocess.run(
        [str(cli.exe), "workspace", "--robot", ROBOT, "--samples", "40"],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    rows = csv_rows(done.stdout)
    assert len(rows) == 2 * kept
    for r in rows:
        i, n = int(r["sample"]) - 1, int(r["module"]) - 1
        assert float(r["x_mm"]) == ws.tracked[i, n, 0] * 1e3
        assert float(r["p2_kpa"]) == ws.pressures[i, n, 1] / 1e3


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda a: a.inverse_statics_bounded(np.full((2, 3), np.nan)), "finite"),
        (lambda a: a.inverse_statics_bounded(np.zeros((3, 3))), "targets"),
        (lambda a: a.inverse_statics_bounded(np.zeros((1, 3)) + 0.02, modules=[1], weights=[0.0]), "weight"),
        (lambda a: a.inverse_statics_bounded(np.zeros((1, 3)) + 0.02, modules=[5]), "module"),
        (lambda a: a.inverse_statics_bounded(np.zeros((1, 3)) + 0.02, modules=[0], weights=[1.0, 2.0]), "weights"),
        (lambda a: a.inverse_statics_bounded(np.zeros((0, 3)), modules=[]), "module"),
        (lambda a: a.inverse_statics_bounded(np.zeros((2, 3)), units="cm"), "units"),
        (lambda a: a.track(np.zeros((2, 3))), "path"),
        (lambda a: a.jacobian(np.full((2, 3), np.inf)), "finite"),
        (lambda a: a.jacobian(np.zeros((2, 3)), force_module=7), "module"),
        (lambda a: a.workspace(0), "samples"),
        (lambda a: a.workspace(10, loads={"forces": [[0, 0, 0], [0, np.nan, 0]]}), "finite"),
    ],
)
def test_bad_input_raises_value_error_with_the_message(arm, call, message):
    with pytest.raises(ValueError, match=message):
        call(arm)
