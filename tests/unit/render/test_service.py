"""POST /api/sample (the still-frame sample source) with real Mitsuba, and the LocalRenderer behind it."""

import base64
import io
import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from PIL import Image

from srssis.stream import codec

from srssis import conventions
from srssis.serve.app import create_app
from srssis.camera import Camera
from srssis.stream.sample_io import mean_irradiance
from srssis.render.sampler import Sample, Sampler
from srssis.scene.gltf import load_gltf
from srssis.scene import registry
from srssis.render.service import LocalRenderer, SampleJob

SRSSIS = str(Path(sys.executable).with_name("srssis"))
PNG_PREFIX = "data:image/png;base64,"


@pytest.fixture(scope="module")
def client():
    app = create_app()
    with TestClient(app, base_url="http://127.0.0.1") as c:  # a Host the server answers (srssis.serve.security)
        yield c


@pytest.fixture(scope="module")
def cornell_pose(client):
    return client.get("/api/scenes/cornell").json()["poses"]["default"]


def body(camera, **kw):
    return {"scene": "cornell", "camera": camera, "width": 16, "height": 16, **kw}


def png_of(answer: dict) -> bytes:
    assert answer["encoded"].startswith(PNG_PREFIX)
    return base64.b64decode(answer["encoded"][len(PNG_PREFIX):])


# --- the endpoint, with real Mitsuba at tiny sizes ------------------------------------------------

TIMES = ("render_ms", "denoise_ms")  # what differs between two runs of the same render


