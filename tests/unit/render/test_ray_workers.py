"""Render workers on a local Ray instance this module starts (2 CPUs, no dashboard, loopback):
samples byte-identical to the in-process renderer's (fresh, refined, accumulated; by key on the
worker holding the last sample, or with the arrays), stills through the render service, a worker
killed mid-job (the job is retried on the other, the worker replaced and used again), and every
worker gone (a clear NoWorkers, then rendering resumes when they return)."""

import copy
import logging
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

ray = pytest.importorskip("ray")

from srssis.camera import Camera  # noqa: E402
from srssis.render import ray_workers  # noqa: E402
from srssis.render.accumulate import History  # noqa: E402
from srssis.render.service import LocalRenderer, NoWorkers, RenderService, SampleJob, StillRequest  # noqa: E402
from srssis.scene import registry  # noqa: E402

pytestmark = pytest.mark.slow  # a Ray instance, worker processes and real renders

CAMERA = Camera.look_at((0.0, 1.0, 3.4), (0.0, 1.0, 0.0), fov=45.0)
MOVED = Camera.look_at((0.25, 1.05, 3.3), (0.0, 1.0, 0.0), fov=45.0)
FIELDS = ("radiance", "emission", "albedo", "depth", "normal", "position", "irradiance", "valid")
TIMES = ("render_ms", "denoise_ms")


def same(a, b) -> bool:
    return all(np.array_equal(getattr(a, f), getattr(b, f)) for f in FIELDS) and (a.spp, a.passes) == (b.spp, b.passes)


@pytest.fixture(scope="module")
def scene_path():
    return str(registry.resolve("cornell"))


@pytest.fixture(scope="module")
def renderer():
    ray.init(address="local", num_cpus=2, include_dashboard=False, logging_level=logging.WARNING, log_to_driver=False)
    r = ray_workers.RayRenderer(2, threads=1, num_cpus=1)
    try:
        assert r.wait_ready(60) == 2
        yield r
    finally:
        r.close()
        ray.shutdown()


@pytest.fixture(scope="module")
def local():
    return LocalRenderer()


def holder(renderer, sample):
    held = renderer._holder(sample, None)
    return None if held is None else held.slot


def test_worker_samples_are_the_in_process_renderers_byte_for_byte(renderer, local, scene_path):
    job = SampleJob(scene_path, CAMERA, 40, 30, 4, seed=9)
    first = renderer.sample(job)
    assert same(first, local.sample(job)) and first.variant == local.sample(job).variant
    refined = renderer.sample(job, previous=first)  # the worker holding `first` is free: by key
    assert holder(renderer, refined) is holder(renderer, first)  # a session's frames stay on its worker
    assert same(refined, local.sample(job, previous=local.sample(job)))
    again = renderer.sample(job, previous=copy.copy(first))  # a sample no worker holds: its arrays go along
    assert same(again, refined)
    with pytest.raises(ValueError, match="refined only by a job for its own view"):  # the job's own error, as itself
        renderer.sample(SampleJob(scene_path, CAMERA, 20, 30, 4), previous=first)
    moved = SampleJob(scene_path, MOVED, 40, 30, 4, seed=10)
    accumulated = renderer.sample(moved, history=History.of(refined))
    expected = local.sample(moved, history=History.of(local.sample(job, previous=local.sample(job))))
    assert accumulated.prior is not None and same(accumulated, expected)
    assert renderer.encode(accumulated, "cornell").png == local.encode(expected, "cornell").png


def test_stills_through_the_render_service_match_the_in_process_service(renderer, local, scene_path):
    still = StillRequest(scene="cornell", scene_path=scene_path, camera=CAMERA, width=24, height=16, spp=40, seed=3)
    frames = []
    for r, workers in ((renderer, 2), (local, 1)):
        service = RenderService(r, workers=workers)
        try:
            frames.append(service.submit(still).result(timeout=120))
        finally:
            service.close()
    (ours, theirs) = frames
    assert ours.png == theirs.png and ours.meta["passes"] == 2
    assert {k: v for k, v in ours.meta.items() if k not in TIMES} == {k: v for k, v in theirs.meta.items() if k not in TIMES}
    status = RenderService(renderer, workers=2)
    try:
        listed = status.status()
        assert listed["renderer"] == "RayRenderer" and [w["state"] for w in listed["workers"]] == ["up", "up"]
        assert any("cornell" in s for w in listed["workers"] for s in w["scenes"]) and sum(w["jobs"] for w in listed["workers"]) > 0
    finally:
        status.close()


def test_a_worker_killed_mid_job_has_its_job_retried_and_is_replaced(renderer, local, scene_path, caplog):
    caplog.set_level(logging.WARNING, "srssis.render.ray_workers")
    job = SampleJob(scene_path, CAMERA, 128, 96, 48, seed=21)
    done = {}
    thread = threading.Thread(target=lambda: done.setdefault("sample", renderer.sample(job)))
    thread.start()
    deadline = time.monotonic() + 30
    while not any(s.busy for s in renderer.slots):
        assert time.monotonic() < deadline
        time.sleep(0.01)
    victim = next(s for s in renderer.slots if s.busy)
    pid, restarts = victim.info["pid"], victim.deaths
    time.sleep(0.2)  # inside Mitsuba now
    os.kill(pid, signal.SIGKILL)
    thread.join(120)
    assert same(done["sample"], local.sample(job))  # the job came back, from the other worker
    assert holder(renderer, done["sample"]) is not victim and victim.deaths == restarts + 1
    assert any("retried on another worker" in r.getMessage() for r in caplog.records)
    assert renderer.wait_ready(60) == 2  # replaced by a new worker ...
    assert victim.info["pid"] != pid and victim.state == "up"
    for seed in range(4):  # ... which takes jobs again
        renderer.sample(SampleJob(scene_path, CAMERA, 16, 16, 1, seed=seed))
    assert victim.info["jobs"] >= 1


