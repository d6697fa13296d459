"""The RenderService's work, on a fake renderer: stills in passes, live jobs first and sessions in
turn, bounded queues and quotas, the cost cap, cancellation at the next pass, the wall-time
limit and closing; and POST /api/sample's answers for each."""

import asyncio
import threading
import time
from types import SimpleNamespace

import pytest
from fastapi.testclient import TestClient

from srssis import SrssisError, conventions
from srssis.camera import Camera
from srssis.render.service import (ClientBusy, RenderCancelled, RenderService, RenderTimeout, SampleJob, ServiceBusy,
                                   StillRequest)
from srssis.serve.app import create_app
from srssis.stream.sample_io import EncodedFrame

CAMERA = Camera.look_at((0, 1, 3), (0, 1, 0))


class FakeRenderer:
    """Renders nothing, one call at a time as the test lets it (`step()`; `open()`: all), and logs
    each call: (what, seed, spp, refining)."""

    def __init__(self, opened: bool = False, seconds: float = 0.0, clock=None):
        self.permits = threading.Semaphore(0)
        self.opened, self.seconds, self.clock = opened, seconds, clock
        self.started = threading.Semaphore(0)
        self.log: list[tuple] = []

    def open(self):
        self.opened = True
        for _ in range(1000):
            self.permits.release()

    def step(self, n: int = 1):
        for _ in range(n):
            self.permits.release()

    def sample(self, job: SampleJob, previous=None, history=None):
        self.started.release()
        if not self.opened:
            assert self.permits.acquire(timeout=30), "the test never let the render go"
        if self.seconds:
            time.sleep(self.seconds)
        if self.clock is not None:
            self.clock.t += 100.0  # a long pass, on the service's clock
        if job.seed == 666:
            raise SrssisError("the renderer refused")
        self.log.append((job.scene_path, job.seed, job.spp, previous is not None))
        spp = job.spp + (previous.spp if previous is not None else 0)
        return SimpleNamespace(seed=job.seed if previous is None else previous.seed, spp=spp)

    def encode(self, sample, scene: str) -> EncodedFrame:
        return EncodedFrame(png=b"png", meta={"scene": scene, "seed": sample.seed, "spp": sample.spp, "mean_irradiance": [1.0, 2.0, 3.0]})


def _still(seed=0, spp=16, size=8):
    return StillRequest(scene="fake", scene_path="still", camera=CAMERA, width=size, height=size, spp=spp, seed=seed)


def _job(session="s", seed=0, spp=4):
    return SampleJob(scene_path=f"live-{session}", camera=CAMERA, width=8, height=8, spp=spp, seed=seed)


@pytest.fixture
def fake():
    return FakeRenderer()


@pytest.fixture
def service(fake):
    service = RenderService(fake, max_waiting=4)
    yield service
    fake.open()
    service.close()


