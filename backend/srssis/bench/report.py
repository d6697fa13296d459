"""The bench's report: `report.md` laid out like the paper's Tables 1–5 (every method side by side),
`results.json` (the raw measurements), two plots, and the Fig. 9-like image grids.

Nothing here measures anything or holds a number of its own: every figure in the report comes
from the `results` dict that `srssis bench` fills. Any section may be empty or missing; the report
then says "not measured" for it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

NOT_MEASURED = "not measured"
MISSING = "—"  # a cell whose value is absent or NaN
IRRADIANCE_STREAM = "srssis irradiance"
NATIVE_STREAM = "pixel streaming (native radiance)"
SERVER_SAMPLE = "srssis sample"
SERVER_NATIVE = "native radiance"
BROADCAST_MARK = "†"

GRID_DPI = 100
PANEL_INCHES = 2.6  # width of one grid panel
CAPTION_INCHES = 0.42  # the caption band above each panel
TITLE_INCHES = 0.35
GAP_INCHES = 0.06  # between neighbouring panels

Row = dict[str, Any]
Key = str | Sequence[str] | Callable[[Row], Any]


# ---------------------------------------------------------------------------------------------
# formatting and the generic table builder


def is_missing(value: Any) -> bool:
    return value is None or (isinstance(value, float | np.floating) and math.isnan(value))


def fmt(value: Any, digits: int | None = None) -> str:
    """A number with `digits` decimals (without: an int as it is, a float shortest); — for
    absent/NaN, ∞ for infinities, yes/no for flags, anything else as text."""
    if is_missing(value):
        return MISSING
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, int | np.integer | float | np.floating):
        if math.isinf(value):
            return "∞" if value > 0 else "−∞"
        if digits is not None:
            return f"{float(value):.{digits}f}"
        return str(int(value)) if isinstance(value, int | np.integer) else f"{float(value):g}"
    return str(value)


def fmt_percent(value: Any) -> str:
    return MISSING if is_missing(value) else f"{100 * float(value):.1f} %"


def fmt_scale(scale: Any) -> str:
    if is_missing(scale):
        return MISSING
    s = float(scale)
    return f"×{int(s)}" if s.is_integer() else f"×{s:g}"


def fmt_resolution(row: Row) -> str:
    w, h = row.get("width"), row.get("height")
    return MISSING if is_missing(w) or is_missing(h) else f"{w}×{h}"


def bold(text: str) -> str:
    return f"**{text}**" if text != MISSING else text


def markdown_table(header: Sequence[str], body: Iterable[Sequence[Any]], labels: int = 1) -> str:
    """A GitHub markdown table; the first `labels` columns left-aligned, the rest right-aligned."""
    clean = lambda cell: str(cell).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    lines = ["| " + " | ".join(clean(h) for h in header) + " |",
             "|" + "|".join([":---"] * labels + ["---:"] * (len(header) - labels)) + "|"]
    lines += ["| " + " | ".join(clean(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def key_of(row: Row, key: Key) -> Any:
    if callable(key):
        return key(row)
    if isinstance(key, str):
        return row.get(key)
    return tuple(row.get(k) for k in key)


def unique(values: Iterable[Any]) -> list[Any]:
    """The distinct values in first-seen order."""
    seen: list[Any] = []
    for v in values:
        if v not in seen:
            seen.append(v)
    return seen


def group_by(rows: Iterable[Row], key: Key) -> dict[Any, list[Row]]:
    """Rows grouped by key, groups in first-seen order."""
    groups: dict[Any, list[Row]] = {}
    for row in rows:
        groups.setdefault(key_of(row, key), []).append(row)
    return groups


def pivot(rows: Iterable[Row], index: Key, columns: Key) -> tuple[list[Any], list[Any], dict[tuple[Any, Any], Row]]:
    """Rows → (index labels, column labels, {(index, column): row}); the last row of a cell wins."""
    rows = list(rows)
    cells = {(key_of(r, index), key_of(r, columns)): r for r in rows}
    return unique(key_of(r, index) for r in rows), unique(key_of(r, columns) for r in rows), cells


def pivot_table(index: Sequence[Any], columns: Sequence[Any], cells: dict[tuple[Any, Any], Any],
                cell: Callable[[Any, Any], str], *, corner: str = "", index_label: Callable[[Any], str] = str,
                column_label: Callable[[Any], str] = str) -> str:
    """A pivot (see `pivot`) as a markdown table: each present cell through cell(value, column),
    an absent one a dash."""
    header = [corner] + [column_label(c) for c in columns]
    body = [[index_label(i)] + [cell(cells[i, c], c) if (i, c) in cells else MISSING for c in columns] for i in index]
    return markdown_table(header, body)


def section(title: str, *parts: str) -> str:
    return "\n\n".join([f"## {title}", *(p for p in parts if p)])


def rows_of(results: dict, name: str) -> list[Row]:
    return [r for r in (results.get(name) or []) if isinstance(r, dict)]


def finite_mean(values: Iterable[Any]) -> float:
    vals = [float(v) for v in values if not is_missing(v)]
    return float(np.mean(vals)) if vals else math.nan


def best_of(values: Iterable[Any]) -> float:
    vals = [float(v) for v in values if not is_missing(v)]
    return max(vals) if vals else math.nan


# ---------------------------------------------------------------------------------------------
# header


def key_value_table(title: str, values: dict | None) -> str:
    if not values:
        return f"{title}: not recorded"
    shown = lambda v: ", ".join(fmt(x) for x in v) if isinstance(v, list | tuple) else fmt(v)  # noqa: E731
    return markdown_table([title, ""], [[k, shown(v)] for k, v in values.items()], labels=2)


def header_block(results: dict) -> str:
    settings = results.get("settings") or {}
    lines = ["# SRSSIS bench report"]
    if settings.get("quick"):
        lines.append("> Quick run: reduced resolution and sample counts; the numbers are indicative only.")
    lines += [key_value_table("Settings", settings), key_value_table("Machine", results.get("machine")),
              key_value_table("Versions", results.get("versions"))]
    return "\n\n".join(lines)


# ---------------------------------------------------------------------------------------------
# Table 1: reconstruction quality


def quality_scales(results: dict, rows: list[Row]) -> list[Any]:
    """The magnification columns: those measured, in the settings' order, then any others sorted.
    ×1 (native) is a column only when nothing else was measured."""
    measured = unique(r.get("scale") for r in rows if not is_missing(r.get("scale")))
    above = [s for s in measured if float(s) != 1]
    if not above:
        return measured
    order = [s for s in (results.get("settings") or {}).get("scales") or [] if s in above]
    return order + sorted(s for s in above if s not in order)


def quality_cells(rows: list[Row], scales: list[Any]) -> tuple[list[str], dict[tuple[str, Any], Row], set[str]]:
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


def reference_line(results: dict, scene: Any, pose: Any, rows: list[Row]) -> str:
    ref = next((r for r in rows_of(results, "references") if r.get("scene") == scene and r.get("pose") == pose), None)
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


def quality_group(results: dict, scene: Any, pose: Any, rows: list[Row], scales: list[Any]) -> str:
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


def mean_quality(groups: dict[Any, list[Row]], scales: list[Any]) -> tuple[list[str], dict[tuple[str, Any], Row], set[str]]:
    """Mean PSNR / corrected PSNR / SSIM / FLIP per method and scale over all scenes and poses."""
    collected: dict[tuple[str, Any], list[Row]] = {}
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


def quality_summary(groups: dict[Any, list[Row]], scales: list[Any]) -> str:
    methods, means, broadcast = mean_quality(groups, scales)
    return "\n\n".join(filter(None, [
        "### Mean over all scenes and poses",
        "Mean PSNR (dB) / SSIM / FLIP; best PSNR per magnification in bold.",
        scaled_table(methods, scales, means, broadcast, psnr_ssim_flip, "psnr"),
        broadcast_note(broadcast),
    ]))


def quality_section(results: dict) -> str:
    title = "Table 1 — reconstruction quality"
    rows = rows_of(results, "quality")
    if not rows:
        return section(title, NOT_MEASURED)
    scales = quality_scales(results, rows)
    groups = group_by(rows, ("scene", "pose"))
    parts = [quality_group(results, scene, pose, g, scales) for (scene, pose), g in groups.items()]
    return section(title, *parts, quality_summary(groups, scales))


# ---------------------------------------------------------------------------------------------
# Table 2: the outer filter


def outer_section(results: dict) -> str:
    title = "Table 2 — outer filter"
    rows = rows_of(results, "outer")
    if not rows:
        return section(title, NOT_MEASURED)
    header = ["Scene", "Config", "Move", "PSNR off", "PSNR on", "Δ", "seen off", "seen on", "unseen off", "unseen on",
              "seen fraction", "engaged fraction", "ceiling"]
    body = []
    for (scene, config, move), g in group_by(rows, ("scene", "config", "move")).items():
        off = next((r for r in g if not r.get("outer")), {})
        on = next((r for r in g if r.get("outer")), {})
        delta = math.nan if is_missing(on.get("psnr")) or is_missing(off.get("psnr")) else on["psnr"] - off["psnr"]
        seen = on.get("seen_fraction", off.get("seen_fraction"))
        ceiling = on.get("ceiling", off.get("ceiling"))
        body.append([scene, config, move, fmt(off.get("psnr"), 2), fmt(on.get("psnr"), 2),
                     MISSING if is_missing(delta) else f"{delta:+.2f}",
                     *[fmt(r.get(k), 2) for k in ("psnr_seen", "psnr_unseen") for r in (off, on)],
                     fmt_percent(seen), fmt_percent(on.get("engaged_fraction")), fmt(ceiling, 2)])
    return section(title, "PSNR (dB) with the outer filter off and on; seen/unseen: the pixels the sample did / did not see.",
                   markdown_table(header, body, labels=3))


# ---------------------------------------------------------------------------------------------
# Tables 3–5 and latency


def client_section(results: dict) -> str:
    title = "Table 3 — client cost"
    rows = rows_of(results, "client")
    if not rows:
        return section(title, NOT_MEASURED)
    header = ["Scene", "Method", "Resolution", "ms / frame", "p90 ms", "ratio to srssis"]
    body = [[r.get("scene"), r.get("method"), fmt_resolution(r), fmt(r.get("ms_per_frame"), 3), fmt(r.get("ms_p90"), 3),
             fmt(r.get("ratio_to_srssis"), 2)] for g in group_by(rows, "scene").values() for r in g]
    return section(title, markdown_table(header, body, labels=2))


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


def bandwidth_section(results: dict) -> str:
    title = "Table 4 — network bandwidth"
    rows = rows_of(results, "bandwidth")
    if not rows:
        return section(title, NOT_MEASURED)
    body, natives_seen = [], set()
    for scene, g in group_by(rows, "scene").items():
        native = {bool(r.get("interpolation")): r for r in g if r.get("method") == NATIVE_STREAM}
        natives_seen |= set(native)
        reference = native.get(False) or next(iter(native.values()), None)
        stream = {(r.get("scale"), bool(r.get("interpolation"))): r for r in g if r.get("method") == IRRADIANCE_STREAM}
        for scale in unique(s for s, _ in stream):
            off, on = stream.get((scale, False)), stream.get((scale, True))
            body.append([scene, fmt_scale(scale), fmt(kbit((off or {}).get("bytes_per_s")), 1), fmt(kbit((on or {}).get("bytes_per_s")), 1),
                         *[fmt(kbit(native[f]["bytes_per_s"]) if f in native else math.nan, 1) for f in (False, True)],
                         fmt(ratio(off, reference), 3), fmt(ratio(on, reference), 3)])
        if not stream:
            body.append([scene, MISSING, MISSING, MISSING, *[fmt(kbit(native[f]["bytes_per_s"]) if f in native else math.nan, 1)
                                                              for f in (False, True)], MISSING, MISSING])
    header = ["Scene", "Scale", "irradiance, interp off", "irradiance, interp on", "native", "native, interp on",
              "off ÷ native", "on ÷ native"]
    if True not in natives_seen:  # the native stream measured only without interpolation: drop that column
        header.pop(5)
        body = [r[:5] + r[6:] for r in body]
    return section(title, "kbit/s of the irradiance stream per magnification beside the native pixel stream (H.264).",
                   markdown_table(header, body, labels=2))


def server_frame(row: Row, native: Row | None) -> str:
    if row is native:
        return "native"
    scale = fmt_scale(row.get("scale"))
    return scale if row.get("method") == SERVER_SAMPLE else f"{row.get('method')} {scale}"


def server_section(results: dict) -> str:
    title = "Table 5 — server cost"
    rows = rows_of(results, "server")
    if not rows:
        return section(title, NOT_MEASURED)
    header = ["Scene", "Frame", "Resolution", "spp", "ms / frame", "ratio to native"]
    body = []
    for scene, g in group_by(rows, "scene").items():
        native = next((r for r in g if r.get("method") == SERVER_NATIVE), None)
        ordered = ([native] if native else []) + [r for r in g if r is not native]
        for r in ordered:
            body.append([scene, server_frame(r, native), fmt_resolution(r), fmt(r.get("spp")), fmt(r.get("ms_per_frame"), 2),
                         fmt(ratio(r, native, "ms_per_frame"), 3)])
    return section(title, "Server time per frame: the SRSSIS sample at each magnification against native-resolution radiance.",
                   markdown_table(header, body, labels=2))


def latency_section(results: dict) -> str:
    title = "Latency"
    rows = rows_of(results, "latency")
    if not rows:
        return section(title, NOT_MEASURED)
    header = ["Scene", "Scale", "Resolution", "n", "median ms", "p90 ms", "Δ ms", "render ms", "predicted Δ+render",
              "median − predicted"]
    body = []
    for r in rows:
        med, pred = r.get("median_ms"), r.get("predicted_ms")
        diff = math.nan if is_missing(med) or is_missing(pred) else float(med) - float(pred)
        body.append([r.get("scene"), fmt_scale(r.get("scale")), fmt_resolution(r), fmt(r.get("count")),
                     *[fmt(r.get(k), 1) for k in ("median_ms", "p90_ms", "delta_ms", "render_ms", "predicted_ms")],
                     MISSING if is_missing(diff) else f"{diff:+.1f}"])
    return section(title, "Measured latency against the prediction of eq. 13 (sampling interval Δ plus render time).",
                   markdown_table(header, body, labels=2))


# ---------------------------------------------------------------------------------------------
# images, plots, notes


IMAGE_TABLES = {None: "Reconstruction (Table 1)", "outer": "Outer filter (Table 2)"}


def image_label(row: Row) -> str:
    parts = [row.get("scene"), None if is_missing(row.get("pose")) else f"pose {row['pose']}",
             None if is_missing(row.get("scale")) else fmt_scale(row["scale"])]
    return ", ".join(str(p) for p in parts if p is not None)


def images_section(results: dict) -> str:
    title = "Images"
    rows = [r for r in rows_of(results, "images") if r.get("path")]
    if not rows:
        return section(title, NOT_MEASURED)
    parts = ["The reference, then each method; under each method, its FLIP error map (magma, 0–1)."]
    for table, group in group_by(rows, lambda r: r.get("table")).items():
        parts.append(f"### {IMAGE_TABLES.get(table, str(table))}")
        parts += [f"**{image_label(r)}**\n\n![{image_label(r)}]({Path(str(r['path'])).as_posix()})" for r in group]
    return section(title, *parts)


def plots_section(results: dict, plots: dict[str, Path], out: Path) -> str:
    captions = {"psnr": ("PSNR against magnification", "quality"), "bandwidth": ("Bandwidth against magnification", "bandwidth")}
    parts = []
    for name, path in plots.items():
        caption, source = captions[name]
        rel = path.relative_to(out).as_posix()
        parts.append(f"**{caption}**: {NOT_MEASURED}" if not rows_of(results, source) else f"**{caption}**\n\n![{caption}]({rel})")
    return section("Plots", *parts)


def notes_section(results: dict) -> str:
    notes = [str(n) for n in results.get("notes") or []]
    return section("Notes", "\n".join(f"- {n}" for n in notes) if notes else "No notes.")


def new_figure(n_panels: int, panel: tuple[float, float] = (4.0, 3.2)):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = max(1, min(n_panels, 3))
    rows = max(1, math.ceil(n_panels / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(panel[0] * cols, panel[1] * rows), dpi=GRID_DPI, squeeze=False)
    for ax in axes.flat[n_panels:]:
        ax.set_visible(False)
    return plt, fig, list(axes.flat)


def save_figure(plt, fig, path: Path, axes: list) -> None:
    handles, labels = {}, []
    for ax in axes:
        for h, l in zip(*ax.get_legend_handles_labels()):
            if l not in handles:
                handles[l] = h
                labels.append(l)
    bottom = 0.0
    if handles:  # one legend under the subplots, the figure grown to hold it
        width, height = fig.get_size_inches()
        ncol = max(1, min(len(labels), int(width // 2.0)))
        legend_h = 0.22 * math.ceil(len(labels) / ncol) + 0.15
        fig.set_size_inches(width, height + legend_h)
        bottom = legend_h / (height + legend_h)
        fig.legend([handles[l] for l in labels], labels, loc="lower center", ncol=ncol, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, bottom, 1, 1))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def empty_plot(path: Path, title: str) -> Path:
    plt, fig, axes = new_figure(1)
    axes[0].text(0.5, 0.5, NOT_MEASURED, ha="center", va="center", transform=axes[0].transAxes)
    axes[0].set_title(title)
    axes[0].set_axis_off()
    save_figure(plt, fig, path, [])
    return path


def scale_axis(ax, scales: list[Any]) -> None:
    ax.set_xticks([float(s) for s in scales], [fmt_scale(s) for s in scales])
    ax.set_xlabel("magnification")
    ax.grid(alpha=0.3)


def psnr_plot(results: dict, path: Path) -> Path:
    """One subplot per scene: mean PSNR over poses against magnification, a line per method, the
    references' noise ceiling dashed; a method measured only at ×1 is a horizontal dash-dot line."""
    rows = rows_of(results, "quality")
    if not rows:
        return empty_plot(path, "PSNR against magnification")
    scales = quality_scales(results, rows)
    scenes = group_by(rows, "scene")
    plt, fig, axes = new_figure(len(scenes))
    for ax, (scene, g) in zip(axes, scenes.items()):
        by_method = group_by(g, "method")
        for method, mrows in by_method.items():
            by_scale = group_by(mrows, "scale")
            xs = [s for s in scales if s in by_scale]
            if xs:
                ax.plot([float(s) for s in xs], [finite_mean(r.get("psnr") for r in by_scale[s]) for s in xs], marker="o", label=method)
            elif mrows:
                ax.axhline(finite_mean(r.get("psnr") for r in mrows), linestyle="-.", color="0.35", label=f"{method} (×1)")
        refs = [r.get("ceiling") for r in rows_of(results, "references") if r.get("scene") == scene]
        ceiling = finite_mean(refs if refs else [r.get("ceiling") for r in g])
        if not is_missing(ceiling) and math.isfinite(ceiling):
            ax.axhline(ceiling, linestyle="--", color="k", linewidth=1, label="reference noise ceiling")
        scale_axis(ax, scales)
        ax.set_ylabel("PSNR (dB)")
        ax.set_title(str(scene))
    save_figure(plt, fig, path, axes)
    return path


