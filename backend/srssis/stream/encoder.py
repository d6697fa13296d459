"""The video stream of sample frames: each frame carries its own sequence number as a code strip
under the image, so a decoded frame can only ever be applied with its own metadata; encoded here
(not by aiortc) so that colour, bitrate and keyframes are ours: H.264 frames are converted to YUV
with BT.709, the matrix Chromium assumes; VP8 with BT.601, the matrix of its spec."""

from __future__ import annotations

import fractions
from dataclasses import dataclass

import av
import numpy as np

from srssis import conventions

VIDEO_CLOCK = 90_000  # RTP video clock rate
_LIBS = {"h264": "libx264", "vp8": "libvpx"}
YUV_MATRIX = {"h264": "ITU709", "vp8": "ITU601"}  # RGB → YUV per codec; a decoder converts back with the same
CRF = 4  # x264 constant-rate factor: transparent for irradiance (the bitrate cap still holds)
MACROBLOCK = 16  # the strip starts on a macroblock row: sharing one with the image cost its last rows 13 levels


def _cfg() -> dict:
    return conventions.constants()["stream"]


def frame_size(width: int, height: int) -> tuple[int, int]:
    """The video frame's size for a width×height image: even, at least min_width wide, the image's
    rows padded to whole macroblocks, then the code strip and the calibration patches."""
    cfg = _cfg()
    w = max(width, cfg["min_width"])
    w += w % 2
    h = -(-height // MACROBLOCK) * MACROBLOCK + cfg["code_rows"] + cfg["calibration_rows"]
    return w, h


def _columns(width: int, cells: int) -> np.ndarray:
    return np.linspace(0, width, cells + 1).round().astype(int)


def with_code(rgb: np.ndarray, seq: int) -> np.ndarray:
    """The image at the top-left (padded by edge replication); under it the code strip, bit i
    (most significant first) of seq mod 2^bits as a black or white cell across the width; and in
    the last rows the flat calibration patches."""
    cfg = _cfg()
    h, w = rgb.shape[:2]
    fw, fh = frame_size(w, h)
    code_rows, cal_rows = cfg["code_rows"], cfg["calibration_rows"]
    image = np.pad(rgb, ((0, fh - code_rows - cal_rows - h), (0, fw - w), (0, 0)), mode="edge")
    strip = np.zeros((code_rows, fw, 3), np.uint8)
    bits = cfg["code_bits"]
    value = seq % (1 << bits)
    edges = _columns(fw, bits)
    for i in range(bits):
        if (value >> (bits - 1 - i)) & 1:
            strip[:, edges[i] : edges[i + 1]] = 255
    patches = np.zeros((cal_rows, fw, 3), np.uint8)
    edges = _columns(fw, len(cfg["calibration"]))
    for i, colour in enumerate(cfg["calibration"]):
        patches[:, edges[i] : edges[i + 1]] = colour
    return np.concatenate([image, strip, patches], axis=0)


def read_code(frame_rgb: np.ndarray) -> int:
    """The sequence number in a decoded frame's strip (NumPy twin of web/shaders/code.frag.glsl)."""
    cfg = _cfg()
    fh, fw = frame_rgb.shape[:2]
    bits = cfg["code_bits"]
    y = fh - cfg["calibration_rows"] - cfg["code_rows"] // 2
    value = 0
    for i in range(bits):
        x = int((i + 0.5) * fw / bits)
        value = (value << 1) | int(frame_rgb[y, x].astype(int).mean() > 127)
    return value


def read_calibration(frame_rgb: np.ndarray) -> np.ndarray:
    """The calibration patches' centres as decoded (NumPy twin of the client's read)."""
    cfg = _cfg()
    fh, fw = frame_rgb.shape[:2]
    n = len(cfg["calibration"])
    y = fh - cfg["calibration_rows"] // 2
    return np.array([frame_rgb[y, int((i + 0.5) * fw / n)] for i in range(n)])


@dataclass
class EncodedPacket:
    packet: av.Packet
    size: int
    keyframe: bool


class FrameEncoder:
    """One encoder per stream and frame size; H.264 Baseline (what every browser decodes) or VP8."""

    def __init__(self, codec: str = "h264", bitrate: int | None = None, keyframe_interval: int | None = None, frame_rate: float = 30.0,
                 crf: int | None = None):
        if codec not in _LIBS:
            raise ValueError(f"unknown codec {codec!r} (have: {', '.join(_LIBS)})")
        self.codec_name = codec
        self.bitrate = int(bitrate or _cfg()["bitrate_bps"])
        self.crf = CRF if crf is None else int(crf)  # H.264 only (srssis.stream.layout.stream_crf for irradiance)
        self.keyframe_interval = int(keyframe_interval or _cfg()["keyframe_interval"])
        # Rate control spends bitrate / frame_rate per frame: pts alone (90 kHz) would mean 90 000 fps.
        self.frame_rate = fractions.Fraction(frame_rate).limit_denominator(1000)
        self._ctx = None
        self._frames = 0
        self.bytes_out = 0

    def _open(self, width: int, height: int):
        ctx = av.CodecContext.create(_LIBS[self.codec_name], "w")
        ctx.width, ctx.height = width, height
        ctx.pix_fmt = "yuv420p"
        ctx.time_base = fractions.Fraction(1, VIDEO_CLOCK)
        ctx.framerate = self.frame_rate
        if self.codec_name == "h264":
            ctx.profile = "Baseline"
            # Constant quality, capped at the session's bitrate: average-bitrate control starts every
            # stream (and every resize) at a coarse quantizer, smearing irradiance by tens of levels.
            kbit = max(self.bitrate // 1000, 100)
            ctx.options = {"tune": "zerolatency", "preset": "veryfast", "level": "31",
                           "x264-params": f"keyint=infinite:scenecut=0:crf={self.crf}:vbv-maxrate={kbit}:vbv-bufsize={kbit}"
}
        else:
            ctx.bit_rate = self.bitrate
            ctx.options = {"deadline": "realtime", "cpu-used": "8", "lag-in-frames": "0", "g": str(self.keyframe_interval), "qmax": "24"}
        self._ctx = ctx
        self._frames = 0

    def encode(self, frame_rgb: np.ndarray, pts: int) -> list[EncodedPacket]:
        """One video frame (already with its code strip) at pts (90 kHz ticks) → packets."""
        h, w = frame_rgb.shape[:2]
        if self._ctx is None or (self._ctx.width, self._ctx.height) != (w, h):
            self._open(w, h)
        frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(frame_rgb), format="rgb24")
        frame = frame.reformat(format="yuv420p", src_colorspace="ITU709", dst_colorspace=YUV_MATRIX[self.codec_name])
        frame.pts = pts
        frame.time_base = fractions.Fraction(1, VIDEO_CLOCK)
        frame.pict_type = av.video.frame.PictureType.I if self._frames % self.keyframe_interval == 0 else av.video.frame.PictureType.NONE
        self._frames += 1
        out = []
        for packet in self._ctx.encode(frame):
            packet.time_base = fractions.Fraction(1, VIDEO_CLOCK)
            self.bytes_out += packet.size
            out.append(EncodedPacket(packet, packet.size, bool(packet.is_keyframe)))
        return out

    def force_keyframe(self) -> None:
        self._frames = 0

    @property
    def keyframe_due(self) -> bool:
        """The next frame will be a keyframe (forced, or the first of a stream)."""
        return self._frames == 0
