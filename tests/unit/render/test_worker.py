"""A render worker's body in this process (srssis.render.worker, what a Ray actor runs): the same
samples as the in-process renderer, refinement and accumulation onto a sample it holds by key,
MISSING where a key or a scene's bytes are needed, scenes by hash, the held samples bounded."""

import numpy as np
import pytest

from srssis.camera import Camera
from srssis.render import worker as worker_module
from srssis.render.accumulate import History
from srssis.render.service import LocalRenderer, SampleJob
from srssis.render.worker import MISSING, RenderWorker, SceneFile, file_digest
from srssis.scene import registry

CAMERA = Camera.look_at((0.0, 1.0, 3.4), (0.0, 1.0, 0.0), fov=45.0)
FIELDS = ("radiance", "emission", "albedo", "depth", "normal", "position", "irradiance", "valid")


def same(a, b) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in FIELDS) and (a.spp, a.passes) == (b.spp, b.passes)


@pytest.fixture(scope="module")
def cornell():
    path = registry.resolve("cornell")
    return str(path), SceneFile(file_digest(path), str(path), path.name)


@pytest.fixture(scope="module")
def worker():
    return RenderWorker(name="test")


def test_a_worker_renders_refines_and_accumulates_what_the_local_renderer_does(cornell, worker):
    path, scene = cornell
    local = LocalRenderer()
    job = SampleJob(path, CAMERA, 16, 12, 4, seed=5)
    first, info = worker.sample("a", scene, job)
    assert same(first, local.sample(job)) and info["jobs"] >= 1 and info["scenes"] == [scene.name]
    refined, _ = worker.sample("b", scene, job, previous="a")  # by key: no arrays sent
    assert same(refined, local.sample(job, previous=first)) and refined.spp == 8
    moved = SampleJob(path, Camera.look_at((0.2, 1.0, 3.4), (0.0, 1.0, 0.0), fov=45.0), 16, 12, 4, seed=6)
    accumulated, _ = worker.sample("c", scene, moved, history="b")
    assert same(accumulated, local.sample(moved, history=History.of(refined)))
    assert np.array_equal(worker.encode("c", "cornell").png, local.encode(accumulated, "cornell").png)


def test_an_unknown_key_or_a_scene_not_here_asks_for_what_is_missing(cornell, worker, tmp_path, monkeypatch):
    path, scene = cornell
    job = SampleJob(path, CAMERA, 16, 12, 2)
    assert worker.sample("x", scene, job, previous="never")[0] == MISSING
    assert worker.sample("x", scene, job, history="never")[0] == MISSING
    assert worker.encode("never", "cornell") == MISSING
    monkeypatch.setenv("SRSSIS_CACHE", str(tmp_path))
    elsewhere = SceneFile(scene.digest, str(tmp_path / "on-another-machine" / "cornell.glb"), "cornell.glb")
    fresh = RenderWorker()
    assert fresh.sample("y", elsewhere, job)[0] == MISSING  # neither the file nor its bytes
    with open(path, "rb") as f:
        sample, info = fresh.sample("y", SceneFile(**{**elsewhere.__dict__, "data": f.read()}), job)
    copy = fresh.local_path(elsewhere)
    assert copy.startswith(str(tmp_path)) and file_digest(copy) == scene.digest and info["scenes"] == ["cornell.glb"]
    assert same(sample, LocalRenderer().sample(job))


def test_held_samples_are_bounded(cornell, worker, monkeypatch):
    path, scene = cornell
    monkeypatch.setattr(worker_module, "MAX_HELD", 2)
    for key in "pqr":
        worker.sample(key, scene, SampleJob(path, CAMERA, 8, 8, 1))
    assert list(worker.held)[-2:] == ["q", "r"] and len(worker.held) == 2


def test_a_ping_answered_before_a_job_does_not_undo_the_jobs_report(cornell, worker):
    """An actor answers in order, but the supervisor may collect a ping's answer after the job that
    followed it: the host keeps the later report (the job counted), as GET /api/workers shows."""
    ray_workers = pytest.importorskip("srssis.render.ray_workers")
    path, scene = cornell
    slot = ray_workers.Slot(0)
    ping = worker.ping()
    _, after_job = worker.sample("d", scene, SampleJob(path, CAMERA, 8, 8, 1, seed=2))
    slot.take(after_job)
    slot.take(ping)
    assert slot.info["jobs"] == after_job["jobs"] == ping["jobs"] + 1
