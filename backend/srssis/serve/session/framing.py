"""What a session streams, one framer per mode: a sample → the 8-bit image that goes into the video
encoder and the metadata that decodes it. `VideoOut` then numbers each frame (the code strip under
the image), encodes it and writes the frame message that describes it."""

from __future__ import annotations

import math
import time

import numpy as np

from srssis.serve import protocol
from srssis.stream import codec, layout
from srssis.stream.display import to_display
from srssis.stream.encoder import VIDEO_CLOCK, FrameEncoder, with_code
from srssis.stream.sample_io import encode_sample, sample_meta

SENT_IMAGES_KEPT = 8


class IrradianceFramer:
    """The paper's stream (mode "srssis"): low-resolution irradiance, mapped to bytes with the
    frame's own self-adaptive Imax (eq. 9–10); the client super-resolves it."""

    mode = "srssis"
    streams_irradiance = True  # what a session's denoise and accumulate options act on

    @property
    def crf(self) -> int:
        return layout.stream_crf()

    def sample_size(self, width: int, height: int, scale: float) -> tuple[int, int]:
        return max(1, math.ceil(width / scale)), max(1, math.ceil(height / scale))

    def frame(self, sample, scene: str) -> tuple[np.ndarray, dict]:
        image, mapping = encode_sample(sample)
        kind = layout.stream_layout()
        return layout.to_video(image, kind), {**sample_meta(sample, mapping, scene), "layout": kind}


class RadianceFramer:
    """The baseline the paper compares against (mode "pixel"): full-resolution radiance, tone mapped
    and sRGB encoded as the client would show it, displayed as it is."""

    mode = "pixel"
    streams_irradiance = False  # radiance as it is: nothing to denoise or accumulate
    crf = None  # the encoder's own

    def sample_size(self, width: int, height: int, scale: float) -> tuple[int, int]:
        return width, height

    def frame(self, sample, scene: str) -> tuple[np.ndarray, dict]:
        return to_display(sample.radiance), sample_meta(sample, codec.mapping_for(1.0), scene)


FRAMERS = {f.mode: f for f in (IrradianceFramer(), RadianceFramer())}


class VideoOut:
    """A session's video: frame numbers, the encoder, and the last few images exactly as they went
    into it (what the client's decoded frames must equal)."""

    def __init__(self, framer, scene: str, codec_name: str, bitrate: int, frame_rate: float, clock=time.monotonic):
        self.framer, self.scene, self.clock = framer, scene, clock
        self.encoder = FrameEncoder(codec_name, bitrate=bitrate, frame_rate=frame_rate, crf=framer.crf)
        self.started = clock()
        self.seq = 0  # the number the next frame carries
        self.sent_images: dict[int, np.ndarray] = {}

    def encode(self, sample, pose: protocol.PoseMessage, render_ms: float, converged: bool,
               session: dict | None = None) -> tuple[list, str]:
        """The next frame's packets and the frame message that describes it (sent first); `session`:
        the session's options of the moment, added to the frame's metadata (accumulate)."""
        image, meta = self.framer.frame(sample, self.scene)
        # render_ms: this frame's own render (a refined sample's meta would sum every pass);
        # denoise_ms and history_spp (sample_meta) are this frame's own too
        meta = {**meta, **(session or {}), "mode": self.framer.mode, "render_ms": round(render_ms, 2),
                "total_render_ms": meta["render_ms"]}
        seq = self.seq
        self.sent_images[seq] = image
        self.sent_images.pop(seq - SENT_IMAGES_KEPT, None)
        elapsed = self.clock() - self.started
        packets = self.encoder.encode(with_code(image, seq), int(elapsed * VIDEO_CLOCK))
        size = sum(p.size for p in packets)
        kbps = 8 * self.encoder.bytes_out / max(elapsed, 1e-3) / 1000
        text = protocol.frame_message(seq, pose.seq, pose.t, meta, size, kbps, converged)
        return [p.packet for p in packets], text

    @property
    def keyframe_due(self) -> bool:
        return self.encoder.keyframe_due

    def force_keyframe(self) -> None:
        self.encoder.force_keyframe()

    def sent(self) -> None:
        """The frame just encoded is on its way: the next one carries the next number."""
        self.seq += 1
