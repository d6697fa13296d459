"""Driving the SRSSIS client page (window.srssis) from Python Playwright: tests and the bench."""

from __future__ import annotations

import base64
import io
import time

import numpy as np
from PIL import Image

from srssis.stream.sample_io import encode_sample, sample_meta


def open_client(page, server, scene="cornell", width=160, height=120, **query):
    params = {"scene": scene, "width": width, "height": height, "auto": 0, "ui": 0, **query}
    page.goto(f"{server}/web/index.html?" + "&".join(f"{k}={v}" for k, v in params.items()))
    page.evaluate("() => window.srssis.ready")
    return page


def wait_for_quiet(page, seconds: float, timeout: float = 90.0) -> dict:
    """Waits until the live page has taken in no new sample for `seconds` (a resting view's grids
    done, and any the video skipped sent again: srssis.serve.session.scheduler); its stats then."""
    deadline = time.monotonic() + timeout
    last, since = None, time.monotonic()
    while time.monotonic() - since < seconds:
        stats = page.evaluate("() => window.srssis.stats")
        assert time.monotonic() < deadline, f"never quiet: {stats}"
        if stats["samplesReceived"] != last:
            last, since = stats["samplesReceived"], time.monotonic()
        time.sleep(0.3)
    return page.evaluate("() => window.srssis.stats")


def sample_message(sample, scene: str, encoded: np.ndarray | None = None) -> dict:
    """A sample exactly as the server sends it: the encoded PNG as a data URL and its metadata.
    `encoded` replaces the encoder's bytes (with what came out of a video decoder, say)."""
    sent, mapping = encode_sample(sample)
    encoded = sent if encoded is None else encoded
    png = io.BytesIO()
    Image.fromarray(encoded).save(png, format="PNG")
    meta = sample_meta(sample, mapping, scene)
    irr = sample.irradiance[sample.valid]
    mean = irr.mean(0).tolist() if irr.size else [0.0, 0.0, 0.0]
    return {"meta": meta, "encoded": "data:image/png;base64," + base64.b64encode(png.getvalue()).decode(), "mean_irradiance": mean}


def floats(b64: str, width: int, height: int) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), np.float32).reshape(height, width, 4)


def read_pixels(page) -> np.ndarray:
    """The final 8-bit image, row 0 at the top."""
    return _pixels(page.evaluate("() => window.srssis.readPixels()"))


def draw_and_read(page) -> np.ndarray:
    """A whole frame drawn and read in one task: a frame drawn smaller in between (the camera just
    set counts as moving) would leave the canvas at its size."""
    return _pixels(page.evaluate("() => window.srssis.renderFrame().then(() => window.srssis.readPixels())"))


def _pixels(r: dict) -> np.ndarray:
    return np.frombuffer(base64.b64decode(r["data"]), np.uint8).reshape(r["height"], r["width"], 4)


def read_buffer(page, name: str) -> np.ndarray:
    """A float readout of the forward pass at pixel centres, row 0 at the bottom."""
    r = page.evaluate("(n) => window.srssis.readBuffer(n)", name)
    return floats(r["data"], r["width"], r["height"])


def read_composed(page, name: str, offset=None) -> np.ndarray:
    """The MSAA pass over centre-shaded colours read at pixel centres: the centres from the page's
    camera, the fragments from it moved by `offset` pixels (x right, y up; None: the page's
    default); row 0 at the bottom."""
    r = page.evaluate("(a) => window.srssis.readComposed(...a)", [name] if offset is None else [name, list(offset)])
    return floats(r["data"], r["width"], r["height"])


def read_sample_buffers(page, which: str):
    r = page.evaluate("(w) => window.srssis.readSampleBuffers(w)", which)
    return floats(r["irradiance"], r["width"], r["height"]), floats(r["gbuffer"], r["width"], r["height"]), r["meta"]
