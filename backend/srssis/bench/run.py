"""`srssis bench`: the paper's Tables 1–5 and latency, measured in one run on one machine, every
method beside its baselines, written as a report (srssis.bench.report)."""

from __future__ import annotations

import gc
import json
import logging
import math
import os
import platform
import tempfile
import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from importlib import metadata
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from srssis import SrssisError, __version__
from srssis.camera import Camera
from srssis.scene.gltf import load_gltf
from srssis.render.sampler import Sampler
from srssis.scene import registry
from srssis.scene.poses import load_poses
from srssis.bench import albedo, client_cost, flicker, latency, live, motion, outer, quality, report, scaleout, stream_cost
from srssis.bench.harness import chromium, serving
from srssis.bench.path import bench_path
from srssis.bench.rows import BandwidthRow, ErrorRow, ImageRow, ReferenceRow, Results, ServerRow
from srssis import paths

log = logging.getLogger(__name__)

NOTES = [
    "Every method of a view is given the same sample: camera, seed, spp and pixel count; every image is shown with the "
    "same tone mapping (exposure × ACES (Narkowicz) then sRGB) and judged against the same reference.",
    "srssis and its variants are the client's own shader in headless Chromium (SwiftShader WebGL2); samples reach it "
    "through the live session's H.264 encoder (as grey tiles per channel at CRF 20, srssis.stream.layout; capped at "
    "1.5 Mbit/s, the frame sent as a keyframe, as a resting view is) and libavcodec's decoder. The radiance baselines go "
    "through the same codec (as colour, CRF 4).",
    "srssis (direct estimate): irradiance from a Mitsuba integrator whose first bounce is a white Lambertian "
    "(srssis.render.direct) instead of eq. 4's ratio (L − Le) / albedo; bilinear irradiance: the NumPy twin at pixel centres, "
    "no edge-stopping.",
    "FSR 1 EASU radiance: EASU then RCAS (sharpness 0.2 stops) re-implemented in NumPy from AMD FidelityFX Super "
    "Resolution 1.0 (ffx_fsr1.h, MIT licence, © Advanced Micro Devices, Inc.): srssis.bench.upscale.",
    "native pixel streaming renders every display pixel at the samples' spp: it costs the server the Table 5 native "
    "frame time and the network the Table 4 native bandwidth.",
    "Texture filtering: the client's albedo (footprint taps, and one hardware lookup per pixel) against the reference's "
    "box-filtered albedo AOV at the same size (srssis.bench.albedo); it shows how much of Table 1's error is texture "
    "filtering rather than super-resolution.",
    "Client cost is measured on SwiftShader, which runs shaders on the CPU: per-pixel shading cost dominates there, "
    "unlike on a GPU, so its ratios say little about a real thin client's GPU.",
]


# what `tables` may name; None measures them all
TABLES = ("quality", "albedo", "outer", "streams", "client", "latency", "motion", "flicker", "scaleout")


@dataclass
class Settings:
    scenes: list[str]
    out: Path
    quick: bool = False
    poses_file: Path | None = None
    pose_names: list[str] = field(default_factory=list)
    scales: list[float] = field(default_factory=lambda: [2.0, 3.0, 4.0, 6.0])
    width: int = 256
    height: int = 256
    seed: int = quality.SAMPLE_SEED
    sample_spp: int = 256
    ref_spp: int = 512
    ref_spp_max: int = 8192
    codec: str = "h264"
    direct: bool = True
    outer_scenes: list[str] | None = None  # None: every scene
    fps: float = 30.0
    path_seconds: float = 2.0
    interpolated: int = 3
    client_frames: int = 20
    client_rounds: int = 3
    latency_scale: float = 4.0
    latency_poses: int = 8
    albedo_spp: int = albedo.ALBEDO_SPP
    live_spp: int = 16  # a live sample's paths per pixel (the motion table's samples and pixel-stream frames;
    # Table 1's live rows, the flicker table, Tables 4 and 5)
    flicker_frames: int = 6  # independent live samples of the resting view (srssis.bench.flicker)
    motion_rate: float = 4.0  # samples per second in the motion table's simulated live loop
    motion_latency: float = 0.25  # s from a sample's start to its arrival
    motion_frames: int = 6  # display frames judged along the path
    motion_scales: list[float] = field(default_factory=lambda: [2.0, 4.0])
    motion_seconds: float = 4.0  # of the bench path
    tables: list[str] | None = None  # of TABLES (streams: Tables 4 and 5); None: every one

    @classmethod
    def quick_defaults(cls, scenes: list[str], out: Path, **overrides) -> "Settings":
        base = dict(quick=True, width=96, height=96, sample_spp=64, ref_spp=256, ref_spp_max=2048, path_seconds=1.0,
                    client_frames=8, client_rounds=2, latency_poses=4, albedo_spp=256,
                    motion_frames=3, motion_scales=[2.0], motion_seconds=1.0, flicker_frames=4)
        return cls(scenes=scenes, out=out, **{**base, **overrides})


