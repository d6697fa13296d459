"""A render worker's body, as plain Python (srssis.render.ray_workers runs it as a Ray actor; the
tests run it in process too): Mitsuba with its variant, a LocalRenderer, the scenes it has loaded
keyed by the scene file's hash, and the last samples it returned, held so that a refinement or an
accumulation onto one of them needs only its key, not its arrays.

- A scene comes as a `SceneFile`: its SHA-256, the path it has on the web server's machine and,
  where that path is not the same file here (another machine), its bytes (an object reference the
  worker resolves with `fetch`), written once to the cache folder under its hash.
- `sample(key, scene, job, previous, history)`: `previous` and `history` are a Sample and a
  History, or the key of a sample this worker holds (its History is History.of that sample: the
  same arrays the web process has); the answer is (the finished sample, this worker's info), or
  (MISSING, info) where a key or the scene's bytes are needed and were not given: the caller sends
  them. The sample is held under `key` (the last MAX_HELD, at most HELD_PIXELS pixels in all).
"""

from __future__ import annotations

import hashlib
import os
import socket
import time
from collections import OrderedDict
from dataclasses import dataclass, replace
from pathlib import Path

from srssis import paths
from srssis.render.accumulate import History
from srssis.render.jobs import SampleJob
from srssis.render.sampler import Sample
from srssis.render.service import SCENES_PER_WORKER, LocalRenderer
from srssis.render.variant import select_variant
from srssis.stream.sample_io import EncodedFrame

MISSING = "missing"  # a held sample's key or a scene's bytes were needed: send them
MAX_HELD = 32  # samples held per worker, least recently used dropped,
HELD_PIXELS = 2**21  # and at most this many of their pixels (about 100 bytes each)


@dataclass(frozen=True)
class SceneFile:
    """A scene as a worker asks for it: by hash; `data` (its bytes, or a reference to them) only
    where the worker could not find the file at `path`."""

    digest: str
    path: str
    name: str
    data: object = None


def file_digest(path: str | Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


class RenderWorker:
    """One worker. `threads`: Mitsuba's (Dr.Jit's) CPU threads, 0 for its default (every core)."""

    def __init__(self, threads: int = 0, max_scenes: int = SCENES_PER_WORKER, name: str = "worker"):
        self.name = name
        self.variant = select_variant()
        if threads > 0 and not self.variant.startswith("scalar"):
            import drjit as dr

            dr.set_thread_count(threads)
        self.renderer = LocalRenderer(max_scenes)
        self.held: OrderedDict[str, Sample] = OrderedDict()
        self.scenes: dict[str, tuple[str, str]] = {}  # digest → (the local path, the scene's name)
        self.jobs = 0
        self.reports = 0  # orders this worker's reports: a ping answered before a job can arrive after it
        self.last_ms = 0.0  # the last job's time in this worker (its render, accumulation and denoising)

    def fetch(self, data) -> bytes:
        """A scene's bytes from what was sent (the Ray actor resolves an object reference)."""
        return data

    # --- what this worker is --------------------------------------------------------------------
    def info(self) -> dict:
        self.reports += 1
        threads = 0
        if not self.variant.startswith("scalar"):
            import drjit as dr

            threads = dr.thread_count()
        loaded = set(self.renderer.cached_scenes())
        scenes = [name for local, name in self.scenes.values() if str(Path(local).resolve()) in loaded]
        return {"name": self.name, "host": socket.gethostname(), "pid": os.getpid(), "device": self.variant,
                "gpu": self.variant.startswith("cuda"), "threads": threads, "scenes": scenes, "jobs": self.jobs,
                "held": len(self.held), "last_ms": round(self.last_ms, 3), "report": self.reports}

    def ping(self) -> dict:
        return self.info()

    # --- scenes -----------------------------------------------------------------------------------
    def local_path(self, scene: SceneFile) -> str | None:
        """The scene's file here: its own path if that is the same file, else a copy under its
        hash written from its bytes; None where neither is at hand (the caller sends the bytes)."""
        if scene.digest in self.scenes and Path(self.scenes[scene.digest][0]).is_file():
            return self.scenes[scene.digest][0]
        local = None
        if Path(scene.path).is_file() and file_digest(scene.path) == scene.digest:
            local = scene.path
        else:
            copy = paths.cache_dir("worker-scenes") / f"{scene.digest[:32]}{Path(scene.path).suffix}"
            if not copy.is_file() or file_digest(copy) != scene.digest:
                if scene.data is None:
                    return None
                partial = copy.with_name(f"{copy.name}.{os.getpid()}.part")
                partial.write_bytes(self.fetch(scene.data))
                partial.replace(copy)
            local = str(copy)
        self.scenes[scene.digest] = (local, scene.name)
        return local

    # --- held samples -----------------------------------------------------------------------------
    def hold(self, key: str, sample: Sample) -> None:
        self.held[key] = sample
        self.held.move_to_end(key)
        while len(self.held) > 1 and (len(self.held) > MAX_HELD
                                      or sum(s.width * s.height for s in self.held.values()) > HELD_PIXELS):
            self.held.popitem(last=False)

    def _held(self, key: str) -> Sample | None:
        sample = self.held.get(key)
        if sample is not None:
            self.held.move_to_end(key)
        return sample

    # --- work -------------------------------------------------------------------------------------
    def sample(self, key: str, scene: SceneFile, job: SampleJob, previous: Sample | str | None = None,
               history: History | str | None = None) -> tuple[Sample | str, dict]:
        t0 = time.perf_counter()
        if isinstance(previous, str):
            previous = self._held(previous)
            if previous is None:
                return MISSING, self.info()
        if isinstance(history, str):
            held = self._held(history)
            if held is None:
                return MISSING, self.info()
            history = History.of(held)
        local = self.local_path(scene)
        if local is None:
            return MISSING, self.info()
        sample = self.renderer.sample(replace(job, scene_path=local), previous, history)
        self.hold(key, sample)
        self.jobs += 1
        self.last_ms = 1000 * (time.perf_counter() - t0)
        return sample, self.info()

    def encode(self, key: str, scene: str) -> EncodedFrame | str:
        sample = self._held(key)
        return MISSING if sample is None else self.renderer.encode(sample, scene)
