"""Python at scale: every public object pickles and deep-copies to an equal one, an Arm sent to
other processes computes bit for bit what it computes here, batches survive bad rows with
on_error="nan", and softarm.sweep on a 2-worker Dask LocalCluster equals a serial run exactly."""

import copy
import logging
import multiprocessing
import importlib.util
import pickle
import sys
from concurrent.futures import ProcessPoolExecutor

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


def every_result(arm):
    """One object of each public result type, from the arm's methods (batch and single-pose)."""
    q, tips = poses(arm, 5)
    inv = arm.inverse_statics(tips)
    fit = softarm.Arm.builtin("stiff-flop-module").identify(
        REPO / "examples" / "stiff-flop-noload-dataset.csv",
        ["youngs_modulus_kpa"],
        max_iterations=5,
    )
    return {
        "InverseResult": inv,
        "InverseResult (single pose)": arm.inverse_statics(tips[0]),
        "ForwardResult": arm.forward_statics(inv.pressures),
        "ForwardResult (single pose)": arm.forward_statics(inv.pressures[0]),
        "EnergyResult": arm.energy(q, pressures=inv.pressures),
        "BoundedResult": arm.inverse_statics_bounded(tips[:2]),
        "BoundedResult (track)": arm.track(tips[:3], max_step=5e3),
        "JacobianResult": arm.jacobian(inv.pressures[:2]),
        "WorkspaceResult": arm.workspace(20),
        "IdentifyResult": fit,
    }


def fields(obj):
    return [name for name in dir(obj) if not name.startswith("_")]


def assert_same(a, b):
    """Equal field by field, arrays in dtype, shape and bits."""
    assert type(a) is type(b)
    for name in fields(a):
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            assert x.dtype == y.dtype and x.shape == y.shape, name
            assert x.tobytes() == y.tobytes(), name
        elif isinstance(x, softarm.Arm):
            assert x == y and x.to_toml() == y.to_toml(), name
        else:
            assert x == y, name


def test_arm_pickles_and_deep_copies_to_an_equal_arm():
    for name in softarm.builtin_names():
        arm = softarm.Arm.builtin(name)
        for again in (pickle.loads(pickle.dumps(arm)), copy.deepcopy(arm), copy.copy(arm)):
            assert isinstance(again, softarm.Arm)
            assert again == arm and again.to_dict() == arm.to_dict()
            assert again.name == arm.name and again.warnings == arm.warnings
    assert softarm.Arm.builtin("stiff-flop-2016") != softarm.Arm.builtin("stiff-flop-module")
    # Hashable, consistently with ==: a set of arms holds each robot once.
    arms = {softarm.Arm.builtin(n) for n in softarm.builtin_names() * 2}
    assert len(arms) == 2
    assert hash(pickle.loads(pickle.dumps(arm))) == hash(arm)
    assert softarm.Arm.builtin("stiff-flop-2016") != "stiff-flop-2016"
    # An edited description is a different arm, and pickles as itself.
    d = softarm.Arm.builtin("stiff-flop-2016").to_dict()
    d["module"][0]["youngs_modulus_kpa"] = 20.0
    edited = softarm.Arm.from_dict(d)
    assert edited != softarm.Arm.builtin("stiff-flop-2016")
    assert pickle.loads(pickle.dumps(edited)).to_dict()["module"][0]["youngs_modulus_kpa"] == 20.0


def test_an_unpickled_arm_computes_the_same_bits(arm):
    q, tips = poses(arm, 50, seed=3)
    again = pickle.loads(pickle.dumps(arm, protocol=pickle.HIGHEST_PROTOCOL))
    assert_same(again.inverse_statics(tips), arm.inverse_statics(tips))
    p = arm.inverse_statics(tips).pressures
    assert_same(again.forward_statics(p), arm.forward_statics(p))


