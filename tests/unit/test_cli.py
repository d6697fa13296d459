"""`srssis` as a user runs it: a real render of the default scene, and one-line errors."""

import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from srssis.paths import ROOT
from srssis.stream import codec

pytestmark = pytest.mark.slow  # each test runs the CLI in a process of its own (Mitsuba loads each time)
from srssis.stream.sample_io import read_exr

SRSSIS = str(Path(sys.executable).with_name("srssis"))


def run(*args, timeout=300):
    return subprocess.run([SRSSIS, *map(str, args)], capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def cornell(tmp_path_factory):
    out = tmp_path_factory.mktemp("cornell")
    t0 = time.perf_counter()
    proc = run("render", "--scene", "cornell", "--pose", "default", "--width", 150, "--height", 150, "--spp", 16, "--out", out)
    assert proc.returncode == 0, proc.stderr
    return out, time.perf_counter() - t0


def test_render_writes_every_output(cornell):
    out, seconds = cornell
    for name in ("radiance.exr", "radiance.png", "irradiance.exr", "encoded.png", "albedo.png", "depth.exr", "normal.exr", "meta.json"):
        assert (out / name).stat().st_size > 0, name
    meta = json.loads((out / "meta.json").read_text())
    for key in ("camera", "width", "height", "spp", "seed", "max_depth", "imax", "a", "b", "mean_irradiance", "render_ms", "variant",
                "denoise", "denoise_ms", "history_spp"):
        assert key in meta
    assert (meta["width"], meta["height"], meta["spp"]) == (150, 150, 16)
    assert (meta["denoise"], meta["denoise_ms"], meta["history_spp"]) == ("off", 0.0, 16.0)  # not denoised by default
    assert seconds < 60  # "in seconds": generous, as this machine is shared


def test_irradiance_is_finite_and_smooth_on_the_back_wall(cornell):
    out, _ = cornell
    irr = read_exr(out / "irradiance.exr")
    assert np.isfinite(irr).all() and (irr >= 0).all()
    normal, depth = read_exr(out / "normal.exr"), read_exr(out / "depth.exr")
    wall = (normal[..., 2] > 0.999) & (np.abs(depth - np.median(depth[normal[..., 2] > 0.999])) < 0.05)
    assert wall.sum() > 2000
    ys, xs = np.nonzero(wall)
    value = irr[wall].mean(-1)
    # a quadratic in image position explains a flat wall's irradiance up to 16 spp noise
    basis = np.stack([np.ones_like(xs), xs, ys, xs * xs, xs * ys, ys * ys], 1).astype(np.float64)
    fit, *_ = np.linalg.lstsq(basis, value, rcond=None)
    residual = value - basis @ fit
    assert np.sqrt(np.mean(residual**2)) / value.mean() < 0.35
    assert np.percentile(np.abs(residual), 99.9) / value.mean() < 3  # no fireflies


def test_encoded_png_decodes_to_the_irradiance(cornell):
    out, _ = cornell
    meta = json.loads((out / "meta.json").read_text())
    mapping = codec.Mapping(imax=meta["imax"], a=meta["a"], b=meta["b"])
    encoded = np.asarray(Image.open(out / "encoded.png").convert("RGB"))
    decoded = codec.decode(encoded, mapping)
    irr = np.minimum(read_exr(out / "irradiance.exr"), mapping.imax)
    k = np.floor(codec.encode_continuous(irr, mapping)).clip(0, 254)
    assert np.all(np.abs(decoded - irr) <= 0.5 * codec.byte_step(k, mapping) * 1.0001 + 1e-6)
    assert meta["truncated_fraction"] <= 0.001


def test_scenes_lists_builtins_and_poses():
    proc = run("scenes")
    assert proc.returncode == 0, proc.stderr
    for name in ("cornell", "room", "atrium", "billiards", "default"):
        assert name in proc.stdout


def _camera_file(tmp_path, text, name="cam.json"):
    path = tmp_path / name
    path.write_text(text)
    return path


GOOD = {"matrixWorld": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 1, 3.7, 1], "fov": 40, "aspect": 1, "near": 0.05, "far": 100}


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--scene", "nowhere", "--pose", "default"], "unknown scene"),
        (["--scene", "cornell", "--pose", "nope"], "no pose 'nope'"),
        (["--scene", "cornell", "--camera", "{broken}"], "not valid JSON"),
        (["--scene", "cornell", "--camera", "{nan}"], "invalid camera"),
        (["--scene", "cornell", "--camera", "{multi}"], "choose one with --pose"),
        (["--scene", "cornell", "--pose", "default", "--width", 0], "out of range"),
        (["--scene", "cornell", "--pose", "default", "--width", 100000, "--height", 100000], "out of range"),
        (["--scene", "cornell", "--pose", "default", "--width", "abc"], "width"),
        (["--scene", "cornell", "--pose", "default", "--spp", 0], "spp"),
        (["--scene", "/tmp/does-not-exist.glb", "--pose", "default"], "no such file"),
        (["--scene", "cornell", "--pose", "default", "--denoise", "bm3d"], "denoise must be one of oidn, off"),
    ],
)
def test_bad_arguments_end_with_one_line_and_no_traceback(tmp_path, args, needle):
    files = {
        "{broken}": _camera_file(tmp_path, "{not json", "broken.json"),
        "{nan}": _camera_file(tmp_path, json.dumps({**GOOD, "fov": math.nan}), "nan.json"),
        "{multi}": _camera_file(tmp_path, json.dumps({"poses": {"a": GOOD, "b": GOOD}}), "multi.json"),
    }
    args = [files.get(a, a) for a in args]
    defaults = {"--width": 8, "--height": 8}
    for flag, value in defaults.items():
        if flag not in args:
            args += [flag, value]
    proc = run("render", *args, "--out", tmp_path / "out")
    assert proc.returncode != 0
    lines = [l for l in proc.stderr.splitlines() if l.strip() and not l.startswith("INFO")]
    assert len(lines) == 1, proc.stderr
    assert needle in lines[0] and "Traceback" not in proc.stderr


