"""Converged references: cached by what they depend on, continued bit-identically, interruptible."""

import json
import math

import numpy as np
import pytest

from srssis import SrssisError
from srssis.scene.gltf import load_gltf
from srssis.bench.metrics import display_float, mse
from srssis.bench.references import (CEILING_SEEDS, REFERENCE_SEED, cache_dir, noise_ceiling, reference_info,
                               reference_path, reference_radiance)
from srssis.render.sampler import Sampler
from srssis.scene import registry

W, H = 12, 10


@pytest.fixture
def cache(tmp_path, monkeypatch):
    # references land in a fresh cache; the scene GLBs stay where they are (no regeneration)
    scenes = registry.cache_dir()
    monkeypatch.setenv("SRSSIS_CACHE", str(tmp_path))
    monkeypatch.setattr(registry, "cache_dir", lambda: scenes)
    return tmp_path / "references"


@pytest.fixture(scope="module")
def scene():
    return load_gltf(registry.builtin_path("cornell"))


@pytest.fixture(scope="module")
def sampler(scene):
    return Sampler(scene, texel_centre=False)  # what a reference renders: jittered pixel averages


def no_render():
    raise AssertionError("rendered although the reference is cached")


class Stop(Exception):
    pass


def test_reference_is_rendered_once_then_read_from_the_cache(cache, scene, sampler):
    seen = []
    first = reference_radiance("cornell", "default", W, H, 96, progress=lambda d, t: seen.append((d, t)), sampler=sampler)
    assert seen == [(32, 96), (64, 96), (96, 96)]
    assert first.shape == (H, W, 3) and first.dtype == np.float32 and np.isfinite(first).all() and first.max() > 0
    again = reference_radiance("cornell", scene.poses["default"], W, H, 96, sampler=no_render)
    assert np.array_equal(first, again)
    npy = reference_path("cornell", "default", W, H, 96)
    assert npy.parent == cache == cache_dir() and npy.is_file()
    assert npy.with_name(npy.stem + ".state.npz").is_file()
    info = reference_info("cornell", "default", W, H, 96)
    assert (info["scene"], info["width"], info["height"], info["spp"], info["seed"], info["max_depth"]) == \
        ("cornell", W, H, 96, REFERENCE_SEED, 8)
    assert info["render_s"] > 0 and info["camera"]["aspect"] == pytest.approx(W / H)
    assert not list(cache.glob("*.tmp")) and not list(cache.glob(".*"))


def test_reference_is_the_progressive_render_srssis_render_does(cache, scene, sampler):
    ref = reference_radiance(scene, "default", W, H, 80, seed=5, sampler=sampler)
    direct = Sampler(scene, texel_centre=False).render_progressive(scene.poses["default"], W, H, 80, seed=5)
    assert np.array_equal(ref, direct.radiance)


def test_a_longer_reference_continues_a_shorter_one_bit_identically(cache, scene, sampler):
    reference_radiance("cornell", "default", W, H, 64, sampler=sampler)
    seen = []
    longer = reference_radiance("cornell", "default", W, H, 128, progress=lambda d, t: seen.append(d), sampler=sampler)
    assert seen == [64, 96, 128]  # only the new passes were rendered
    fresh = sampler.render_progressive(scene.poses["default"], W, H, 128, seed=REFERENCE_SEED)
    assert np.array_equal(longer, fresh.radiance)
    assert reference_info("cornell", "default", W, H, 64) is not None  # the shorter one stays


def test_an_interrupted_reference_resumes_from_its_checkpoint(cache, scene, sampler):
    def stop_at_64(done, total):
        if done == 64:
            raise Stop

    with pytest.raises(Stop):
        reference_radiance("cornell", "default", W, H, 160, progress=stop_at_64, sampler=sampler, checkpoint_s=1e9)
    assert not reference_path("cornell", "default", W, H, 160).exists()
    checkpoints = list(cache.glob("*.state.npz"))
    assert [p.name.split("-")[-1] for p in checkpoints] == ["64spp.state.npz"]
    seen = []
    resumed = reference_radiance("cornell", "default", W, H, 160, progress=lambda d, t: seen.append(d), sampler=sampler)
    assert seen == [64, 96, 128, 160]
    fresh = sampler.render_progressive(scene.poses["default"], W, H, 160, seed=REFERENCE_SEED)
    assert np.array_equal(resumed, fresh.radiance)
    assert [p.name.split("-")[-1] for p in cache.glob("*.state.npz")] == ["160spp.state.npz"]  # checkpoint gone


