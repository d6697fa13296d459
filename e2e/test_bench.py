"""`srssis bench --quick` as a user runs it: on a built-in scene and on a glTF given on the command
line with its own poses file, every table but motion (e2e/test_bench_motion.py) measured with the real parts (Mitsuba, H.264, Chromium,
WebRTC on loopback), written as a report."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from srssis.bench import client_cost, flicker, live, outer, quality
from srssis.bench.rows import (ACCUMULATED_SUN, NATIVE_EQUAL_TIME_DENOISED, IRRADIANCE_ACCUMULATED, IRRADIANCE_ACCUMULATED_SUN, IRRADIANCE_DENOISED, IRRADIANCE_STREAM, SERVER_ACCUMULATE,
                               SERVER_DENOISE, SERVER_NATIVE, SERVER_PROBE_DENOISE, SERVER_SAMPLE)

from srssis.paths import ROOT
TABLES = ("quality", "albedo", "outer", "streams", "client", "latency", "flicker")  # every one but motion: e2e/test_bench_motion.py
SCALES = (2.0, 4.0, 6.0)  # the quick default 2,3,4,6 without 3: a CI-time cut, the others hold the trends
MAGNIFIED = (quality.SRSSIS, quality.NO_MSAA, quality.DENOISED, quality.DIRECT, quality.BILINEAR, quality.BICUBIC, quality.EASU)
LIVE = (quality.SRSSIS, quality.DENOISED, quality.ACCUMULATED, quality.NATIVE_EQUAL_TIME, NATIVE_EQUAL_TIME_DENOISED)
LIVE_SPP = 16


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    srssis = str(Path(sys.executable).with_name("srssis"))
    run = subprocess.run([srssis, "bench", "--quick", "--scene", "cornell", "--scene", str(ROOT / "examples/courtyard.glb"),
                          "--poses", str(ROOT / "examples/courtyard.poses.json"), "--scales", ",".join(f"{s:g}" for s in SCALES),
                          *(a for t in TABLES for a in ("--table", t)),
                          "--outer-scene", "cornell",  # Table 2 on one scene: its tests read cornell's (a CI-time cut)
                          "--out", str(out)],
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


def test_a_jitter_cycle_at_rest_beats_one_sample_at_x4(bench):
    """Jittered samples at rest: the k × k cycle of jittered samples, kept by the display history,
    resolves what one sample's filter blurs (cornell at ×4, quick: +4.7 dB measured, native within 1 dB)."""
    _, results = bench
    by = {r["method"]: r["psnr"] for r in _rows(results, "quality", scene="cornell", scale=4.0)}
    (native,) = _rows(results, "quality", scene="cornell", method=quality.NATIVE)
    assert by[quality.JITTERED] > by[quality.NO_HISTORY] + 2.0, by
    assert by[quality.JITTERED] > native["psnr"] - 1.5, (by, native["psnr"])
    assert abs(by[quality.SRSSIS] - by[quality.NO_HISTORY]) < 0.3, by  # one sample: the history changes little


def test_the_client_sun_sharpens_the_courtyards_sunlight(bench):
    """The courtyard has a sun: its samples without it (srssis.render.sun), the client drawing it with
    a shadow map, beat the paper's way at every magnification; cornell has no sun and no such rows."""
    _, results = bench
    assert not _rows(results, "quality", scene="cornell", method=quality.CLIENT_SUN)
    for scale in SCALES:
        by = {r["method"]: r["psnr"] for r in _rows(results, "quality", scene="courtyard", scale=scale)}
        print(f"courtyard x{scale:g}: srssis {by[quality.SRSSIS]:.2f}, client sun {by[quality.CLIENT_SUN]:.2f}"
              + (f", jittered {by[quality.JITTERED]:.2f} -> {by[quality.JITTERED_SUN]:.2f}" if quality.JITTERED in by else ""))
        assert by[quality.CLIENT_SUN] > by[quality.SRSSIS] + 1.0, by  # quick: +2.0 to +5.1 dB measured
        if quality.JITTERED in by:
            assert by[quality.JITTERED_SUN] > by[quality.JITTERED], by


@pytest.mark.parametrize("scene", ["cornell", "courtyard"])
def test_streams_and_server_cost_shrink_with_magnification(bench, scene):
    _, results = bench
    native = _rows(results, "bandwidth", scene=scene, scale=1)[0]["bytes_per_s"]
    off = [_rows(results, "bandwidth", scene=scene, scale=s, interpolation=False)[0]["bytes_per_s"] for s in SCALES]
    on = [_rows(results, "bandwidth", scene=scene, scale=s, interpolation=True)[0]["bytes_per_s"] for s in SCALES]
    assert off[-1] < off[0] < native and all(b < a for a, b in zip(off, on))
    ms = {r["scale"]: r["ms_per_frame"] for r in _rows(results, "server", scene=scene) if r["method"] in (SERVER_SAMPLE, SERVER_NATIVE)}
    assert ms[6.0] < ms[1]