def test_denoise_oidn_cleans_the_irradiance_it_writes(tmp_path):
    args = ["render", "--scene", "cornell", "--pose", "default", "--width", 32, "--height", 24, "--spp", 4]
    proc = run(*args, "--denoise", "oidn", "--out", tmp_path / "oidn")
    assert proc.returncode == 0, proc.stderr
    assert "denoised (oidn)" in proc.stderr
    meta = json.loads((tmp_path / "oidn" / "meta.json").read_text())
    assert meta["denoise"] == "oidn" and meta["denoise_ms"] > 0
    assert run(*args, "--out", tmp_path / "off").returncode == 0
    clean, raw = read_exr(tmp_path / "oidn" / "irradiance.exr"), read_exr(tmp_path / "off" / "irradiance.exr")
    assert clean.shape == raw.shape and np.isfinite(clean).all()
    # the same paths, cleaned: far less pixel-to-pixel variation
    roughness = lambda irr: np.abs(np.diff(irr, axis=1)).mean()
    assert roughness(clean) < 0.7 * roughness(raw), (roughness(clean), roughness(raw))


def test_camera_file_with_named_pose(tmp_path):
    path = _camera_file(tmp_path, json.dumps({"poses": {"front": GOOD, "other": GOOD}}))
    proc = run("render", "--scene", "cornell", "--camera", path, "--pose", "front", "--width", 16, "--height", 12, "--spp", 1, "--out", tmp_path / "o")
    assert proc.returncode == 0, proc.stderr
    meta = json.loads((tmp_path / "o" / "meta.json").read_text())
    assert meta["camera"]["aspect"] == pytest.approx(16 / 12)  # the render's resolution decides




@pytest.mark.parametrize(
    "args,needle",
    [
        (["--scene", "nowhere"], "unknown scene"),
        (["--scene", ROOT / "examples/courtyard.glb"], "no poses"),
        (["--scene", ROOT / "examples/courtyard.glb", "--poses", "{bad pose}"], "pose 'a' is not a camera"),
        (["--scene", ROOT / "examples/courtyard.glb", "--poses", "{broken}"], "not valid JSON"),
        (["--scales", "2,x"], "--scales"),
        (["--scales", "0.5"], "--scales"),
        (["--width", 5], "width"),
        (["--table", "albedo", "--table", "nope"], "--table"),
    ],
)
def test_bench_refuses_bad_arguments_before_it_starts(tmp_path, args, needle):
    files = {"{bad pose}": _camera_file(tmp_path, json.dumps({"a": {"eye": [1, 2, 3]}}), "bad.json"),
             "{broken}": _camera_file(tmp_path, "{not json", "broken.json")}
    proc = run("bench", "--quick", *[files.get(a, a) for a in args], "--out", tmp_path / "out", timeout=60)
    assert proc.returncode == 2
    lines = [l for l in proc.stderr.splitlines() if l.strip() and not l.startswith("INFO")]
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in proc.stderr, proc.stderr
    assert not (tmp_path / "out" / "report.md").exists()
