"""Arm.identify: the library's identification from Python — same numbers as the CLI, synthetic
recovery from NumPy arrays, and ValueError for bad input.

The real data set is examples/stiff-flop-noload-dataset.csv, imported from the TMTDyn log
(github.com/smhadisadati/TMTDyn); this product includes software developed by the S.M.Hadi Sadati.
"""

import numpy as np
import pytest

import softarm
from conftest import REPO

DATA = REPO / "examples" / "stiff-flop-noload-dataset.csv"


def test_identify_real_data_equals_the_cli(cli):
    arm = softarm.Arm.builtin("stiff-flop-module")
    fit = ["youngs_modulus_kpa", "twist_deg"]
    res = arm.identify(str(DATA), fit, objective="position", train="split")
    assert res.converged, res.termination
    assert res.train_trials == ["1", "3", "5", "7", "9"]
    names = [p["name"] for p in res.parameters]
    assert names == fit
    e = res.parameters[0]
    assert abs(e["value"] - 172.5) < 1.0 and 0 < e["std_error"] < 10
    assert res.residuals.shape == (5, 1, 3) and res.correlation.shape == (2, 2)
    assert res.rms < res.start_rms
    # The fitted Arm carries the value, in SI inside.
    assert res.arm.to_dict()["module"][0]["youngs_modulus_kpa"] == e["value"]
    out = cli.run(
        "identify", "--robot", "stiff-flop-module", "--data", DATA, "--fit", ",".join(fit),
        "--objective", "position", "--split-column", "--json",
    )
    cli_fit = out["fit"]
    for p, c in zip(res.parameters, cli_fit["parameters"]):
        assert p["value"] == c["value"] and p["std_error"] == c["std_error"]


def test_identify_recovers_e_from_arrays():
    truth = softarm.Arm.builtin("stiff-flop-module").to_dict()
    truth["module"][0]["youngs_modulus_kpa"] = 165.0
    true_arm = softarm.Arm.from_dict(truth)
    p = np.zeros((6, 1, 3))
    for k in range(6):
        p[k, 0, k % 3] = 20e3 + 10e3 * k
    fwd = true_arm.forward_statics(p, units="mm")
    assert fwd.converged.all()
    start = softarm.Arm.builtin("stiff-flop-module")
    data = {"positions": fwd.tracked, "pressures": p, "units": "mm"}
    for objective in ("pressure", "position"):
        res = start.identify(data, ["youngs_modulus_kpa=50:400"], objective=objective)
        assert res.converged
        assert abs(res.parameters[0]["value"] - 165.0) < 1e-6, objective


def test_identify_bad_input_raises_value_error():
    arm = softarm.Arm.builtin("stiff-flop-module")
    with pytest.raises(ValueError, match="no field `youngs_modulus`"):
        arm.identify(str(DATA), ["youngs_modulus"])
    with pytest.raises(ValueError, match="outside the bounds"):
        arm.identify(str(DATA), ["youngs_modulus_kpa=150:200"])
    with pytest.raises(ValueError, match="objective"):
        arm.identify(str(DATA), ["twist_deg"], objective="tip")
    with pytest.raises(ValueError, match="not in the data set"):
        arm.identify(str(DATA), ["twist_deg"], train=["1", "42"])
    with pytest.raises(ValueError, match="missing \"pressures\""):
        arm.identify({"positions": np.zeros((2, 1, 3))}, ["twist_deg"])
    with pytest.raises(ValueError):
        arm.identify({"positions": np.full((2, 1, 3), np.nan), "pressures": np.zeros((2, 1, 3))},
                     ["twist_deg"])
    with pytest.raises(ValueError, match="no trial"):
        arm.identify({"positions": np.zeros((0, 1, 3)), "pressures": np.zeros((0, 1, 3))},
                     ["twist_deg"])
    res = arm.identify(str(DATA), ["youngs_modulus_kpa", "twist_deg"], max_iterations=1)
    assert not res.converged and "iteration limit" in res.termination
