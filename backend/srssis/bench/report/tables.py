"""The report's sections after Table 1: Table 2 (outer filter), Tables 3–5, latency, the images and
the notes, and the header above them all. Each table is a `Section` over one list of the results;
SECTIONS is their order in report.md."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from srssis.bench.report.markdown import (MISSING, Row, Section, captioned_table, fmt, fmt_percent, fmt_resolution,
                                          fmt_scale, fmt_signed, group_by, is_missing, key_value_table, section, unique)
from srssis.bench.report.live_tables import FLICKER, LIVE_QUALITY, LIVE_STREAMS
from srssis.bench.report.motion_table import MOTION
from srssis.bench.report.scaleout_table import SCALEOUT
from srssis.bench.report.quality_table import QUALITY
from srssis.bench.rows import (ALBEDO_FOOTPRINT, ALBEDO_ONE_TAP, IRRADIANCE_STREAM, NATIVE_STREAM, SERVER_NATIVE,
                               SERVER_SAMPLE, AlbedoRow, BandwidthRow, ClientRow, ImageRow, LatencyRow, OuterRow, ServerRow)


def header_block(results: Mapping) -> str:
    settings = results.get("settings") or {}
    lines = ["# SRSSIS bench report"]
    if settings.get("quick"):
        lines.append("> Quick run: reduced resolution and sample counts; the numbers are indicative only.")
    lines += [key_value_table("Settings", settings), key_value_table("Machine", results.get("machine")),
              key_value_table("Versions", results.get("versions"))]
    return "\n\n".join(lines)


# ---------------------------------------------------------------------------------------------
# texture filtering: the client's albedo against the reference's


def albedo_parts(rows: list[AlbedoRow], results: Mapping) -> list[str]:
    header = ["Scene", "Pose", "Readout", "footprint taps", "one tap", "Δ", "SSIM taps", "SSIM one tap", "ceiling", "ref spp"]
    body = []
    for (scene, pose, readout), g in group_by(rows, ("scene", "pose", "readout")).items():
        taps = next((r for r in g if r.get("method") == ALBEDO_FOOTPRINT), {})
        one = next((r for r in g if r.get("method") == ALBEDO_ONE_TAP), {})
        delta = math.nan if is_missing(taps.get("psnr")) or is_missing(one.get("psnr")) else taps["psnr"] - one["psnr"]
        body.append([scene, pose, readout, fmt(taps.get("psnr"), 2), fmt(one.get("psnr"), 2), fmt_signed(delta, 2),
                     fmt(taps.get("ssim"), 3), fmt(one.get("ssim"), 3), fmt(taps.get("ceiling", one.get("ceiling")), 2),
                     fmt(taps.get("ref_spp", one.get("ref_spp")))])
    return captioned_table("PSNR (dB, 8-bit sRGB) of the client's albedo against the reference's, which the box filter "
                           "integrates over each pixel (Mitsuba's albedo AOV, two seeds): with the footprint taps (the "
                           "client's default) and with one hardware lookup per pixel (texture_taps 1); at pixel centres "
                           "(readBuffer) and as the final image shows it (4× MSAA resolved).", header, body, labels=3)


# ---------------------------------------------------------------------------------------------
# Table 2: the outer filter


def outer_parts(rows: list[OuterRow], results: Mapping) -> list[str]:
    header = ["Scene", "Config", "Move", "PSNR off", "PSNR on", "Δ", "seen off", "seen on", "unseen off", "unseen on",
              "seen fraction", "engaged fraction", "ceiling"]
    body = []
    for (scene, config, move), g in group_by(rows, ("scene", "config", "move")).items():
        off = next((r for r in g if not r.get("outer")), {})
        on = next((r for r in g if r.get("outer")), {})
        delta = math.nan if is_missing(on.get("psnr")) or is_missing(off.get("psnr")) else on["psnr"] - off["psnr"]
        seen = on.get("seen_fraction", off.get("seen_fraction"))
        ceiling = on.get("ceiling", off.get("ceiling"))
        body.append([scene, config, move, fmt(off.get("psnr"), 2), fmt(on.get("psnr"), 2), fmt_signed(delta, 2),
                     *[fmt(r.get(k), 2) for k in ("psnr_seen", "psnr_unseen") for r in (off, on)],
                     fmt_percent(seen), fmt_percent(on.get("engaged_fraction")), fmt(ceiling, 2)])
    return captioned_table("PSNR (dB) with the outer filter off and on; seen/unseen: the pixels the sample did / did not see.",
                           header, body, labels=3)


# ---------------------------------------------------------------------------------------------
# Table 3: client cost


def client_parts(rows: list[ClientRow], results: Mapping) -> list[str]:
    header = ["Scene", "Method", "Resolution", "ms / frame", "p90 ms", "ratio to srssis"]
    body = [[r.get("scene"), r.get("method"), fmt_resolution(r), fmt(r.get("ms_per_frame"), 3), fmt(r.get("ms_p90"), 3),
             fmt(r.get("ratio_to_srssis"), 2)] for g in group_by(rows, "scene").values() for r in g]
    return captioned_table("", header, body, labels=2)


# ---------------------------------------------------------------------------------------------
# Tables 4 and 5: bandwidth and server cost


def kbit(bytes_per_s: Any) -> float:
    return math.nan if is_missing(bytes_per_s) else float(bytes_per_s) * 8 / 1000


def ratio(row: Row | None, native: Row | None, field: str = "bytes_per_s", given: str = "ratio_to_native") -> float:
    """The row's own ratio to native where it carries one, else computed from the values."""
    if row is None:
        return math.nan
    if not is_missing(row.get(given)):
        return float(row[given])
    if native is None or is_missing(row.get(field)) or is_missing(native.get(field)) or not native[field]:
        return math.nan
    return float(row[field]) / float(native[field])


