"""The report's sections at the live spp: Table 1 again (srssis raw, denoised, denoised +
accumulated, beside native pixel streaming raw, denoised and at equal server time), the flicker at
rest, and Tables 4 and 5 per live variant (bandwidth at constant quality and at the cap, the
denoiser's and the accumulation's server time)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from srssis.bench.report.markdown import (MISSING, Row, Section, best_of, captioned_table, finite_mean, fmt, fmt_scale,
                                          fmt_signed, group_by, is_missing, rows_of, unique)
from srssis.bench.report.quality_table import quality_parts
from srssis.bench.rows import (ACCUMULATED, DENOISED, IRRADIANCE_ACCUMULATED, IRRADIANCE_ACCUMULATED_SUN, IRRADIANCE_DENOISED, IRRADIANCE_STREAM,
                               JITTERED, NATIVE, NATIVE_DENOISED, NATIVE_EQUAL_TIME, NATIVE_STREAM, SERVER_ACCUMULATE, SERVER_DENOISE, SERVER_NATIVE,
                               SERVER_NATIVE_DENOISE, SERVER_PROBE_DENOISE, SERVER_PROBE_SAMPLE, SERVER_SAMPLE, SRSSIS,
                               BandwidthRow, FlickerRow, QualityRow)

VARIANTS = {IRRADIANCE_STREAM: "raw", IRRADIANCE_DENOISED: "denoised", IRRADIANCE_ACCUMULATED: "denoised + accumulated",
            IRRADIANCE_ACCUMULATED_SUN: "denoised + accumulated, client sun"}


def live_spp(results: Mapping, rows: list[Row]) -> Any:
    spp = unique(r.get("sample_spp") for r in rows if not is_missing(r.get("sample_spp")))
    return spp[0] if len(spp) == 1 else (results.get("settings") or {}).get("live_spp")


def render_times(rows: list[QualityRow]) -> list[str]:
    """What each image's render took (warm, ms), and native at equal server time's spp."""
    header = ["Scene", "Pose", "Scale", "srssis sample ms", "native at equal server time: spp", "its ms",
              "native ms", "native OIDN ms"]
    body = []
    for (scene, pose), g in group_by(rows, ("scene", "pose")).items():
        by = {(r.get("method"), r.get("scale")): r for r in g}
        native, clean = by.get((NATIVE, 1.0), by.get((NATIVE, 1), {})), by.get((NATIVE_DENOISED, 1.0), by.get((NATIVE_DENOISED, 1), {}))
        for scale in unique(s for m, s in by if m == SRSSIS):
            equal = by.get((NATIVE_EQUAL_TIME, scale), {})
            body.append([scene, pose, fmt_scale(scale), fmt(by[SRSSIS, scale].get("render_ms"), 1), fmt(equal.get("spp")),
                         fmt(equal.get("render_ms"), 1), fmt(native.get("render_ms"), 1), fmt(clean.get("denoise_ms"), 1)])
    return captioned_table("Render time behind each image (ms, warm; this run's machine): native at equal server time gets "
                           "the srssis sample's path samples (pixels × spp); its measured time shows how far that is from "
                           "equal time at this size.", header, body, labels=3)


def _psnr(rows: list[Row], method: str) -> float:
    return best_of(r.get("psnr") for r in rows if r.get("method") == method)


def one_sample_gains(rows: list[QualityRow], results: Mapping) -> list[dict[str, Any]]:
    """Per view and magnification with both a live row and a Table 1 row at rest: the live raw
    sample's PSNR, and what denoised + accumulated, one sample of the view at Table 1's spp (the
    better of raw and denoised) and the resting jitter cycle gain over it."""
    rest = group_by(rows_of(results, "quality"), ("scene", "pose", "width", "height", "scale"))
    gains = []
    for key, live in group_by(rows, ("scene", "pose", "width", "height", "scale")).items():
        raw, at_rest = _psnr(live, SRSSIS), rest.get(key, [])
        if is_missing(raw) or not at_rest:
            continue
        gains.append({"scene": key[0], "pose": key[1], "scale": key[4], "raw": raw,
                      "accumulated": _psnr(live, ACCUMULATED) - raw,
                      "one_sample": best_of([_psnr(at_rest, SRSSIS), _psnr(at_rest, DENOISED)]) - raw,
                      "cycle": _psnr(at_rest, JITTERED) - raw})
    return gains


def one_sample_bound(rows: list[QualityRow], results: Mapping) -> list[str]:
    """Why a live sample's gain over raw has a ceiling: no sample of the view, however clean,
    scores above Table 1's one sample at its spp; only the resting jitter cycle goes past it."""
    gains = one_sample_gains(rows, results)
    if not gains:
        return []
    columns = ("accumulated", "one_sample", "cycle")
    body = [[g["scene"], g["pose"], fmt_scale(g["scale"]), fmt(g["raw"], 2), *(fmt_signed(g[c], 2) for c in columns)]
            for g in gains]
    for scale, g in group_by(gains, "scale").items():
        body.append(["mean", MISSING, fmt_scale(scale), fmt(finite_mean(r["raw"] for r in g), 2),
                     *(fmt_signed(finite_mean(r[c] for r in g), 2) for c in columns)])
    sample_spp = unique(fmt(r.get("sample_spp")) for r in rows_of(results, "quality") if not is_missing(r.get("sample_spp")))
    header = ["Scene", "Pose", "Scale", "srssis raw, live spp", "denoised + accumulated, gain",
              f"one sample at {', '.join(sample_spp) or MISSING} spp (Table 1), gain", "jitter cycle at rest (Table 1), gain"]
    return captioned_table("What a sample of the view can gain over the raw live sample (dB): Table 1's one sample at its spp, "
                           "the better of raw and denoised, is about the most any one sample of the view gives through "
                           "the client at this magnification; past it, only several samples of the view (the resting "
                           "jitter cycle) go.", header, body, labels=3)


