"""The report's plots (matplotlib, PNG): PSNR and bandwidth against magnification, a subplot per
scene, one legend under them; and the report's section that shows them."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from srssis.bench.report.grids import GRID_DPI
from srssis.bench.report.markdown import NOT_MEASURED, finite_mean, fmt_scale, group_by, is_missing, rows_of, section, unique
from srssis.bench.report.quality_table import quality_scales
from srssis.bench.report.tables import interp_label, kbit
from srssis.bench.rows import IRRADIANCE_STREAM, NATIVE_STREAM

PSNR_TITLE = "PSNR against magnification"
BANDWIDTH_TITLE = "Bandwidth against magnification"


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


def per_scene_plot(results: Mapping, path: Path, source: str, title: str, ylabel: str, draw) -> Path:
    """One subplot per scene of the `source` rows, draw(ax, scene, its rows) in each; an empty plot
    saying "not measured" where there are none."""
    rows = rows_of(results, source)
    if not rows:
        return empty_plot(path, title)
    scenes = group_by(rows, "scene")
    plt, fig, axes = new_figure(len(scenes))
    for ax, (scene, g) in zip(axes, scenes.items()):
        draw(ax, scene, g)
        ax.set_ylabel(ylabel)
        ax.set_title(str(scene))
    save_figure(plt, fig, path, axes)
    return path


def psnr_plot(results: Mapping, path: Path) -> Path:
    """One subplot per scene: mean PSNR over poses against magnification, a line per method, the
    references' noise ceiling dashed; a method measured only at ×1 is a horizontal dash-dot line."""
    scales = quality_scales(results, rows_of(results, "quality"))

    def draw(ax, scene: Any, g: list) -> None:
        for method, mrows in group_by(g, "method").items():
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

    return per_scene_plot(results, path, "quality", PSNR_TITLE, "PSNR (dB)", draw)


def bandwidth_plot(results: Mapping, path: Path) -> Path:
    """One subplot per scene: kbit/s of the irradiance stream (interpolation off and on) against
    magnification, the native pixel stream as horizontal lines; log y."""

    def draw(ax, scene: Any, g: list) -> None:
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

    return per_scene_plot(results, path, "bandwidth", BANDWIDTH_TITLE, "kbit/s", draw)


# plot name → (file under plots/, caption, the results list it draws, the function drawing it)
PLOTS = {"psnr": ("psnr_vs_scale.png", PSNR_TITLE, "quality", psnr_plot),
         "bandwidth": ("bandwidth_vs_scale.png", BANDWIDTH_TITLE, "bandwidth", bandwidth_plot)}


def write_plots(results: Mapping, folder: Path) -> dict[str, Path]:
    """Every plot in PLOTS as folder/<file>; name → path."""
    return {name: draw(results, folder / file) for name, (file, _, _, draw) in PLOTS.items()}


def plots_section(results: Mapping, plots: dict[str, Path], out: Path) -> str:
    parts = []
    for name, path in plots.items():
        _, caption, source, _ = PLOTS[name]
        rel = path.relative_to(out).as_posix()
        parts.append(f"**{caption}**: {NOT_MEASURED}" if not rows_of(results, source) else f"**{caption}**\n\n![{caption}]({rel})")
    return section("Plots", *parts)
