"""The Python API: constructors and round trips, shapes and dtypes, units, loads, and the
exceptions for bad input."""

import threading
import time

import numpy as np
import pytest

import softarm
from conftest import REPO


@pytest.fixture(scope="module")
def arm():
    return softarm.Arm.builtin("stiff-flop-2016")


def poses(arm, count, seed=0, theta=0.4, stretch=(1.0, 1.1)):
    """Reachable configurations q (count, n_modules, 3) and their tracked points (m)."""
    rng = np.random.default_rng(seed)
    n = arm.n_modules
    th = rng.uniform(0.0, theta, (count, n))
    phi = rng.uniform(-np.pi, np.pi, (count, n))
    length = rng.uniform(*stretch, (count, n)) * arm.lengths
    q = np.stack([th * np.cos(phi), th * np.sin(phi), length], axis=-1)
    return q, arm.forward_kinematics(q)[1]


def test_builtins_and_files():
    assert softarm.builtin_names() == ["stiff-flop-2016", "stiff-flop-module"]
    for name in softarm.builtin_names():
        a = softarm.Arm.builtin(name)
        assert a.name == name and repr(a).startswith("Arm(")
    assert softarm.Arm.builtin("stiff-flop-2016").n_modules == 2
    assert softarm.Arm.builtin("stiff-flop-module").n_modules == 1
    from_file = softarm.Arm.from_file(REPO / "robots" / "stiff-flop-2016.toml")
    assert from_file.to_dict() == softarm.Arm.builtin("stiff-flop-2016").to_dict()
    np.testing.assert_array_equal(from_file.max_pressures, [100e3, 100e3])
    np.testing.assert_array_equal(from_file.lengths, [0.020, 0.0282])


