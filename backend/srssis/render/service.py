"""The render service: every render, still or live, goes through it, off the event loop, in the
order one scheduler gives (srssis.render.schedule: live frames first, sessions round-robin, stills
a guaranteed share, one pass at a time).

A renderer has two methods, on plain, picklable data, so nothing above it assumes the renderer
lives in this process (srssis.render.ray_workers implements the same `Renderer` on Ray workers):
- `sample(SampleJob, previous=None) -> Sample`: a sample frame in one pass of job.spp paths, or
  `previous` (what an earlier call returned for that very view) refined by job.spp more;
- `encode(Sample, scene) -> EncodedFrame`: the frame as `srssis render` writes it (PNG and metadata).
A still (POST /api/sample) is run by the service as its progressive passes (StillRequest.plan):
the first pass a job, every later one refining the last, then encoded: bit-identical to
`srssis render`, and the scheduler, not the renderer, decides what runs between two passes.

Limits: a job over the cost cap (pixels × spp, shared/constants.json `limits.max_cost`) is refused
at once; a still stops at its next pass once past its wall-time limit (`limits.max_render_s`,
RenderTimeout), when it is cancelled (its client went away: `cancel`, or a cancelled await) and
when the service closes (RenderCancelled). Stills wait in a bounded queue: one that finds
`capacity` stills in hand is refused at once (ServiceBusy, HTTP 503), as is one from a client that
already has `max_stills_per_client` in flight (ClientBusy, HTTP 429). Live jobs are not bounded
here: each session has at most one in hand. Workers are daemon threads, so a process can exit in
the middle of a pass (Mitsuba cannot be interrupted inside one; see `rendering`).
"""

from __future__ import annotations

import asyncio
import base64
import logging
import threading
import time
from collections import OrderedDict
from concurrent.futures import Future, InvalidStateError
from pathlib import Path
from typing import Callable, Protocol

from srssis.render import sun as sun_modes
from srssis.render.accumulate import History, reproject
from srssis.render.jobs import (ClientBusy, NoWorkers, RenderCancelled, RenderTimeout, SampleJob, SampleRequest,
                                ServiceBusy, StillRequest, limits)
from srssis.render.sampler import Sample, Sampler
from srssis.render.schedule import STILL_SHARE, Work, WorkQueue
from srssis.render.shapes import sample_camera
from srssis.stream.sample_io import EncodedFrame, encode_frame

log = logging.getLogger(__name__)

SCENES_PER_WORKER = 2  # billiards alone holds > 1 M triangles
MAX_WAITING = 4
MAX_STILLS_PER_CLIENT = 2  # stills in flight (rendering or waiting) per client address

__all__ = ["ClientBusy", "LocalRenderer", "NoWorkers", "RenderCancelled", "RenderService", "RenderTimeout", "Renderer", "SampleJob",
           "SampleRequest", "ServiceBusy", "StillRequest", "data_url", "sample_response"]


class Renderer(Protocol):
    """What the service runs on its worker threads: in this process (LocalRenderer) or on Ray
    workers (srssis.render.ray_workers.RayRenderer, one service thread per worker). Both methods
    take and give plain, picklable data."""

    def sample(self, job: SampleJob, previous: Sample | None = None, history: History | None = None) -> Sample:
        """A new sample of the job's view in one pass of job.spp paths (seed job.seed), with
        `history` (an earlier view's, srssis.render.accumulate) reprojected into it; or, given
        `previous` (a sample of that very view), previous refined by job.spp more paths. Its
        irradiance is finished (accumulated and denoised as job.denoise says) before it returns."""
        ...

    def encode(self, sample: Sample, scene: str) -> EncodedFrame:
        """The sample encoded as `srssis render` writes it, `scene` named in its metadata."""
        ...


