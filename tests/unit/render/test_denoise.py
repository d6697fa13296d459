"""The denoiser on rendered samples of the built-in cornell box."""

import numpy as np
import pytest

from srssis import SrssisError
from srssis.render import denoise
from srssis.render.sampler import Sampler
from srssis.scene import registry
from srssis.scene.poses import look_at_pose

SIZE = 64


def _psnr(a, b, mask):
    tone = lambda x: x / (1 + x)  # noqa: E731 - what the eye weighs: bright light saturates
    return 10 * np.log10(1 / np.mean((tone(a) - tone(b))[mask] ** 2))


@pytest.fixture(scope="module")
def cornell():
    sampler = Sampler(registry.builtin_path("cornell"))
    cam = look_at_pose(next(iter(registry.builtin_poses("cornell").values())))
    noisy = sampler.render(cam, SIZE, SIZE, spp=16, seed=1)
    converged = sampler.render_progressive(cam, SIZE, SIZE, 1024, seed=99)
    return noisy, converged


def test_oidn_improves_a_16_spp_sample_by_6_db(cornell):
    noisy, converged = cornell
    mask = noisy.valid & converged.valid
    clean, ms = denoise.denoise(noisy.raw_irradiance, noisy.valid, noisy.spp)
    raw_db, clean_db = _psnr(noisy.raw_irradiance, converged.irradiance, mask), _psnr(clean, converged.irradiance, mask)
    assert clean_db >= raw_db + 6, (raw_db, clean_db)
    assert ms > 0


def test_invalid_pixels_stay_invalid_and_nothing_is_nan_or_inf(cornell):
    noisy, _ = cornell
    valid = noisy.valid.copy()
    valid[: SIZE // 4] = False  # a band of missed rays across the top
    irr = noisy.raw_irradiance.copy()
    irr[~valid] = 0
    irr[SIZE // 2, SIZE // 2] = np.inf  # a firefly gone wrong
    clean, _ = denoise.denoise(np.nan_to_num(irr, posinf=1e4), valid, 16)
    assert np.all(np.isfinite(clean)) and np.all(clean >= 0)
    assert np.all(clean[~valid] == 0)
    assert np.all(clean[valid].sum(-1) > 0)


def test_a_sample_denoised_as_asked_and_raw_otherwise(cornell):
    noisy, _ = cornell
    from dataclasses import replace

    off, on = replace(noisy), replace(noisy, denoiser=denoise.OIDN)
    assert np.array_equal(off.irradiance, noisy.raw_irradiance) and off.denoise_ms == 0
    assert not np.array_equal(on.irradiance, noisy.raw_irradiance) and on.denoise_ms > 0
    assert np.array_equal(on.valid, noisy.valid)


def test_the_fade_keeps_a_converged_sample_as_it_is():
    s = denoise.settings()
    assert denoise.fade_weight(s["fade_start_spp"]) == 1 and denoise.fade_weight(16) == 1
    assert denoise.fade_weight(s["fade_end_spp"]) == 0
    middle = float(denoise.fade_weight(np.sqrt(s["fade_start_spp"] * s["fade_end_spp"])))
    assert abs(middle - 0.5) < 1e-6
    irr = np.random.default_rng(0).random((8, 8, 3), np.float32)
    out, _ = denoise.denoise(irr, np.ones((8, 8), bool), s["fade_end_spp"])
    assert np.array_equal(out, irr)


def test_an_unknown_method_is_refused():
    with pytest.raises(SrssisError, match="denoise must be one of"):
        denoise.check_method("magic")