def interp_label(flag: Any) -> str:
    return "interp on" if flag else "interp off"


def bandwidth_parts(rows: list[BandwidthRow], results: Mapping) -> list[str]:
    body, natives_seen = [], set()
    for scene, g in group_by(rows, "scene").items():
        native = {bool(r.get("interpolation")): r for r in g if r.get("method") == NATIVE_STREAM}
        natives_seen |= set(native)
        reference = native.get(False) or next(iter(native.values()), None)
        natives = [fmt(kbit(native[f]["bytes_per_s"]) if f in native else math.nan, 1) for f in (False, True)]
        stream = {(r.get("scale"), bool(r.get("interpolation"))): r for r in g if r.get("method") == IRRADIANCE_STREAM}
        for scale in unique(s for s, _ in stream):
            off, on = stream.get((scale, False)), stream.get((scale, True))
            body.append([scene, fmt_scale(scale), fmt(kbit((off or {}).get("bytes_per_s")), 1), fmt(kbit((on or {}).get("bytes_per_s")), 1),
                         *natives, fmt(ratio(off, reference), 3), fmt(ratio(on, reference), 3)])
        if not stream:
            body.append([scene, MISSING, MISSING, MISSING, *natives, MISSING, MISSING])
    header = ["Scene", "Scale", "irradiance, interp off", "irradiance, interp on", "native", "native, interp on",
              "off ÷ native", "on ÷ native"]
    if True not in natives_seen:  # the native stream measured only without interpolation: drop that column
        header.pop(5)
        body = [r[:5] + r[6:] for r in body]
    return captioned_table("kbit/s of the irradiance stream per magnification beside the native pixel stream (H.264).",
                           header, body, labels=2)


def server_frame(row: ServerRow, native: ServerRow | None) -> str:
    if row is native:
        return "native"
    if is_missing(row.get("scale")):  # a probe at a fixed size
        return str(row.get("method"))
    scale = fmt_scale(row.get("scale"))
    return scale if row.get("method") == SERVER_SAMPLE else f"{row.get('method')} {scale}"


def server_parts(rows: list[ServerRow], results: Mapping) -> list[str]:
    header = ["Scene", "Frame", "Resolution", "spp", "ms / frame", "ratio to native"]
    body = []
    for scene, g in group_by(rows, "scene").items():
        native = next((r for r in g if r.get("method") == SERVER_NATIVE), None)
        ordered = ([native] if native else []) + [r for r in g if r is not native]
        for r in ordered:
            body.append([scene, server_frame(r, native), fmt_resolution(r), fmt(r.get("spp")), fmt(r.get("ms_per_frame"), 2),
                         fmt(ratio(r, native, "ms_per_frame"), 3)])
    return captioned_table("Server time per frame: the SRSSIS sample at each magnification against native-resolution radiance.",
                           header, body, labels=2)


# ---------------------------------------------------------------------------------------------
# latency


def latency_parts(rows: list[LatencyRow], results: Mapping) -> list[str]:
    header = ["Scene", "Scale", "Resolution", "n", "median ms", "p90 ms", "Δ ms", "render ms", "predicted Δ+render",
              "median − predicted"]
    body = []
    for r in rows:
        med, pred = r.get("median_ms"), r.get("predicted_ms")
        diff = math.nan if is_missing(med) or is_missing(pred) else float(med) - float(pred)
        body.append([r.get("scene"), fmt_scale(r.get("scale")), fmt_resolution(r), fmt(r.get("count")),
                     *[fmt(r.get(k), 1) for k in ("median_ms", "p90_ms", "delta_ms", "render_ms", "predicted_ms")],
                     fmt_signed(diff, 1)])
    return captioned_table("Measured latency against the prediction of eq. 13 (sampling interval Δ plus render time).",
                           header, body, labels=2)


# ---------------------------------------------------------------------------------------------
# images and notes


IMAGE_TABLES = {None: "Reconstruction (Table 1)", "outer": "Outer filter (Table 2)", "motion": "Motion (the live loop)",
                "live": "Reconstruction at the live spp (Table 1 at the live spp)"}


def image_label(row: ImageRow) -> str:
    parts = [row.get("scene"), None if is_missing(row.get("pose")) else f"pose {row['pose']}",
             None if is_missing(row.get("scale")) else fmt_scale(row["scale"])]
    return ", ".join(str(p) for p in parts if p is not None)


def images_parts(rows: list[ImageRow], results: Mapping) -> list[str]:
    parts = ["The reference, then each method; under each method, its FLIP error map (magma, 0–1)."]
    for table, group in group_by(rows, lambda r: r.get("table")).items():
        parts.append(f"### {IMAGE_TABLES.get(table, str(table))}")
        parts += [f"**{image_label(r)}**\n\n![{image_label(r)}]({Path(str(r['path'])).as_posix()})" for r in group]
    return parts


def notes_section(results: Mapping) -> str:
    notes = [str(n) for n in results.get("notes") or []]
    return section("Notes", "\n".join(f"- {n}" for n in notes) if notes else "No notes.")


SECTIONS = [
    QUALITY,
    LIVE_QUALITY,
    FLICKER,
    Section("Texture filtering — the client's albedo against the reference's", "albedo", albedo_parts),
    Section("Table 2 — outer filter", "outer", outer_parts),
    Section("Table 3 — client cost", "client", client_parts),
    Section("Table 4 — network bandwidth", "bandwidth", bandwidth_parts),
    Section("Table 5 — server cost", "server", server_parts),
    LIVE_STREAMS,
    Section("Latency", "latency", latency_parts),
    MOTION,
    SCALEOUT,
    Section("Images", "images", images_parts, keep=lambda r: r.get("path")),
]