def live_quality_parts(rows: list[QualityRow], results: Mapping) -> list[str]:
    caption = (f"Samples at the live spp ({fmt(live_spp(results, rows))}), against Table 1's references. "
               "denoised + accumulated: three earlier samples at poses approaching the view (sideways, 0.125 m apart), "
               "accumulated onto each other, then this one onto them, denoised; native at equal server time: the same "
               "path samples as the srssis sample; see the notes.")
    return [caption, *quality_parts(rows, results), *render_times(rows), *one_sample_bound(rows, results)]


def flicker_parts(rows: list[FlickerRow], results: Mapping) -> list[str]:
    header = ["Scene", "Pose", "Scale", "Method", "spp", "frames", "change (8-bit)", "reference change (8-bit)", "ratio"]
    body = [[r.get("scene"), r.get("pose"), fmt_scale(r.get("scale")), r.get("method"), fmt(r.get("spp")), fmt(r.get("frames")),
             fmt(255 * r["change"] if not is_missing(r.get("change")) else None, 2),
             fmt(255 * r["reference_change"] if not is_missing(r.get("reference_change")) else None, 2), fmt(r.get("ratio"), 1)]
            for r in rows]
    measured = ", ".join(unique(str(r.get("measured_on")) for r in rows))
    ref_spp = ", ".join(unique(fmt(r.get("ref_spp")) for r in rows))
    return captioned_table(f"Mean absolute change between successive frames of a resting view (in 8-bit levels, measured "
                           f"on the {measured}), over independent live samples, and its ratio to the change between the "
                           f"two independently seeded references ({ref_spp} spp each).", header, body, labels=4)


def _kbit(value: Any) -> str:
    return fmt(None if is_missing(value) else float(value) * 8 / 1000, 1)


def _clipped(off: Row, on: Row) -> str:
    cut = [label for label, r in (("off", off), ("on", on)) if r.get("clipped")]
    if all(is_missing(r.get("clipped")) for r in (off, on)):
        return MISSING
    return " and ".join(cut) if cut else "no"