def test_unknown_robot_and_bad_files(tmp_path):
    with pytest.raises(ValueError, match='unknown robot "stiff-flop-2017"'):
        softarm.Arm.builtin("stiff-flop-2017")
    with pytest.raises(FileNotFoundError, match="cannot read robot description"):
        softarm.Arm.from_file(tmp_path / "missing.toml")
    text = (REPO / "robots" / "stiff-flop-2016.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("length_mm = 20.0", "length_cm = 2.0", 1))
    with pytest.raises(ValueError, match="length_cm"):
        softarm.Arm.from_file(bad)
    bad.write_text(text.replace("youngs_modulus_kpa = 17.324", "youngs_modulus_kpa = -17.324", 1))
    with pytest.raises(ValueError, match=r"(?s)invalid robot description.*youngs_modulus_kpa = -17.324: must be positive"):
        softarm.Arm.from_file(bad)


def test_dict_and_toml_round_trips(arm):
    d = arm.to_dict()
    assert d["name"] == "stiff-flop-2016" and len(d["module"]) == 2
    again = softarm.Arm.from_dict(d)
    assert again.to_dict() == d
    assert softarm.Arm.from_toml(arm.to_toml()).to_dict() == d
    try:
        import tomllib
    except ImportError:  # Python < 3.11
        tomllib = None
    if tomllib is not None:
        assert tomllib.loads(arm.to_toml()) == d
    q, tips = poses(arm, 4)
    np.testing.assert_array_equal(
        again.inverse_statics(tips).pressures, arm.inverse_statics(tips).pressures
    )
    # An edited dict is a different robot: doubling E doubles the elastic part of the pressures.
    stiffer = dict(d, module=[dict(m, youngs_modulus_kpa=2 * m["youngs_modulus_kpa"]) for m in d["module"]])
    p1 = arm.inverse_statics(tips).pressures
    p2 = softarm.Arm.from_dict(stiffer).inverse_statics(tips).pressures
    assert np.abs(p2 - p1).max() > 0.1 * np.abs(p1).max()
    with pytest.raises(ValueError, match="unknown field"):
        softarm.Arm.from_dict(dict(d, colour="red"))
    with pytest.raises(ValueError, match="invalid robot description"):
        softarm.Arm.from_dict(dict(d, module=[]))


def test_shapes_and_dtypes(arm):
    n = arm.n_modules
    q, tips = poses(arm, 7)
    inv = arm.inverse_statics(tips)
    assert inv.pressures.shape == (7, n, 3) and inv.pressures.dtype == np.float64
    assert inv.feasible.shape == (7, n) and inv.feasible.dtype == np.bool_
    assert inv.q.shape == (7, n, 3) and inv.q.dtype == np.float64
    np.testing.assert_allclose(inv.q, q, rtol=0, atol=1e-12)
    fwd = arm.forward_statics(inv.pressures)
    assert fwd.tips.shape == fwd.tracked.shape == fwd.q.shape == (7, n, 3)
    assert fwd.converged.shape == fwd.iterations.shape == fwd.residual.shape == (7,)
    assert fwd.min_eigenvalue.shape == (7,) and fwd.min_eigenvalue.dtype == np.float64
    assert fwd.converged.dtype == np.bool_ and fwd.iterations.dtype == np.int64
    assert fwd.termination == ["converged"] * 7
    # Forward statics of the inverse's pressures returns to the poses (tips to 1e-9 mm).
    np.testing.assert_allclose(fwd.tracked, tips, rtol=0, atol=1e-12)
    e = arm.energy(q, pressures=inv.pressures)
    assert e.body.shape == (7, n) and e.chambers.shape == e.volumes.shape == (7, n, 3)
    assert e.loads.shape == e.potential.shape == (7,)
    # A single pose (n_modules, 3) drops the pose axis, and equals the batch entry exactly.
    one = arm.inverse_statics(tips[3])
    assert one.pressures.shape == (n, 3) and one.feasible.shape == (n,)
    np.testing.assert_array_equal(one.pressures, inv.pressures[3])
    f1 = arm.forward_statics(inv.pressures[3])
    assert f1.tips.shape == (n, 3) and f1.converged.shape == () and f1.termination == "converged"
    np.testing.assert_array_equal(f1.q, fwd.q[3])
    assert arm.energy(q[3]).body.shape == (n,)
    # Lists, integer arrays and non-contiguous views are accepted and read in logical order.
    np.testing.assert_array_equal(arm.inverse_statics(tips[3].tolist()).pressures, one.pressures)
    fortran = np.asfortranarray(tips)
    np.testing.assert_array_equal(arm.inverse_statics(fortran).pressures, inv.pressures)
    np.testing.assert_array_equal(arm.inverse_statics(tips[::2]).pressures, inv.pressures[::2])
    zero = arm.forward_statics(np.zeros((n, 3), dtype=np.int32))
    assert bool(zero.converged)


def test_units(arm):
    q, tips = poses(arm, 3)
    metres = arm.inverse_statics(tips)
    millimetres = arm.inverse_statics(tips * 1e3, units="mm")
    np.testing.assert_allclose(millimetres.pressures, metres.pressures, rtol=1e-12, atol=1e-9)
    fwd = arm.forward_statics(metres.pressures, units="mm")
    np.testing.assert_allclose(fwd.tracked, tips * 1e3, rtol=0, atol=1e-9)
    np.testing.assert_allclose(arm.forward_kinematics(q, units="mm")[0], arm.forward_kinematics(q)[0] * 1e3)
    with pytest.raises(ValueError, match='units must be "m" or "mm"'):
        arm.inverse_statics(tips, units="cm")


def test_tip_loads_round_trip(arm):
    q, tips = poses(arm, 5, seed=3)
    n = arm.n_modules
    shared = {"forces": [[0.0, 0.0, 0.0], [0.02, -0.05, 0.01]], "moments": np.zeros((n, 3))}
    rng = np.random.default_rng(4)
    per_pose = {"forces": rng.uniform(-0.03, 0.03, (5, n, 3)), "moments": rng.uniform(-2e-4, 2e-4, (5, n, 3))}
    free = arm.inverse_statics(tips).pressures
    for loads in (shared, per_pose):
        inv = arm.inverse_statics(tips, loads=loads)
        assert np.abs(inv.pressures - free).max() > 1.0  # Pa: the load matters
        fwd = arm.forward_statics(inv.pressures, loads=loads)
        assert fwd.converged.all(), fwd.termination
        np.testing.assert_allclose(fwd.tracked, tips, rtol=0, atol=1e-10)
        # Single pose with the per-pose loads of pose 2.
        one = arm.inverse_statics(tips[2], loads={k: np.asarray(v)[2] if np.ndim(v) == 3 else v for k, v in loads.items()})
        np.testing.assert_array_equal(one.pressures, inv.pressures[2])
    # Gravity work: the loads' potential drops by f·Δr when a force is added.
    e0 = arm.energy(q)
    e1 = arm.energy(q, loads={"forces": [[0.0, 0.0, 0.0], [0.0, -1.0, 0.0]]})
    tip_y = arm.forward_kinematics(q)[0][:, 1, 1]
    np.testing.assert_allclose(e1.loads - e0.loads, tip_y, rtol=1e-12)
    with pytest.raises(ValueError, match="unknown key"):
        arm.inverse_statics(tips, loads={"force": np.zeros((n, 3))})
    with pytest.raises(ValueError, match="loads"):
        arm.inverse_statics(tips, loads=[1, 2, 3])
    with pytest.raises(ValueError, match="has 4 poses, the batch has 5"):
        arm.inverse_statics(tips, loads={"forces": np.zeros((4, n, 3))})
    bad = np.zeros((n, 3))
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="module 2: force or its point is not finite"):
        arm.inverse_statics(tips, loads={"forces": bad})


