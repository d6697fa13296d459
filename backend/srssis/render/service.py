"""The render service: every render, still or live, goes through it, off the event loop.

A renderer has two methods, on plain, picklable data, so nothing above it assumes the renderer
lives in this process (a pool of render processes or Ray workers can implement the same `Renderer`):
- `still(StillRequest) -> EncodedFrame`: one sample frame rendered on request (POST /api/sample),
  progressively in passes of PASS_SPP and encoded (PNG bytes and metadata);
- `sample(SampleJob, previous=None) -> Sample`: a live session's sample frame in one pass, or
  `previous` (a sample of the same view) refined by the job's spp more paths per pixel.
`RenderService` runs both on the same worker thread(s), first come first served, so still and live
renders never run Mitsuba at once and sessions take turns. By default one worker thread renders
(Mitsuba already uses every core for one render). Stills wait in a bounded queue: a still that finds
`capacity` stills rendering or waiting is refused at once (`ServiceBusy`, HTTP 503) instead of piling
up. Live jobs are counted apart (`live_pending`) and never refused while the service is open: each
session has at most one in hand. Each worker keeps the last few scenes loaded (`LocalRenderer`).
"""

from __future__ import annotations

import asyncio
import base64
import logging
import threading
from collections import OrderedDict
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Callable, Protocol

from pydantic import BaseModel, ConfigDict, Field, StrictInt

from srssis import SrssisError
from srssis.camera import Camera
from srssis.stream.sample_io import EncodedFrame, encode_frame
from srssis.render.sampler import DEFAULT_MAX_DEPTH, MAX_DEPTH_RANGE, Sample, Sampler, check_resolution

log = logging.getLogger(__name__)

DEFAULT_SPP = 16
SCENES_PER_WORKER = 2  # billiards alone holds > 1 M triangles
MAX_WAITING = 4


class SampleRequest(BaseModel):
    """The body of POST /api/sample. `scene` is a catalog name (never a path)."""

    model_config = ConfigDict(extra="forbid")

    scene: str
    camera: Camera
    width: StrictInt
    height: StrictInt
    spp: StrictInt = DEFAULT_SPP
    seed: Annotated[StrictInt, Field(ge=0, le=2**32 - 1)] = 0
    max_depth: Annotated[StrictInt, Field(ge=MAX_DEPTH_RANGE[0], le=MAX_DEPTH_RANGE[1])] = DEFAULT_MAX_DEPTH


@dataclass(frozen=True)
class SampleJob:
    """One live sample frame to render (or, with a previous sample, the spp more paths to refine
    it by). Plain data, so it can cross a process or machine boundary."""

    scene_path: str
    camera: Camera
    width: int
    height: int
    spp: int
    seed: int = 0
    max_depth: int = DEFAULT_MAX_DEPTH

    def check(self) -> None:
        """Raises SrssisError where the shared limits (resolution, spp) are exceeded."""
        check_resolution(self.width, self.height, self.spp)


@dataclass(frozen=True)
class StillRequest(SampleJob):
    """A still sample frame: the job rendered progressively in passes of PASS_SPP and encoded, with
    `scene` the name recorded in the frame's metadata (the body's scene, resolved to scene_path)."""

    spp: int = DEFAULT_SPP
    scene: str = field(kw_only=True)

    @classmethod
    def from_body(cls, body: SampleRequest, scene_path: Path | str) -> "StillRequest":
        return cls(scene=body.scene, scene_path=str(scene_path), camera=body.camera, width=body.width,
                   height=body.height, spp=body.spp, seed=body.seed, max_depth=body.max_depth)


class Renderer(Protocol):
    """What the service runs on its worker threads: in this process (LocalRenderer) or, later, a
    stand-in for render workers elsewhere. Both methods take and give plain, picklable data."""

    def still(self, request: StillRequest) -> EncodedFrame:
        """request.spp paths per pixel in passes of PASS_SPP, encoded as `srssis render` writes them."""
        ...

    def sample(self, job: SampleJob, previous: Sample | None = None) -> Sample:
        """A new sample of the job's view in one pass of job.spp paths (seed job.seed); or, given
        `previous` (a sample of that very view), previous refined by job.spp more paths."""
        ...


