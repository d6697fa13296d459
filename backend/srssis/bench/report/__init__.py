"""The bench's report: `report.md` laid out like the paper's Tables 1–5 (every method side by side),
`results.json` (the raw measurements), two plots, and the Fig. 9-like image grids.

Nothing here measures anything or holds a number of its own: every figure in the report comes
from the results (srssis.bench.rows.Results) that `srssis bench` fills. Any section may be empty
or missing; the report then says "not measured" for it.

- markdown: cell formatting, tables, pivots, and `Section` (one table section's shape);
- quality_table: Table 1; tables: the other sections, and SECTIONS, their order;
- plots: the matplotlib plots; grids: the image grids and FLIP error maps.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from srssis.bench.report.grids import GRID_DPI, PANEL_INCHES, error_map, grid_size, image_grid
from srssis.bench.report.markdown import NOT_MEASURED, markdown_table, pivot
from srssis.bench.report.plots import plots_section, write_plots
from srssis.bench.report.tables import SECTIONS, header_block, notes_section

__all__ = ["GRID_DPI", "NOT_MEASURED", "PANEL_INCHES", "error_map", "grid_size", "image_grid", "markdown_table", "pivot",
           "report_markdown", "results_json", "write_report"]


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


def results_json(results: Mapping) -> str:
    return json.dumps(json_safe(results), indent=1, allow_nan=False)


def report_markdown(results: Mapping, plots: dict[str, Path], out: Path) -> str:
    parts = [header_block(results), *(s.markdown(results) for s in SECTIONS), plots_section(results, plots, out),
             notes_section(results)]
    parts = [p for p in parts if p]  # an optional table not asked for
    return "\n\n".join(parts) + "\n"


def write_report(results: Mapping, out: Path) -> Path:
    """Write out/report.md, out/results.json and out/plots/*.png; returns the report's path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(results_json(results) + "\n")
    plots = write_plots(results, out / "plots")
    report = out / "report.md"
    report.write_text(report_markdown(results, plots, out))
    return report