def test_load_points_move_where_the_force_acts(arm):
    q, tips = poses(arm, 5, seed=5)
    n = arm.n_modules
    f = [[0.0, 0.0, 0.0], [0.02, -0.05, 0.01]]
    at_tip = arm.inverse_statics(tips, loads={"forces": f}).pressures
    explicit = arm.inverse_statics(tips, loads={"forces": f, "points": np.zeros((n, 3))}).pressures
    np.testing.assert_array_equal(at_tip, explicit)
    lever = {"forces": f, "points": [[0.0, 0.0, 0.0], [0.0, 0.0145, 0.0]]}
    inv = arm.inverse_statics(tips, loads=lever)
    assert np.abs(inv.pressures - at_tip).max() > 1.0  # Pa: the lever matters
    fwd = arm.forward_statics(inv.pressures, loads=lever)
    assert fwd.converged.all(), fwd.termination
    np.testing.assert_allclose(fwd.tracked, tips, rtol=0, atol=1e-10)
    bad = np.zeros((n, 3))
    bad[1, 0] = np.inf
    with pytest.raises(ValueError, match="module 2: force or its point is not finite"):
        arm.inverse_statics(tips, loads={"forces": f, "points": bad})


def test_feasibility_and_non_convergence_are_reported(arm):
    n = arm.n_modules
    # Straight and shorter than at rest: the chambers would have to pull (negative pressure).
    q = np.array([[0.0, 0.0, 0.9 * l] for l in arm.lengths])
    tips = arm.forward_kinematics(q)[1]
    inv = arm.inverse_statics(tips)
    assert not inv.feasible.any() and (inv.pressures < 0).all()
    # Above the pressure limit (100 kPa): module 2 stretched threefold.
    q[:, 2] = 3.0 * arm.lengths
    inv = arm.inverse_statics(arm.forward_kinematics(q)[1])
    assert not inv.feasible.all() and (inv.pressures > arm.max_pressures[:, None]).any()
    fwd = arm.forward_statics(np.full((n, 3), 5e3), max_iterations=1)
    assert not bool(fwd.converged) and fwd.termination == "iteration limit reached"
    assert int(fwd.iterations) == 1
    with pytest.raises(ValueError, match="tolerance"):
        arm.forward_statics(np.zeros((n, 3)), tolerance=0.0)


