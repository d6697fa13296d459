"""Markdown for the report: cell formatting, tables and pivots, and `Section`, the one shape every
table section of the report has (a title over one list of rows, or "not measured")."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

NOT_MEASURED = "not measured"
MISSING = "—"  # a cell whose value is absent or NaN

Row = Mapping[str, Any]  # a row of any table (srssis.bench.rows), or one read back from results.json
Key = str | Sequence[str] | Callable[[Row], Any]


# ---------------------------------------------------------------------------------------------
# cells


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


def fmt_signed(value: Any, digits: int) -> str:
    """A difference with its sign (+4.55); — for absent/NaN."""
    return MISSING if is_missing(value) else f"{float(value):+.{digits}f}"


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


def finite_mean(values: Iterable[Any]) -> float:
    vals = [float(v) for v in values if not is_missing(v)]
    return float(np.mean(vals)) if vals else math.nan


def best_of(values: Iterable[Any]) -> float:
    vals = [float(v) for v in values if not is_missing(v)]
    return max(vals) if vals else math.nan


# ---------------------------------------------------------------------------------------------
# tables and pivots


def markdown_table(header: Sequence[str], body: Iterable[Sequence[Any]], labels: int = 1) -> str:
    """A GitHub markdown table; the first `labels` columns left-aligned, the rest right-aligned."""
    clean = lambda cell: str(cell).replace("|", "\\|").replace("\n", " ")  # noqa: E731
    lines = ["| " + " | ".join(clean(h) for h in header) + " |",
             "|" + "|".join([":---"] * labels + ["---:"] * (len(header) - labels)) + "|"]
    lines += ["| " + " | ".join(clean(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def key_value_table(title: str, values: dict | None) -> str:
    if not values:
        return f"{title}: not recorded"
    shown = lambda v: ", ".join(fmt(x) for x in v) if isinstance(v, list | tuple) else fmt(v)  # noqa: E731
    return markdown_table([title, ""], [[k, shown(v)] for k, v in values.items()], labels=2)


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


# ---------------------------------------------------------------------------------------------
# sections


def section(title: str, *parts: str) -> str:
    """`## title` and its parts (empty ones left out), a blank line between."""
    return "\n\n".join([f"## {title}", *(p for p in parts if p)])


def rows_of(results: Mapping, name: str) -> list[Row]:
    return [r for r in (results.get(name) or []) if isinstance(r, dict)]


def captioned_table(caption: str, header: Sequence[str], body: Iterable[Sequence[Any]], labels: int) -> list[str]:
    """A section's parts for one flat table under a caption ("" for none)."""
    return [caption, markdown_table(header, body, labels)]


@dataclass(frozen=True)
class Section:
    """A section of the report over one list of the results: `## title`, then what `parts` makes
    of the list's rows (those `keep` keeps), or "not measured" where there are none (an `optional`
    section: nothing at all).

    A new table is a new Section: its title, the results key its rows are in, and a function
    (rows, results) → its paragraphs and tables (rows never empty), e.g. `captioned_table`."""

    title: str
    source: str
    parts: Callable[[list[Row], Mapping], Sequence[str]]
    keep: Callable[[Row], Any] | None = None
    optional: bool = False  # a table measured only when asked for: left out, not "not measured", without rows

    def markdown(self, results: Mapping) -> str:
        rows = [r for r in rows_of(results, self.source) if self.keep is None or self.keep(r)]
        if not rows and self.optional:
            return ""
        return section(self.title, *(self.parts(rows, results) if rows else [NOT_MEASURED]))