def test_every_result_type_pickles_and_deep_copies_to_an_equal_object(arm):
    results = every_result(arm)
    public = {n for n in softarm.__all__ if n.endswith("Result")}
    assert {type(r).__name__ for r in results.values()} == public
    for label, result in results.items():
        for again in (
            pickle.loads(pickle.dumps(result)),
            pickle.loads(pickle.dumps(result, protocol=0)),
            copy.deepcopy(result),
        ):
            assert again == result, label
            assert not (again != result), label
            assert_same(again, result)
        assert repr(pickle.loads(pickle.dumps(result))) == repr(result)


def test_result_equality_sees_every_field(arm):
    _, tips = poses(arm, 3)
    a = arm.inverse_statics(tips)
    b = arm.inverse_statics(tips)
    assert a == b
    moved = tips.copy()
    moved[2, 1, 0] += 1e-6
    assert arm.inverse_statics(moved) != a
    assert arm.inverse_statics(tips[:2]) != a  # another shape
    assert a != arm.forward_statics(a.pressures)  # another type
    assert a != "InverseResult"
    # The constructor takes the fields in order (what unpickling calls).
    rebuilt = softarm.InverseResult(a.pressures, a.feasible, a.q, a.ok, a.errors)
    assert rebuilt == a
    assert softarm.InverseResult(a.pressures, ~a.feasible, a.q, a.ok, a.errors) != a


def _inverse_in_worker(arm_and_tips):
    arm, tips = arm_and_tips
    return arm.inverse_statics(tips), arm.forward_statics(arm.inverse_statics(tips).pressures)


# Python ≥ 3.12 warns that forking a multi-threaded process may deadlock the child: exactly the
# case this test shows handled.
@pytest.mark.filterwarnings("ignore:This process .* is multi-threaded:DeprecationWarning")
@pytest.mark.parametrize("start_method", ["fork", "spawn"])
def test_an_arm_through_a_process_pool_gives_the_same_results_bit_for_bit(arm, start_method):
    chunks = [poses(arm, 40, seed=s)[1] for s in range(4)]
    module = softarm.Arm.builtin("stiff-flop-module")
    module_tips = module.forward_statics(np.full((40, 1, 3), 30e3) * [1.0, 0.5, 0.0]).tracked
    jobs = [(arm, c) for c in chunks] + [(module, module_tips)]
    # A batch of ≥ 32 poses here first: the parallel pool exists in this process when it
    # forks, and the forked workers (batches of 40 poses: parallel too) must not wait on it.
    arm.inverse_statics(chunks[0])
    context = multiprocessing.get_context(start_method)
    with ProcessPoolExecutor(max_workers=2, mp_context=context) as pool:
        remote = list(pool.map(_inverse_in_worker, jobs, timeout=300))
    for (a, tips), (inv, fwd) in zip(jobs, remote):
        assert_same(inv, a.inverse_statics(tips))
        assert_same(fwd, a.forward_statics(a.inverse_statics(tips).pressures))


# --- on_error ---------------------------------------------------------------------------------


def test_on_error_nan_gives_nan_exactly_at_the_bad_rows(arm):
    q, tips = poses(arm, 8, seed=5)
    bad = [2, 5, 6]
    broken = tips.copy()
    broken[2, 0] = [0.0, -0.01, 0.0]  # module 1 below its base: needs θ = 2π
    broken[5, 1, 0] = np.nan  # not a number
    broken[6, 0] = [0.0, -0.02, 0.0]
    good = [i for i in range(8) if i not in bad]
    with pytest.raises(ValueError, match=r"pose 2: module 1: θ"):
        arm.inverse_statics(broken)
    with pytest.raises(ValueError, match=r"pose 2: module 1: θ"):
        arm.inverse_statics(broken, on_error="raise")
    res = arm.inverse_statics(broken, on_error="nan")
    reference = arm.inverse_statics(tips[good])
    np.testing.assert_array_equal(res.ok, [i not in bad for i in range(8)])
    assert res.ok.dtype == np.bool_
    assert np.isnan(res.pressures[bad]).all() and np.isnan(res.q[bad]).all()
    assert not res.feasible[bad].any()
    np.testing.assert_array_equal(res.pressures[good], reference.pressures)
    np.testing.assert_array_equal(res.q[good], reference.q)
    np.testing.assert_array_equal(res.feasible[good], reference.feasible)
    assert [e is None for e in res.errors] == list(res.ok)
    assert "module 1: θ" in res.errors[2] and "θ" in res.errors[6]
    assert "module 2: tip position is not a finite number" in res.errors[5]
    # The messages are the library's, as the raising mode gives them for each pose alone.
    for i in bad:
        with pytest.raises(ValueError) as raised:
            arm.inverse_statics(broken[i])
        assert str(raised.value) == res.errors[i]
    # Without failures the default mode gives the same object with an all-True mask.
    clean = arm.inverse_statics(tips)
    assert clean.ok.all() and clean.errors == [None] * 8
    assert arm.inverse_statics(tips, on_error="nan") == clean
    # A single pose: a 0-d mask and one message.
    single = arm.inverse_statics(broken[2], on_error="nan")
    assert single.ok.shape == () and not single.ok and "θ" in single.errors
    assert np.isnan(single.pressures).all()