# --- scenes and poses --------------------------------------------------------------------------

@dataclass
class BenchScene:
    arg: str  # as given: a built-in name or a file
    name: str  # as the server calls it
    path: Path
    poses: dict[str, Camera]
    background: tuple
    data: object

    def view(self, pose: str, width: int, height: int) -> quality.View:
        return quality.View(self.name, self.path, pose, self.poses[pose], width, height, self.background)


def bench_scene(arg: str, settings: Settings) -> BenchScene:
    path = registry.resolve(arg)
    data = load_gltf(path)
    builtin = arg in registry.BUILTIN
    poses = dict(data.poses)
    if settings.poses_file is not None and not builtin:
        poses = load_poses(settings.poses_file)
    if not poses:
        raise SrssisError(f"{arg}: no poses (the file has no cameras; give --poses FILE)")
    chosen = [p for p in settings.pose_names if p in poses]
    if chosen:
        poses = {p: poses[p] for p in chosen}
    elif settings.quick or settings.pose_names:  # a scene without the poses named judges its first
        first = "default" if "default" in poses else next(iter(poses))
        poses = {first: poses[first]}
    env = data.environment
    background = tuple(env["radiance"]) if env and env["type"] == "constant" else (0.0, 0.0, 0.0)
    return BenchScene(arg, arg if builtin else path.stem, path, poses, background, data)


# --- the run -----------------------------------------------------------------------------------

def _versions(page) -> dict:
    from srssis.render.variant import mitsuba, select_variant

    packages = ["mitsuba", "drjit", "numpy", "av", "aiortc", "scikit-image", "flip-evaluator", "playwright"]
    three = json.loads((paths.NODE_MODULES / "three" / "package.json").read_text())["version"]
    return {"srssis": __version__, "python": platform.python_version(), "variant": select_variant(),
            "mitsuba": mitsuba().__version__, "three": three, "chromium": page.evaluate("() => navigator.userAgent"),
            **{p: metadata.version(p) for p in packages}}


def _machine(page) -> dict:
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor())
    memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**30
    webgl = page.evaluate("""() => { const gl = document.createElement('canvas').getContext('webgl2');
      const ext = gl && gl.getExtension('WEBGL_debug_renderer_info');
      return gl ? gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER) : null; }""")
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gb": round(memory, 1), "gpu": None, "webgl_renderer": webgl,
            "platform": platform.platform()}


class Steps:
    """A progress bar over the run's steps, with the current step's name."""

    def __init__(self, progress: Progress, total: int):
        self.progress = progress
        self.task = progress.add_task("", total=total)

    def doing(self, what: str) -> None:
        self.progress.update(self.task, description=what)

    def done(self, what: str | None = None) -> None:
        self.progress.advance(self.task)
        if what:
            self.doing(what)


def _step_count(scenes: list[BenchScene], settings: Settings) -> int:
    # per view: each magnification, native, the judging; the albedo
    per_view = (2 * len(settings.scales) + 3) * _wants(settings, "quality") + _wants(settings, "albedo")  # + the live spp's
    per_scene = sum(_wants(settings, t) for t in ("streams", "client", "latency", "motion", "flicker"))
    outer_count = sum(len(outer.MOVES) for s in scenes if _wants_outer(s, settings))
    return sum(len(s.poses) * per_view + per_scene for s in scenes) + outer_count


