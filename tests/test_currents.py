"""Current fields: the constant, irrotational, horizontal current of the paper."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auvpf.currents import ConstantCurrent, CurrentField, parse_current
from auvpf.inputs import InputError


def test_constant_current_everywhere_and_always():
    c = ConstantCurrent(0.0841, -0.1718)
    for pos, t in [(np.zeros(3), 0.0), (np.array([100.0, -5.0, 30.0]), 1e4)]:
        np.testing.assert_allclose(c.velocity(pos, t), [0.0841, -0.1718, 0.0], atol=0)
    # U_c = sqrt(0.0841^2 + 0.1718^2) = sqrt(0.00707281 + 0.02951524) = sqrt(0.03658805)
    assert c.speed == pytest.approx(0.19128003, abs=1e-8)
    assert isinstance(c, CurrentField)
    assert ConstantCurrent().speed == 0.0


def test_constant_current_rejects_non_finite():
    with pytest.raises(InputError) as info:
        ConstantCurrent(math.nan, 0.0)
    assert info.value.field == "vx"
    with pytest.raises(InputError) as info:
        ConstantCurrent(0.0, math.inf)
    assert info.value.field == "vy"


def test_parse_current():
    c = parse_current("0.0417, 0.0963")
    assert (c.vx, c.vy) == (0.0417, 0.0963)
    assert parse_current("-0.0342,-0.0678") == ConstantCurrent(-0.0342, -0.0678)


@pytest.mark.parametrize("text, field", [
    ("0.1", ""), ("0.1,0.2,0.3", ""), ("abc,0", "VX"), ("0,x", "VY"), ("nan,0", "VX"),
    ("0,inf", "VY")])
def test_parse_current_errors_name_the_part(text, field):
    with pytest.raises(InputError) as info:
        parse_current(text)
    assert info.value.field == field
    assert info.value.source == "--current"
