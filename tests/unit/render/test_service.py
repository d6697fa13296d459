"""POST /api/sample (the still-frame sample source) and the RenderService behind it."""

import asyncio
import base64
import io
import json
import subprocess
import sys
import threading
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient
from PIL import Image

from srssis import SrssisError

from srssis.stream import codec

from srssis import conventions
from srssis.serve.app import create_app
from srssis.camera import Camera
from srssis.stream.sample_io import EncodedFrame, mean_irradiance
from srssis.render.sampler import Sample, Sampler
from srssis.scene.gltf import load_gltf
from srssis.scene import registry
from srssis.render.service import LocalRenderer, RenderService, SampleJob, ServiceBusy, StillRequest

SRSSIS = str(Path(sys.executable).with_name("srssis"))
PNG_PREFIX = "data:image/png;base64,"


@pytest.fixture(scope="module")
def client():
    app = create_app()
    with TestClient(app) as c:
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

def test_sample_is_what_srssis_render_writes(client, cornell_pose, tmp_path):
    # 40 spp: two passes (32 + 8), as the CLI renders them; a non-square size and seed 3
    args = dict(width=20, height=12, spp=40, seed=3)
    r = client.post("/api/sample", json=body(cornell_pose, **args))
    assert r.status_code == 200, r.text
    answer = r.json()
    proc = subprocess.run([SRSSIS, "render", "--scene", "cornell", "--pose", "default", "--width", "20", "--height", "12",
                           "--spp", "40", "--seed", "3", "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert png_of(answer) == (tmp_path / "encoded.png").read_bytes()  # byte for byte
    meta = json.loads((tmp_path / "meta.json").read_text())
    assert set(answer["meta"]) == set(meta)
    assert {k: v for k, v in answer["meta"].items() if k != "render_ms"} == {k: v for k, v in meta.items() if k != "render_ms"}
    assert answer["mean_irradiance"] == meta["mean_irradiance"]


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
    ],
)
def test_beyond_the_shared_limits_is_400(client, cornell_pose, change, needle):
    limits = conventions.constants()["limits"]
    assert 8192 * 4096 > limits["max_pixels"] and 10**6 > limits["max_spp"]
    r = client.post("/api/sample", json=body(cornell_pose, **change))
    assert r.status_code == 400 and needle in r.json()["detail"], r.text


def test_defaults(client, cornell_pose):
    m = client.post("/api/sample", json=body(cornell_pose)).json()["meta"]
    assert (m["spp"], m["seed"], m["max_depth"]) == (16, 0, 8)


# --- the RenderService, with a fake renderer --------------------------------------------------------

class SlowRenderer:
    """Blocks every render until released; counts what it rendered."""

    def __init__(self):
        self.gate = threading.Event()
        self.started = threading.Semaphore(0)
        self.done = []

    def still(self, request: StillRequest) -> EncodedFrame:
        self.started.release()
        assert self.gate.wait(30)
        if request.seed == 666:
            raise SrssisError("the renderer refused")
        self.done.append(request.seed)
        return EncodedFrame(png=b"png", meta={"seed": request.seed, "mean_irradiance": [1.0, 2.0, 3.0]})

    def sample(self, job: SampleJob, previous=None):
        self.started.release()
        assert self.gate.wait(30)
        self.done.append(("live", job.seed))
        return ("sample", job.seed, previous)


def _request(seed=0):
    cam = Camera.look_at((0, 1, 3), (0, 1, 0))
    return StillRequest(scene="fake", scene_path="/nowhere.glb", camera=cam, width=8, height=8, seed=seed)


def test_service_refuses_beyond_one_rendering_and_four_waiting():
    fake = SlowRenderer()
    service = RenderService(fake, workers=1, max_waiting=4)
    try:
        futures = [service.submit(_request(i)) for i in range(5)]
        assert fake.started.acquire(timeout=10)  # the first is rendering, four wait
        assert service.pending == 5 == service.capacity
        with pytest.raises(ServiceBusy, match="busy"):
            service.submit(_request(99))
        fake.gate.set()
        assert [f.result(timeout=30).meta["seed"] for f in futures] == [0, 1, 2, 3, 4]
        assert fake.done == [0, 1, 2, 3, 4]  # in order, one at a time
        assert service.pending == 0
        assert service.submit(_request(5)).result(timeout=30).meta["seed"] == 5  # room again
    finally:
        fake.gate.set()
        service.close()