class LocalRenderer:
    """Renders in the calling thread with Mitsuba, keeping the last `max_scenes` scenes loaded.
    The frame is bit-identical to what `srssis render` writes for the same inputs."""

    def __init__(self, max_scenes: int = SCENES_PER_WORKER, sampler_factory: Callable[[str], Sampler] = Sampler):
        self.max_scenes = max_scenes
        self._factory = sampler_factory
        self._samplers: OrderedDict[tuple, Sampler] = OrderedDict()
        self._lock = threading.Lock()
        self.jobs = 0

    def sampler(self, scene_path: str) -> Sampler:
        path = Path(scene_path)
        key = (str(path.resolve()), path.stat().st_mtime_ns)  # a user's file rewritten in place reloads
        with self._lock:
            if key in self._samplers:
                self._samplers.move_to_end(key)
                return self._samplers[key]
            while len(self._samplers) >= self.max_scenes:
                self._samplers.popitem(last=False)  # drop before loading: never hold max_scenes + 1
            sampler = self._samplers[key] = self._factory(str(path))
            return sampler

    def cached_scenes(self) -> list[str]:
        return [k[0] for k in self._samplers]

    def workers(self) -> list[dict]:
        """This renderer as GET /api/workers lists a worker (srssis.render.ray_workers: several)."""
        from srssis.render.variant import select_variant

        chosen = select_variant.cache_info().currsize > 0  # not before the first render: no Mitsuba import for a status
        return [{"name": "in-process", "state": "up", "device": select_variant() if chosen else None, "jobs": self.jobs,
                 "scenes": [Path(p).name for p in self.cached_scenes()]}]

    def sample(self, job: SampleJob, previous: Sample | None = None, history: History | None = None) -> Sample:
        sampler = self.sampler(job.scene_path)
        if previous is None:
            sample = sampler.render(job.camera, job.width, job.height, job.spp, job.seed, max_depth=job.max_depth,
                                    footprint=job.footprint, sun=job.sun)
            if history is not None and history.sun == sample.sun:  # another sun mode: another signal, no history
                sample.prior = reproject(history, sample.camera, sample.position, sample.normal, sample.valid)
        elif (previous.camera != sample_camera(job.camera, job.width, job.height)
                or (previous.width, previous.height, previous.max_depth, previous.footprint, previous.sun)
                != (job.width, job.height, job.max_depth, job.footprint, sun_modes.effective(sampler.scene, job.sun))):
            raise ValueError("a sample is refined only by a job for its own view (camera, size, max_depth, footprint, sun)")
        else:
            sample = sampler.refine(previous, job.spp)  # keeps previous's prior: at rest, the exact progressive average
        sample.denoiser = job.denoise
        self.jobs += 1
        return sample.finish()

    def encode(self, sample: Sample, scene: str) -> EncodedFrame:
        return encode_frame(sample, scene)


class _Still:
    """A still in progress: its passes so far (the service's worker runs one per step)."""

    def __init__(self, request: StillRequest, max_s: float, clock: Callable[[], float]):
        self.request, self.plan, self.max_s, self.clock = request, request.plan(), max_s, clock
        self.sample: Sample | None = None
        self.passes = 0
        self.deadline: float | None = None

    def step(self, renderer: Renderer, work: Work) -> tuple[bool, object]:
        """One pass; (True, the encoded frame) after the last. Stops here if cancelled or too long."""
        if work.cancelled:
            raise RenderCancelled(f"the still was stopped after {self.passes} of {len(self.plan)} passes")
        now = self.clock()
        if self.deadline is None:
            self.deadline = now + self.max_s
            r = self.request
            log.info("still %dx%d at %d spp: first render pass of %d", r.width, r.height, r.spp, len(self.plan))
        elif now > self.deadline:
            raise RenderTimeout(f"the still took longer than {self.max_s:g} s and was stopped after {self.passes} of "
                                f"{len(self.plan)} passes ({sum(self.plan[:self.passes])} of {self.request.spp} spp)")
        last = self.passes + 1 == len(self.plan)
        self.sample = renderer.sample(self.request.pass_job(self.plan[self.passes], last), previous=self.sample)
        self.passes += 1
        if self.passes < len(self.plan):
            return False, None
        return True, renderer.encode(self.sample, self.request.scene)