def _wants(settings: Settings, table: str) -> bool:
    return settings.tables is None or table in settings.tables


def _wants_outer(scene: BenchScene, settings: Settings) -> bool:
    return _wants(settings, "outer") and (settings.outer_scenes is None or scene.arg in settings.outer_scenes
                                          or scene.name in settings.outer_scenes)


def _grid_path(out: Path, *parts) -> Path:
    safe = "-".join(str(p).replace(" ", "_").replace("/", "_").replace("°", "deg").replace(",", "") for p in parts)
    return out / "grids" / f"{safe}.jpg"


def _quality(page, server, sampler, scene: BenchScene, settings: Settings, results: Results, steps: Steps) -> None:
    direct = None
    if settings.direct:
        from srssis.render.direct import direct_sample

        direct = lambda camera, w, h, spp, seed: direct_sample(sampler, camera, w, h, spp, seed)  # noqa: E731
    for pose in scene.poses:
        view = scene.view(pose, settings.width, settings.height)
        quality.open_view(page, server, view)
        cases = []
        for scale in settings.scales:
            steps.doing(f"{scene.name} {pose}: ×{scale:g}")
            cases.append(quality.magnified_case(page, sampler, view, scale, settings.sample_spp, settings.seed, settings.codec, direct))
            steps.done()
        steps.doing(f"{scene.name} {pose}: native pixel stream")
        cases.append(quality.native_case(sampler, view, settings.sample_spp, settings.seed, settings.codec))
        steps.done(f"{scene.name} {pose}: references")
        rows, ref, noise, flips = quality.judge(view, cases, settings.ref_spp, settings.ref_spp_max,
                                            extra={"sample_spp": settings.sample_spp}, sampler=sampler)
        results["quality"] += rows
        results["references"].append(ReferenceRow(scene=scene.name, pose=pose, width=view.width, height=view.height,
                                                  spp=noise["spp"], ceiling=noise["ceiling"], margin_met=noise["margin_met"]))
        _grids(view, cases, ref, flips, settings, results)
        steps.done(f"{scene.name} {pose}: the live spp ({settings.live_spp})")
        cases = live.live_cases(page, sampler, view, settings.scales, settings.live_spp, settings.seed, settings.codec,
                                progress=lambda scale: steps.done())
        rows, flips = quality.score(view, cases, ref, noise, extra={"sample_spp": settings.live_spp})  # its reference
        results["live_quality"] += rows
        _grids(view, cases, ref, flips, settings, results, "live")
        steps.done()


def _grids(view: quality.View, cases: list[quality.Case], ref, flips: dict, settings: Settings, results: Results,
           table: str | None = None) -> None:
    """A grid per magnified case, with the ×1 case (the last) beside it; `table`: None for Table 1's."""
    native = cases[-1]
    spp = f", {settings.live_spp} spp" if table == "live" else ""
    for case in cases[:-1]:
        path = _grid_path(settings.out, view.scene, view.pose, f"x{case.scale:g}", *([table] if table else []))
        known = {m: flips[(case.scale, m)] for m in case.images} | {m: flips[(native.scale, m)] for m in native.images}
        report.image_grid({**case.images, **native.images}, ref, path, f"{view.scene} ({view.pose}), ×{case.scale:g}{spp}", known)
        results["images"].append(ImageRow(scene=view.scene, pose=view.pose, scale=case.scale,
                                          path=str(path.relative_to(settings.out)), **({"table": table} if table else {})))


