"""Still-frame sample source: one sample frame rendered on request (POST /api/sample).

Renders run off the event loop behind a small interface, `RenderService.render(request)`: it takes a
`StillRequest` (plain, picklable data: the scene already resolved to a file) and gives back an
`EncodedFrame` (PNG bytes and metadata), so nothing above it assumes the renderer lives in this
process. By default one worker thread renders (Mitsuba already uses every core for one render)
with a bounded queue behind it: a request that finds it full is refused at once (`ServiceBusy`,
HTTP 503) instead of piling up. Each worker keeps the last few scenes loaded (`LocalRenderer`).
A pool of render processes or machines can later replace the renderer or the whole service.
"""

from __future__ import annotations

import asyncio
import base64
import logging
import threading
from collections import OrderedDict
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Callable, Protocol

from pydantic import BaseModel, ConfigDict, Field, StrictInt

from srssis import SrssisError
from srssis.camera import Camera
from srssis.stream.sample_io import EncodedFrame, encode_frame
from srssis.render.sampler import DEFAULT_MAX_DEPTH, MAX_DEPTH_RANGE, Sampler, check_resolution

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
class StillRequest:
    """What a renderer is given: the request with its scene resolved to a file. Plain data, so it
    can cross a process or machine boundary."""

    scene: str  # the name recorded in the frame's metadata
    scene_path: str
    camera: Camera
    width: int
    height: int
    spp: int = DEFAULT_SPP
    seed: int = 0
    max_depth: int = DEFAULT_MAX_DEPTH

    @classmethod
    def from_body(cls, body: SampleRequest, scene_path: Path | str) -> "StillRequest":
        return cls(scene=body.scene, scene_path=str(scene_path), camera=body.camera, width=body.width,
                   height=body.height, spp=body.spp, seed=body.seed, max_depth=body.max_depth)

    def check(self) -> None:
        """Raises SrssisError where the shared limits (resolution, spp) are exceeded."""
        check_resolution(self.width, self.height, self.spp)


class Renderer(Protocol):
    def __call__(self, request: StillRequest) -> EncodedFrame: ...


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

    def __call__(self, request: StillRequest) -> EncodedFrame:
        request.check()
        sample = self.sampler(request.scene_path).render_progressive(
            request.camera, request.width, request.height, request.spp, request.seed, max_depth=request.max_depth)
        return encode_frame(sample, request.scene)


class ServiceBusy(SrssisError):
    """Every worker is rendering and the queue behind them is full: try again shortly."""


class RenderService:
    """Renders still frames off the event loop: `workers` threads and at most `max_waiting` requests
    queued behind them; a request beyond that is refused with ServiceBusy at once."""

    def __init__(self, renderer: Renderer | None = None, workers: int = 1, max_waiting: int = MAX_WAITING):
        if workers < 1 or max_waiting < 0:
            raise ValueError("a render service needs at least one worker and a queue of 0 or more")
        self.renderer = renderer if renderer is not None else LocalRenderer()
        self.workers, self.max_waiting = workers, max_waiting
        self._executor = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="srssis-render")
        self._lock = threading.Lock()
        self._pending = 0  # rendering + waiting
        self._closed = False

    @property
    def capacity(self) -> int:
        return self.workers + self.max_waiting

    @property
    def pending(self) -> int:
        """Requests in hand: rendering or waiting."""
        return self._pending

    def _release(self, _future: Future | None = None) -> None:
        with self._lock:
            self._pending -= 1

    def submit(self, request: StillRequest) -> Future:
        """Queues a render; raises ServiceBusy when the queue is full. The slot is held until the
        render ends (or is cancelled before it starts), even if whoever asked has gone."""
        with self._lock:
            if self._closed:
                raise ServiceBusy("the render service is shutting down")
            if self._pending >= self.capacity:
                raise ServiceBusy(f"the renderer is busy ({self._pending} requests rendering or waiting); try again shortly")
            self._pending += 1
        try:
            future = self._executor.submit(self.renderer, request)
        except BaseException:
            self._release()
            raise
        future.add_done_callback(self._release)
        return future

    async def run(self, fn: Callable[[], object]):
        """fn() on the render thread(s), behind whatever is queued there: live sessions render through
        here, so still and live renders never run Mitsuba at once, and sessions take turns (FIFO)."""
        if self._closed:
            raise ServiceBusy("the render service is shutting down")
        return await asyncio.wrap_future(self._executor.submit(fn))

    async def render(self, request: StillRequest) -> EncodedFrame:
        # A cancelled await (client gone) cancels the render if it has not started yet.
        return await asyncio.wrap_future(self.submit(request))

    def close(self) -> None:
        with self._lock:
            self._closed = True
        self._executor.shutdown(wait=False, cancel_futures=True)


def data_url(png: bytes) -> str:
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def sample_response(frame: EncodedFrame) -> dict:
    """The JSON answer to POST /api/sample."""
    return {"meta": frame.meta, "encoded": data_url(frame.png), "mean_irradiance": frame.meta["mean_irradiance"]}