def bandwidth_plot(results: dict, path: Path) -> Path:
    """One subplot per scene: kbit/s of the irradiance stream (interpolation off and on) against
    magnification, the native pixel stream as horizontal lines; log y."""
    rows = rows_of(results, "bandwidth")
    if not rows:
        return empty_plot(path, "Bandwidth against magnification")
    scenes = group_by(rows, "scene")
    plt, fig, axes = new_figure(len(scenes))
    for ax, (scene, g) in zip(axes, scenes.items()):
        stream = [r for r in g if r.get("method") == IRRADIANCE_STREAM and not is_missing(r.get("scale"))]
        scales = sorted(unique(r["scale"] for r in stream), key=float)
        for flag, g2 in group_by(stream, lambda r: bool(r.get("interpolation"))).items():
            by_scale = {r["scale"]: r for r in g2}
            xs = [s for s in scales if s in by_scale]
            ax.plot([float(s) for s in xs], [kbit(by_scale[s].get("bytes_per_s")) for s in xs], marker="o",
                    label=f"irradiance, {interp_label(flag)}")
        for r in g:
            if r.get("method") == NATIVE_STREAM and not is_missing(r.get("bytes_per_s")):
                flag = bool(r.get("interpolation"))
                ax.axhline(kbit(r["bytes_per_s"]), color="k", linestyle=":" if flag else "-", linewidth=1,
                           label=f"native pixel stream, {interp_label(flag)}")
        ax.set_yscale("log")
        if scales:
            scale_axis(ax, scales)
        ax.set_ylabel("kbit/s")
        ax.set_title(str(scene))
    save_figure(plt, fig, path, axes)
    return path


