"""The bench's report writer on synthetic results: the files, Table 1's layout and numbers, the
bolding, "not measured" for what is missing, NaN → null in results.json, and the image grids."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from PIL import Image

from srssis.bench.report import (GRID_DPI, NOT_MEASURED, PANEL_INCHES, error_map, grid_size, image_grid,
                                 markdown_table, pivot, write_report)

NAN = float("nan")
NATIVE = "native pixel streaming"


def quality_row(scene, pose, scale, method, psnr, ssim=0.9, flip=0.1, corrected=None):
    return {"scene": scene, "pose": pose, "scale": scale, "method": method, "psnr": psnr,
            "psnr_corrected": psnr + 0.5 if corrected is None else corrected, "ssim": ssim, "flip": flip,
            "ceiling": 40.0, "sample_pixels": 100, "bytes_per_frame": 1000}


@pytest.fixture
def results():
    quality = [
        quality_row("room", 0, 2, "srssis", 31.8412, ssim=0.86081, flip=0.04449),
        quality_row("room", 0, 4, "srssis", 28.6749, ssim=0.80253, flip=0.07),
        quality_row("room", 0, 2, "bicubic radiance", 29.9215, ssim=0.915, flip=0.06),
        quality_row("room", 0, 4, "bicubic radiance", 29.1234, ssim=0.87, flip=0.08),  # beats srssis at ×4
        quality_row("room", 0, 1, "native pixel streaming", 35.5, ssim=0.97, flip=0.02, corrected=NAN),
        quality_row("hall", 1, 2, "srssis", NAN, ssim=0.5, flip=0.5),  # a failed measurement
        quality_row("hall", 1, 2, "bicubic radiance", 24.0),
        quality_row("hall", 1, 4, "srssis", 22.0),
        quality_row("hall", 1, 4, "bicubic radiance", 21.0),
    ]
    return {
        "settings": {"quick": True, "width": 64, "height": 48, "scales": [2, 4], "seed": 3, "sample_spp": 16, "codec": "h264"},
        "machine": {"cpu": "test cpu", "cores": 4, "memory_gb": 8.0, "gpu": None, "webgl_renderer": "SwiftShader"},
        "versions": {"srssis": "0.1.0", "python": "3.11"},
        "references": [{"scene": "room", "pose": 0, "width": 64, "height": 48, "spp": 4096, "ceiling": 41.237},
                       {"scene": "hall", "pose": 1, "width": 64, "height": 48, "spp": 2048, "ceiling": 37.5}],
        "quality": quality,
        "outer": [
            {"scene": "room", "move": "1 m lateral", "config": "equal FOV 60°, half resolution", "outer": False, "psnr": 20.99,
             "psnr_seen": 27.0, "psnr_unseen": 12.5, "seen_fraction": 0.8, "engaged_fraction": 0.0, "ceiling": 40.0},
            {"scene": "room", "move": "1 m lateral", "config": "equal FOV 60°, half resolution", "outer": True, "psnr": 25.54,
             "psnr_seen": 27.1, "psnr_unseen": 19.25, "seen_fraction": 0.8, "engaged_fraction": 0.15, "ceiling": 40.0},
        ],
        "bandwidth": [
            {"scene": "room", "method": "srssis irradiance", "scale": 2, "interpolation": False, "bytes_per_s": 250_000, "ratio_to_native": 0.5},
            {"scene": "room", "method": "srssis irradiance", "scale": 2, "interpolation": True, "bytes_per_s": 62_500, "ratio_to_native": 0.125},
            {"scene": "room", "method": "pixel streaming (native radiance)", "scale": 1, "interpolation": False, "bytes_per_s": 500_000,
             "ratio_to_native": 1.0},
        ],
        "server": [],  # measured nothing
        # "client" and "latency" are missing altogether
        "images": [{"scene": "room", "pose": 0, "scale": 4, "path": "grids/room_0_x4.png"},
                   {"scene": "room", "pose": 0, "scale": 2, "path": "grids/outer/lateral.png", "table": "outer"}],
        "notes": ["synthetic results for the report's test"],
    }


def table_rows(report: str, heading: str) -> list[list[str]]:
    """The cells of the first markdown table after `heading`."""
    text = report[report.index(heading):]
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return [rows[0]] + rows[2:]  # header, then the body without the alignment row


def section_text(report: str, title: str) -> str:
    start = report.index(f"## {title}")
    end = report.find("\n## ", start + 1)
    return report[start:end if end >= 0 else None]


def test_writes_all_files(tmp_path, results):
    report = write_report(results, tmp_path)
    assert report == tmp_path / "report.md"
    for name in ("report.md", "results.json", "plots/psnr_vs_scale.png", "plots/bandwidth_vs_scale.png"):
        assert (tmp_path / name).is_file(), name
    for plot in ("psnr_vs_scale.png", "bandwidth_vs_scale.png"):
        with Image.open(tmp_path / "plots" / plot) as im:
            assert im.format == "PNG" and im.width > 100 and im.height > 100


def test_table1_rows_columns_and_formatting(tmp_path, results):
    report = write_report(results, tmp_path).read_text()
    rows = table_rows(report, "### room, pose 0")
    assert rows[0] == ["Method", "×2", "×4"]
    by_method = {r[0]: r[1:] for r in rows[1:]}
    assert set(by_method) == {"srssis", "bicubic radiance", "native pixel streaming †"}
    assert by_method["srssis"][0] == "31.84 / 0.861 / 0.044"  # the ×2 column: best PSNR, bolded below
    assert by_method["srssis"][1] == "28.67 / 0.803 / 0.070"
    assert by_method["bicubic radiance"][0] == "29.92 / 0.915 / 0.060"
    # native pixel streaming, measured at ×1 only, is shown (and best) under every magnification
    assert by_method["native pixel streaming †"] == ["**35.50** / 0.970 / 0.020"] * 2
    assert "Reference: 64×48, 4096 spp; noise ceiling 41.24 dB" in report


def test_best_psnr_bolded_per_column(tmp_path, results):
    results["quality"] = [r for r in results["quality"] if r["method"] != "native pixel streaming"]
    report = write_report(results, tmp_path).read_text()
    by_method = {r[0]: r[1:] for r in table_rows(report, "### room, pose 0")[1:]}
    assert by_method["srssis"] == ["**31.84** / 0.861 / 0.044", "28.67 / 0.803 / 0.070"]
    assert by_method["bicubic radiance"] == ["29.92 / 0.915 / 0.060", "**29.12** / 0.870 / 0.080"]
    # a NaN PSNR is a dash, never the best; the other method is bolded
    hall = {r[0]: r[1:] for r in table_rows(report, "### hall, pose 1")[1:]}
    assert hall["srssis"][0] == "— / 0.500 / 0.500"
    assert hall["bicubic radiance"][0].startswith("**24.00**")
    # the noise-corrected table under it
    corrected = {r[0]: r[1:] for r in table_rows(report[report.index("### room, pose 0"):], "Noise-corrected PSNR")[1:]}
    assert corrected["srssis"] == ["**32.34**", "29.17"]
    assert corrected["bicubic radiance"] == ["30.42", "**29.62**"]


def test_summary_means_over_scenes(tmp_path, results):
    report = write_report(results, tmp_path).read_text()
    summary = {r[0]: r[1:] for r in table_rows(report, "### Mean over all scenes and poses")[1:]}
    # ×4: srssis (28.6749 + 22.0) / 2 = 25.34; bicubic (29.1234 + 21.0) / 2 = 25.06; native only in room
    assert summary["srssis"][1].startswith("25.34 /")
    assert summary["bicubic radiance"][1].startswith("25.06 /")
    assert summary["native pixel streaming †"][1].startswith("**35.50**")
    # ×2: the NaN is left out of srssis's mean
    assert summary["srssis"][0].startswith("31.84 /")


def test_other_tables(tmp_path, results):
    report = write_report(results, tmp_path).read_text()
    outer = table_rows(report, "## Table 2")
    assert outer[0][:6] == ["Scene", "Config", "Move", "PSNR off", "PSNR on", "Δ"]
    assert outer[1][:6] == ["room", "equal FOV 60°, half resolution", "1 m lateral", "20.99", "25.54", "+4.55"]
    assert outer[1][8:12] == ["12.50", "19.25", "80.0 %", "15.0 %"]
    bandwidth = table_rows(report, "## Table 4")
    assert bandwidth[1] == ["room", "×2", "2000.0", "500.0", "4000.0", "0.500", "0.125"]
    assert "![room, pose 0, ×4](grids/room_0_x4.png)" in report
    images = section_text(report, "Images")
    assert images.index("Outer filter (Table 2)") < images.index("![room, pose 0, ×2](grids/outer/lateral.png)")
    assert "![PSNR against magnification](plots/psnr_vs_scale.png)" in report
    assert "- synthetic results for the report's test" in report


def test_albedo_table_sets_the_footprint_taps_beside_one_tap(tmp_path, results):
    assert NOT_MEASURED in section_text(write_report(results, tmp_path).read_text(), "Texture filtering")
    row = {"scene": "room", "pose": "default", "width": 64, "height": 48, "ssim": 0.9, "mean_difference": 0.001,
           "ceiling": 50.0, "ref_spp": 4096}
    results["albedo"] = [{**row, "method": method, "readout": readout, "psnr": value}
                         for method, readout, value in [("footprint taps", "pixel centres (readBuffer)", 31.234),
                                                        ("one tap", "pixel centres (readBuffer)", 25.1),
                                                        ("footprint taps", "MSAA 4× (final image)", 37.5)]]
    rows = table_rows(write_report(results, tmp_path).read_text(), "## Texture filtering")
    assert rows[0][:6] == ["Scene", "Pose", "Readout", "footprint taps", "one tap", "Δ"]
    assert rows[1][:6] == ["room", "default", "pixel centres (readBuffer)", "31.23", "25.10", "+6.13"]
    assert rows[2][:6] == ["room", "default", "MSAA 4× (final image)", "37.50", "—", "—"]
    assert rows[1][8:] == ["50.00", "4096"]


def test_missing_sections_say_not_measured(tmp_path, results):
    report = write_report(results, tmp_path).read_text()
    for title in ("Table 3", "Table 5", "Latency"):
        assert NOT_MEASURED in section_text(report, title), title
    for title in ("Table 1", "Table 2", "Table 4"):
        assert NOT_MEASURED not in section_text(report, title), title


def test_the_scale_out_table_is_there_when_measured_and_absent_when_not(tmp_path, results):
    assert "Scale-out" not in write_report(results, tmp_path).read_text()  # not asked for: no section, no "not measured"
    results["scaleout"] = [
        {"kind": "overhead", "size": 150, "spp": 4, "in_process_ms": 195.9, "ray_ms": 221.6, "overhead_ms": 25.7,
         "transport_ms": 23.8, "transport_min_ms": 6.9},
        {"kind": "throughput", "sessions": 4, "size": 150, "spp": 4, "renderer": "2 Ray workers", "threads_per_worker": 1,
         "samples_per_s": 7.5, "per_session": [2.0, 1.7, 1.9, 1.9]},
        {"kind": "sketch", "size": 300, "spp": 16, "fps": 15.0, "device": "llvm_ad_rgb, 2 cores", "ms_per_sample": 2400.0,
         "sessions_per_worker": 1000 / 15 / 2400},
    ]
    text = section_text(write_report(results, tmp_path).read_text(), "Scale-out")
    assert "| 150² | 4 | 195.9 | 221.6 | +25.7 | 23.8 (6.9) |" in text
    assert "| 2 Ray workers | 1 | 7.5 | 2.0, 1.7, 1.9, 1.9 |" in text
    assert "| llvm_ad_rgb, 2 cores | 300² | 16 | 2400.0 | 15 | 0.03 |" in text and NOT_MEASURED not in text


def test_empty_results(tmp_path):
    report = write_report({}, tmp_path).read_text()
    for title in ("Table 1", "Table 2", "Table 3", "Table 4", "Table 5", "Latency", "Images"):
        assert NOT_MEASURED in section_text(report, title), title
    assert (tmp_path / "plots" / "psnr_vs_scale.png").is_file()
    assert json.loads((tmp_path / "results.json").read_text()) == {}


def test_results_json_round_trips_with_nan_as_null(tmp_path, results):
    results["settings"]["extra"] = [math.inf, np.float64(1.5), np.int64(7)]
    write_report(results, tmp_path)
    text = (tmp_path / "results.json").read_text()
    assert "NaN" not in text and "Infinity" not in text
    back = json.loads(text)
    hall = [r for r in back["quality"] if r["scene"] == "hall" and r["method"] == "srssis" and r["scale"] == 2][0]
    assert hall["psnr"] is None and hall["ssim"] == 0.5
    assert back["settings"]["extra"] == [None, 1.5, 7]
    assert back["references"] == results["references"]
    assert back["server"] == [] and "client" not in back
    assert text.startswith('{\n "settings"')  # indent=1


def test_float_scales_and_native_at_every_scale(tmp_path):
    quality = [quality_row("room", "a", s, m, p) for s in (2.0, 3.0) for m, p in (("srssis", 30.0 - s), (NATIVE, 33.0 + s))]
    report = write_report({"settings": {"scales": [2.0, 3.0]}, "quality": quality}, tmp_path).read_text()
    rows = table_rows(report, "### room, pose a")
    assert rows[0] == ["Method", "×2", "×3"]
    assert {r[0]: r[1][:9] for r in rows[1:]} == {"srssis": "28.00 / 0", NATIVE: "**35.00**"}  # no † mark
    assert "Reference: not recorded; noise ceiling 40.00 dB." in report


def test_pivot_and_markdown_table():
    rows = [{"m": "a", "s": 2, "v": 1}, {"m": "b", "s": 2, "v": 2}, {"m": "a", "s": 3, "v": 3}]
    index, columns, cells = pivot(rows, "m", "s")
    assert index == ["a", "b"] and columns == [2, 3] and cells["a", 3]["v"] == 3 and ("b", 3) not in cells
    assert markdown_table(["x", "y"], [[1, "p|q"]]).splitlines() == ["| x | y |", "|:---|---:|", "| 1 | p\\|q |"]


def test_error_map():
    rng = np.random.default_rng(0)
    ref = rng.random((24, 32, 3))
    magma, mean = error_map(ref, ref)
    assert magma.shape == (24, 32, 3) and magma.dtype == np.uint8
    assert mean == 0.0
    magma, mean = error_map(ref, np.clip(ref + 0.2, 0, 1))
    assert mean > 0.0 and magma.max() > 0
    with pytest.raises(ValueError):
        error_map(ref, ref[:10])


def grid_of(tmp_path, n: int, title: str = "") -> Image.Image:
    rng = np.random.default_rng(n)
    ref = rng.random((30, 40, 3))
    images = {f"method {i}": np.clip(ref + rng.normal(0, 0.05 * (i + 1), ref.shape), 0, 1) for i in range(n)}
    path = tmp_path / f"grid_{n}.png"
    image_grid(images, ref, path, title=title)
    im = Image.open(path)
    im.load()
    return im


def test_image_grid_layout(tmp_path):
    one, three = grid_of(tmp_path, 1), grid_of(tmp_path, 3)
    assert one.format == three.format == "PNG"
    panel = round(PANEL_INCHES * GRID_DPI)
    assert one.width == 2 * panel and three.width == 4 * panel  # the reference plus one panel per method
    assert one.height == three.height
    w, h = grid_size(3, 30, 40)
    assert three.size == (round(w * GRID_DPI), round(h * GRID_DPI))
    assert grid_of(tmp_path, 2, title="a title").height > one.height  # room for the title
    # the top row shows the images themselves, the bottom row the magma maps (dark, reddish)
    arr = np.asarray(three.convert("RGB"), np.float64)
    bottom = arr[int(0.75 * arr.shape[0]), panel + panel // 2]
    assert bottom[0] >= bottom[1]
