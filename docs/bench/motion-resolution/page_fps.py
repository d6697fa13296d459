"""Frames per second the page draws while its camera turns (docs/bench/motion-resolution.md).

Run from the repository root:
    .venv/bin/python docs/bench/motion-resolution/page_fps.py room 600 ["&motionfps=0"]
`srssis serve` runs in its own process (a live session renders while the camera moves, unless the
query says source=still); the page turns its camera 0.02 rad every 50 ms, for WARMUP_S (the first
frames, drawn whole before a frame's cost is known, and the first sample's whole frame, are not the
steady state: a whole atrium frame costs seconds here), then for 15 s, counting
window.srssis.stats.framesDrawn over those. Prints the frames per second and, every 2 s, the render
scale and the last frame's GPU time (window.srssis.app.motion.lastFrameMs).
"""
import os
import sys
import tempfile
import time
from contextlib import contextmanager
from pathlib import Path

from srssis.bench.harness import chromium, running_server

TURN = """() => { const c = window.srssis.getCamera(); const m = c.matrixWorld.slice();
    const ca = Math.cos(0.02), sa = Math.sin(0.02), x = [m[0], m[1], m[2]], z = [m[8], m[9], m[10]];
    for (let i = 0; i < 3; i++) { m[i] = ca * x[i] + sa * z[i]; m[8 + i] = -sa * x[i] + ca * z[i]; }
    c.matrixWorld = m; window.srssis.setCamera(c); }"""
SECONDS = 15
WARMUP_S = float(os.environ.get("WARMUP_S", 10))  # 0: counted from the first sample, as before 2026-12-24


@contextmanager
def scene_page(scene: str, size: int, query: str):
    """A page of `srssis serve --scene scene` (its own process) at size², once it has a sample."""
    with tempfile.TemporaryDirectory() as profile, chromium(Path(profile)) as context, \
            running_server(Path(profile) / "serve.log", "--scene", scene) as url:
        page = context.new_page()
        page.set_viewport_size({"width": size + 40, "height": size + 40})
        page.goto(f"{url}/?scene={scene}&width={size}&height={size}{query}")
        page.wait_for_function("() => window.srssis?.stats?.samplesReceived > 0", timeout=120000)
        yield page


def main(scene: str, size: int, query: str) -> None:
    with scene_page(scene, size, query) as page:
        warm = time.time()
        while time.time() - warm < WARMUP_S:
            page.evaluate(TURN)
            time.sleep(0.05)
        start, drawn = time.time(), page.evaluate("() => window.srssis.stats.framesDrawn")
        report = start
        while time.time() - start < SECONDS:
            page.evaluate(TURN)
            time.sleep(0.05)
            if time.time() - report >= 2:
                report = time.time()
                scale, ms = page.evaluate("() => [window.srssis.stats.renderScale, window.srssis.app.motion.lastFrameMs]")
                print(f"  {report - start:4.1f} s: scale {scale:.2f}, last frame {ms or 0:.0f} ms on the GPU")
        fps = (page.evaluate("() => window.srssis.stats.framesDrawn") - drawn) / (time.time() - start)
        spp = page.evaluate("() => window.srssis.stats.spp")
        print(f"{scene} {size}² {query or '(defaults)'}: {fps:.2f} frames/s drawn while turning; the last sample {spp} spp")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3] if len(sys.argv) > 3 else "")