def _server_ms(server: list[Row], scene: Any, method: str, scale: Any) -> str:
    r = next((r for r in server if (r.get("scene"), r.get("method")) == (scene, method)
              and (scale is None or r.get("scale") == scale)), None)
    if r is None:
        return MISSING
    share = r.get("ratio_to_sample")
    return fmt(r.get("ms_per_frame"), 1) + ("" if is_missing(share) else f" ({100 * float(share):.0f} %)")


def live_streams_parts(rows: list[BandwidthRow], results: Mapping) -> list[str]:
    server = rows_of(results, "server")
    header = ["Scene", "Variant", "Scale", "kbit/s, interp off", "interp on", "off ÷ native", "on ÷ native",
              "at the cap, off", "at the cap, on", "clipped by the cap", "render ms", "denoiser ms (÷ render)",
              "accumulation ms (÷ render)"]
    body = []
    for scene, g in group_by(rows, "scene").items():
        native = next((r for r in g if r.get("method") == NATIVE_STREAM), {})
        body.append([scene, "native radiance", "×1", _kbit(native.get("bytes_per_s")), MISSING, "1.000", MISSING,
                     _kbit(native.get("capped_bytes_per_s")), MISSING, _clipped(native, {}),
                     _server_ms(server, scene, SERVER_NATIVE, None), _server_ms(server, scene, SERVER_NATIVE_DENOISE, None), MISSING])
        cells = {(r.get("method"), r.get("scale"), bool(r.get("interpolation"))): r for r in g}
        for method, label in VARIANTS.items():
            for scale in unique(s for m, s, _ in cells if m == method):
                off, on = cells.get((method, scale, False), {}), cells.get((method, scale, True), {})
                ms = [_server_ms(server, scene, m, scale) for m in (SERVER_SAMPLE, SERVER_DENOISE, SERVER_ACCUMULATE)]
                body.append([scene, label, fmt_scale(scale), _kbit(off.get("bytes_per_s")), _kbit(on.get("bytes_per_s")),
                             fmt(off.get("ratio_to_native"), 3), fmt(on.get("ratio_to_native"), 3),
                             _kbit(off.get("capped_bytes_per_s")), _kbit(on.get("capped_bytes_per_s")), _clipped(off, on),
                             ms[0], ms[1] if method != IRRADIANCE_STREAM else MISSING,
                             ms[2] if method in (IRRADIANCE_ACCUMULATED, IRRADIANCE_ACCUMULATED_SUN) else MISSING])
    probes = [f"{scene}: render {_server_ms(server, scene, SERVER_PROBE_SAMPLE, None)} ms, denoiser "
              f"{_server_ms(server, scene, SERVER_PROBE_DENOISE, None)} (ms, its share of the render)"
              for scene in unique(r.get("scene") for r in server if r.get("method") == SERVER_PROBE_SAMPLE)]
    spp = unique(fmt(r.get("spp")) for r in rows if not is_missing(r.get("spp")))
    caption = (f"Each live stream at {', '.join(spp) or MISSING} spp over the camera path: kbit/s at the encoder's constant "
               "quality (uncapped; the ratios to native) and at the live sessions' bitrate cap (clipped: the cap cut the "
               "stream below 97 % of constant quality); the server's median ms per frame for the render, the denoiser and "
               "the accumulation, the last two with their share of the render. Native: its render, and OIDN on it with "
               "albedo and normal.")
    parts = captioned_table(caption, header, body, labels=3)
    if probes:
        parts.append("A 150² sample at the live spp (median of 3): " + "; ".join(probes) + ".")
    return parts


LIVE_QUALITY = Section("Table 1 at the live spp — denoised and accumulated", "live_quality", live_quality_parts)
FLICKER = Section("Flicker at rest", "flicker", flicker_parts)
LIVE_STREAMS = Section("Tables 4 and 5 per live variant", "bandwidth", live_streams_parts,
                       keep=lambda r: not is_missing(r.get("capped_bytes_per_s")))