@pytest.mark.parametrize("scene,pose", [("cornell", "default"), ("courtyard", "entrance")])
def test_table1_at_the_live_spp_has_every_method_at_every_magnification(bench, scene, pose):
    _, results = bench
    (ref,) = _rows(results, "references", scene=scene)
    for scale in SCALES:
        side = math.ceil(96 / scale)
        for method in LIVE:
            (row,) = _rows(results, "live_quality", scene=scene, pose=pose, scale=scale, method=method)
            assert 5 < row["psnr"] < 60 and 0 < row["ssim"] <= 1 and 0 <= row["flip"] <= 1, row
            assert row["sample_spp"] == LIVE_SPP and row["ref_spp"] == ref["spp"] and row["render_ms"] > 0, row
        (equal,) = _rows(results, "live_quality", scene=scene, scale=scale, method=quality.NATIVE_EQUAL_TIME)
        assert equal["spp"] == live.equal_time_spp(side * side, 96 * 96, LIVE_SPP) and equal["sample_pixels"] == 96 * 96
        (equal_clean,) = _rows(results, "live_quality", scene=scene, scale=scale, method=NATIVE_EQUAL_TIME_DENOISED)
        assert equal_clean["spp"] == equal["spp"] and equal_clean["denoise_ms"] > 0
        (denoised,) = _rows(results, "live_quality", scene=scene, scale=scale, method=quality.DENOISED)
        assert denoised["denoise_ms"] > 0
    for method in (quality.NATIVE, quality.NATIVE_DENOISED):
        (row,) = _rows(results, "live_quality", scene=scene, pose=pose, method=method)
        assert row["scale"] == 1 and 5 < row["psnr"] < 60 and row["sample_pixels"] == 96 * 96


def test_denoising_beats_raw_at_the_live_spp_on_cornell(bench):
    _, results = bench
    for scale in SCALES:
        by = {r["method"]: r["psnr"] for r in _rows(results, "live_quality", scene="cornell", scale=scale)}
        assert by[quality.DENOISED] > by[quality.SRSSIS], (scale, by)
        assert by[quality.ACCUMULATED] > by[quality.SRSSIS], (scale, by)
    native = {r["method"]: r["psnr"] for r in _rows(results, "live_quality", scene="cornell", scale=1.0)}
    assert native[quality.NATIVE_DENOISED] > native[quality.NATIVE]


@pytest.mark.parametrize("scene", ["cornell", "courtyard"])
def test_flicker_at_rest_falls_with_denoising_and_accumulation(bench, scene):
    _, results = bench
    for scale in SCALES:
        by = {r["method"]: r for r in _rows(results, "flicker", scene=scene, scale=scale)}
        assert set(by) == {quality.SRSSIS, quality.DENOISED, quality.ACCUMULATED}
        for r in by.values():
            assert r["frames"] == 4 and r["spp"] == LIVE_SPP and r["measured_on"] == flicker.MEASURED_ON
            assert 0 < r["change"] < 0.5 and 0 < r["reference_change"] and r["ratio"] == pytest.approx(r["change"] / r["reference_change"])
        assert by[quality.ACCUMULATED]["change"] < by[quality.SRSSIS]["change"], (scale, by)


@pytest.mark.parametrize("scene", ["cornell", "courtyard"])
def test_streams_and_server_cost_of_every_live_variant(bench, scene):
    _, results = bench
    for method in (IRRADIANCE_STREAM, IRRADIANCE_DENOISED, IRRADIANCE_ACCUMULATED):
        for scale in SCALES:
            for interp in (False, True):
                (r,) = _rows(results, "bandwidth", scene=scene, method=method, scale=scale, interpolation=interp)
                assert r["spp"] == LIVE_SPP and r["bytes_per_s"] > 0 and r["capped_bytes_per_s"] > 0, r
                assert isinstance(r["clipped"], bool)
    for step in (SERVER_DENOISE, SERVER_ACCUMULATE):
        for scale in SCALES:
            (r,) = _rows(results, "server", scene=scene, method=step, scale=scale)
            assert r["ms_per_frame"] > 0 and r["ratio_to_sample"] > 0
    (probe,) = _rows(results, "server", scene=scene, method=SERVER_PROBE_DENOISE)
    assert (probe["width"], probe["height"]) == (150, 150) and probe["ratio_to_sample"] > 0