def test_with_every_worker_gone_a_job_fails_clearly_and_rendering_resumes(renderer, scene_path, monkeypatch):
    job = SampleJob(scene_path, CAMERA, 16, 16, 2, seed=1)
    monkeypatch.setattr(renderer, "grace_s", 0.5)
    options = dict(renderer._options)
    renderer._options["resources"] = {"srssis-test-nowhere": 1}  # replacements cannot be placed for now
    for slot in renderer.slots:
        os.kill(slot.info["pid"], signal.SIGKILL)
    with pytest.raises(NoWorkers, match="no render worker is available.*resumes when one returns"):
        renderer.sample(job)
    assert all(w["state"] != "up" for w in renderer.workers())
    renderer._options = options  # a node with room comes back: the pending replacements give way
    for slot in renderer.slots:
        ray.kill(slot.actor)
    assert renderer.wait_ready(60) == 2
    assert renderer.sample(job).spp == 2


def test_four_sessions_on_two_workers_share_fairly_and_a_still_does_not_stall_them(renderer, scene_path):
    service = RenderService(renderer, workers=2)
    counts, gaps, stop = [0] * 4, [0.0] * 4, threading.Event()

    def session(i):
        last = time.monotonic()
        while not stop.is_set():
            service.submit_sample(SampleJob(scene_path, CAMERA, 32, 32, 2, seed=counts[i]), owner=f"s{i}").result(60)
            counts[i] += 1
            now = time.monotonic()
            gaps[i], last = max(gaps[i], now - last), now

    threads = [threading.Thread(target=session, args=(i,)) for i in range(4)]
    try:
        for t in threads:
            t.start()
        time.sleep(1.0)
        still = service.submit(StillRequest(scene="cornell", scene_path=scene_path, camera=CAMERA, width=64, height=64, spp=64))
        frame = still.result(60)
        time.sleep(1.0)
    finally:
        stop.set()
        for t in threads:
            t.join(60)
        service.close()
    mean = sum(counts) / 4
    assert frame.meta["spp"] == 64 and mean >= 10, counts
    assert all(abs(c - mean) <= 0.25 * mean for c in counts), counts  # within 25 % of a fair share
    assert max(gaps) < 5.0, gaps  # no session waited long for the still


def test_two_nodes_on_one_machine_both_render_and_losing_one_loses_no_job(renderer, local, scene_path, caplog):
    caplog.set_level(logging.WARNING, "srssis.render.ray_workers")
    address = ray.get_runtime_context().gcs_address
    node = subprocess.Popen([sys.executable, "-m", "ray.scripts.scripts", "start", "--address", address, "--num-cpus", "1",
                             "--block", "--disable-usage-stats"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    spread = None
    try:
        deadline = time.monotonic() + 60
        while sum(n["Alive"] and n["Resources"].get("CPU", 0) > 0 for n in ray.nodes()) < 2:
            assert node.poll() is None and time.monotonic() < deadline, "the second node did not join"
            time.sleep(0.2)
        spread = ray_workers.RayRenderer(2, threads=1, num_cpus=0, spread=True)  # one worker on each node
        assert spread.wait_ready(60) == 2
        assert len({w["node"] for w in spread.workers()}) == 2
        head = ray.get_runtime_context().get_node_id()
        job = SampleJob(scene_path, CAMERA, 128, 96, 48, seed=5)
        done = {}
        remote = next(s for s in spread.slots if s.info["node"] != head)
        thread = threading.Thread(target=lambda: done.setdefault("sample", spread.sample(job)))
        with spread._cond:  # the job goes to the second node's worker
            local_slot = next(s for s in spread.slots if s is not remote)
            local_slot.busy = True
        thread.start()
        while not remote.busy:
            time.sleep(0.01)
        time.sleep(0.2)
        spread._release(local_slot)
        os.kill(_parent(remote.info["pid"]), signal.SIGKILL)  # the second node's raylet: the node is lost mid-job
        thread.join(120)
        assert same(done["sample"], local.sample(job))
        assert any("retried on another worker" in r.getMessage() for r in caplog.records)
    finally:
        if spread is not None:
            spread.close()
        if node.poll() is None:
            node.send_signal(signal.SIGTERM)
        node.wait(30)
        current = Path(tempfile.gettempdir()) / "ray" / "ray_current_cluster"  # what `ray start` leaves behind
        if current.is_file() and current.read_text().strip() == address:
            current.unlink()


def _parent(pid: int) -> int:
    with open(f"/proc/{pid}/stat") as f:
        return int(f.read().rsplit(")", 1)[1].split()[1])
