"""The `srssis` command line: list scenes, render a sample frame, serve the app, run the bench."""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table

from srssis import SrssisError, conventions
from srssis.camera import Camera
from srssis.scene import registry
from srssis.scene.poses import load_poses, pick_pose

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="SRSSIS-web: super-resolution screen-space irradiance sampling.")
err = Console(stderr=True)


@app.command()
def scenes() -> None:
    """List the built-in scenes and their named poses."""
    table = Table("scene", "poses", "description")
    for name in registry.BUILTIN:
        table.add_row(name, ", ".join(registry.builtin_poses(name)), registry.describe(name))
    Console().print(table)


def _pick_camera(scene, camera_file: Optional[Path], pose: Optional[str]) -> Camera:
    """--camera FILE (its only pose, or --pose NAME of it), else the scene's pose --pose NAME."""
    if camera_file is not None:
        poses = load_poses(camera_file)
        if pose is not None:
            return pick_pose(poses, pose, str(camera_file))
        if len(poses) > 1:
            raise SrssisError(f"{camera_file} holds several poses ({', '.join(poses)}): choose one with --pose")
        return next(iter(poses.values()))
    if pose is None:
        raise SrssisError("give --pose NAME or --camera FILE.json")
    return scene.pose(pose)


@app.command()
def render(
    scene: str = typer.Option(..., help="Built-in scene name or path to a .glb/.gltf file."),
    pose: Optional[str] = typer.Option(None, help="Named pose: of the scene, or of the --camera file."),
    camera: Optional[Path] = typer.Option(None, help="JSON file with a camera state (or named states or look-ats)."),
    width: int = typer.Option(..., help="Sample width in pixels."),
    height: int = typer.Option(..., help="Sample height in pixels."),
    spp: int = typer.Option(16, help="Paths per pixel."),
    seed: int = typer.Option(0, min=0, max=2**32 - 1),
    max_depth: int = typer.Option(8, min=1, max=64, help="Path length limit (max_depth of Mitsuba's path integrator)."),
    denoise: str = typer.Option(conventions.constants()["denoise"]["still_default"], help="What cleans the irradiance after the last pass: oidn or off (as POST /api/sample's denoise)."),
    sun: str = typer.Option(conventions.constants()["sun"]["still_default"], help="Where the directional lights' direct light is: sample (in the irradiance) or client (left out for the client's shadow map; as POST /api/sample's sun)."),
    out: Path = typer.Option(..., help="Output folder."),
) -> None:
    """Render one sample frame: radiance, irradiance (eq. 4), its 8-bit encoding, albedo, depth, normal."""
    from dataclasses import replace

    from srssis.render.denoise import check_method
    from srssis.render.sun import check_mode
    from srssis.scene.gltf import load_gltf
    from srssis.stream.sample_io import write_sample
    from srssis.render.sampler import Sampler, check_resolution, progressive_plan

    check_resolution(width, height, spp)
    check_method(denoise)
    check_mode(sun)
    scene_data = load_gltf(registry.resolve(scene))
    cam = _pick_camera(scene_data, camera, pose)
    sampler = Sampler(scene_data, max_depth=max_depth)
    with Progress(TextColumn("[bold]render[/] {task.description}"), BarColumn(), TextColumn("{task.completed}/{task.total} spp"),
                  TimeElapsedColumn(), TimeRemainingColumn(), console=err, transient=True, disable=len(progressive_plan(width, height, spp)) < 2) as progress:
        task = progress.add_task(f"{width}x{height}", total=spp)
        sample = sampler.render_progressive(cam, width, height, spp, seed, sun=sun,
                                            progress=lambda done, total: progress.update(task, completed=done))
    sample = replace(sample, denoiser=denoise).finish()  # denoised after its last pass, as a still is
    meta = write_sample(out, sample, scene)
    cleaned = f", denoised ({denoise}) in {meta['denoise_ms']:.0f} ms" if denoise != "off" else ""
    err.print(f"wrote {out}/ ({width}x{height}, {spp} spp, Imax {meta['imax']:.3g}, {meta['render_ms']:.0f} ms{cleaned}, {meta['variant']})")


