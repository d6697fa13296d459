"""A live session with the server's denoising and accumulation on (OIDN, reprojected history):
the decoded frames are the denoised images the server sent, within the codec's bound; the page's
options message turns both off, and what is sent then is the raw estimate."""

import io
import time
import urllib.request

import numpy as np
from PIL import Image

from srssis.bench.client import floats
from srssis.stream import codec, layout
from stream_bounds import assert_decoded_close

W, H, SCALE = 192, 144, 4  # as e2e/test_live.py: 48x36 samples
SPP = 16  # max_spp: each view converges in two frames (4 spp, then 12 more)


def _connect(page, server, **query):
    params = {"scene": "cornell", "width": W, "height": H, "scale": SCALE, "ui": 0, "auto": 0, **query}
    page.goto(f"{server}/?" + "&".join(f"{k}={v}" for k, v in params.items()))
    page.evaluate("() => window.srssis.ready")
    page.evaluate("() => window.srssis.connect()")


def _stats(page) -> dict:
    return page.evaluate("() => window.srssis.stats")


def _get(url, token):
    return urllib.request.urlopen(urllib.request.Request(url, headers={"Authorization": f"Bearer {token}"}), timeout=10)


def _last_frame(page) -> dict:
    """The newest sample's buffers, the message it came with and the stats, read in one task of
    the page (a frame that comes between two reads would make them disagree)."""
    return page.evaluate("""() => ({b: window.srssis.readSampleBuffers('newer'), message: window.srssis.app.lastFrameMessage,
                                    stats: window.srssis.stats,
                                    id: window.srssis.app.live.session, token: window.srssis.app.live.token})""")


def _wait_frame(page, predicate, timeout=90, what="a frame"):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        message = page.evaluate("() => window.srssis.app.lastFrameMessage || null")
        if message is not None and predicate(message):
            return message
        time.sleep(0.2)
    raise AssertionError(f"timed out waiting for {what}: {_stats(page)}")


def _sent(server, got) -> np.ndarray:
    """The frame the page shows last, as it went into the server's video encoder, as an RGB image."""
    with _get(f"{server}/api/session/{got['id']}/frames/{got['message']['seq']}", got["token"]) as r:
        picture = np.asarray(Image.open(io.BytesIO(r.read())).convert("RGB"))
    meta = got["message"]["meta"]
    return layout.from_video(picture, meta["width"], meta["height"], meta["layout"]).astype(float)


def _roughness(sent: np.ndarray, meta: dict) -> float:
    """Noise of the sent irradiance (decoded): the median magnitude of its Laplacian, relative to
    its mean (the median: the few pixels along edges do not count). Cornell at 48×36, 16 spp:
    about 0.6 raw, 0.15 denoised (measured with the sampler)."""
    irr = codec.decode(sent.astype(np.uint8), codec.Mapping(imax=meta["imax"], a=meta["a"], b=meta["b"])).mean(-1)
    lap = 4 * irr[1:-1, 1:-1] - irr[:-2, 1:-1] - irr[2:, 1:-1] - irr[1:-1, :-2] - irr[1:-1, 2:]
    return float(np.median(np.abs(lap)) / irr.mean())


def _received(got) -> np.ndarray:
    """The page's decoded irradiance of its newest sample, mapped back to bytes (rows down)."""
    meta = got["b"]["meta"]
    irr = floats(got["b"]["irradiance"], got["b"]["width"], got["b"]["height"])
    return codec.encode_continuous(np.flipud(irr[..., :3]), codec.Mapping(imax=meta["imax"], a=meta["a"], b=meta["b"]))


