"""Client cost (the paper's Table 3): the frame time of the SRSSIS client against an unlit albedo
rasterizer and three.js's own direct lighting (8 shadowed lights), measured in one page
(web/bench/client-cost.html) on the same canvas, scene and camera, interleaved in rounds;
`srssis bench` runs it for each scene."""

from __future__ import annotations

import base64
import math
from urllib.parse import urlencode

import numpy as np

from srssis import conventions
from srssis.bench.rows import ClientRow

METHODS = {
    "srssis": "srssis (SR + present)",
    "srssis_prepass": "srssis (SR + present), depth pre-pass",
    "srssis_forward": "srssis (SR + present), every MSAA fragment shaded",
    "srssis_centres": "srssis (SR + present), shaded at pixel centres, MSAA resolved from them",
    "srssis_no_history": "srssis (SR + present), display history not read",
    "srssis_no_sun": "srssis (SR + present), the client sun off",
    "history_update": "history update pass (once per sample)",
    "unlit": "unlit albedo forward",
    "standard": "three.js MeshStandardMaterial, 8 shadowed lights",
    "standard_static": "three.js MeshStandardMaterial, 8 shadowed lights, static shadow maps",
}
DEFAULT_METHODS = tuple(conventions.constants()["client_cost"]["default_methods"])  # shared with the page


def open_page(page, server: str, scene: str):
    """The bench page for a scene, ready."""
    page.goto(f"{server}/web/bench/client-cost.html?" + urlencode({"scene": scene}))
    page.evaluate("() => window.clientCostReady")
    return page


def run(page, server: str, scene: str, width: int, height: int, frames: int = 20, rounds: int = 3, *,
        scale: float = 2, msaa: bool = True, spp: int = 16, warmup: int = 3, methods=DEFAULT_METHODS,
        shadow_map_size: int = 512, samples: list[dict] | None = None, camera: dict | None = None) -> dict:
    """The page's whole result (per-frame lists, renderer info, extensions). `samples`: sample
    messages (srssis.bench.client.sample_message) to use instead of asking the server for two;
    `camera`: a camera state (default: the scene's default pose)."""
    open_page(page, server, scene)
    options = {"scene": scene, "width": width, "height": height, "scale": scale, "msaa": msaa, "spp": spp,
               "frames": frames, "rounds": rounds, "warmup": warmup, "methods": list(methods),
               "shadowMapSize": shadow_map_size}
    if samples is not None:
        options["samples"] = samples
    if camera is not None:
        options["camera"] = camera
    return page.evaluate("(o) => window.clientCost.measure(o)", options)


def rows_of(result: dict) -> list[ClientRow]:
    """Table rows, each method's median and 90th percentile over all its timed frames, and its
    ratio to the SRSSIS client's median from the same run."""
    methods = result["methods"]
    reference = methods["srssis"]["ms"] if "srssis" in methods else math.nan
    rows = []
    for key, m in methods.items():
        times = np.asarray(m["frame_ms"], np.float64)
        ms = float(np.median(times))
        rows.append(ClientRow(
            scene=result["scene"], method=METHODS[key], width=result["width"], height=result["height"],
            ms_per_frame=ms, ms_p90=float(np.percentile(times, 90)), frames=int(times.size),
            ratio_to_srssis=ms / reference if reference > 0 else math.nan,
            draw_calls=m["calls"], triangles=m["triangles"], timing=result["timing"],
        ))
    return rows


def measure(page, server, scene: str, width: int, height: int, frames: int = 20, rounds: int = 3, **options) -> list[ClientRow]:
    """Rows {scene, method, width, height, ms_per_frame (median), ms_p90, frames, ratio_to_srssis}
    (and draw calls, triangles, timing source) for the three clients, from one interleaved run."""
    return rows_of(run(page, server, scene, width, height, frames, rounds, **options))


def decode_image(image: dict) -> np.ndarray:
    """window.clientCost.render's readback: 8-bit RGBA, row 0 at the top."""
    return np.frombuffer(base64.b64decode(image["data"]), np.uint8).reshape(image["height"], image["width"], 4)
