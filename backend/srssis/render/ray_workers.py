"""Render workers on Ray: a `Renderer` (srssis.render.service) whose samples are rendered by Ray
actors, each a srssis.render.worker.RenderWorker (Mitsuba, its variant, its scenes by hash, the
samples it last returned). Imported only by `srssis serve --workers N / --ray ADDRESS`
(srssis.render.ray_cluster) and the tests: the in-process renderer needs no Ray.

- **One service thread per worker.** The render service keeps its one queue and its order (live
  first, sessions round-robin, stills a share) and runs `workers` threads, one per actor here: a
  thread takes the next job in that order and renders it on a free worker, so no job leaves the
  queue before a worker can start it, and the queue, not Ray, decides what runs next.
- **What crosses the wire.** A job goes out as its SampleJob and, where the worker that returned
  the previous sample (a refinement) or the sample behind the history (an accumulation) holds it
  and is free, as that sample's key only: a session's consecutive frames stay on its worker while
  it is free, and a still's passes on one worker. Otherwise the arrays go with the job. The
  finished Sample comes back (the web process needs its arrays: the next refinement, the history,
  the framer); a still's PNG is encoded on the worker that holds its last pass.
- **Faults.** A worker whose process, node or connection fails during a job is marked down, logged,
  and the job is retried at once on another (the session loses no frame, or the one in flight). A
  supervisor thread pings the workers: a dead one is replaced by a new actor, used as soon as it
  answers (so is a worker back from a lost node). While no worker is up, a job waits `grace_s`
  for one, then fails with NoWorkers (the session says so in an `error` message and goes on; a
  still is a 503): rendering resumes when one returns.
"""

from __future__ import annotations

import contextlib
import logging
import threading
import time
import uuid
import weakref
from collections import OrderedDict
from dataclasses import dataclass, field, replace
from pathlib import Path

import ray
from ray import exceptions as rx

from srssis import SrssisError
from srssis.render.jobs import NoWorkers, RenderCancelled, SampleJob
from srssis.render.sampler import Sample
from srssis.render.service import SCENES_PER_WORKER
from srssis.render.worker import MISSING, RenderWorker, SceneFile, file_digest
from srssis.stream.sample_io import EncodedFrame, encode_frame

log = logging.getLogger(__name__)

GRACE_S = 5.0  # how long a job waits for a worker while none is up, before it fails
PROBE_S = 0.25  # the supervisor's tick: workers starting or down are pinged this often,
HEALTH_S = 2.0  # an idle worker that is up this often,
UNRESPONSIVE_S = 10.0  # and one that does not answer for this long is not used until it does
MAX_BACKOFF_S = 30.0  # the longest wait before replacing a worker that keeps dying as it starts
SCENES_KEPT = 8  # scene files hashed (and shipped) by this process, least recently used dropped


class _Actor(RenderWorker):
    def fetch(self, data) -> bytes:
        return ray.get(data) if isinstance(data, ray.ObjectRef) else data

    def info(self) -> dict:
        return {**super().info(), "node": ray.get_runtime_context().get_node_id()}


RemoteWorker = ray.remote(_Actor)


class WorkerLost(Exception):
    """A worker's process, node or connection failed during a call (not the job's own error)."""


@dataclass(eq=False)
class Slot:
    """One worker's place: its actor (replaced when it dies), whether it is up, busy, what it said."""

    index: int
    actor: object = None
    generation: int = 0
    state: str = "starting"  # starting (not answered yet), up, down (failed; being probed or replaced)
    busy: bool = False
    info: dict = field(default_factory=dict)
    ping: object = None
    pinged: float = 0.0
    deaths: int = 0
    error: str = ""
    node: str | None = None  # where it was placed (spread over the nodes)
    failed_starts: int = 0  # replacements in a row that died before they answered
    retry_at: float = 0.0  # a replacement after those waits until then

    def take(self, info: dict) -> None:
        """The actor's report, unless one it made later is here (a ping queued before a job)."""
        self.info = info if info.get("report", 0) > self.info.get("report", 0) else self.info


@dataclass(frozen=True)
class _Held:
    """Where the arrays of a sample this process received are held too: its worker and key."""

    slot: Slot
    generation: int
    key: str
    refs: tuple  # weak references: the sample, its depth, normal, accumulated irradiance and length


def _arrays(sample: Sample) -> tuple:
    irradiance, length = sample.accumulated
    return sample.depth, sample.normal, irradiance, length


