"""The client-cost bench (the paper's Table 3) in headless Chromium: each client draws what it
claims to (the SRSSIS client exactly what index.html's App draws for the same samples), and the
timings are real numbers in an order the work they do makes certain."""

import math

import numpy as np
import pytest

from srssis.bench.client import floats, open_client, read_pixels
from srssis.bench.client_cost import DEFAULT_METHODS, METHODS, decode_image, rows_of, run
from srssis.stream.display import srgb8

SCENE = "cornell"
W, H = 160, 120


@pytest.fixture(scope="module")
def bench(browser, server):
    page = browser.new_page()
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    result = run(page, server, SCENE, W, H, frames=6, rounds=2, spp=8, warmup=2)
    rows = rows_of(result)
    images = {m: decode_image(page.evaluate("(m) => window.clientCost.render(m)", m)) for m in DEFAULT_METHODS}
    albedo = page.evaluate("() => window.clientCost.readBuffer('albedo')")
    info = page.evaluate("() => window.clientCost.rendererInfo()")
    samples = page.evaluate("() => window.clientCost.sampleMessages()")
    camera = page.evaluate("() => window.clientCost.getCamera()")
    yield {"rows": {r["method"]: r for r in rows}, "frame_ms": {k: m["frame_ms"] for k, m in result["methods"].items()}, "images": images, "albedo": np.flipud(floats(albedo["data"], W, H)),
           "info": info, "samples": samples, "camera": camera}
    page.close()
    assert not errors, errors


def test_rows_are_one_runs_timings(bench):
    rows = bench["rows"]
    assert list(rows) == [METHODS[m] for m in DEFAULT_METHODS if m != "srssis_no_sun"]  # the scene has no sun to leave out
    for r in rows.values():
        assert (r["scene"], r["width"], r["height"], r["frames"]) == (SCENE, W, H, 12)
        assert math.isfinite(r["ms_per_frame"]) and r["ms_per_frame"] > 0
        assert math.isfinite(r["ms_p90"]) and r["ms_p90"] >= r["ms_per_frame"]
        assert r["ratio_to_srssis"] == pytest.approx(r["ms_per_frame"] / rows[METHODS["srssis"]]["ms_per_frame"])
        assert r["draw_calls"] >= 2  # a forward pass and an output pass at least
    print({m: (round(r["ms_per_frame"], 2), round(r["ratio_to_srssis"], 2)) for m, r in rows.items()}, bench["info"]["renderer"])


def test_work_orders_the_costs(bench):
    """Both the SR pass and 8 shadow maps + PBR do strictly more than the unlit pass, which shares
    their raster, textures and output pass (here several times more: the margin is wide). Judged
    by each method's fastest frame: a busy machine only ever adds time, and the medians of 12
    frames once read unlit 34 ms against SR 54 (CI; 17 against 69 on a quiet run)."""
    rows, fastest = bench["rows"], {m: min(ms) for m, ms in bench["frame_ms"].items()}
    assert fastest["standard"] > 2 * fastest["unlit"], fastest
    assert fastest["srssis"] > 2 * fastest["unlit"], fastest
    assert rows[METHODS["standard"]]["draw_calls"] >= rows[METHODS["unlit"]]["draw_calls"] + 8  # its 8 shadow passes


def test_unlit_is_the_albedo(bench):
    image = bench["images"]["unlit"][..., :3].astype(int)
    covered = bench["albedo"][..., 3] > 0.5
    assert covered.mean() > 0.5
    assert (image.max(-1) > 8).mean() > 0.5  # not the (black) background
    expected = srgb8(bench["albedo"][..., :3]).astype(int)
    close = np.abs(image - expected).max(-1) <= 2
    assert close[covered].mean() > 0.97  # MSAA edges aside, the same texels


def test_standard_is_lit_by_its_lights(bench):
    lit = bench["images"]["standard"][..., :3].astype(float)
    unlit = bench["images"]["unlit"][..., :3].astype(float)
    covered = bench["albedo"][..., 3] > 0.5
    assert lit[covered].mean() > 30  # not black
    assert np.abs(lit - unlit)[covered].mean() > 15  # shaded and shadowed, not the albedo
    luminance = lit.mean(-1)[covered]
    assert np.percentile(luminance, 90) - np.percentile(luminance, 10) > 30  # light falls off, shadows fall


def test_srssis_draws_what_the_client_draws(bench, page, server):
    """The same two samples and camera in index.html's App: the same image (the display history not
    read on either side: which samples the app's history took in depends on when its frames ran)."""
    open_client(page, server, scene=SCENE, width=W, height=H, scale=2, msaa=1, history=0)
    page.evaluate("(c) => window.srssis.setCamera(c)", bench["camera"])
    for s in bench["samples"]:
        page.evaluate("(m) => window.srssis.loadSample(m)", s)
    page.evaluate("() => window.srssis.renderFrame()")
    app = read_pixels(page)[..., :3].astype(int)
    ours = bench["images"]["srssis_no_history"][..., :3].astype(int)
    assert len(bench["samples"]) == 2
    assert ours.std() > 10  # a lit picture, not a flat fill
    diff = np.abs(app - ours).max(-1)
    assert (diff <= 1).mean() > 0.999, f"{(diff > 1).sum()} pixels differ (max {diff.max()})"