# ---------------------------------------------------------------------------------------------
# results.json


def json_safe(value: Any) -> Any:
    """Plain JSON values: NaN/inf → None, numpy scalars and arrays → Python, paths → text."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, Path):
        return str(value)
    return value


def results_json(results: dict) -> str:
    return json.dumps(json_safe(results), indent=1, allow_nan=False)


# ---------------------------------------------------------------------------------------------
# the report


def report_markdown(results: dict, plots: dict[str, Path], out: Path) -> str:
    parts = [header_block(results), quality_section(results), outer_section(results), client_section(results),
             bandwidth_section(results), server_section(results), latency_section(results), images_section(results),
             plots_section(results, plots, out), notes_section(results)]
    return "\n\n".join(parts) + "\n"


def write_report(results: dict, out: Path) -> Path:
    """Write out/report.md, out/results.json and out/plots/*.png; returns the report's path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(results_json(results) + "\n")
    plots = {"psnr": psnr_plot(results, out / "plots" / "psnr_vs_scale.png"),
             "bandwidth": bandwidth_plot(results, out / "plots" / "bandwidth_vs_scale.png")}
    report = out / "report.md"
    report.write_text(report_markdown(results, plots, out))
    return report


# ---------------------------------------------------------------------------------------------
# Fig. 9-like image grids


def as_display(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image, np.float32)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"expected an HxWx3 image, not {image.shape}")
    return np.clip(image, 0.0, 1.0)


def error_map(reference: np.ndarray, image: np.ndarray, flip: tuple[float, np.ndarray] | None = None) -> tuple[np.ndarray, float]:
    """LDR FLIP of a display-referred image against the reference: (magma map as uint8 HxWx3, mean).
    `flip`: the (mean, map) of srssis.bench.metrics.flip when it was already computed."""
    from matplotlib import colormaps

    from srssis.bench.metrics import flip as flip_of

    ref, test = as_display(reference), as_display(image)
    if ref.shape != test.shape:
        raise ValueError(f"images differ in shape: {ref.shape} vs {test.shape}")
    mean, values = flip if flip is not None else flip_of(ref, test)
    magma = colormaps["magma"](np.clip(np.asarray(values, np.float64).reshape(ref.shape[:2]), 0, 1))[..., :3]
    return (magma * 255 + 0.5).astype(np.uint8), float(mean)


def grid_size(n_methods: int, height: int, width: int, title: str = "") -> tuple[float, float]:
    """The grid's figure size in inches: (1 + n) panels across, two rows of panel plus caption."""
    panel_h = (PANEL_INCHES - GAP_INCHES) * height / width
    return PANEL_INCHES * (n_methods + 1), 2 * (panel_h + CAPTION_INCHES) + (TITLE_INCHES if title else 0.0)


def image_grid(images: dict[str, np.ndarray], reference: np.ndarray, path: Path, title: str = "",
               flips: dict[str, tuple[float, np.ndarray]] | None = None) -> None:
    """A Fig. 9-like grid PNG: the reference then each method across the top, each method's FLIP
    error map under it, captioned with its name, PSNR and mean FLIP; a FLIP colour bar under the
    reference. Images are display-referred floats in [0, 1], HxWx3, row 0 at the top. `flips`:
    each method's (mean, map) from srssis.bench.metrics.flip, where the caller already has them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import cm, colors

    from srssis.bench.metrics import psnr

    ref = as_display(reference)
    h, w = ref.shape[:2]
    fig_w, fig_h = grid_size(len(images), h, w, title)
    panel_h = (PANEL_INCHES - GAP_INCHES) * h / w
    fig = plt.figure(figsize=(fig_w, fig_h), dpi=GRID_DPI)
    top = fig_h - (TITLE_INCHES if title else 0.0)
    if title:
        fig.text(0.5, 1 - 0.5 * TITLE_INCHES / fig_h, title, ha="center", va="center", fontsize=10, weight="bold")

    def box(col: int, row: int, caption: str, height: float = 1.0, width: float = 1.0):
        """The axes of grid cell (col, row), `height` and `width` of it centred, the caption above
        the cell."""
        y = top - (row + 1) * (panel_h + CAPTION_INCHES)
        inner_w = (PANEL_INCHES - GAP_INCHES) * width
        x = col * PANEL_INCHES + (PANEL_INCHES - inner_w) / 2
        ax = fig.add_axes((x / fig_w, (y + panel_h * (1 - height) / 2) / fig_h, inner_w / fig_w, panel_h * height / fig_h))
        fig.text((col + 0.5) * PANEL_INCHES / fig_w, (y + panel_h + 0.5 * CAPTION_INCHES) / fig_h, caption,
                 ha="center", va="center", fontsize=8, linespacing=1.2)
        return ax

    def picture(col: int, row: int, image: np.ndarray, caption: str) -> None:
        ax = box(col, row, caption)
        ax.imshow(image, interpolation="antialiased")
        ax.set_axis_off()

    picture(0, 0, ref, "reference")
    bar = box(0, 1, "FLIP error", height=min(0.12, 0.15 / panel_h), width=0.75)
    fig.colorbar(cm.ScalarMappable(norm=colors.Normalize(0, 1), cmap="magma"), cax=bar, orientation="horizontal")
    bar.tick_params(labelsize=7)
    for col, (name, image) in enumerate(images.items(), start=1):
        test = as_display(image)
        magma, mean = error_map(ref, test, (flips or {}).get(name))
        picture(col, 0, test, name)
        picture(col, 1, magma, f"{name}\nPSNR {fmt(psnr(ref, test), 2)} dB · FLIP {fmt(mean, 3)}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # JPEG for .jpg paths: a grid of noisy images is megabytes as PNG; the figures come from the arrays
    extra = {"pil_kwargs": {"quality": 90}} if path.suffix.lower() in (".jpg", ".jpeg") else {}
    fig.savefig(path, dpi=GRID_DPI, **extra)
    plt.close(fig)