@pytest.mark.parametrize(
    "shape", [(3,), (3, 3), (2, 2), (4, 3, 3), (1, 2, 3, 4), (2, 4), ()]
)
def test_bad_shapes_raise_value_error(arm, shape):
    x = np.zeros(shape)
    for call in (arm.inverse_statics, arm.forward_statics, arm.energy, arm.forward_kinematics):
        with pytest.raises(ValueError, match=r"must have shape \(n_poses, 2, 3\) or \(2, 3\)"):
            call(x)
    with pytest.raises(ValueError, match="array of numbers"):
        arm.inverse_statics([["a", "b", "c"], ["d", "e", "f"]])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_raises_value_error(arm, bad):
    q, tips = poses(arm, 4)
    tips[2, 1, 0] = bad
    with pytest.raises(ValueError, match="pose 2: module 2: tip position is not a finite number"):
        arm.inverse_statics(tips)
    p = np.zeros((4, 2, 3))
    p[1, 0, 2] = bad
    with pytest.raises(ValueError, match="pose 1: module 1: pressure is not a finite number"):
        arm.forward_statics(p)
    with pytest.raises(ValueError, match="pose 1: module 1: pressure is not a finite number"):
        arm.energy(q, pressures=p)
    q[3, 0, 0] = bad
    with pytest.raises(ValueError, match="pose 3: module 1: q"):
        arm.energy(q)
    with pytest.raises(ValueError, match="pose 3: module 1: q is not a finite number"):
        arm.forward_kinematics(q)
    with pytest.raises(ValueError, match="module 1"):
        arm.forward_statics(np.zeros((2, 3)), start=q[3])


def test_unreachable_and_out_of_domain_poses_raise_value_error(arm):
    q, tips = poses(arm, 6)
    # Module 1's tip below its base on the axis needs θ = 2π; the first bad pose is named.
    tips[4, 0] = [0.0, -0.01, 0.0]
    tips[5, 0] = [0.0, -0.02, 0.0]
    with pytest.raises(ValueError, match=r"pose 4: module 1: θ = .*θ < 2π"):
        arm.inverse_statics(tips)
    with pytest.raises(ValueError, match=r"module 1: θ"):
        arm.inverse_statics(tips[5])
    # Module 2's tip on module 1's axis below module 1's tip (module 1 straight): module 2 named.
    tips[3] = [[0.0, 0.02, 0.0], [0.0, 0.01, 0.0]]
    with pytest.raises(ValueError, match=r"^pose 3: module 2: θ = "):
        arm.inverse_statics(tips)
    # Bent beyond the fold limit of the flexure map: outside the model's domain.
    far = q[:2].copy()
    far[1, 0] = [1.0, 0.0, arm.lengths[0]]
    with pytest.raises(ValueError, match=r"pose 1: module 1: κ·r_So = .* must stay below"):
        arm.energy(far)
    with pytest.raises(ValueError, match=r"pose 1: module 1: κ·r_So"):
        arm.inverse_statics(arm.forward_kinematics(far)[1])


def test_batches_release_the_gil(arm):
    """Another Python thread runs while a batch computes (it could not if the GIL were held)."""
    # Long enough (~0.25 s on an idle machine) that the batch outlasts many switch intervals.
    _, tips = poses(arm, 100_000)
    done = threading.Event()
    ticks = 0

    def work():
        arm.inverse_statics(tips)
        done.set()

    t = threading.Thread(target=work)
    start = time.perf_counter()
    t.start()
    while not done.is_set():
        ticks += 1
        time.sleep(0)
    t.join()
    elapsed = time.perf_counter() - start
    assert elapsed > 0.05, "batch too short to tell"
    # With the GIL held the loop would stall for the whole batch (one tick at most per switch
    # interval of 5 ms); released, it spins freely.
    assert ticks > 20 * elapsed / 0.005, f"{ticks} ticks in {elapsed:.3f} s"


def test_stubs_and_docstrings_describe_the_module():
    """The installed package ships py.typed and stubs naming exactly the runtime API."""
    import ast
    from pathlib import Path

    package = Path(softarm.__file__).parent
    assert (package / "py.typed").is_file()
    tree = ast.parse((package / "_softarm.pyi").read_text())
    classes = {c.name: c for c in tree.body if isinstance(c, ast.ClassDef)}
    assert set(classes) == {
        "Arm",
        "InverseResult",
        "ForwardResult",
        "EnergyResult",
        "IdentifyResult",
        "BoundedResult",
        "JacobianResult",
        "WorkspaceResult",
    }
    for name, node in classes.items():
        stubbed = {f.name for f in node.body if isinstance(f, ast.FunctionDef)}
        runtime = {a for a in dir(getattr(softarm, name)) if not a.startswith("_")}
        assert stubbed == runtime, name
    assert "Pa" in softarm.Arm.inverse_statics.__doc__
    assert "units" in softarm.Arm.forward_statics.__doc__
    assert "J" in softarm.EnergyResult.body.__doc__
