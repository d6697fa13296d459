"""Table 1 of the report, reconstruction quality: per scene and pose, the methods down and the
magnifications across (PSNR / SSIM / FLIP, then noise-corrected PSNR), the view's reference, and
the mean over all views."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from srssis.bench.report.markdown import (Row, Section, best_of, bold, finite_mean, fmt, fmt_resolution, fmt_scale,
                                          group_by, is_missing, pivot, pivot_table, rows_of, unique)
from srssis.bench.rows import QualityRow, ReferenceRow

BROADCAST_MARK = "†"



def quality_scales(results: Mapping, rows: list[QualityRow]) -> list[Any]:
    """The magnification columns: those measured, in the settings' order, then any others sorted.
    ×1 (native) is a column only when nothing else was measured."""
    measured = unique(r.get("scale") for r in rows if not is_missing(r.get("scale")))
    above = [s for s in measured if float(s) != 1]
    if not above:
        return measured
    order = [s for s in (results.get("settings") or {}).get("scales") or [] if s in above]
    return order + sorted(s for s in above if s not in order)


def quality_cells(rows: list[QualityRow], scales: list[Any]) -> tuple[list[str], dict[tuple[str, Any], QualityRow], set[str]]:
    """One scene/pose's rows → (methods, {(method, scale): row}, methods shown from ×1). A method
    measured at ×1 but not at a magnification (native pixel streaming does not depend on it) is
    shown with its ×1 value in that column."""
    methods, _, cells = pivot(rows, "method", "scale")
    broadcast: set[str] = set()
    for m in methods:
        native = next((cells[m, s] for s in (1, 1.0) if (m, s) in cells), None)
        for s in scales:
            if (m, s) not in cells and native is not None:
                cells[m, s] = native
                broadcast.add(m)
    return methods, cells, broadcast


def method_label(method: str, broadcast: set[str]) -> str:
    return f"{method} {BROADCAST_MARK}" if method in broadcast else method


def bolded_psnr(row: Row, best: float, key: str = "psnr") -> str:
    """The row's PSNR (2 decimals), bold where it is its column's best."""
    p = row.get(key)
    text = fmt(p, 2)
    return bold(text) if not is_missing(p) and not is_missing(best) and float(p) >= best else text


def psnr_ssim_flip(row: Row, best: float) -> str:
    return f"{bolded_psnr(row, best)} / {fmt(row.get('ssim'), 3)} / {fmt(row.get('flip'), 3)}"


def column_best(methods: list[str], scales: list[Any], cells: dict, key: str) -> dict[Any, float]:
    return {s: best_of(cells[m, s].get(key) for m in methods if (m, s) in cells) for s in scales}


def scaled_table(methods: list[str], scales: list[Any], cells: dict, broadcast: set[str],
                 cell: Callable[[Row, float], str], key: str) -> str:
    """Methods down, magnifications across; cell(row, best value of `key` in its column)."""
    best = column_best(methods, scales, cells, key)
    return pivot_table(methods, scales, cells, lambda row, s: cell(row, best[s]), corner="Method",
                       index_label=lambda m: method_label(m, broadcast), column_label=fmt_scale)


def reference_line(results: Mapping, scene: Any, pose: Any, rows: list[QualityRow]) -> str:
    refs: list[ReferenceRow] = rows_of(results, "references")
    ref = next((r for r in refs if r.get("scene") == scene and r.get("pose") == pose), None)
    if ref is None:
        ceiling = finite_mean(r.get("ceiling") for r in rows)
        return f"Reference: not recorded; noise ceiling {fmt(ceiling, 2)} dB."
    return (f"Reference: {fmt_resolution(ref)}, {fmt(ref.get('spp'))} spp; "
            f"noise ceiling {fmt(ref.get('ceiling'), 2)} dB (PSNR between two independently seeded references, +3 dB for their mean)."
            + (" The reference's noise margin was not met." if ref.get("margin_met") is False else ""))


def broadcast_note(broadcast: set[str]) -> str:
    if not broadcast:
        return ""
    return f"{BROADCAST_MARK} measured once at native resolution (×1); the same value is shown under every magnification."


def quality_group(results: Mapping, scene: Any, pose: Any, rows: list[QualityRow], scales: list[Any]) -> str:
    methods, cells, broadcast = quality_cells(rows, scales)
    return "\n\n".join(filter(None, [
        f"### {scene}" + ("" if is_missing(pose) else f", pose {pose}"),
        "PSNR (dB) / SSIM / FLIP; best PSNR per magnification in bold.",
        scaled_table(methods, scales, cells, broadcast, psnr_ssim_flip, "psnr"),
        reference_line(results, scene, pose, rows),
        "Noise-corrected PSNR (dB):",
        scaled_table(methods, scales, cells, broadcast, lambda r, b: bolded_psnr(r, b, "psnr_corrected"), "psnr_corrected"),
        broadcast_note(broadcast),
    ]))


def mean_quality(groups: dict[Any, list[QualityRow]], scales: list[Any]) -> tuple[list[str], dict[tuple[str, Any], dict], set[str]]:
    """Mean PSNR / corrected PSNR / SSIM / FLIP per method and scale over all scenes and poses."""
    collected: dict[tuple[str, Any], list[QualityRow]] = {}
    methods: list[str] = []
    broadcast: set[str] = set()
    for rows in groups.values():
        ms, cells, bc = quality_cells(rows, scales)
        methods += [m for m in ms if m not in methods]
        broadcast |= bc
        for (m, s), row in cells.items():
            if s in scales:
                collected.setdefault((m, s), []).append(row)
    fields = ("psnr", "psnr_corrected", "ssim", "flip")
    means = {k: {f: finite_mean(r.get(f) for r in rs) for f in fields} for k, rs in collected.items()}
    return methods, means, broadcast


def quality_summary(groups: dict[Any, list[QualityRow]], scales: list[Any]) -> str:
    methods, means, broadcast = mean_quality(groups, scales)
    return "\n\n".join(filter(None, [
        "### Mean over all scenes and poses",
        "Mean PSNR (dB) / SSIM / FLIP; best PSNR per magnification in bold.",
        scaled_table(methods, scales, means, broadcast, psnr_ssim_flip, "psnr"),
        broadcast_note(broadcast),
    ]))


def quality_parts(rows: list[QualityRow], results: Mapping) -> list[str]:
    scales = quality_scales(results, rows)
    groups = group_by(rows, ("scene", "pose"))
    parts = [quality_group(results, scene, pose, g, scales) for (scene, pose), g in groups.items()]
    return [*parts, quality_summary(groups, scales)]


QUALITY = Section("Table 1 — reconstruction quality", "quality", quality_parts)
