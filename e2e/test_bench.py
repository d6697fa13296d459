"""`srssis bench --quick` as a user runs it: on a built-in scene and on a glTF given on the command
line with its own poses file, every table measured with the real parts (Mitsuba, H.264, Chromium,
WebRTC on loopback), written as a report."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from srssis.bench import quality

from srssis.paths import ROOT
SCALES = (2.0, 3.0, 4.0, 6.0)
MAGNIFIED = (quality.SRSSIS, quality.NO_MSAA, quality.DIRECT, quality.BILINEAR, quality.BICUBIC, quality.EASU)


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    srssis = str(Path(sys.executable).with_name("srssis"))
    run = subprocess.run([srssis, "bench", "--quick", "--scene", "cornell", "--scene", str(ROOT / "examples/courtyard.glb"),
                          "--poses", str(ROOT / "examples/courtyard.poses.json"), "--out", str(out)],
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-4000:]
    return out, json.loads((out / "results.json").read_text())


def _rows(results, table, **match):
    return [r for r in results[table] if all(r.get(k) == v for k, v in match.items())]


@pytest.mark.parametrize("scene,pose", [("cornell", "default"), ("courtyard", "entrance")])
def test_every_method_is_judged_at_every_magnification(bench, scene, pose):
    _, results = bench
    for scale in SCALES:
        for method in MAGNIFIED:
            (row,) = _rows(results, "quality", scene=scene, pose=pose, scale=scale, method=method)
            assert 5 < row["psnr"] < 60 and 0 < row["ssim"] <= 1 and 0 <= row["flip"] <= 1, row
            assert row["sample_pixels"] == math.ceil(96 / scale) ** 2 and row["bytes_per_frame"] > 0
    (native,) = _rows(results, "quality", scene=scene, method=quality.NATIVE)
    assert native["scale"] == 1 and native["sample_pixels"] == 96 * 96


@pytest.mark.parametrize("scene", ["cornell", "courtyard"])
def test_the_references_stand_above_what_they_judge(bench, scene):
    _, results = bench
    (ref,) = _rows(results, "references", scene=scene)
    best = max(r["psnr"] for r in _rows(results, "quality", scene=scene))
    assert ref["margin_met"] == (ref["ceiling"] >= best + quality.CEILING_MARGIN_DB)
    assert ref["margin_met"], (ref, best)
    for r in _rows(results, "quality", scene=scene):  # the noise correction only ever raises the PSNR
        assert r["psnr_corrected"] >= r["psnr"] - 1e-9


def test_srssis_beats_upscaled_radiance_at_high_magnification(bench):
    """At ×6 the G-buffer's edges are worth more than the radiance stream's pixels (cornell)."""
    _, results = bench
    by = {r["method"]: r for r in _rows(results, "quality", scene="cornell", scale=6.0)}
    assert by[quality.SRSSIS]["psnr"] > max(by[quality.BICUBIC]["psnr"], by[quality.EASU]["psnr"])


@pytest.mark.parametrize("scene", ["cornell", "courtyard"])
def test_streams_and_server_cost_shrink_with_magnification(bench, scene):
    _, results = bench
    native = _rows(results, "bandwidth", scene=scene, scale=1)[0]["bytes_per_s"]
    off = [_rows(results, "bandwidth", scene=scene, scale=s, interpolation=False)[0]["bytes_per_s"] for s in SCALES]
    on = [_rows(results, "bandwidth", scene=scene, scale=s, interpolation=True)[0]["bytes_per_s"] for s in SCALES]
    assert off[-1] < off[0] < native and all(b < a for a, b in zip(off, on))
    ms = {r["scale"]: r["ms_per_frame"] for r in _rows(results, "server", scene=scene)}
    assert ms[6.0] < ms[1]


def test_outer_filter_table_covers_every_move_and_config(bench):
    _, results = bench
    rows = _rows(results, "outer", scene="cornell")
    assert len(rows) == 4 * 2 * 2
    for r in rows:
        assert 0 < r["seen_fraction"] < 1 and 0 <= r["engaged_fraction"] < 1
        assert r["outer"] or r["engaged_fraction"] == 0  # off, the ring never engages
    assert all(r["engaged_fraction"] > 0 for r in rows if r["outer"] and r["move"] == "1 m lateral")
    lateral = {r["outer"]: r["psnr_unseen"] for r in rows if r["move"] == "1 m lateral" and r["config"].startswith("sample 90")}
    assert lateral[True] > lateral[False]  # the ring fills what the sample never saw


@pytest.mark.parametrize("scene", ["cornell", "courtyard"])
def test_client_cost_and_latency_are_measured(bench, scene):
    _, results = bench
    client = _rows(results, "client", scene=scene)
    assert len(client) == 3 and all(r["ms_per_frame"] > 0 for r in client)
    (lat,) = _rows(results, "latency", scene=scene)
    assert lat["count"] >= 2 and 0 < lat["median_ms"] < 30_000 and lat["predicted_ms"] > 0


def test_report_with_plots_and_grids(bench):
    out, results = bench
    report = (out / "report.md").read_text()
    for title in ("Table 1", "Table 2", "Table 3", "Table 4", "Table 5", "Latency"):
        assert title in report
    assert "not measured" not in report
    for image in results["images"]:
        assert f"]({image['path']})" in report
        with Image.open(out / image["path"]) as grid:
            assert grid.width > 600 and grid.format == "JPEG"
    assert (out / "plots/psnr_vs_scale.png").stat().st_size > 10_000
    assert results["versions"]["mitsuba"] and results["machine"]["webgl_renderer"]
