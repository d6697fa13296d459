"""`srssis bench --quick --table motion` as a user runs it: the live loop simulated along cornell's
bench path (real Mitsuba samples, OIDN, accumulation, H.264, the client's shader in Chromium),
written as the report's motion table."""

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from srssis.bench import motion

METHODS = (motion.RAW, motion.DENOISED, motion.ACCUMULATED, motion.PREDICTED, motion.HISTORY)


@pytest.fixture(scope="module")
def bench(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench-motion")
    srssis = str(Path(sys.executable).with_name("srssis"))
    run = subprocess.run([srssis, "bench", "--quick", "--scene", "cornell", "--table", "motion", "--out", str(out)],
                         capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stderr[-4000:]
    return out, json.loads((out / "results.json").read_text())


def _row(results, method, scale):
    (row,) = [r for r in results["motion"] if r["scene"] == "cornell" and r["method"] == method and r["scale"] == scale]
    return row


def test_every_method_has_a_finite_row(bench):
    _, results = bench
    assert results["errors"] == [] and len(results["motion"]) == len(METHODS) + 1  # quick: ×2 alone, and pixel streaming
    for method, scale in [*((m, 2.0) for m in METHODS), (motion.PIXEL, 1.0)]:
        row = _row(results, method, scale)
        figures = [row[k] for k in ("psnr_mean", "psnr_worst", "psnr_seen", "psnr_unseen", "seen_fraction", "lag_ms")]
        assert all(math.isfinite(v) for v in figures), row
        assert row["frames"] == 3 == len(row["frame_psnr"]) and row["psnr_worst"] == min(row["frame_psnr"])
        assert 5 < row["psnr_worst"] <= row["psnr_mean"] < row["ceiling"] and row["margin_met"], row
        assert 0.5 < row["seen_fraction"] <= 1 and (row["spp"], row["rate"], row["latency_ms"]) == (16, 4.0, 250.0)
        # the pixels neither shown sample saw are among those the newest did not (all of them for the one frame shown)
        neither, unseen = row["unseen_by_both_fraction"], 1 - row["seen_fraction"]
        assert 0 <= neither <= unseen + 1e-9, row
        if method == motion.PIXEL:
            assert neither == pytest.approx(unseen), row
        assert (neither > 0) == (row["psnr_unseen_by_both"] is not None) and math.isfinite(row["psnr_both_filled"]), row
    assert _row(results, motion.RAW, 2.0)["sample_width"] == 48 and _row(results, motion.PIXEL, 1.0)["sample_width"] == 96


def test_denoised_and_accumulated_beats_todays_srssis(bench):
    _, results = bench
    raw, best = _row(results, motion.RAW, 2.0), _row(results, motion.ACCUMULATED, 2.0)
    assert best["psnr_mean"] > raw["psnr_mean"] + 0.5 and best["psnr_worst"] > raw["psnr_worst"], (raw, best)


def test_the_report_has_the_motion_table_and_its_grid(bench):
    out, results = bench
    report = (out / "report.md").read_text()
    assert "## Motion" in report and "srssis denoised + accumulated" in report
    grids = [r for r in results["images"] if r.get("table") == "motion"]
    assert grids and all((out / r["path"]).is_file() for r in grids)