def _scales(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise SrssisError(f"--scales: expected numbers separated by commas, not {text!r}") from None
    if not values or any(not (1 <= v <= 16) for v in values):
        raise SrssisError(f"--scales: each magnification must lie in 1..16, not {text!r}")
    return values


@app.command()
def bench(
    scene: list[str] = typer.Option(["cornell", "room", "atrium", "billiards"], help="Built-in scene or .glb/.gltf path (repeat for several)."),
    quick: bool = typer.Option(False, "--quick", help="Small resolution, one pose, short path: minutes, for CI."),
    poses: Optional[Path] = typer.Option(None, help="JSON file of named cameras for the scenes given as files."),
    pose: list[str] = typer.Option([], help="Named pose to judge (repeat); default: all (one with --quick)."),
    scales: str = typer.Option("2,3,4,6", help="Magnifications, comma-separated."),
    width: Optional[int] = typer.Option(None, min=16, max=1024, help="Display width (default 256, 96 with --quick)."),
    height: Optional[int] = typer.Option(None, min=16, max=1024, help="Display height (default 256, 96 with --quick)."),
    sample_spp: Optional[int] = typer.Option(None, min=1, max=65536, help="spp of every sample (default 256, 64 with --quick)."),
    outer_scene: list[str] = typer.Option([], help="Scenes for the outer-filter table (default: all)."),
    direct: bool = typer.Option(True, help="Also judge the direct irradiance estimate."),
    table: list[str] = typer.Option([], help="Table to measure (repeat): quality, albedo, outer, streams (Tables 4, 5), client, latency, motion, flicker, scaleout (Ray workers); default: all (scaleout not with --quick)."),
    live_spp: Optional[int] = typer.Option(None, min=1, max=65536, help="spp of a live sample (default 16): Table 1's live rows, flicker, Tables 4 and 5, the motion table."),
    motion_rate: Optional[float] = typer.Option(None, min=0.1, max=120, help="Motion table: samples per second (default 4)."),
    motion_latency: Optional[float] = typer.Option(None, min=0, max=10, help="Motion table: seconds from a sample's start to its arrival (default 0.25)."),
    motion_frames: Optional[int] = typer.Option(None, min=1, max=240, help="Motion table: display frames judged along the path (default 6, 3 with --quick)."),
    motion_scales: Optional[str] = typer.Option(None, help="Motion table: magnifications, comma-separated (default 2,4; 2 with --quick)."),
    motion_seconds: Optional[float] = typer.Option(None, min=0.5, max=60, help="Motion table: seconds of the bench path (default 4, 1 with --quick)."),
    out: Path = typer.Option(Path("bench-out"), help="Where report.md, results.json, plots and grids go."),
) -> None:
    """The paper's Tables 1–5 and latency, every method beside its baselines, on one machine."""
    from srssis.bench.run import TABLES, Settings, run

    for name in scene:
        registry.resolve(name)
    if set(table) - set(TABLES):
        raise SrssisError(f"--table: {', '.join(sorted(set(table) - set(TABLES)))} is not one of {', '.join(TABLES)}")
    given = {k: v for k, v in {"width": width, "height": height, "sample_spp": sample_spp, "live_spp": live_spp,
                               "motion_rate": motion_rate, "motion_latency": motion_latency, "motion_frames": motion_frames,
                               "motion_scales": _scales(motion_scales) if motion_scales else None,
                               "motion_seconds": motion_seconds}.items() if v is not None}
    common = dict(poses_file=poses, pose_names=list(pose), scales=_scales(scales), direct=direct,
                  outer_scenes=list(outer_scene) or None, tables=list(table) or None, **given)
    settings = Settings.quick_defaults(list(scene), out, **common) if quick else Settings(scenes=list(scene), out=out, **common)
    results = run(settings, err)
    err.print(f"wrote {out}/report.md ({len(results['quality'])} quality rows, {results['settings']['seconds']:.0f} s)")
    for failure in results["errors"]:
        err.print(f"[red]not measured[/]: {failure['table']} of {failure['scene']}: {failure['error']}")
    if results["errors"]:
        raise typer.Exit(1)


@app.command()
def serve(
    host: str = typer.Option("127.0.0.1"),
    port: int = typer.Option(8000, min=1, max=65535),
    scene: str = typer.Option(registry.DEFAULT_SCENE, help="Default scene: built-in name or .glb/.gltf path."),
    open_browser: bool = typer.Option(False, "--open", help="Open the page in a browser once serving (needs a display)."),
    ice_hosts: Optional[str] = typer.Option(None, help="Comma-separated host candidates to offer (e.g. 127.0.0.1 on a loopback-only network); default $SRSSIS_ICE_HOSTS."),
    max_sessions: Optional[int] = typer.Option(None, min=1, max=256, help="Live sessions at once."),
    token: Optional[str] = typer.Option(None, envvar="SRSSIS_TOKEN", show_envvar=True,
                                        help="Operator secret: opening a session or a still needs it (the page: /?token=SECRET). Prefer $SRSSIS_TOKEN: a command line is visible to every user."),
    allowed_hosts: Optional[str] = typer.Option(None, help="Comma-separated Host names to answer ('*': any); default: the --host address and 127.0.0.1, localhost, [::1]."),
    allowed_origins: Optional[str] = typer.Option(None, help="Comma-separated origins (https://example.org) whose pages may call the API (CORS); default: none."),
    max_sessions_per_client: Optional[int] = typer.Option(None, min=1, max=256, help="Live sessions one client address may hold (default 8)."),
    max_stills_per_client: Optional[int] = typer.Option(None, min=1, max=64, help="Stills one client address may have rendering or waiting (default 2)."),
    workers: Optional[int] = typer.Option(None, min=1, max=256, help="Render workers on a local Ray instance the server starts (docs/ray.md); default: render in this process. With --ray: how many on the cluster (default one per node)."),
    ray_address: Optional[str] = typer.Option(None, "--ray", help="Join this Ray cluster (ADDRESS: its head, e.g. 10.0.0.5:6379) and render on workers there (docs/ray.md)."),
    worker_threads: Optional[int] = typer.Option(None, min=1, max=1024, help="Mitsuba threads per worker (default: the cores shared out; with --ray, all of its node's)."),
    ray_dashboard: bool = typer.Option(False, help="Start the Ray dashboard with the local Ray instance (on 127.0.0.1; needs the dashboard extras of Ray)."),
) -> None:
    """Serve the web client, the scenes and the JSON API (README "Security": who may do what)."""
    import os

    import uvicorn

    from srssis.serve.app import create_app
    from srssis.serve.security import default_hosts

    split = lambda text: [h.strip() for h in text.split(",") if h.strip()] if text is not None else None
    names = split(allowed_hosts) or default_hosts(host)
    if host in ("0.0.0.0", "::") and allowed_hosts is None:
        logging.getLogger("srssis.serve").warning(
            "serving on %s but answering only Host %s: give --allowed-hosts with the names clients use", host, ", ".join(names))
    service = _ray_service(workers, ray_address, worker_threads, ray_dashboard, max_stills_per_client) if workers or ray_address else None
    app_ = create_app(default_scene=scene, render_service=service, ice_hosts=split(ice_hosts), max_sessions=max_sessions, operator_token=token or None,
                      allowed_hosts=names, allowed_origins=split(allowed_origins) or (),
                      max_sessions_per_client=max_sessions_per_client, max_stills_per_client=max_stills_per_client)
    if open_browser:
        _open_when_up(f"http://{'127.0.0.1' if host in ('0.0.0.0', '::') else host}:{port}/", f"?token={token}" if token else "")
    # On SIGTERM or Ctrl-C, requests still waiting after GRACEFUL_SHUTDOWN_S are cancelled (a still
    # stops at its next pass), the sessions and the render service close, and uvicorn raises the
    # signal again. A pass inside Mitsuba cannot be interrupted, and Python's exit would wait for it
    # (and then crash): the process leaves without it.
    try:
        uvicorn.run(app_, host=host, port=port, log_level="info", timeout_graceful_shutdown=GRACEFUL_SHUTDOWN_S)
    finally:
        if service is not None:
            service.renderer.close()  # its actors, and the local Ray instance it started
        if app_.state.render_service.rendering:
            logging.getLogger("srssis.serve").info("leaving a render pass in progress behind")
            logging.shutdown()
            os._exit(130 if sys.exc_info()[0] is KeyboardInterrupt else 0)


GRACEFUL_SHUTDOWN_S = 1.0


def _ray_service(workers: int | None, address: str | None, threads: int | None, dashboard: bool, max_stills: int | None):
    """A render service on Ray workers (srssis.render.ray_workers: imported only here), one thread each."""
    from srssis.render.ray_cluster import start
    from srssis.render.service import RenderService

    try:
        renderer = start(workers, address, threads, dashboard)
    except (ConnectionError, RuntimeError, ValueError) as exc:  # no cluster there, or Ray would not start
        raise SrssisError(f"Ray: {exc}") from None
    up = renderer.wait_ready(timeout=60.0, count=1)
    where = f"the Ray cluster at {address}" if address else "a local Ray instance"
    dash = f"Ray dashboard: {renderer.dashboard_url}" if renderer.dashboard_url else "no Ray dashboard"
    err.print(f"{len(renderer.slots)} render workers on {where} ({up} up so far; {dash})")
    return RenderService(renderer, workers=len(renderer.slots), **({"max_stills_per_client": max_stills} if max_stills else {}))


def _open_when_up(url: str, query: str = "") -> None:
    import os
    import threading
    import urllib.request
    import webbrowser

    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY") or sys.platform == "darwin"):
        return  # no screen: a text-mode browser must not take over the terminal

    def wait_and_open():
        for _ in range(100):
            try:
                urllib.request.urlopen(url + "api/health", timeout=1)
                webbrowser.open(url + query)
                return
            except OSError:
                threading.Event().wait(0.2)

    threading.Thread(target=wait_and_open, daemon=True).start()


@app.command()
def soak(
    minutes: float = typer.Option(10.0, min=0.5, help="Minutes of load after the warm-up."),
    movers: int = typer.Option(4, min=0, max=7, help="Clients moving their cameras throughout."),
    out: Optional[Path] = typer.Option(None, help="Also write the results and the samples (every 5 s) as JSON."),
) -> None:
    """Soak the live service: clients moving and sessions opened and closed one after another for
    N minutes against one `srssis serve`; its RSS, threads and fds after a warm-up and after."""
    import json
    import tempfile

    from srssis.bench.harness import chromium
    from srssis.bench.harness import serve_process
    from srssis.bench.soak import run_soak

    with tempfile.TemporaryDirectory(prefix="srssis-soak-") as tmp:
        with serve_process(Path(tmp) / "serve.log") as (url, pid), chromium(Path(tmp) / "profile") as context:
            result = run_soak(url, pid, context, movers=movers, cycles=None, seconds=60 * minutes, log=err.print)
    Console().print(result.markdown())
    if out is not None:
        out.write_text(json.dumps(result.as_dict(), indent=2) + "\n")
    if result.sessions_left or result.soak.failures:
        raise typer.Exit(1)


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    try:
        app(args=argv, standalone_mode=False)
    except SrssisError as exc:
        print(f"srssis: error: {exc}", file=sys.stderr)
        return 2
    except typer.Exit as exc:
        return exc.exit_code
    except typer.Abort:
        print("srssis: aborted", file=sys.stderr)
        return 130
    except typer.TyperException as exc:  # typer's own usage errors (it vendors click)
        message = exc.format_message() if hasattr(exc, "format_message") else str(exc)
        print(f"srssis: error: {message}", file=sys.stderr)
        return getattr(exc, "exit_code", 2) or 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