def test_on_error_nan_for_forward_energy_bounded_and_jacobian(arm):
    q, tips = poses(arm, 6, seed=7)
    p = arm.inverse_statics(tips).pressures
    bad_p = p.copy()
    bad_p[1, 0, 2] = np.inf
    bad_p[4, 1, 0] = 1e300  # beyond the accepted magnitude
    good = [0, 2, 3, 5]

    fwd = arm.forward_statics(bad_p, on_error="nan")
    ref = arm.forward_statics(p[good])
    np.testing.assert_array_equal(fwd.ok, [True, False, True, True, False, True])
    for name in ("tips", "tracked", "q", "residual", "min_eigenvalue"):
        assert np.isnan(getattr(fwd, name)[[1, 4]]).all(), name
        np.testing.assert_array_equal(getattr(fwd, name)[good], getattr(ref, name), err_msg=name)
    np.testing.assert_array_equal(fwd.iterations[[1, 4]], [-1, -1])
    np.testing.assert_array_equal(fwd.iterations[good], ref.iterations)
    assert not fwd.converged[[1, 4]].any() and fwd.converged[good].all()
    assert [fwd.termination[i] for i in (1, 4)] == ["failed", "failed"]
    assert [fwd.termination[i] for i in good] == ref.termination
    assert "pressure is not a finite number" in fwd.errors[1]
    assert "beyond the accepted magnitude" in fwd.errors[4]
    with pytest.raises(ValueError, match="pose 1: module 1: pressure is not a finite number"):
        arm.forward_statics(bad_p)

    energy = arm.energy(q, pressures=bad_p, on_error="nan")
    ref_e = arm.energy(q[good], pressures=p[good])
    for name in ("body", "chambers", "volumes", "loads", "potential"):
        assert np.isnan(getattr(energy, name)[[1, 4]]).all(), name
        np.testing.assert_array_equal(getattr(energy, name)[good], getattr(ref_e, name))
    np.testing.assert_array_equal(energy.ok, fwd.ok)

    jac = arm.jacobian(bad_p, on_error="nan")
    ref_j = arm.jacobian(p[good])
    for name in ("dx_dp", "dx_df", "tracked", "q"):
        assert np.isnan(getattr(jac, name)[[1, 4]]).all(), name
        np.testing.assert_array_equal(getattr(jac, name)[good], getattr(ref_j, name))
    np.testing.assert_array_equal(jac.ok, fwd.ok)
    assert jac.force_module == 1

    bad_t = tips.copy()
    bad_t[3, 0, 1] = np.nan
    bounded = arm.inverse_statics_bounded(bad_t, on_error="nan")
    keep = [0, 1, 2, 4, 5]
    ref_b = arm.inverse_statics_bounded(tips[keep])
    np.testing.assert_array_equal(bounded.ok, [True, True, True, False, True, True])
    for name in ("pressures", "achieved", "residual", "q"):
        assert np.isnan(getattr(bounded, name)[3]).all(), name
        np.testing.assert_array_equal(getattr(bounded, name)[keep], getattr(ref_b, name))
    assert (bounded.active[3] == 0).all() and not bounded.converged[3]
    assert bounded.termination[3] == "failed" and "finite" in bounded.errors[3]
    # Results with failed rows pickle to equal objects too (NaN rows compare equal).
    for r in (fwd, energy, jac, bounded):
        assert pickle.loads(pickle.dumps(r)) == r


