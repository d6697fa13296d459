"""The bench's rows: one TypedDict per table, made by the measuring modules (quality, outer,
stream_cost, client_cost, latency, run) and read by the report (srssis.bench.report).

A row is a plain dict, so `results.json` is the rows as they are (keys in the order written here,
which is the order the producers fill them). The report reads rows with `.get`: a row loaded from
an older or partial results.json may lack any key.
"""

# no `from __future__ import annotations`: TypedDict must see NotRequired[...] itself (Python 3.11)
from typing import Any, NotRequired, TypedDict

# the methods of Tables 4 and 5 (the report finds the native row of each scene by these)
IRRADIANCE_STREAM = "srssis irradiance"
NATIVE_STREAM = "pixel streaming (native radiance)"
SERVER_SAMPLE = "srssis sample"
SERVER_NATIVE = "native radiance"
# Table 1's methods the report names (srssis.bench.quality has them all; the live ones: srssis.bench.live)
SRSSIS, NATIVE = "srssis", "native pixel streaming"
DENOISED, ACCUMULATED = "srssis denoised", "srssis denoised + accumulated"
NO_HISTORY, JITTERED = "srssis (no history)", "srssis jittered ×k² (history)"  # Table 1 at rest
CLIENT_SUN, JITTERED_SUN = f"{SRSSIS}, client sun", f"{JITTERED}, client sun"  # the same, the sun drawn by the client (scenes with one)
NATIVE_DENOISED, NATIVE_EQUAL_TIME = "native pixel streaming denoised", "native at equal server time"
NATIVE_EQUAL_TIME_DENOISED = "native at equal server time, denoised"
# the live variants in Tables 4 and 5 (srssis.bench.stream_cost): the streams, and the server's steps
IRRADIANCE_DENOISED = "srssis irradiance, denoised"
IRRADIANCE_ACCUMULATED = "srssis irradiance, denoised + accumulated"
IRRADIANCE_ACCUMULATED_SUN = f"{IRRADIANCE_ACCUMULATED}, client sun"  # its samples without their sun (srssis.render.sun)
ACCUMULATED_SUN = f"{ACCUMULATED}, client sun"  # Table 1 at the live spp, the same
SERVER_DENOISE = "OIDN denoiser"
SERVER_ACCUMULATE = "accumulation (reproject + blend)"
SERVER_NATIVE_DENOISE = "native radiance OIDN (albedo + normal)"
SERVER_PROBE_SAMPLE, SERVER_PROBE_DENOISE = "srssis sample, 150² probe", "OIDN denoiser, 150² probe"
# the texture-filtering table's methods and readouts (srssis.bench.albedo)
ALBEDO_FOOTPRINT, ALBEDO_ONE_TAP = "footprint taps", "one tap"
ALBEDO_CENTRES, ALBEDO_MSAA = "pixel centres (readBuffer)", "MSAA 4× (final image)"


class QualityRow(TypedDict):
    """Table 1: one method's image of one view at one magnification, against the view's reference."""

    scene: str
    pose: str
    width: int
    height: int
    scale: float  # 1 for native pixel streaming
    method: str
    psnr: float
    psnr_corrected: float  # PSNR less the reference's own noise (srssis.bench.metrics.psnr_noise_corrected)
    ssim: float
    flip: float  # mean LDR-FLIP
    ceiling: float  # the reference's noise ceiling, dB
    ref_spp: int
    sample_pixels: int
    bytes_per_frame: int | None  # the streamed frame's size
    sample_spp: NotRequired[int]  # what the bench adds to every row of a run (the live rows: the live spp)
    spp: NotRequired[int]  # the method's own paths per pixel, where not sample_spp (native at equal server time)
    render_ms: NotRequired[float]  # the live rows: the render behind the image (srssis: the sample's; native: its own)
    denoise_ms: NotRequired[float]  # the live rows: the denoiser's time behind the image (0 for none)


class ReferenceRow(TypedDict):
    """Table 1's reference of one view."""

    scene: str
    pose: str
    width: int
    height: int
    spp: int
    ceiling: float
    margin_met: bool  # the ceiling stands srssis.bench.quality.CEILING_MARGIN_DB above the best figure


class OuterRow(TypedDict):
    """Table 2: the outer filter on or off after one move, in one FOV configuration."""

    scene: str
    pose: str
    move: str
    config: str
    outer: bool
    width: int
    height: int
    sample_width: int
    sample_height: int
    psnr: float
    psnr_seen: float  # over the pixels the sample saw
    psnr_unseen: float  # over the covered pixels it did not
    seen_fraction: float
    engaged_fraction: float  # where the outer ring engaged (0 with it off)
    ceiling: float
    ref_spp: int


class BandwidthRow(TypedDict):
    """Table 4: one stream over the scene's camera path (scene, frames, fps and kbit_per_s are
    added by the bench to what srssis.bench.stream_cost measures)."""

    scene: NotRequired[str]
    frames: NotRequired[int]
    fps: NotRequired[float]
    method: str  # IRRADIANCE_STREAM or NATIVE_STREAM
    scale: float
    interpolation: bool
    bytes_per_s: float
    ratio_to_native: float
    spp: NotRequired[int]  # the samples' paths per pixel (the live spp)
    capped_bytes_per_s: NotRequired[float]  # the same frames at the live sessions' bitrate cap
    clipped: NotRequired[bool]  # the cap cut the stream (capped below 0.97 × constant quality)
    kbit_per_s: NotRequired[float]