class RenderService:
    """Runs a renderer off the event loop on `workers` daemon threads, in the scheduler's order.
    At most `max_waiting` stills wait behind the workers (ServiceBusy beyond), at most
    `max_stills_per_client` per named client (ClientBusy); live jobs are not bounded (see above)."""

    def __init__(self, renderer: Renderer | None = None, workers: int = 1, max_waiting: int = MAX_WAITING,
                 max_stills_per_client: int = MAX_STILLS_PER_CLIENT, max_cost: int | None = None,
                 max_render_s: float | None = None, still_share: float = STILL_SHARE, clock: Callable[[], float] = time.monotonic):
        if workers < 1 or max_waiting < 0 or max_stills_per_client < 1:
            raise ValueError("a render service needs at least one worker, a queue of 0 or more and 1 still per client")
        self.renderer = renderer if renderer is not None else LocalRenderer()
        self.workers, self.max_waiting, self.max_stills_per_client = workers, max_waiting, max_stills_per_client
        self.max_cost = limits()["max_cost"] if max_cost is None else max_cost
        self.max_render_s = limits()["max_render_s"] if max_render_s is None else max_render_s
        self.clock = clock
        self._queue = WorkQueue(still_share=still_share, clock=clock)
        self._cond = threading.Condition()
        self._futures: dict[Work, Future] = {}
        self._running = 0  # workers inside a step
        self._closed = False
        self._threads = [threading.Thread(target=self._worker, name=f"srssis-render-{i}", daemon=True) for i in range(workers)]
        for thread in self._threads:
            thread.start()

    # --- what is in hand --------------------------------------------------------------------------
    @property
    def capacity(self) -> int:
        """How many stills may be in hand (rendering or waiting) at once."""
        return self.workers + self.max_waiting

    @property
    def pending(self) -> int:
        """Stills in hand: rendering or waiting."""
        return self._queue.still_count

    @property
    def live_pending(self) -> int:
        """Live jobs in hand: rendering or waiting (not bounded by capacity)."""
        return sum(1 for w in self._futures if w.live)

    def live_share(self, owner: str | None = None) -> float:
        """The part of one render worker's time live session `owner` may plan for: the workers split
        evenly among the sessions active now and it, one worker at most (a session renders one job
        at a time). Counted only once it had asked, a new session planned its first frame for the
        whole thread beside another (21 spp against 10, e2e/test_live.py)."""
        with self._cond:
            return min(1.0, self.workers / max(1, self._queue.active_owners(counting=owner)))

    def status(self) -> dict:
        """The renderer's workers (where it lists them) and what waits for them (GET /api/workers)."""
        listed = getattr(self.renderer, "workers", None)
        return {"renderer": type(self.renderer).__name__, "threads": self.workers,
                "workers": listed() if callable(listed) else [],
                "queue": {"live": self._queue.live_count, "stills": self._queue.still_count, "running": self._running},
                "dashboard": getattr(self.renderer, "dashboard_url", None)}

    @property
    def rendering(self) -> bool:
        """Whether a worker is inside a render step now (a process exiting would wait for it)."""
        return self._running > 0

    # --- submitting -------------------------------------------------------------------------------
    def _add(self, work: Work) -> Future:
        future: Future = Future()
        self._futures[work] = future
        self._queue.add(work)
        self._cond.notify_all()
        future.add_done_callback(lambda f: f.cancelled() and self.cancel(work))  # a cancelled future stops its work
        return future

    def submit(self, request: StillRequest, owner: str | None = None) -> Future:
        """Queues a still; raises SrssisError over the limits, ServiceBusy when `capacity` stills are
        in hand, ClientBusy when `owner` (a client address; None: no quota) has its quota in flight."""
        request.check(self.max_cost)
        with self._cond:
            if self._closed:
                raise ServiceBusy("the render service is shutting down")
            if self._queue.still_count >= self.capacity:
                raise ServiceBusy(f"the renderer is busy ({self._queue.still_count} stills rendering or waiting); try again shortly")
            if owner is not None and self._queue.stills_of(owner) >= self.max_stills_per_client:
                raise ClientBusy(f"{self.max_stills_per_client} stills of this client are already rendering or waiting; "
                                 "try again when one is done")
            work = Work(live=False, owner=owner, payload=_Still(request, self.max_render_s, self.clock))
            return self._add(work)

    def submit_sample(self, job: SampleJob, previous: Sample | None = None, owner: str | None = None,
                      history: History | None = None) -> Future:
        """Queues a live job (owner: its session, for the round-robin; history: see Renderer.sample);
        raises over the limits or when closed."""
        job.check(self.max_cost)
        with self._cond:
            if self._closed:
                raise ServiceBusy("the render service is shutting down")
            return self._add(Work(live=True, owner=owner, payload=(job, previous, history)))

    async def render(self, request: StillRequest, owner: str | None = None) -> EncodedFrame:
        """A still; a cancelled await (its client gone) stops it at its next pass."""
        return await _awaited(self.submit(request, owner))

    async def sample(self, job: SampleJob, previous: Sample | None = None, owner: str | None = None,
                     history: History | None = None) -> Sample:
        """A live sample frame (or `previous` refined by job.spp), in the scheduler's turn."""
        return await _awaited(self.submit_sample(job, previous, owner, history))

    def cancel(self, future_or_work) -> None:
        """Stops a still or live job: now if it waits, at its next pass if it is rendering."""
        with self._cond:
            work = future_or_work if isinstance(future_or_work, Work) else next(
                (w for w, f in self._futures.items() if f is future_or_work), None)
            if work is None or work not in self._futures:
                return
            work.cancelled = True
            if work.running:
                return
            self._queue.remove(work)
            future = self._futures.pop(work)
        _settle(future, error=RenderCancelled("the render was cancelled before it finished"))

    # --- the worker -------------------------------------------------------------------------------
    def _take(self) -> Work | None:
        with self._cond:
            while True:
                if self._closed:
                    return None
                work, wait = self._queue.next()
                if work is not None:
                    work.running = True
                    self._running += 1
                    return work
                self._cond.wait(wait)

    def _worker(self) -> None:
        while (work := self._take()) is not None:
            t0 = self.clock()
            try:
                if work.live:
                    job, previous, history = work.payload
                    done, result = True, self.renderer.sample(job, previous, history)
                else:
                    done, result = work.payload.step(self.renderer, work)
            except BaseException as exc:  # the caller hears of it; the worker goes on
                done, result = True, exc
            future = None
            with self._cond:
                work.running = False
                self._running -= 1
                self._queue.ran(work, self.clock() - t0)
                if done or work.cancelled:
                    self._queue.remove(work)
                    future = self._futures.pop(work, None)
                self._cond.notify_all()
            if done or work.cancelled:
                if not done:
                    result = RenderCancelled("the render was stopped at a pass boundary")
                if future is not None:
                    _settle(future, None, result) if isinstance(result, BaseException) else _settle(future, result)

    def close(self) -> None:
        """Refuses new work and stops what is in hand: waiting work at once, a render at its next
        pass. Does not wait for a pass in progress (the workers are daemon threads)."""
        with self._cond:
            self._closed = True
            for work in self._queue.works():
                work.cancelled = True
            dropped = [(w, self._futures.pop(w)) for w in self._queue.works() if not w.running and w in self._futures]
            for work, _ in dropped:
                self._queue.remove(work)
            self._cond.notify_all()
        for _, future in dropped:
            _settle(future, error=RenderCancelled("the server is shutting down"))


def _settle(future: Future, result=None, error: BaseException | None = None) -> None:
    try:
        if error is not None:
            future.set_exception(error)
        else:
            future.set_result(result)
    except InvalidStateError:  # cancelled meanwhile
        pass


async def _awaited(future: Future):
    # wrap_future cancels the concurrent future when this await is cancelled: the work stops (see _add)
    return await asyncio.wrap_future(future)


def data_url(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def sample_response(frame: EncodedFrame) -> dict:
    """The JSON answer to POST /api/sample."""
    return {"meta": frame.meta, "encoded": data_url(frame.png), "mean_irradiance": frame.meta["mean_irradiance"]}
