"""The exponential 8-bit mapping (eq. 9–10) and its adaptive Imax."""

import numpy as np
import pytest

from srssis.stream import codec

from srssis import conventions

IMAXES = [1.5, 2.0, 5.0, 17.0, 100.0, 3000.0]


@pytest.mark.parametrize("imax", IMAXES)
def test_slope_is_one_at_zero_and_top_byte_is_imax(imax):
    m = codec.mapping_for(imax)
    assert m.a * np.log(m.b) == pytest.approx(1.0, rel=1e-12)
    # dI/dc at c = 0 by a one-sided finite difference in c (byte units / 255)
    h = 1e-7
    slope = (codec.decode(np.array([255 * h]), m).astype(np.float64)[0]) / h
    assert slope == pytest.approx(1.0, rel=1e-4)
    assert m.a * (m.b**255 - 1) / 255 == pytest.approx(imax, rel=1e-9)
    assert codec.decode(np.array([255], np.uint8), m)[0] == pytest.approx(imax, rel=1e-6)


@pytest.mark.parametrize("imax", [0.05, 0.5, 1.0, *IMAXES])
def test_round_trip_within_half_a_byte_step(imax):
    m = codec.mapping_for(imax)
    values = np.linspace(0.0, imax, 200_001)
    k = codec.encode(values, m)
    back = codec.decode(k, m).astype(np.float64)
    # half the width of the byte interval the value fell in (plus float32 rounding of the decode)
    lower = np.floor(codec.encode_continuous(values, m)).clip(0, 254)
    half_step = 0.5 * codec.byte_step(lower, m)
    assert np.all(np.abs(back - values) <= half_step * (1 + 1e-5) + 1e-6 * imax)


def test_values_above_imax_clamp_and_negative_or_nan_become_zero():
    m = codec.mapping_for(4.0)
    k = codec.encode(np.array([4.0, 4.0001, 50.0, np.inf, -3.0, np.nan]), m)
    assert k.tolist() == [255, 255, 255, 255, 0, 0]


@pytest.mark.parametrize("imax", [0.001, 0.2, 1.0])
def test_imax_up_to_one_is_linear(imax):
    m = codec.mapping_for(imax)
    assert m.linear and m.a == imax and m.b == 1.0
    k = np.arange(256)
    np.testing.assert_allclose(codec.decode(k, m), imax * k / 255, rtol=1e-6)


def test_mapping_is_continuous_at_imax_one():
    lin, exp = codec.mapping_for(1.0), codec.mapping_for(1.0 + 1e-6)
    k = np.arange(256)
    np.testing.assert_allclose(codec.decode(k, lin), codec.decode(k, exp), atol=1e-5)


def test_more_precision_for_low_values():
    m = codec.mapping_for(20.0)
    steps = codec.byte_step(np.arange(255), m)
    assert np.all(np.diff(steps) > 0)  # monotonically coarser toward Imax
    assert steps[0] == pytest.approx(1 / 255, rel=0.1)


def test_bad_imax_is_rejected():
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError):
            codec.mapping_for(bad)


def test_adaptive_imax_truncates_at_most_the_documented_fraction():
    frac = conventions.constants()["mapping"]["truncate_fraction"]
    rng = np.random.default_rng(1)
    irr = rng.lognormal(0.0, 1.5, size=(300, 300, 3)).astype(np.float32)
    irr[0, 0] = 1e9  # one firefly must not decide the range
    valid = np.ones(irr.shape[:2], bool)
    valid[:10] = False
    imax = codec.adaptive_imax(irr, valid)
    truncated = (irr[valid] > imax).mean()
    assert truncated <= frac
    assert truncated > frac / 4  # and it does use the range, not the firefly's max
    assert imax < 1e3


def test_adaptive_imax_ignores_invalid_pixels_and_stays_bounded():
    cfg = conventions.constants()["mapping"]
    irr = np.full((8, 8, 3), 5e6, np.float32)
    valid = np.zeros((8, 8), bool)
    assert codec.adaptive_imax(irr, valid) == cfg["imax_min"]
    assert codec.adaptive_imax(irr, ~valid) == cfg["imax_max"]