def test_denoised_accumulated_frames_decode_to_what_the_server_sent(page, server):
    # one grid: a jittered grid's first sample starts clean, so the converged frame would not carry the history
    _connect(page, server, maxspp=SPP, denoise="oidn", accumulate=1, jitter=0)
    _wait_frame(page, lambda m: m["converged"], what="a converged first view")
    got = _last_frame(page)
    meta = got["b"]["meta"]
    assert meta == got["message"]["meta"]  # the sample shown is the one the message describes
    assert (meta["denoise"], meta["accumulate"], meta["spp"]) == ("oidn", True, SPP) and meta["denoise_ms"] > 0
    stats = got["stats"]
    assert (stats["denoise"], stats["accumulate"]) == ("oidn", True)  # the session's, from its hello and frames
    assert stats["denoiseMs"] == meta["denoise_ms"] and stats["historySpp"] == meta["history_spp"]
    # the decoded frame is the sent (denoised) one, within the bounds test_live.py holds the default stream to
    assert_decoded_close(_received(got), _sent(server, got))

    # a small move: the new view starts from the last one's history, reprojected
    moved = page.evaluate("""() => { const c = window.srssis.getCamera(); c.matrixWorld[12] += 0.05; window.srssis.setCamera(c);
                                     return window.srssis.app.live.poseSeq - 1; }""")
    _wait_frame(page, lambda m: m["pose_seq"] >= moved and m["converged"], what="the moved view, converged")
    got = _last_frame(page)
    meta = got["message"]["meta"]
    assert (meta["denoise"], meta["accumulate"]) == ("oidn", True) and meta["history_spp"] > meta["spp"] == SPP, meta
    assert got["stats"]["historySpp"] == meta["history_spp"]
    sent = _sent(server, got)
    # as at rest, but the mean error after a move was ~1.5 levels in blue in every mode (~1.0 at
    # rest) with rgb frames: an H.264 inter frame's, not the denoiser's (measured with denoise on and off)
    assert_decoded_close(_received(got), sent, bias_levels=2.0)
    denoised = _roughness(sent, meta)

    # the GUI's toggles (app.setOptions): one options message; the moved view is rendered again, raw
    page.evaluate("() => window.srssis.setOptions({ denoise: 'off', accumulate: false })")
    _wait_frame(page, lambda m: m["meta"]["denoise"] == "off" and m["converged"], what="a converged raw frame")
    got = _last_frame(page)
    meta = got["message"]["meta"]
    assert (meta["accumulate"], meta["denoise_ms"], meta["history_spp"]) == (False, 0.0, float(SPP))  # history dropped
    assert (_stats(page)["denoise"], _stats(page)["accumulate"]) == ("off", False)
    raw = _roughness(_sent(server, got), meta)
    print(f"roughness of the sent irradiance: denoised {denoised:.4f}, raw {raw:.4f}")
    assert denoised < 0.5 * raw, (denoised, raw)  # what was sent with denoise on was the denoised image
    assert _stats(page)["errors"] == 0


def test_the_guis_toggles_change_the_running_session(page, server):
    _connect(page, server, maxspp=4, ui=1)
    _wait_frame(page, lambda m: m["meta"]["denoise"] == "oidn" and m["converged"], what="a denoised frame")
    gui = page.locator(".lil-gui.lil-root")
    gui.locator(".lil-controller", has_text="denoise (server)").locator("select").select_option("off")
    _wait_frame(page, lambda m: m["meta"]["denoise"] == "off" and m["converged"], what="a raw frame")
    gui.locator(".lil-controller", has_text="accumulate (server)").locator("input").uncheck()
    meta = _wait_frame(page, lambda m: m["meta"]["accumulate"] is False and m["converged"], what="a frame without history")["meta"]
    assert page.evaluate("() => window.srssis.options.denoise") == "off" and _stats(page)["errors"] == 0
    assert meta["history_spp"] == meta["spp"]  # (a new view takes the spp budget, which may pass max_spp)
    page.evaluate("() => window.srssis.renderFrame()")
    overlay = page.locator("#stats").inner_text()
    assert "denoise 0.0 ms" in overlay and f"history {meta['spp']} spp" in overlay, overlay
