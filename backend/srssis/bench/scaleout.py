"""Scale-out on Ray (docs/ray.md), measured on this machine:

- the per-sample overhead of a render worker: the same job in this process and through one Ray
  worker with as many Mitsuba threads, interleaved (so a busy machine slows both alike), at each
  size; and, of the round trip, what is not the worker's own time (its `last_ms`): the transport;
- samples per second delivered to `sessions` moving sessions (each its own camera path, every
  sample accumulated onto its last, as a live session does), through the render service on the
  in-process renderer, then on 1 and 2 workers whose threads add up to the cores.

- a sketch of what one worker serves: sessions at the paper's ×4 of 1200² (300² samples) and
  15 samples/s, from the per-sample time measured here at the live spp: a CPU figure on this
  machine, a GPU one where the cuda variant runs (`device` says which).

`srssis bench --table scaleout` puts them in the report ("Scale-out"; `measure`);
`python -m srssis.bench.scaleout` prints them as Markdown.
"""

from __future__ import annotations

import argparse
import os
import statistics
import threading
import time

from srssis.camera import Camera
from srssis.render.accumulate import History
from srssis.render.service import LocalRenderer, RenderService, SampleJob
from srssis.render.variant import select_variant
from srssis.scene import registry

PAPER_SAMPLE = 300  # the paper's 1200² display at ×4
PAPER_FPS = 15.0  # the paper's sampling rate


def camera(step: int, session: int = 0) -> Camera:
    x = 0.3 * ((step % 20) / 20 - 0.5) + 0.05 * session
    return Camera.look_at((x, 1.0, 3.4), (0.0, 1.0, 0.0), fov=45.0)


def overhead(sizes=(150, 300), spp: int = 4, runs: int = 15) -> list[dict]:
    """Per size: in-process and through-Ray medians (ms), their difference, and the transport."""
    from srssis.render import ray_cluster

    path = str(registry.resolve("cornell"))
    cores = os.cpu_count() or 1
    renderer = ray_cluster.start(workers=1, threads=cores, niceness=0)  # as this process: a fair race
    local = LocalRenderer()
    rows = []
    try:
        renderer.wait_ready(120)
        for size in sizes:
            job = SampleJob(path, camera(0), size, size, spp, seed=1)
            local.sample(job), renderer.sample(job)  # kernels compiled, scene loaded: both sides
            here, there, transport = [], [], []
            for i in range(runs):
                job = SampleJob(path, camera(i), size, size, spp, seed=i)
                t0 = time.perf_counter()
                local.sample(job)
                t1 = time.perf_counter()
                renderer.sample(job)
                t2 = time.perf_counter()
                here.append(1000 * (t1 - t0))
                there.append(1000 * (t2 - t1))
                transport.append(there[-1] - renderer.workers()[0]["last_ms"])
            med = statistics.median
            rows.append({"size": size, "spp": spp, "in_process_ms": med(here), "ray_ms": med(there),
                         "overhead_ms": med(there) - med(here), "transport_ms": med(transport),
                         "transport_min_ms": min(transport)})
    finally:
        renderer.close()
    return rows


def _deliver(service: RenderService, path: str, sessions: int, size: int, spp: int, seconds: float) -> list[int]:
    counts, stop = [0] * sessions, threading.Event()

    def session(i: int) -> None:
        history = None
        while not stop.is_set():
            job = SampleJob(path, camera(counts[i], i), size, size, spp, seed=counts[i])
            sample = service.submit_sample(job, owner=f"s{i}", history=history).result(120)
            history = History.of(sample)
            counts[i] += 1

    threads = [threading.Thread(target=session, args=(i,), daemon=True) for i in range(sessions)]
    for t in threads:
        t.start()
    time.sleep(seconds)
    stop.set()
    for t in threads:
        t.join(120)
    return counts


def throughput(sessions: int = 4, size: int = 150, spp: int = 4, seconds: float = 20.0, warm_s: float = 4.0) -> list[dict]:
    """Samples per second to `sessions` moving sessions: in process, then on 1 and 2 Ray workers."""
    import ray

    from srssis.render import ray_cluster

    path = str(registry.resolve("cornell"))
    cores = os.cpu_count() or 1
    rows = []
    for workers in (0, 1, 2):
        renderer = LocalRenderer() if workers == 0 else ray_cluster.start(workers=workers, niceness=0)
        try:
            if workers:
                renderer.wait_ready(120)
            service = RenderService(renderer, workers=max(1, workers))
            _deliver(service, path, sessions, size, spp, warm_s)
            counts = _deliver(service, path, sessions, size, spp, seconds)
            service.close()
            rows.append({"renderer": "in-process" if workers == 0 else f"{workers} Ray worker{'s' * (workers > 1)}",
                         "threads_per_worker": cores if workers == 0 else max(1, cores // workers),
                         "samples_per_s": sum(counts) / seconds, "per_session": [c / seconds for c in counts]})
        finally:
            if workers:
                renderer.close()
            if ray.is_initialized():
                ray.shutdown()
    return rows


def sketch(spp: int, size: int = PAPER_SAMPLE, fps: float = PAPER_FPS, runs: int = 3) -> dict:
    """Sessions one in-process worker serves at `fps` samples/s of size², from its median time per
    sample (the first, which compiles and loads, not counted)."""
    path = str(registry.resolve("cornell"))
    local = LocalRenderer()
    local.sample(SampleJob(path, camera(0), size, size, spp, seed=1))
    times = []
    for i in range(runs):
        t0 = time.perf_counter()
        local.sample(SampleJob(path, camera(i + 1), size, size, spp, seed=i + 2))
        times.append(1000 * (time.perf_counter() - t0))
    ms = statistics.median(times)
    return {"kind": "sketch", "size": size, "spp": spp, "fps": fps, "device": f"{select_variant()}, {os.cpu_count()} cores",
            "ms_per_sample": ms, "sessions_per_worker": 1000.0 / fps / ms}


def measure(live_spp: int, quick: bool = False) -> list[dict]:
    """Every scale-out row for the bench (rows.ScaleoutRow): the overhead, the throughput, the sketch."""
    runs, seconds = (5, 6.0) if quick else (15, 20.0)
    rows = [{"kind": "overhead", **r} for r in overhead(runs=runs)]
    rows += [{"kind": "throughput", "sessions": 4, "size": 150, "spp": 4, **r} for r in throughput(seconds=seconds)]
    return rows + [sketch(live_spp, runs=2 if quick else 3)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="Throughput: seconds measured per renderer.")
    parser.add_argument("--runs", type=int, default=15, help="Overhead: samples per size and side.")
    args = parser.parse_args()
    print(f"CPU figures: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start\n")
    print("| size | spp | in process (ms) | through Ray (ms) | overhead (ms) | transport: median (min) ms |")
    print("|---|---|---|---|---|---|")
    for r in overhead(runs=args.runs):
        print(f"| {r['size']}² | {r['spp']} | {r['in_process_ms']:.1f} | {r['ray_ms']:.1f} | {r['overhead_ms']:.1f} | "
              f"{r['transport_ms']:.1f} ({r['transport_min_ms']:.1f}) |")
    print("\n| renderer | threads per worker | samples/s (4 sessions, 150², 4 spp) | per session |\n|---|---|---|---|")
    for r in throughput(seconds=args.seconds):
        print(f"| {r['renderer']} | {r['threads_per_worker']} | {r['samples_per_s']:.1f} | "
              f"{', '.join(f'{v:.1f}' for v in r['per_session'])} |")
    print(f"\nload average {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
