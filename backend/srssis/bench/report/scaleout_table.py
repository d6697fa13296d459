"""The report's scale-out table (srssis.bench.scaleout, docs/ray.md): a render worker's overhead per
sample against the in-process renderer, the samples per second four moving sessions get from the
in-process renderer and from 1 and 2 Ray workers, and the sessions one worker would serve at the
paper's ×4 and 15 samples/s. Measured only when asked for (`srssis bench --table scaleout`)."""

from __future__ import annotations

from collections.abc import Mapping

from srssis.bench.report.markdown import Section, captioned_table, fmt, fmt_signed
from srssis.bench.rows import ScaleoutRow

OVERHEAD_GOAL_MS = 10.0  # at 150² (issue 14)


def _overhead(rows: list[ScaleoutRow]) -> list[str]:
    body = [[f"{r.get('size')}²", fmt(r.get("spp")), fmt(r.get("in_process_ms"), 1), fmt(r.get("ray_ms"), 1),
             fmt_signed(r.get("overhead_ms"), 1), f"{fmt(r.get('transport_ms'), 1)} ({fmt(r.get('transport_min_ms'), 1)})"]
            for r in rows]
    return captioned_table(f"Per-sample overhead of a Ray worker (1 worker with as many threads as this process, interleaved; "
                           f"transport: the round trip less the worker's own time). Goal: ≤ {OVERHEAD_GOAL_MS:g} ms at 150².",
                           ["Size", "spp", "in process ms", "through Ray ms", "overhead ms", "transport: median (min) ms"], body, labels=1)


def _throughput(rows: list[ScaleoutRow]) -> list[str]:
    body = [[r.get("renderer"), fmt(r.get("threads_per_worker")), fmt(r.get("samples_per_s"), 1),
             ", ".join(fmt(v, 1) for v in r.get("per_session") or [])] for r in rows]
    first = rows[0]
    return captioned_table(f"Samples per second delivered to {fmt(first.get('sessions'))} moving sessions "
                           f"({first.get('size')}², {fmt(first.get('spp'))} spp, each sample accumulated onto its last).",
                           ["Renderer", "threads per worker", "samples/s", "per session"], body, labels=1)


def _sketch(rows: list[ScaleoutRow]) -> list[str]:
    body = [[r.get("device"), f"{r.get('size')}²", fmt(r.get("spp")), fmt(r.get("ms_per_sample"), 1), fmt(r.get("fps")),
             fmt(r.get("sessions_per_worker"), 2)] for r in rows]
    return captioned_table("Sessions one worker serves at the paper's ×4 of 1200² and 15 samples/s, from the per-sample "
                           "time measured on the device named (a CPU figure unless it says cuda).",
                           ["Measured on", "Sample", "spp", "ms per sample", "samples/s each", "sessions per worker"], body, labels=1)


def scaleout_parts(rows: list[ScaleoutRow], results: Mapping) -> list[str]:
    parts = []
    for kind, table in (("overhead", _overhead), ("throughput", _throughput), ("sketch", _sketch)):
        picked = [r for r in rows if r.get("kind") == kind]
        if picked:
            parts += table(picked)
    return parts


SCALEOUT = Section("Scale-out — render workers on Ray", "scaleout", scaleout_parts, optional=True)