@pytest.mark.parametrize("value", ["ignore", "NaN", "", "warn"])
def test_a_bad_on_error_is_a_value_error_naming_it(arm, value):
    _, tips = poses(arm, 2)
    p = arm.inverse_statics(tips).pressures
    q = arm.inverse_statics(tips).q
    calls = [
        lambda: arm.inverse_statics(tips, on_error=value),
        lambda: arm.forward_statics(p, on_error=value),
        lambda: arm.energy(q, on_error=value),
        lambda: arm.inverse_statics_bounded(tips, on_error=value),
        lambda: arm.jacobian(p, on_error=value),
    ]
    for call in calls:
        with pytest.raises(ValueError, match=f'on_error must be "raise" or "nan", got "{value}"'):
            call()


# --- softarm.sweep ----------------------------------------------------------------------------


def _tip_pressures(description):
    """A small evaluation: the pressures holding a fixed bent pose, for one design."""
    arm = softarm.Arm.from_dict(description)
    q = np.array([[0.2, 0.1, 1.05 * arm.lengths[0]]])
    return arm.inverse_statics(arm.forward_kinematics(q)[1]).pressures


def _designs(count):
    base = softarm.Arm.builtin("stiff-flop-module").to_dict()
    out = []
    for i in range(count):
        d = copy.deepcopy(base)
        d["module"][0]["youngs_modulus_kpa"] = 100.0 + 5.0 * i
        out.append(d)
    return out


def test_sweep_serially_is_the_plain_loop():
    designs = _designs(5)
    seen = []
    got = softarm.sweep(designs, _tip_pressures, on_result=lambda i, r: seen.append(i))
    assert seen == [0, 1, 2, 3, 4]
    for d, r in zip(designs, got):
        np.testing.assert_array_equal(r, _tip_pressures(d))
    # Pressures are linear in E here: the designs differ.
    assert not np.array_equal(got[0], got[1])
    assert softarm.sweep([], _tip_pressures) == []
    for chunk in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="chunk must be an integer"):
            softarm.sweep(designs, _tip_pressures, chunk=chunk)
    with pytest.raises(ValueError, match="unknown field"):
        softarm.sweep([dict(designs[0], colour="red")], _tip_pressures)


def load_example():
    path = REPO / "examples" / "python" / "design_sweep.py"
    spec = importlib.util.spec_from_file_location("design_sweep", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip(
        "distributed", reason="dask.distributed not installed (pip install softarm[dask])"
    )
    cluster = distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        dashboard_address=None,
        silence_logs=logging.CRITICAL,
    )
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


def test_sweep_on_a_two_worker_local_cluster_equals_a_serial_run(dask_client):
    import cloudpickle

    # This test module is not importable on the workers: send its functions by value.
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    designs = _designs(9)
    serial = softarm.sweep(designs, _tip_pressures)
    arrived = []
    for chunk in (1, 4):
        remote = softarm.sweep(
            designs, _tip_pressures, dask_client, chunk=chunk, on_result=lambda i, r: arrived.append(i)
        )
        assert len(remote) == len(serial)
        for a, b in zip(remote, serial):
            assert a.tobytes() == b.tobytes()
    assert sorted(arrived) == sorted(list(range(9)) * 2)
    # Both workers took part.
    assert len(dask_client.scheduler_info()["workers"]) == 2
    # An error of the evaluation comes back as itself.
    with pytest.raises(ValueError, match="unknown field"):
        softarm.sweep([designs[0], dict(designs[1], colour="red")], _tip_pressures, dask_client)
    # Pose chunks of one arm: the same as the whole batch.
    arm = softarm.Arm.builtin("stiff-flop-2016")
    _, tips = poses(arm, 300, seed=11)
    parts = softarm.sweep(
        np.array_split(tips, 6), lambda t: arm.inverse_statics(t, on_error="nan").pressures, dask_client
    )
    assert np.concatenate(parts).tobytes() == arm.inverse_statics(tips).pressures.tobytes()