class LocalRenderer:
    """Renders in the calling thread with Mitsuba, keeping the last `max_scenes` scenes loaded.
    The frame is bit-identical to what `srssis render` writes for the same inputs."""

    def __init__(self, max_scenes: int = SCENES_PER_WORKER, sampler_factory: Callable[[str], Sampler] = Sampler):
        self.max_scenes = max_scenes
        self._factory = sampler_factory
        self._samplers: OrderedDict[tuple, Sampler] = OrderedDict()
        self._lock = threading.Lock()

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

    def still(self, request: StillRequest) -> EncodedFrame:
        request.check()
        sample = self.sampler(request.scene_path).render_progressive(
            request.camera, request.width, request.height, request.spp, request.seed, max_depth=request.max_depth)
        return encode_frame(sample, request.scene)

    def sample(self, job: SampleJob, previous: Sample | None = None) -> Sample:
        sampler = self.sampler(job.scene_path)
        if previous is None:
            return sampler.render(job.camera, job.width, job.height, job.spp, job.seed, max_depth=job.max_depth)
        if (previous.camera != job.camera.with_aspect(job.width / job.height)
                or (previous.width, previous.height, previous.max_depth) != (job.width, job.height, job.max_depth)):
            raise ValueError("a sample is refined only by a job for its own view (camera, size, max_depth)")
        return sampler.refine(previous, job.spp)


class ServiceBusy(SrssisError):
    """Every worker is rendering and the queue behind them is full: try again shortly."""


class RenderService:
    """Runs a renderer off the event loop: `workers` threads, in the order the work came. At most
    `max_waiting` stills wait behind the workers; a still beyond that is refused with ServiceBusy at
    once. Live jobs share the threads and the order but not that bound (see the module's note)."""

    def __init__(self, renderer: Renderer | None = None, workers: int = 1, max_waiting: int = MAX_WAITING):
        if workers < 1 or max_waiting < 0:
            raise ValueError("a render service needs at least one worker and a queue of 0 or more")
        self.renderer = renderer if renderer is not None else LocalRenderer()
        self.workers, self.max_waiting = workers, max_waiting
        self._executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="srssis-render")
        self._lock = threading.Lock()
        self._pending = 0  # stills rendering + waiting
        self._live = 0  # live jobs rendering + waiting
        self._closed = False

    @property
    def capacity(self) -> int:
        """How many stills may be in hand (rendering or waiting) at once."""
        return self.workers + self.max_waiting

    @property
    def pending(self) -> int:
        """Stills in hand: rendering or waiting."""
        return self._pending

    @property
    def live_pending(self) -> int:
        """Live jobs in hand: rendering or waiting (not bounded by capacity)."""
        return self._live

    def _release(self, live: bool) -> None:
        with self._lock:
            if live:
                self._live -= 1
            else:
                self._pending -= 1

    def _enqueue(self, live: bool, fn: Callable, *args) -> Future:
        """fn(*args) on the render thread(s), counted until it ends (or is cancelled before it
        starts), even if whoever asked has gone; a still beyond capacity raises ServiceBusy."""
        with self._lock:
            if self._closed:
                raise ServiceBusy("the render service is shutting down")
            if not live and self._pending >= self.capacity:
                raise ServiceBusy(f"the renderer is busy ({self._pending} requests rendering or waiting); try again shortly")
            if live:
                self._live += 1
            else:
                self._pending += 1
        try:
            future = self._executor.submit(fn, *args)
        except BaseException:
            self._release(live)
            raise
        future.add_done_callback(lambda _future: self._release(live))
        return future

    def submit(self, request: StillRequest) -> Future:
        """Queues a still; raises ServiceBusy when `capacity` stills are already in hand."""
        return self._enqueue(False, self.renderer.still, request)

    async def render(self, request: StillRequest) -> EncodedFrame:
        # A cancelled await (client gone) cancels the render if it has not started yet.
        return await asyncio.wrap_future(self.submit(request))

    async def sample(self, job: SampleJob, previous: Sample | None = None) -> Sample:
        """A live sample frame (or `previous` refined by job.spp), behind whatever is queued."""
        return await asyncio.wrap_future(self._enqueue(True, self.renderer.sample, job, previous))

    def close(self) -> None:
        with self._lock:
            self._closed = True
        self._executor.shutdown(wait=False, cancel_futures=True)


def data_url(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def sample_response(frame: EncodedFrame) -> dict:
    """The JSON answer to POST /api/sample."""
    return {"meta": frame.meta, "encoded": data_url(frame.png), "mean_irradiance": frame.meta["mean_irradiance"]}