@pytest.mark.parametrize("denoise", ["off", "oidn"])
def test_sample_is_what_srssis_render_writes(client, cornell_pose, tmp_path, denoise):
    # 40 spp: two passes (32 + 8), as the CLI renders them; a non-square size and seed 3; the
    # denoiser after the last pass only, in both
    args = dict(width=20, height=12, spp=40, seed=3)
    r = client.post("/api/sample", json=body(cornell_pose, **args, **({"denoise": denoise} if denoise != "off" else {})))
    assert r.status_code == 200, r.text
    answer = r.json()
    proc = subprocess.run([SRSSIS, "render", "--scene", "cornell", "--pose", "default", "--width", "20", "--height", "12",
                           "--spp", "40", "--seed", "3", *(["--denoise", denoise] if denoise != "off" else []),
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert png_of(answer) == (tmp_path / "encoded.png").read_bytes()  # byte for byte
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert set(answer["meta"]) == set(meta) and meta["denoise"] == denoise
    assert {k: v for k, v in answer["meta"].items() if k not in TIMES} == {k: v for k, v in meta.items() if k not in TIMES}
    assert answer["mean_irradiance"] == meta["mean_irradiance"]


def test_a_denoised_sample_says_so_and_differs_from_the_raw_one(client, cornell_pose):
    raw = client.post("/api/sample", json=body(cornell_pose, spp=4)).json()
    r = client.post("/api/sample", json=body(cornell_pose, spp=4, denoise="oidn"))
    assert r.status_code == 200, r.text
    clean = r.json()
    assert (raw["meta"]["denoise"], raw["meta"]["denoise_ms"]) == ("off", 0.0)
    assert clean["meta"]["denoise"] == "oidn" and clean["meta"]["denoise_ms"] > 0
    assert clean["meta"]["history_spp"] == 4.0  # a still has no history: its own paths only
    assert png_of(clean) != png_of(raw)
    assert client.post("/api/sample", json=body(cornell_pose, denoise="bm3d")).status_code == 422


def test_sample_meta_and_png(client, cornell_pose):
    r = client.post("/api/sample", json=body(cornell_pose, spp=4, seed=11))
    assert r.status_code == 200, r.text
    a = r.json()
    assert set(a) == {"meta", "encoded", "mean_irradiance"}
    m = a["meta"]
    for key in ("scene", "camera", "width", "height", "spp", "seed", "max_depth", "passes", "imax", "a", "b",
                "truncated_fraction", "valid_fraction", "mean_irradiance", "render_ms", "variant"):
        assert key in m, key
    assert (m["scene"], m["width"], m["height"], m["spp"], m["seed"], m["max_depth"]) == ("cornell", 16, 16, 4, 11, 8)
    Camera.model_validate(m["camera"])
    image = np.asarray(Image.open(io.BytesIO(png_of(a))))
    assert image.shape == (16, 16, 3) and image.dtype == np.uint8
    assert len(a["mean_irradiance"]) == 3 and all(v > 0 for v in a["mean_irradiance"])
    # the decoded frame's mean is the mean irradiance, to the mapping's precision (the whole view hits)
    decoded = codec.decode(image, codec.Mapping(m["imax"], m["a"], m["b"]))
    assert m["valid_fraction"] == 1.0
    assert np.allclose(decoded.reshape(-1, 3).mean(0), a["mean_irradiance"], rtol=0.05, atol=m["imax"] / 255)


def test_max_depth_reaches_the_renderer(client, cornell_pose):
    # max_depth 1 sees emitters only: no light reflected, so no irradiance
    a = client.post("/api/sample", json=body(cornell_pose, spp=2, max_depth=1)).json()
    assert a["meta"]["max_depth"] == 1 and a["mean_irradiance"] == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("scene", ["nowhere", str(registry.builtin_path("cornell")), "../cornell", "cornell.glb"])
def test_unknown_scene_or_a_path_is_404(client, cornell_pose, scene):
    r = client.post("/api/sample", json={**body(cornell_pose), "scene": scene})
    assert r.status_code == 404 and "unknown scene" in r.json()["detail"]


def _raw(client, data: dict):
    # json.dumps writes NaN as the bare literal, which Python's JSON parser (and so FastAPI) accepts
    return client.post("/api/sample", content=json.dumps(data), headers={"content-type": "application/json"})


@pytest.mark.parametrize(
    "change",
    [
        {"camera": {"fov": float("nan")}},
        {"camera": {"near": float("inf")}},
        {"camera": {"matrixWorld": [1, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0, 0, 1, 3.7, 1]}},  # scaled
        {"camera": {"matrixWorld": [1, 0, 0]}},
        {"camera": {"fov": "wide"}},
        {"camera": {"zoom": 2}},
        {"width": "16"},
        {"width": 16.5},
        {"height": None},
        {"spp": True},
        {"seed": -1},
        {"seed": 2**32},
        {"max_depth": 0},
        {"max_depth": 65},
        {"camera": None},
        {"extra": 1},
    ],
)
def test_invalid_request_is_422(client, cornell_pose, change):
    data = body(cornell_pose)
    for key, value in change.items():
        data[key] = {**data["camera"], **value} if key == "camera" and isinstance(value, dict) else value
    r = _raw(client, data)
    assert r.status_code == 422, r.text
    assert r.json()["detail"]


def test_missing_fields_are_422(client, cornell_pose):
    for missing in ("scene", "camera", "width", "height"):
        data = body(cornell_pose)
        del data[missing]
        assert client.post("/api/sample", json=data).status_code == 422, missing


@pytest.mark.parametrize(
    "change,needle",
    [
        ({"width": 0}, "out of range"),
        ({"height": -3}, "out of range"),
        ({"width": 100000}, "out of range"),
        ({"width": 8192, "height": 4096}, "exceeds"),
        ({"spp": 0}, "spp"),
        ({"spp": 10**6}, "spp"),
        ({"width": 4096, "height": 4096, "spp": 65536}, "path samples"),  # within each limit, but 21 days here
    ],
)
def test_beyond_the_shared_limits_is_400(client, cornell_pose, change, needle):
    limits = conventions.constants()["limits"]
    assert 8192 * 4096 > limits["max_pixels"] and 10**6 > limits["max_spp"]
    assert 4096 * 4096 <= limits["max_pixels"] and 65536 <= limits["max_spp"] and 4096 * 4096 * 65536 > limits["max_cost"]
    r = client.post("/api/sample", json=body(cornell_pose, **change))
    assert r.status_code == 400 and needle in r.json()["detail"], r.text


def test_defaults(client, cornell_pose):
    m = client.post("/api/sample", json=body(cornell_pose)).json()["meta"]
    assert (m["spp"], m["seed"], m["max_depth"], m["denoise"]) == (16, 0, 8, conventions.constants()["denoise"]["still_default"])


# --- the LocalRenderer (the service's scheduling and limits: test_service_work.py) ----------------

def test_local_renderer_samples_and_refines_bit_identically_to_the_sampler():
    scene = load_gltf(registry.resolve("cornell"))
    path, camera = str(scene.path), scene.poses["default"]
    renderer = LocalRenderer()
    job = SampleJob(path, camera.with_aspect(12 / 10), 12, 10, spp=4, seed=3)
    first = renderer.sample(job)
    refined = renderer.sample(replace(job, spp=8), first)
    sampler = Sampler(scene)
    expected = sampler.render(camera, 12, 10, 4, seed=3)
    assert np.array_equal(first.radiance, expected.radiance) and np.array_equal(first.irradiance, expected.irradiance)
    expected = sampler.refine(expected, 8)
    assert refined.spp == 12 and refined.passes == 2
    assert np.array_equal(refined.radiance, expected.radiance) and np.array_equal(refined.albedo, expected.albedo)
    with pytest.raises(ValueError, match="own view"):
        renderer.sample(replace(job, width=13), first)


def test_local_renderer_keeps_two_scenes(tmp_path):
    loads = []
    paths = []
    for name in "abc":
        (tmp_path / f"{name}.glb").write_bytes(b"x")
        paths.append(str(tmp_path / f"{name}.glb"))

    renderer = LocalRenderer(max_scenes=2, sampler_factory=lambda p: loads.append(Path(p).stem) or object())
    a, b, c = paths
    for p in (a, b, a, c, a, b):
        renderer.sampler(p)
    # a, b loaded; a reused; c evicts b (least recent); a reused; b evicts c
    assert loads == ["a", "b", "c", "b"]
    assert [Path(p).stem for p in renderer.cached_scenes()] == ["a", "b"]


# --- mean irradiance ---------------------------------------------------------------------------------

def _tiny_sample(hit: np.ndarray) -> Sample:
    h, w = hit.shape
    albedo = np.full((h, w, 3), 0.5, np.float32) * hit[..., None]
    radiance = np.arange(h * w * 3, dtype=np.float32).reshape(h, w, 3) * hit[..., None] / 10
    normal = np.zeros((h, w, 3), np.float32)
    normal[hit, 2] = 1
    z = np.zeros((h, w, 3), np.float32)
    return Sample(camera=Camera.look_at((0, 0, 1), (0, 0, 0)), width=w, height=h, spp=1, seed=0, passes=1,
                  radiance=radiance, emission=z, albedo=albedo, depth=z[..., 0], normal=normal, position=z, render_ms=0,
                  variant="test")


def test_mean_irradiance_is_over_valid_pixels_only():
    hit = np.array([[True, True], [True, False]])
    s = _tiny_sample(hit)
    assert s.valid.tolist() == hit.tolist()
    assert np.allclose(mean_irradiance(s), s.irradiance[hit].mean(0))
    assert mean_irradiance(_tiny_sample(np.zeros((2, 2), bool))) == [0.0, 0.0, 0.0]