def test_design_sweep_example_on_a_local_cluster_equals_serial(dask_client):
    example = load_example()
    radii, angles = [6.0, 8.0], [75.0, 85.0]
    serial = example.run_sweep(radii, angles, samples=4, client=None)
    remote = example.run_sweep(radii, angles, samples=4, client=dask_client)
    assert serial.keys() == remote.keys()
    for key in serial:
        assert serial[key].tobytes() == remote[key].tobytes(), key
    volume, pressure = serial["volume_mm3"], serial["pressure_kpa"]
    assert volume.shape == pressure.shape == (2, 2)
    assert np.isfinite(volume).all() and (volume > 0).all()
    # A larger axis radius gives a longer lever: a bend of the target angle needs less pressure.
    finite = np.isfinite(pressure)
    assert finite.any()
    for j in range(2):
        if finite[:, j].all():
            assert pressure[1, j] < pressure[0, j]


# --- the description's material model from Python ------------------------------------------


def test_the_material_model_is_reachable_from_python(arm):
    q, tips = poses(arm, 6, seed=13, theta=0.6)
    d = arm.to_dict()

    def with_material(material):
        e = copy.deepcopy(d)
        for m in e["module"]:
            m["material"] = material
        return softarm.Arm.from_dict(e)

    neo = arm.inverse_statics(tips).pressures
    # Yeoh with C2 = C3 = 0 is the neo-Hookean body.
    zero = with_material({"model": "yeoh", "c2_kpa": 0.0, "c3_kpa": 0.0})
    np.testing.assert_allclose(zero.inverse_statics(tips).pressures, neo, rtol=1e-12, atol=1e-9)
    # C2 > 0 stiffens the body at large strain: the same poses need more pressure.
    yeoh = with_material({"model": "yeoh", "c2_kpa": 0.5, "c3_kpa": 0.0})
    material = yeoh.to_dict()["module"][0]["material"]
    assert material["model"] == "yeoh" and material["c2_kpa"] == 0.5 and material.get("c3_kpa", 0.0) == 0.0
    assert pickle.loads(pickle.dumps(yeoh)) == yeoh and yeoh != arm
    stiffer = yeoh.inverse_statics(tips).pressures
    assert np.linalg.norm(stiffer) > np.linalg.norm(neo) * (1 + 1e-4)
    with pytest.raises(ValueError, match="material"):
        with_material({"model": "yeoh", "c2_kpa": -1.0, "c3_kpa": -1.0})


def test_each_method_has_its_own_docstring_with_units():
    arm_type = softarm.Arm
    assert arm_type.forward_kinematics.__doc__.startswith("Forward kinematics")
    assert "Identification" not in arm_type.forward_kinematics.__doc__
    assert arm_type.identify.__doc__.startswith("Identification")
    assert "Forward kinematics" not in arm_type.identify.__doc__
    for name in ("inverse_statics", "forward_statics", "energy", "inverse_statics_bounded", "jacobian"):
        doc = getattr(arm_type, name).__doc__
        assert 'on_error: "raise" (default)' in doc and '"nan"' in doc, name
    assert "m/Pa" in arm_type.jacobian.__doc__ and "Pa" in arm_type.workspace.__doc__
    assert "Pa" in arm_type.track.__doc__ and "m/Pa" in arm_type.inverse_statics_bounded.__doc__
    for cls in (softarm.InverseResult, softarm.ForwardResult, softarm.EnergyResult, softarm.BoundedResult, softarm.JacobianResult):
        assert "on_error" in cls.ok.__doc__ and "None" in cls.errors.__doc__, cls.__name__
    assert "Dask" in softarm.sweep.__doc__ and "input order" in softarm.sweep.__doc__