class RayRenderer:
    """`workers` Ray actors (Ray must be initialised: srssis.render.ray_cluster.start), each with
    `threads` Mitsuba threads (0: Dr.Jit's default) and the Ray resources `num_cpus`, `num_gpus`."""

    def __init__(self, workers: int = 1, threads: int = 0, num_cpus: float = 1, num_gpus: float = 0,
                 grace_s: float = GRACE_S, probe_s: float = PROBE_S, max_scenes: int = SCENES_PER_WORKER,
                 spread: bool = False):
        if workers < 1:
            raise ValueError("a Ray renderer needs at least one worker")
        if not ray.is_initialized():
            raise SrssisError("Ray is not initialised: start a local instance or join a cluster first "
                              "(srssis.render.ray_cluster.start)")
        self.threads, self.grace_s, self.probe_s, self.max_scenes = threads, grace_s, probe_s, max_scenes
        self._options = dict(num_cpus=num_cpus, num_gpus=num_gpus, max_restarts=0, max_concurrency=1)
        self.spread = spread  # each worker on the node with the fewest of them
        self.dashboard_url: str | None = None
        self.owns_ray = False  # close() shuts Ray down too (the local instance ray_cluster.start began)
        self._cond = threading.Condition()
        self._closed = False
        self._held: dict[int, _Held] = {}
        self._scenes: OrderedDict[tuple, SceneFile] = OrderedDict()
        self._shipped: dict[str, SceneFile] = {}
        self.slots = [Slot(i) for i in range(workers)]
        for slot in self.slots:
            self._start(slot)
        self._supervisor = threading.Thread(target=self._supervise, name="srssis-ray-supervisor", daemon=True)
        self._supervisor.start()

    # --- the workers' lives --------------------------------------------------------------------
    def _start(self, slot: Slot) -> None:
        if slot.actor is not None:
            with contextlib.suppress(Exception):  # an unreachable one would hold its resources
                ray.kill(slot.actor, no_restart=True)
        slot.generation += 1
        slot.actor = RemoteWorker.options(**self._options, **self._placement(slot)).remote(
            self.threads, self.max_scenes, f"worker-{slot.index}")
        slot.state, slot.ping, slot.pinged, slot.info = "starting", None, 0.0, {}

    def _placement(self, slot: Slot) -> dict:
        if not self.spread:
            return {}
        from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

        nodes = fitting_nodes(self._options["num_cpus"], self._options["num_gpus"])
        if not nodes:
            return {}
        placed = [s.node for s in self.slots if s is not slot]
        slot.node = min(nodes, key=placed.count)
        # the first worker of a node goes there (Ray's soft affinity is not always kept); any more go
        # there if they can. One whose node is lost is replaced, placed again among the live nodes.
        return {"scheduling_strategy": NodeAffinitySchedulingStrategy(slot.node, soft=slot.node in placed)}

    def _supervise(self) -> None:
        while not self._closed:
            for slot in self.slots:
                try:
                    self._probe(slot)
                except Exception:  # the supervisor must outlive any one worker's oddity
                    log.exception("render worker %d: probe failed", slot.index)
            with self._cond:
                self._cond.wait(self.probe_s)

    def _probe(self, slot: Slot) -> None:
        now = time.monotonic()
        with self._cond:
            if self._closed or slot.busy:
                return  # a busy worker's thread sees its failures itself
            if slot.actor is None:
                if now >= slot.retry_at:
                    self._start(slot)
                return
            if slot.ping is None:
                if slot.state != "up" or now - slot.pinged >= HEALTH_S:
                    slot.ping, slot.pinged = slot.actor.ping.remote(), now
                return
            ping, generation = slot.ping, slot.generation
        ready, _ = ray.wait([ping], timeout=0)
        if not ready:
            if slot.state == "up" and now - slot.pinged > UNRESPONSIVE_S:
                self._lost(slot, generation, WorkerLost(f"no answer for {UNRESPONSIVE_S:g} s"))
            return
        try:
            info, error = ray.get(ping), None
        except rx.RayError as exc:
            info, error = None, exc
        with self._cond:
            if slot.generation != generation or slot.ping is not ping:
                return
            slot.ping = None
            if info is not None:
                if slot.state != "up":
                    log.info("render worker %d is up (%s on %s, pid %s, %s threads)", slot.index, info["device"],
                             info["host"], info["pid"], info["threads"] or "all")
                slot.state, slot.error, slot.failed_starts = "up", "", 0
                slot.take(info)
                self._cond.notify_all()
            elif not isinstance(error, rx.ActorUnavailableError) or slot.state == "up":  # dead, or never placed
                slot.failed_starts = slot.failed_starts + 1 if slot.state == "starting" else 0
                wait = min(MAX_BACKOFF_S, 0.5 * 2 ** slot.failed_starts) if slot.failed_starts else 0.0
                if slot.state != "down" or wait:
                    log.warning("render worker %d died (%s): replacing it%s", slot.index, _short(error),
                                f" in {wait:g} s" if wait else "")
                    slot.deaths += slot.state != "down"
                slot.error = _short(error)
                if wait:  # one that dies as it starts (a broken node, a failing import): not at once again
                    slot.state, slot.actor, slot.retry_at = "down", None, time.monotonic() + wait
                else:
                    self._start(slot)  # a new actor: used once it answers (pending until Ray can place it)
            else:
                slot.state, slot.error = "down", _short(error)

    def _lost(self, slot: Slot, generation: int, exc: BaseException) -> None:
        with self._cond:
            if slot.generation != generation or slot.state == "down":
                return
            log.warning("render worker %d failed (%s): its jobs go to the others", slot.index, _short(exc))
            slot.state, slot.error, slot.ping = "down", _short(exc), None
            slot.deaths += 1
            self._cond.notify_all()

    # --- taking a worker ----------------------------------------------------------------------------
    def _acquire(self, prefer: Slot | None) -> Slot:
        waiting_since = None
        with self._cond:
            while True:
                if self._closed:
                    raise RenderCancelled("the render workers are shutting down")
                free = [s for s in self.slots if s.state == "up" and not s.busy]
                if free:
                    slot = prefer if prefer in free else min(free, key=lambda s: s.info.get("jobs", 0))
                    slot.busy = True
                    return slot
                if any(s.state == "up" for s in self.slots):
                    waiting_since = None
                else:
                    now = time.monotonic()
                    waiting_since = now if waiting_since is None else waiting_since
                    if now - waiting_since >= self.grace_s:
                        raise NoWorkers(self._gone_message())
                self._cond.wait(0.05)

    def _release(self, slot: Slot) -> None:
        with self._cond:
            slot.busy = False
            self._cond.notify_all()

    def _gone_message(self) -> str:
        why = "; ".join(f"worker {s.index}: {s.state}{f' ({s.error})' if s.error else ''}" for s in self.slots)
        return f"no render worker is available ({why}); rendering resumes when one returns"

    def _call(self, slot: Slot, method: str, *args):
        """A worker's answer; its job's own error raised as itself, a failed worker as WorkerLost."""
        try:
            return ray.get(getattr(slot.actor, method).remote(*args))
        except rx.RayTaskError as exc:
            cause = getattr(exc, "cause", None)
            if isinstance(cause, Exception):
                raise cause from None
            raise
        except rx.RayError as exc:
            raise WorkerLost(_short(exc)) from exc

    # --- scenes -------------------------------------------------------------------------------------
    def _scene(self, scene_path: str) -> SceneFile:
        path = Path(scene_path).resolve()
        stat = path.stat()
        key = (str(path), stat.st_mtime_ns, stat.st_size)
        with self._cond:
            if key in self._scenes:
                self._scenes.move_to_end(key)
                return self._scenes[key]
        scene = SceneFile(file_digest(path), str(path), path.name)
        with self._cond:
            self._scenes[key] = scene
            while len(self._scenes) > SCENES_KEPT:
                self._scenes.popitem(last=False)
        return scene

    def _with_data(self, scene: SceneFile) -> SceneFile:
        """The scene with its bytes in Ray's object store (once per file), for a worker elsewhere."""
        with self._cond:
            shipped = self._shipped.get(scene.digest)
        if shipped is None:
            shipped = replace(scene, data=ray.put(Path(scene.path).read_bytes()))
            with self._cond:
                self._shipped[scene.digest] = shipped
                while len(self._shipped) > SCENES_KEPT:
                    self._shipped.pop(next(iter(self._shipped)))
        return shipped

    # --- held samples ---------------------------------------------------------------------------
    def _register(self, sample: Sample, slot: Slot, generation: int, key: str) -> None:
        ident = id(sample.depth)
        gone = lambda _ref, ident=ident: self._held.pop(ident, None)
        refs = (weakref.ref(sample), *(weakref.ref(a) for a in _arrays(sample)))
        self._held[ident] = _Held(slot, generation, key, (refs[0], weakref.ref(sample.depth, gone), *refs[2:]))

    def _holder(self, previous: Sample | None, history) -> _Held | None:
        """Where `previous` (a sample received from a worker) or the sample behind `history` is held."""
        what = previous if previous is not None else history
        held = self._held.get(id(what.depth)) if what is not None else None
        if held is None:
            return None
        if previous is not None:
            return held if held.refs[0]() is previous else None
        arrays = (history.depth, history.normal, history.irradiance, history.length)
        return held if all(ref() is a for ref, a in zip(held.refs[1:], arrays)) else None

    # --- the Renderer protocol ----------------------------------------------------------------------
    def sample(self, job: SampleJob, previous: Sample | None = None, history=None) -> Sample:
        scene = self._scene(job.scene_path)
        holder = self._holder(previous, history)
        for _attempt in range(2 * len(self.slots) + 1):
            slot = self._acquire(holder.slot if holder is not None else None)
            generation = slot.generation
            try:
                sticky = holder is not None and holder.slot is slot and holder.generation == generation
                args = [holder.key if sticky and previous is not None else previous,
                        holder.key if sticky and history is not None else history]
                key = uuid.uuid4().hex
                result, info = self._call(slot, "sample", key, scene, job, *args)
                if result == MISSING:  # a held sample dropped, or a worker elsewhere without the scene
                    result, info = self._call(slot, "sample", key, self._with_data(scene), job, previous, history)
            except WorkerLost as exc:
                self._lost(slot, generation, exc)
                log.warning("a %dx%d job is retried on another worker", job.width, job.height)
                continue
            finally:
                self._release(slot)
            with self._cond:
                slot.take(info)
            self._register(result, slot, generation, key)
            return result
        raise NoWorkers(self._gone_message())

    def encode(self, sample: Sample, scene: str) -> EncodedFrame:
        """Encoded on the worker holding the sample when it is free, else here: the same bytes."""
        holder, slot = self._holder(sample, None), None
        with self._cond:
            held = holder.slot if holder is not None else None
            if held is not None and (held.state, held.busy, held.generation) == ("up", False, holder.generation):
                slot, slot.busy = held, True
        if slot is not None:
            try:
                frame = self._call(slot, "encode", holder.key, scene)
                if isinstance(frame, EncodedFrame):
                    return frame
            except WorkerLost as exc:
                self._lost(slot, holder.generation, exc)
            finally:
                self._release(slot)
        return encode_frame(sample, scene)

    # --- what is here -----------------------------------------------------------------------------
    def workers(self) -> list[dict]:
        """Every worker: its state, device, host, scenes loaded, jobs done (cached: no Ray call)."""
        with self._cond:
            return [{"name": f"worker-{s.index}", "state": s.state, "busy": s.busy, "restarts": s.deaths, "error": s.error or None,
                     **{k: s.info.get(k) for k in ("device", "gpu", "host", "node", "pid", "threads", "last_ms")},
                     "scenes": list(s.info.get("scenes", [])), "jobs": s.info.get("jobs", 0)} for s in self.slots]

    def wait_ready(self, timeout: float = 60.0, count: int | None = None) -> int:
        """Blocks until `count` workers (default: all) are up or `timeout` passes; how many are."""
        count = len(self.slots) if count is None else count
        deadline = time.monotonic() + timeout
        with self._cond:
            while (up := sum(s.state == "up" for s in self.slots)) < count and time.monotonic() < deadline:
                self._cond.wait(0.05)
        return up

    def close(self) -> None:
        """Stops the supervisor and the actors; shuts Ray down where ray_cluster.start began it."""
        with self._cond:
            self._closed = True
            self._cond.notify_all()
            actors = [s.actor for s in self.slots]
        for actor in actors:
            with contextlib.suppress(Exception):
                ray.kill(actor)
        if self.owns_ray and ray.is_initialized():
            ray.shutdown()


def _short(exc: BaseException | None) -> str:
    text = str(exc).strip().splitlines()[0] if exc is not None and str(exc).strip() else ""
    return f"{type(exc).__name__}{': ' + text[:160] if text else ''}"


def fitting_nodes(cpus: float = 0, gpus: float = 0) -> list[str]:
    """The ids of the live nodes with at least these CPUs and GPUs."""
    return [n["NodeID"] for n in ray.nodes() if n.get("Alive") and (r := n.get("Resources", {})).get("CPU", 0) >= cpus
            and r.get("GPU", 0) >= gpus]