class ServerRow(TypedDict):
    """Table 5: the server's median render time per frame over the camera path."""

    scene: NotRequired[str]
    frames: NotRequired[int]
    fps: NotRequired[float]
    method: str  # SERVER_SAMPLE or SERVER_NATIVE
    scale: float
    width: int
    height: int
    spp: int
    ms_per_frame: float
    ratio_to_native: float
    ratio_to_sample: NotRequired[float]  # a step after the render (denoiser, accumulation): ÷ the sample's render


class FlickerRow(TypedDict):
    """Flicker at rest (srssis.bench.flicker): the mean absolute change between successive frames
    of one method over independent live samples of a resting view, against the reference's own."""

    scene: str
    pose: str
    width: int
    height: int
    scale: float
    method: str
    spp: int
    frames: int
    change: float  # mean |frame k+1 − frame k|, display-referred [0, 1]
    reference_change: float  # the same between the two independently seeded references
    ratio: float  # change ÷ reference_change
    ref_spp: int  # each reference's spp
    measured_on: str  # what the frames are ("client output": the client's final image)


class ClientRow(TypedDict):
    """Table 3: one client's frame time, from one interleaved run of web/bench/client-cost.html."""

    scene: str
    method: str
    width: int
    height: int
    ms_per_frame: float  # median
    ms_p90: float
    frames: int
    ratio_to_srssis: float
    draw_calls: Any
    triangles: Any
    timing: Any  # the page's timing source


class LatencyRow(TypedDict):
    """Latency: pose sent → first frame shown over one live session, against eq. 13."""

    scene: str
    scale: float
    width: int
    height: int
    count: int
    median_ms: float
    p90_ms: float
    delta_ms: float  # the sampling interval Δ
    render_ms: float
    predicted_ms: float  # Δ + render
    latencies_ms: list[float]
    session_replaced: bool


class AlbedoRow(TypedDict):
    """Texture filtering: the client's albedo against the reference's pixel-integrated albedo
    (srssis.bench.albedo), one texture scheme and one readout of one view."""

    scene: str
    pose: str
    width: int
    height: int
    method: str  # ALBEDO_FOOTPRINT or ALBEDO_ONE_TAP
    readout: str  # ALBEDO_CENTRES or ALBEDO_MSAA
    psnr: float  # 8-bit sRGB
    ssim: float
    mean_difference: float  # largest channel difference of the image means (a colour-space or UV slip shows here)
    ceiling: float  # the reference albedo's own noise ceiling, dB
    ref_spp: int


class MotionRow(TypedDict):
    """The motion table: one method at one magnification over frames of the scene's bench path,
    the live loop simulated (srssis.bench.motion)."""

    scene: str
    method: str  # srssis.bench.motion: RAW, DENOISED, ACCUMULATED or PIXEL
    scale: float  # 1 for pixel streaming
    width: int
    height: int
    sample_width: int
    sample_height: int
    spp: int  # every sample's (and pixel-stream frame's) paths per pixel
    rate: float  # samples per second
    latency_ms: float  # from a sample's start to its arrival
    fps: float  # the display's
    frames: int  # judged
    psnr_mean: float  # the mean of the frames' PSNRs
    psnr_worst: float
    worst_time_s: float
    psnr_seen: float  # of the squared errors pooled over the frames' pixels the sample saw
    psnr_unseen: float  # ... and over their covered pixels it did not
    seen_fraction: float
    psnr_unseen_by_both: float  # over the covered pixels that neither shown sample saw (the newest and the one before)
    unseen_by_both_fraction: float
    psnr_both_filled: float  # psnr_mean had those pixels been as good as the seen ones: what a second viewpoint can add
    lag_ms: float  # mean age of the newest shown sample's pose at the frames judged
    frame_psnr: list[float]
    frame_times_s: list[float]
    ceiling: float  # the lowest of the frames' references' noise ceilings
    ref_spp: int
    margin_met: bool  # for every frame's reference


class ImageRow(TypedDict):
    """An image grid the report links to, its path relative to the output folder."""

    scene: str
    pose: str
    scale: float
    path: str
    table: NotRequired[str]  # "outer" for Table 2's grids; absent for Table 1's


class ErrorRow(TypedDict):
    """A table of a scene that failed to be measured."""

    scene: str
    table: str
    error: str


class ScaleoutRow(TypedDict, total=False):
    """Scale-out on Ray (srssis.bench.scaleout), one row per measure: `kind` "overhead" (a size:
    in-process and through-Ray ms per sample, transport), "throughput" (a renderer: samples/s to
    moving sessions) or "sketch" (sessions one worker serves at the paper's ×4 of 1200² and 15 fps,
    from a measured per-sample time; `device` says on what it was measured)."""

    kind: str
    size: int
    spp: int
    in_process_ms: float
    ray_ms: float
    overhead_ms: float
    transport_ms: float
    transport_min_ms: float
    renderer: str
    threads_per_worker: int
    sessions: int
    samples_per_s: float
    per_session: list[float]
    device: str
    fps: float
    ms_per_sample: float
    sessions_per_worker: float


class Results(TypedDict, total=False):
    """What `srssis bench` measured: results.json, and what the report is written from."""

    settings: dict[str, Any]
    quality: list[QualityRow]
    live_quality: list[QualityRow]  # Table 1 at the live spp (srssis.bench.live)
    flicker: list[FlickerRow]
    references: list[ReferenceRow]
    outer: list[OuterRow]
    bandwidth: list[BandwidthRow]
    server: list[ServerRow]
    client: list[ClientRow]
    latency: list[LatencyRow]
    albedo: list[AlbedoRow]
    motion: list[MotionRow]
    scaleout: list[ScaleoutRow]
    images: list[ImageRow]
    errors: list[ErrorRow]
    notes: list[str]
    machine: dict[str, Any]
    versions: dict[str, Any]