def test_service_render_is_async_and_passes_errors_on():
    fake = SlowRenderer()
    fake.gate.set()
    service = RenderService(fake)

    async def main():
        frames = await asyncio.gather(*(service.render(_request(i)) for i in range(3)))
        with pytest.raises(SrssisError, match="refused"):
            await service.render(_request(666))
        return frames

    try:
        assert [f.meta["seed"] for f in asyncio.run(main())] == [0, 1, 2]
        assert service.pending == 0
    finally:
        service.close()


def test_a_cancelled_waiting_request_frees_its_slot():
    fake = SlowRenderer()
    service = RenderService(fake, max_waiting=1)
    try:
        running, waiting = service.submit(_request(0)), service.submit(_request(1))
        assert fake.started.acquire(timeout=10)
        with pytest.raises(ServiceBusy):
            service.submit(_request(2))
        assert waiting.cancel() and service.pending == 1
        queued = service.submit(_request(3))
        fake.gate.set()
        assert running.result(timeout=30) and queued.result(timeout=30)
        assert fake.done == [0, 3]
    finally:
        fake.gate.set()
        service.close()


def test_endpoint_answers_503_when_the_queue_is_full(cornell_pose):
    fake = SlowRenderer()
    service = RenderService(fake, max_waiting=1)
    try:
        with TestClient(create_app(render_service=service)) as c:
            held = [service.submit(_request(i)) for i in range(2)]
            r = c.post("/api/sample", json=body(cornell_pose))
            assert r.status_code == 503 and "busy" in r.json()["detail"] and r.headers["retry-after"]
            fake.gate.set()
            for f in held:
                f.result(timeout=30)
            ok = c.post("/api/sample", json=body(cornell_pose, seed=7))
            assert ok.status_code == 200 and ok.json() == {"meta": {"seed": 7, "mean_irradiance": [1.0, 2.0, 3.0]},
                                                           "encoded": PNG_PREFIX + base64.b64encode(b"png").decode(),
                                                           "mean_irradiance": [1.0, 2.0, 3.0]}
    finally:
        fake.gate.set()
        service.close()


def _job(seed=0, spp=4):
    return SampleJob(scene_path="/nowhere.glb", camera=Camera.look_at((0, 1, 3), (0, 1, 0)), width=8, height=8, spp=spp, seed=seed)


def test_live_jobs_take_their_turn_with_stills_and_are_never_refused():
    fake = SlowRenderer()
    service = RenderService(fake, max_waiting=1)

    async def main():
        stills = [service.submit(_request(i)) for i in range(2)]
        assert fake.started.acquire(timeout=10)
        with pytest.raises(ServiceBusy):
            service.submit(_request(9))  # stills are bounded
        live = [asyncio.ensure_future(service.sample(_job(10 + i), previous=i or None)) for i in range(3)]
        await asyncio.sleep(0.05)
        assert (service.pending, service.live_pending) == (2, 3)  # live jobs are counted apart, and queued
        fake.gate.set()
        results = await asyncio.gather(*live)
        assert [f.result(timeout=30).meta["seed"] for f in stills] == [0, 1]
        return results

    try:
        assert asyncio.run(main()) == [("sample", 10, None), ("sample", 11, 1), ("sample", 12, 2)]
        assert fake.done == [0, 1, ("live", 10), ("live", 11), ("live", 12)]  # one thread, first come first served
        assert (service.pending, service.live_pending) == (0, 0)
    finally:
        fake.gate.set()
        service.close()

    async def after_close():
        with pytest.raises(ServiceBusy, match="shutting down"):
            await service.sample(_job())

    asyncio.run(after_close())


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