def _flicker(page, server, sampler, scene: BenchScene, settings: Settings, results: Results) -> None:
    """Flicker at rest on the scene's first pose, against the references Table 1 judged it by."""
    pose = next(iter(scene.poses))
    view = scene.view(pose, settings.width, settings.height)
    judged = [r["spp"] // 2 for r in results["references"] if (r["scene"], r["pose"]) == (scene.name, pose)]
    quality.open_view(page, server, view)
    results["flicker"] += flicker.measure(page, sampler, view, settings.scales, settings.live_spp, settings.seed, settings.codec,
                                          settings.flicker_frames, judged[-1] if judged else settings.ref_spp)


def _albedo(page, server, sampler, scene: BenchScene, settings: Settings, results: Results, steps: Steps) -> None:
    for pose in scene.poses:
        steps.doing(f"{scene.name} {pose}: albedo against the reference's")
        view = scene.view(pose, settings.width, settings.height)
        quality.open_view(page, server, view)
        results["albedo"] += albedo.measure(page, view, sampler, settings.albedo_spp)
        steps.done()


def _outer(page, server, sampler, scene: BenchScene, settings: Settings, results: Results, steps: Steps) -> None:
    pose = next(iter(scene.poses))
    view = scene.view(pose, settings.width, settings.height)
    rows, grids = outer.measure(page, server, sampler, view, settings.sample_spp, settings.seed, settings.codec,
                                settings.ref_spp, settings.ref_spp_max, progress=lambda move: steps.done())
    results["outer"] += rows
    for title, images, ref in grids:
        path = _grid_path(settings.out, "outer", title)
        report.image_grid(images, ref, path, title)
        results["images"].append(ImageRow(scene=scene.name, pose=pose, scale=outer.SAMPLE_SCALE,
                                          path=str(path.relative_to(settings.out)), table="outer"))


def _motion(page, server, sampler, scene: BenchScene, settings: Settings, results: Results) -> None:
    pose = next(iter(scene.poses))
    view = scene.view(pose, settings.width, settings.height)
    quality.open_view(page, server, view)
    cameras = bench_path(scene.data, scene.poses, settings.fps, settings.motion_seconds)
    rows, grids = motion.measure(page, sampler, view, cameras, settings.motion_scales, settings.live_spp, settings.motion_rate,
                                 settings.motion_latency, settings.motion_frames, settings.fps, settings.seed, settings.codec,
                                 settings.ref_spp, settings.ref_spp_max)
    results["motion"] += rows
    for title, scale, images, ref in grids:
        path = _grid_path(settings.out, "motion", title)
        report.image_grid(images, ref, path, title)
        results["images"].append(ImageRow(scene=scene.name, pose="bench path", scale=scale,
                                          path=str(path.relative_to(settings.out)), table="motion"))


def _streams(sampler, scene: BenchScene, cameras: list[Camera], settings: Settings, results: Results) -> None:
    bandwidth, server = stream_cost.measure(sampler, cameras, settings.width, settings.height, settings.scales, settings.live_spp,
                                            settings.fps, settings.interpolated, settings.codec)
    path_run = {"scene": scene.name, "frames": len(cameras), "fps": settings.fps}  # first in each row
    results["bandwidth"] += [BandwidthRow(**path_run, **r, kbit_per_s=8 * r["bytes_per_s"] / 1000) for r in bandwidth]
    results["server"] += [ServerRow(**path_run, **r) for r in server]


def _attempt(results: Results, what: str, scene: BenchScene | str, measure) -> None:
    """One table's measurement of one scene; a failure is reported (errors, notes), not fatal:
    the other tables and scenes are still measured."""
    name = scene if isinstance(scene, str) else scene.name
    t0 = time.monotonic()
    try:
        measure()
    except Exception as exc:  # noqa: BLE001 - whatever broke, the rest of the run is still worth having
        log.exception("bench: %s of %s failed", what, name)
        message = f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        results["errors"].append(ErrorRow(scene=name, table=what, error=message))
        results["notes"].append(f"{what} of {name} was not measured: {message}")
    finally:  # where a run's time goes (settings.table_seconds)
        results["settings"].setdefault("table_seconds", {})[f"{what} of {name}"] = round(time.monotonic() - t0, 1)


def _scene(context, server, scene: BenchScene, settings: Settings, results: Results, steps: Steps) -> None:
    sampler = Sampler(scene.data)
    # a fresh tab per scene: a long-lived one piles up WebGL contexts and media players
    page = context.new_page()
    try:
        if _wants(settings, "quality"):
            _attempt(results, "quality", scene, lambda: _quality(page, server, sampler, scene, settings, results, steps))
        if _wants(settings, "albedo"):
            _attempt(results, "albedo", scene, lambda: _albedo(page, server, sampler, scene, settings, results, steps))
        if _wants_outer(scene, settings):
            _attempt(results, "outer filter", scene, lambda: _outer(page, server, sampler, scene, settings, results, steps))
        if _wants(settings, "flicker"):
            steps.doing(f"{scene.name}: flicker at rest")
            _attempt(results, "flicker", scene, lambda: _flicker(page, server, sampler, scene, settings, results))
            steps.done()
        cameras = bench_path(scene.data, scene.poses, settings.fps, settings.path_seconds)
        if _wants(settings, "streams"):
            steps.doing(f"{scene.name}: bandwidth and server cost over the camera path")
            _attempt(results, "bandwidth and server cost", scene, lambda: _streams(sampler, scene, cameras, settings, results))
            steps.done()
        if _wants(settings, "client"):
            steps.doing(f"{scene.name}: client cost")
            camera = scene.poses[next(iter(scene.poses))].with_aspect(settings.width / settings.height)
            _attempt(results, "client cost", scene, lambda: results["client"].extend(client_cost.measure(
                page, server, scene.name, settings.width, settings.height, settings.client_frames, settings.client_rounds,
                camera=camera.model_dump())))
            steps.done()
        if _wants(settings, "motion"):
            steps.doing(f"{scene.name}: the live loop along the camera path")
            _attempt(results, "motion", scene, lambda: _motion(page, server, sampler, scene, settings, results))
            steps.done()
        if _wants(settings, "latency"):
            steps.doing(f"{scene.name}: latency over WebRTC")
            picks = cameras[:: max(1, len(cameras) // settings.latency_poses)][: settings.latency_poses + 1]  # the first opens
            page.close()
            page = context.new_page()
            _attempt(results, "latency", scene, lambda: results["latency"].append(latency.measure(
                page, server, scene.name, settings.width, settings.height, settings.latency_scale, picks)))
            steps.done()
    finally:
        page.close()
        del sampler
        gc.collect()


@contextmanager
def _browser():
    with tempfile.TemporaryDirectory(prefix="srssis-bench-") as profile, chromium(Path(profile)) as context:
        yield context


def run(settings: Settings, console: Console | None = None) -> Results:
    """Measure everything the settings ask for; write the report; return the results."""
    console = console or Console(stderr=True)
    unknown = sorted(set(settings.tables or []) - set(TABLES))
    if unknown:
        raise SrssisError(f"unknown table {', '.join(unknown)} (tables: {', '.join(TABLES)})")
    scenes = [bench_scene(arg, settings) for arg in settings.scenes]
    settings.out.mkdir(parents=True, exist_ok=True)
    results = Results(settings={k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(settings).items()},
                      quality=[], references=[], albedo=[], outer=[], bandwidth=[], server=[], client=[], latency=[], motion=[], live_quality=[], flicker=[], scaleout=[], images=[],
                      errors=[], notes=[*NOTES, *live.NOTES])
    t0 = time.monotonic()
    columns = (TextColumn("[bold]bench[/]"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TextColumn("{task.description}"))
    with _browser() as context, Progress(*columns, console=console) as progress:
        steps = Steps(progress, _step_count(scenes, settings))
        for scene in scenes:
            with serving(default_scene=scene.arg) as server:
                if "machine" not in results:
                    page = context.new_page()
                    page.goto(server + "/api/health")
                    results["machine"], results["versions"] = _machine(page), _versions(page)
                    page.close()
                _scene(context, server, scene, settings, results, steps)
    if settings.tables is not None and "scaleout" in settings.tables or settings.tables is None and not settings.quick:
        console.print("bench: scale-out on Ray (cornell; a local Ray instance, started and stopped)")
        _attempt(results, "scale-out", "cornell", lambda: results["scaleout"].extend(scaleout.measure(settings.live_spp, settings.quick)))
    results["settings"]["seconds"] = round(time.monotonic() - t0, 1)
    report.write_report(results, settings.out)
    return results
