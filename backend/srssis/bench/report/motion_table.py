"""The report's motion table: the live loop simulated along each scene's bench path
(srssis.bench.motion), per method and magnification: mean PSNR over the frames judged, the worst
frame, PSNR over the pixels the shown sample saw and over those it did not, and the gain over
today's srssis (raw samples) at the same magnification."""

from __future__ import annotations

import math
from collections.abc import Mapping

from srssis.bench.report.markdown import (MISSING, Section, captioned_table, fmt, fmt_percent, fmt_resolution, fmt_scale,
                                          fmt_signed, group_by, is_missing, unique)
from srssis.bench.rows import MotionRow

RAW = "srssis"  # srssis.bench.motion.RAW: what the gains are over (kept here: the report imports no measuring code)
PIXEL = "pixel streaming"


def _setup(r: MotionRow) -> str:
    return (f"{fmt(r.get('frames'))} frames judged at {fmt(r.get('fps'))} fps, {fmt(r.get('rate'))} samples/s, "
            f"{fmt(r.get('latency_ms'), 0)} ms latency, {fmt(r.get('spp'))} spp, display {fmt_resolution(r)}")


def motion_parts(rows: list[MotionRow], results: Mapping) -> list[str]:
    header = ["Scene", "Method", "Scale", "mean PSNR", "Δ vs srssis", "worst", "worst at", "seen", "unseen", "seen %",
              "unseen by both %", "both filled", "pose age", "ceiling"]
    body = []
    for scene, g in group_by(rows, "scene").items():
        raw = {r.get("scale"): r.get("psnr_mean") for r in g if r.get("method") == RAW}
        scales = unique(r.get("scale") for r in g if r.get("method") != PIXEL)
        ordered = [r for sc in scales for r in g if r.get("scale") == sc and r.get("method") != PIXEL]
        ordered += [r for r in g if r.get("method") == PIXEL]
        for r in ordered:
            pixel = r.get("method") == PIXEL
            base = raw.get(r.get("scale"))
            delta = math.nan if pixel or is_missing(base) or is_missing(r.get("psnr_mean")) else r["psnr_mean"] - base
            body.append([scene, r.get("method"), "native" if pixel else fmt_scale(r.get("scale")), fmt(r.get("psnr_mean"), 2),
                         fmt_signed(delta, 2) if not pixel else MISSING, fmt(r.get("psnr_worst"), 2),
                         MISSING if is_missing(r.get("worst_time_s")) else f"{r['worst_time_s']:.2f} s",
                         fmt(r.get("psnr_seen"), 2), fmt(r.get("psnr_unseen"), 2), fmt_percent(r.get("seen_fraction")),
                         fmt_percent(r.get("unseen_by_both_fraction")), fmt(r.get("psnr_both_filled"), 2),
                         MISSING if is_missing(r.get("lag_ms")) else f"{r['lag_ms']:.0f} ms", fmt(r.get("ceiling"), 2)])
    unmet = [s for s, g in group_by(rows, "scene").items() if not all(r.get("margin_met", True) for r in g)]
    caption = (f"PSNR (dB) of the display frames along the bench path with the live loop simulated ({_setup(rows[0])}): "
               "the server starts a sample every 1/rate s at the pose the client last sent, at the live spp; it arrives "
               "after the latency; each frame is drawn at its own pose by the client's shader (Chromium, through the "
               "H.264 stream) from the newest arrived sample and the one before it, blended as the live client does "
               "(eq. 11). srssis: raw samples; denoised: OIDN on each sample; denoised + accumulated: each sample "
               "accumulated onto the previous one's history (as a live session) and denoised; predicted: as denoised + "
               "accumulated, each sample rendered at the pose extrapolated (srssis.predict) from the last two poses to "
               "the middle of its use (its arrival plus one sample interval); predicted + history: the predicted "
               "stream with the client's display-resolution history on, each sample taken in at the pose of the first "
               "frame drawn after it arrived (the rows above have it off); client sun (scenes with a directional "
               "light): samples without the sun's direct light at their first hit, which the client draws with a shadow "
               "map at display resolution (srssis.render.sun). Pixel streaming: native "
               "radiance at the same spp, rate and latency, shown unchanged until the next arrives: its lag is its cost. "
               "mean: of the frames' PSNRs; worst: the lowest frame; seen / unseen: squared errors pooled over the "
               "frames' pixels whose surface the shown (newest) sample saw / did not see (reprojection with a depth "
               "test); unseen by both: the covered pixels that neither shown sample (the newest, the one before it) "
               "saw; both filled: the mean PSNR had those pixels been as good as the seen ones, what a second "
               "viewpoint could add at no cost (issue 13's item 4); pose age: how old the newest shown sample's pose "
               "is, on average; ceiling: the lowest of the "
               "frames' references' noise ceilings.")
    if unmet:
        caption += f" The references of {', '.join(unmet)} fall short of the ceiling margin: their figures are bounded by it."
    return captioned_table(caption, header, body, labels=3)


MOTION = Section("Motion — the live loop along the camera path", "motion", motion_parts)