def test_the_live_rows_of_the_courtyard_have_the_client_sun_too(bench):
    """Table 1 at the live spp and Table 4 carry denoised + accumulated with the client's sun where
    the scene has a sun (the courtyard), and it beats the same without at every magnification."""
    _, results = bench
    assert not _rows(results, "bandwidth", scene="cornell", method=IRRADIANCE_ACCUMULATED_SUN)
    for scale in SCALES:
        by = {r["method"]: r["psnr"] for r in _rows(results, "live_quality", scene="courtyard", scale=scale)}
        kbit = {m: _rows(results, "bandwidth", scene="courtyard", method=m, scale=scale, interpolation=False)[0]["bytes_per_s"] * 8e-3
                for m in (IRRADIANCE_ACCUMULATED, IRRADIANCE_ACCUMULATED_SUN)}
        print(f"courtyard x{scale:g} live: d + a {by[quality.ACCUMULATED]:.2f}, client sun {by[ACCUMULATED_SUN]:.2f} dB; "
              f"{kbit[IRRADIANCE_ACCUMULATED]:.0f} -> {kbit[IRRADIANCE_ACCUMULATED_SUN]:.0f} kbit/s")
        assert by[ACCUMULATED_SUN] > by[quality.ACCUMULATED], by
        assert kbit[IRRADIANCE_ACCUMULATED_SUN] > 0


def test_outer_filter_table_covers_every_move_and_config(bench):
    _, results = bench
    rows = _rows(results, "outer", scene="cornell")
    assert len(rows) == len(outer.MOVES) * len(outer.CONFIGS) * 2 + len(outer.RESTED_MOVES) * len(outer.CONFIGS)
    for r in rows:
        assert 0 < r["seen_fraction"] < 1 and 0 <= r["engaged_fraction"] < 1
        assert r["outer"] or r["engaged_fraction"] == 0  # off, the ring never engages
    assert all(r["engaged_fraction"] > 0 for r in rows if r["outer"] and r["move"] == "1 m lateral")
    lateral = {r["outer"]: r["psnr_unseen"] for r in rows if r["move"] == "1 m lateral" and r["config"] == "sample 90°, present 60°"}
    assert lateral[True] > lateral[False]  # the ring fills what the sample never saw


def test_a_view_that_rested_before_the_move_keeps_what_its_jitter_cycle_gathered(bench):
    _, results = bench
    rows = {(r["move"], r["config"], r["outer"]): r for r in _rows(results, "outer", scene="cornell")}
    for move in outer.RESTED_MOVES:
        for config in outer.CONFIGS:
            rested, moved = rows[move, outer.RESTED.format(config=config), True], rows[move, config, True]
            assert rested["psnr"] > moved["psnr"] + 0.3, (move, config, rested["psnr"], moved["psnr"])


@pytest.mark.parametrize("scene", ["cornell", "courtyard"])
def test_client_cost_and_latency_are_measured(bench, scene):
    _, results = bench
    client = _rows(results, "client", scene=scene)
    sunless = {"cornell": 1, "courtyard": 0}[scene]  # srssis_no_sun only where a sun is left to the client
    assert len(client) == len(client_cost.DEFAULT_METHODS) - sunless and all(r["ms_per_frame"] > 0 for r in client)
    (lat,) = _rows(results, "latency", scene=scene)
    assert lat["count"] >= 2 and 0 < lat["median_ms"] < 30_000 and lat["predicted_ms"] > 0


def test_report_with_plots_and_grids(bench):
    out, results = bench
    report = (out / "report.md").read_text()
    for title in ("Table 1", "Table 2", "Table 3", "Table 4", "Table 5", "Latency", "Table 1 at the live spp", "Flicker at rest",
                  "Tables 4 and 5 per live variant"):
        assert title in report
    seconds = results["settings"]["table_seconds"]  # where the run's time went, table by table
    assert seconds["quality of cornell"] > 0 and sum(seconds.values()) <= results["settings"]["seconds"], seconds
    assert results["errors"] == [] and not [n for n in results["notes"] if "was not measured" in n], results["errors"]
    assert report.count("not measured") == 1  # the motion section alone: not asked for here
    for image in results["images"]:
        assert f"]({image['path']})" in report
        with Image.open(out / image["path"]) as grid:
            assert grid.width > 600 and grid.format == "JPEG"
    assert (out / "plots/psnr_vs_scale.png").stat().st_size > 10_000
    assert results["versions"]["mitsuba"] and results["machine"]["webgl_renderer"]
