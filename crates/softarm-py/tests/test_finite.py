"""Finite in, finite out from Python: descriptions beyond the model's accepted ranges, absurd
inputs and overflowing configurations raise ValueError naming the quantity; no NaN or inf is
returned as a result."""

import numpy as np
import pytest

import softarm
from conftest import REPO

MODULE = (REPO / "robots" / "stiff-flop-module.toml").read_text()


def with_line(key, line):
    """The module robot's TOML with the first `key = ...` line replaced."""
    lines = MODULE.splitlines()
    i = next(k for k, l in enumerate(lines) if l.startswith(key + " = "))
    lines[i] = line
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    "key, line, message",
    [
        ("youngs_modulus_kpa", "youngs_modulus_kpa = 1e306", "youngs_modulus_kpa = 1e306: outside the accepted range"),
        ("outer_radius_mm", "outer_radius_mm = 1e308", "outer_radius_mm = 1e308: outside the accepted range"),
        ("length_mm", "length_mm = 5e-324", "length_mm = 5e-324: outside the accepted range"),
        ("braid_angle_deg", "braid_angle_deg = 1e-300", "braid_angle_deg = 1e-300: must be at least 1°"),
        ("gravity_m_s2", "gravity_m_s2 = [0.0, 9.81, 0.0, 5.0]", "3 components"),
    ],
)
def test_descriptions_beyond_the_accepted_ranges_raise(key, line, message):
    with pytest.raises(ValueError, match=message):
        softarm.Arm.from_toml(with_line(key, line))


def test_absurd_inputs_raise_value_error_naming_the_quantity():
    arm = softarm.Arm.from_toml(MODULE)
    tips = np.array([[0.001, 0.058, 0.0]])
    with pytest.raises(ValueError, match="module 1: force component 1e308 N beyond the accepted magnitude"):
        arm.inverse_statics(tips, loads={"forces": [[1e308, 0.0, 0.0]]})
    with pytest.raises(ValueError, match=r"module 1: tip position \[m\] = 1.000000e300"):
        arm.inverse_statics(np.array([[0.0, 1e300, 0.0]]))
    with pytest.raises(ValueError, match=r"module 1: pressure \[Pa\] = 1.000000e300"):
        arm.forward_statics(np.array([[1e300, 0.0, 0.0]]))
    q = np.array([[0.0, 0.0, 0.044]])
    with pytest.raises(ValueError, match="module 1: pressure = 1e300 Pa: beyond the accepted magnitude"):
        arm.energy(q, pressures=np.array([[1e300, 0.0, 0.0]]))
    # A sound call: every number finite.
    inv = arm.inverse_statics(tips)
    assert np.isfinite(inv.pressures).all()


def test_overflowing_configurations_raise_value_error():
    arm = softarm.Arm.from_toml(with_line("chamber_model", 'chamber_model = "simplified"'))
    with pytest.raises(ValueError, match="module 1: "):
        arm.energy(np.array([[0.0, 0.0, 1e200]]))
    # Two modules of 1.7e308 m: the second tip lies beyond the largest float.
    two = softarm.Arm.builtin("stiff-flop-2016")
    with pytest.raises(ValueError, match="module 2: tip position is not finite"):
        two.forward_kinematics(np.array([[0.0, 0.0, 1.7e308], [0.0, 0.0, 1.7e308]]))