def test_periodic_checkpoints_replace_each_other(cache, sampler):
    with pytest.raises(Stop):
        reference_radiance("cornell", "default", W, H, 160, sampler=sampler, checkpoint_s=0,
                           progress=lambda d, t: (_ for _ in ()).throw(Stop) if d == 128 else None)
    assert [p.name.split("-")[-1] for p in cache.glob("*.state.npz")] == ["128spp.state.npz"]


def test_the_key_covers_what_the_image_depends_on(cache, scene, tmp_path):
    base = dict(scene="cornell", camera="default", width=W, height=H, spp=64)
    paths = {reference_path(**base)}
    moved = scene.poses["default"].model_copy(update={"fov": 41.0})
    for change in ({"camera": moved}, {"width": W + 1}, {"height": H + 1}, {"spp": 96}, {"seed": 1}, {"max_depth": 3}):
        paths.add(reference_path(**{**base, **change}))
    other = tmp_path / "other.glb"
    other.write_bytes(registry.builtin_path("cornell").read_bytes() + b"\0")  # other bytes, same scene
    paths.add(reference_path(**{**base, "scene": other}))
    assert len(paths) == 8
    # what does not change the image does not change the key
    same = registry.builtin_path("cornell")
    assert reference_path(**{**base, "scene": same}) == reference_path(**base)
    assert reference_path(**{**base, "camera": scene.poses["default"].with_aspect(3.0)}) == reference_path(**base)


def test_noise_ceiling(cache, sampler):
    low = noise_ceiling("cornell", "default", 16, 16, 32)
    assert set(low) >= {"psnr", "mse", "noise_variance", "spp"} and low["spp"] == 32
    assert low["seeds"] == list(CEILING_SEEDS) and CEILING_SEEDS[0] == REFERENCE_SEED
    a, b = (display_float(reference_radiance("cornell", "default", 16, 16, 32, seed=s, sampler=no_render)) for s in CEILING_SEEDS)
    assert low["mse"] == pytest.approx(mse(a, b)) and low["noise_variance"] == pytest.approx(low["mse"] / 2)
    assert low["psnr"] == pytest.approx(10 * math.log10(1 / low["mse"]))
    high = noise_ceiling("cornell", "default", 16, 16, 128)
    # four times the paths: a quarter of the variance, about 6 dB (noisy with so few pixels)
    assert 3.5 < high["psnr"] - low["psnr"] < 8.5
    assert high["noise_variance"] < low["noise_variance"]
    assert reference_info("cornell", "default", 16, 16, 128, seed=CEILING_SEEDS[1])["scene"] == "cornell"


def test_bad_input(cache):
    with pytest.raises(SrssisError, match="no pose"):
        reference_radiance("cornell", "nowhere", W, H, 32)
    with pytest.raises(SrssisError, match="out of range"):
        reference_radiance("cornell", "default", W, H, 0)
    with pytest.raises(SrssisError, match="unknown scene"):
        reference_radiance("nowhere", "default", W, H, 32)


def test_an_unreadable_cache_file_is_rendered_again(cache, sampler):
    first = reference_radiance("cornell", "default", W, H, 32, sampler=sampler)
    npy = reference_path("cornell", "default", W, H, 32)
    npy.write_bytes(b"garbage")
    npy.with_name(npy.stem + ".state.npz").write_bytes(b"garbage")
    assert np.array_equal(reference_radiance("cornell", "default", W, H, 32, sampler=sampler), first)
    assert json.loads(npy.with_suffix(".json").read_text())["spp"] == 32