def _wait_for(predicate, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not predicate():
        assert time.monotonic() < deadline, "timed out"
        time.sleep(0.005)


def test_a_still_renders_in_its_passes_each_refining_the_last_then_is_encoded(fake, service):
    fake.open()
    frame = service.submit(_still(seed=5, spp=80)).result(timeout=30)
    assert fake.log == [("still", 5, 32, False), ("still", 5, 32, True), ("still", 5, 16, True)]  # 32 + 32 + 16
    assert frame.meta == {"scene": "fake", "seed": 5, "spp": 80, "mean_irradiance": [1.0, 2.0, 3.0]}
    assert service.pending == 0


def test_live_jobs_go_between_a_stills_passes_and_sessions_take_turns(fake, service):
    first = service.submit(_still(seed=1, spp=64))  # two passes
    assert fake.started.acquire(timeout=10)  # its first pass is rendering
    second = service.submit(_still(seed=2, spp=32))  # came before every live job

    async def main():
        live = [asyncio.ensure_future(service.sample(_job(s, seed=i), owner=s)) for i, s in enumerate("aab")]
        await asyncio.sleep(0.05)
        assert (service.pending, service.live_pending) == (2, 3)
        fake.open()
        return await asyncio.gather(*live)

    samples = asyncio.run(main())
    assert [s.seed for s in samples] == [0, 1, 2]
    assert first.result(timeout=30).meta["spp"] == 64 and second.result(timeout=30).meta["spp"] == 32
    # first come first served would be: still 1 (both passes), still 2, a, a, b
    assert [entry[:2] for entry in fake.log] == [("still", 1), ("live-a", 0), ("live-b", 2), ("live-a", 1), ("still", 1), ("still", 2)]


def test_stills_beyond_the_queue_are_refused_and_a_cancelled_one_frees_its_slot(fake):
    service = RenderService(fake, max_waiting=1)
    try:
        running, waiting = service.submit(_still(0)), service.submit(_still(1))
        assert fake.started.acquire(timeout=10)
        with pytest.raises(ServiceBusy, match="busy"):
            service.submit(_still(2))
        assert waiting.cancel() and service.pending == 1
        queued = service.submit(_still(3))
        fake.open()
        assert running.result(timeout=30) and queued.result(timeout=30)
        assert [seed for _, seed, _, _ in fake.log] == [0, 3]
    finally:
        fake.open()
        service.close()


def test_a_client_has_at_most_its_quota_of_stills_in_flight(fake):
    service = RenderService(fake, max_waiting=4, max_stills_per_client=2)
    try:
        held = [service.submit(_still(i), owner="10.0.0.1") for i in range(2)]
        with pytest.raises(ClientBusy, match="2 stills"):
            service.submit(_still(9), owner="10.0.0.1")
        other = service.submit(_still(3), owner="10.0.0.2")  # another client still has room
        fake.open()
        for f in (*held, other):
            f.result(timeout=30)
        assert service.submit(_still(4), owner="10.0.0.1").result(timeout=30)  # done ones no longer count
    finally:
        service.close()


def test_a_render_over_the_cost_cap_is_refused_before_anything_runs(fake, service):
    cap = conventions.constants()["limits"]["max_cost"]
    t0 = time.perf_counter()
    with pytest.raises(SrssisError, match="path samples"):
        service.submit(_still(spp=65536, size=4096))
    with pytest.raises(SrssisError, match="path samples"):
        service.submit_sample(SampleJob("live", CAMERA, 4096, 4096, spp=cap // (4096 * 4096) + 1))
    assert time.perf_counter() - t0 < 1.0 and fake.log == [] and service.pending == 0
    small = RenderService(fake, max_cost=1000)
    try:
        with pytest.raises(SrssisError, match="1,000"):
            small.submit(_still(spp=16, size=8))  # 1024 path samples
    finally:
        small.close()


def test_a_cancelled_still_stops_at_its_next_pass(fake, service):
    async def main():
        task = asyncio.ensure_future(service.render(_still(spp=128)))  # four passes
        await asyncio.get_running_loop().run_in_executor(None, fake.started.acquire)
        task.cancel()  # its client went away while the first pass renders
        with pytest.raises(asyncio.CancelledError):
            await task
        fake.step()

    asyncio.run(main())
    fake.open()
    _wait_for(lambda: service.pending == 0)
    time.sleep(0.1)
    assert fake.log == [("still", 0, 32, False)]  # the pass in progress ends; no other starts
    assert service.submit(_still(seed=7)).result(timeout=30).meta["seed"] == 7  # and the service goes on


def test_a_still_past_its_wall_time_stops_at_its_next_pass():
    clock = SimpleNamespace(t=0.0)
    fake = FakeRenderer(opened=True, clock=clock)
    service = RenderService(fake, max_render_s=150.0, clock=lambda: clock.t)
    try:
        with pytest.raises(RenderTimeout, match="longer than 150 s.*after 2 of 4 passes"):
            service.submit(_still(spp=128)).result(timeout=30)  # each pass takes 100 s on this clock
        assert len(fake.log) == 2
    finally:
        service.close()


def test_closing_stops_waiting_work_at_once_and_a_render_at_its_next_pass(fake, service):
    running = service.submit(_still(spp=128))
    assert fake.started.acquire(timeout=10)
    waiting = service.submit(_still(seed=1))

    async def main():
        live = asyncio.ensure_future(service.sample(_job(), owner="s"))
        await asyncio.sleep(0.05)
        service.close()
        with pytest.raises(RenderCancelled):
            await live
        with pytest.raises(ServiceBusy, match="shutting down"):
            await service.sample(_job())

    asyncio.run(main())
    with pytest.raises(RenderCancelled):
        waiting.result(timeout=1)
    assert service.rendering  # the pass in progress is not interrupted
    fake.step()
    with pytest.raises(RenderCancelled):
        running.result(timeout=10)
    assert len(fake.log) == 1 and not service.rendering
    with pytest.raises(ServiceBusy, match="shutting down"):
        service.submit(_still())


def test_errors_reach_the_caller_and_the_service_goes_on(fake, service):
    fake.open()

    async def main():
        with pytest.raises(SrssisError, match="refused"):
            await service.render(_still(seed=666))
        return await asyncio.gather(*(service.render(_still(i)) for i in range(3)))

    assert [f.meta["seed"] for f in asyncio.run(main())] == [0, 1, 2]
    assert service.pending == 0


def test_a_busy_session_keeps_most_of_its_frame_rate_beside_five_stills():
    """A session asking for frames back to back, then five stills of ten passes each (a pass as
    long as 20 frames) beside it. Time is the render time (a virtual clock each render advances),
    so the machine's load does not enter: before, all of it is the session's; beside the stills,
    the session keeps 1 - STILL_SHARE of it."""
    clock = SimpleNamespace(t=0.0)
    lock = threading.Lock()

    class Timed:
        def sample(self, job, previous=None, history=None):
            with lock:
                clock.t += 0.2 if job.scene_path == "still" else 0.01
            spp = job.spp + (previous.spp if previous is not None else 0)
            return SimpleNamespace(seed=job.seed, spp=spp)

        encode = FakeRenderer.encode

    service = RenderService(Timed(), clock=lambda: clock.t)
    frames, stop = [], threading.Event()

    def session():
        while not stop.is_set():
            service.submit_sample(_job(), owner="bystander").result(timeout=30)
            frames.append(clock.t)

    def rate(t0, t1):
        return sum(t0 < t <= t1 for t in frames) / (t1 - t0)

    thread = threading.Thread(target=session)
    thread.start()
    try:
        _wait_for(lambda: clock.t >= 2.0)
        before = rate(1.0, 2.0)
        start = clock.t
        stills = [service.submit(_still(i, spp=320)) for i in range(5)]  # 10 passes each
        _wait_for(lambda: clock.t >= start + 4.0)
        during = rate(start, start + 4.0)
        assert sum(f.done() for f in stills) < 5  # the rate was measured beside them
        for f in stills:
            assert f.result(timeout=60).meta["spp"] == 320  # and they are served
    finally:
        stop.set()
        thread.join(timeout=30)
        service.close()
    assert before == pytest.approx(100, rel=0.05)
    assert during >= 0.5 * before, (before, during)
    print(f"bystander: {before:.0f} frames per render second alone, {during:.0f} beside five stills")


# --- the endpoint's answers ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def pose():
    return Camera.look_at((0, 1, 3.7), (0, 1, 0), fov=40).model_dump()


def _body(pose, **kw):
    return {"scene": "cornell", "camera": pose, "width": 16, "height": 16, **kw}


def test_the_endpoint_refuses_a_still_over_the_cost_cap_at_once(pose):
    fake = FakeRenderer(opened=True)
    service = RenderService(fake)
    try:
        with TestClient(create_app(render_service=service), base_url="http://127.0.0.1") as c:
            t0 = time.perf_counter()
            r = c.post("/api/sample", json=_body(pose, width=4096, height=4096, spp=65536))
            ms = 1000 * (time.perf_counter() - t0)
            assert r.status_code == 400 and "path samples" in r.json()["detail"], r.text
            assert ms < 2000 and fake.log == []
    finally:
        service.close()


def test_the_endpoint_answers_503_429_and_504(pose):
    fake = FakeRenderer()
    service = RenderService(fake, max_waiting=1, max_stills_per_client=1)
    try:
        with TestClient(create_app(render_service=service), base_url="http://127.0.0.1") as c:
            mine = service.submit(_still(0), owner="testclient")  # TestClient's address
            r = c.post("/api/sample", json=_body(pose))
            assert r.status_code == 429 and "stills of this client" in r.json()["detail"] and r.headers["retry-after"]
            other = service.submit(_still(1), owner="10.0.0.2")
            r = c.post("/api/sample", json=_body(pose))
            assert r.status_code == 503 and "busy" in r.json()["detail"] and r.headers["retry-after"]
            fake.open()
            for f in (mine, other):
                f.result(timeout=30)
            ok = c.post("/api/sample", json=_body(pose, seed=7))
            assert ok.status_code == 200 and ok.json()["meta"]["seed"] == 7
    finally:
        fake.open()
        service.close()
    clock = SimpleNamespace(t=0.0)
    service = RenderService(FakeRenderer(opened=True, clock=clock), max_render_s=150.0, clock=lambda: clock.t)
    try:
        with TestClient(create_app(render_service=service), base_url="http://127.0.0.1") as c:
            r = c.post("/api/sample", json=_body(pose, spp=128))
            assert r.status_code == 504 and "longer than 150 s" in r.json()["detail"]
    finally:
        service.close()
