"""Frames through the real video codec and back: the server's FrameEncoder (the live session's
encoder, settings and code strip) and libavcodec's decoder, converted back to RGB with the matrix
the stream was encoded with (what the browser does with the same stream)."""

from __future__ import annotations

from dataclasses import dataclass

import av
import numpy as np

from srssis.stream import layout
from srssis.stream.encoder import YUV_MATRIX, FrameEncoder, with_code


@dataclass
class Transmitted:
    frames: list[np.ndarray]  # decoded 8-bit RGB, the code strip cut off, as sent (row 0 at the top)
    bytes_per_frame: list[int]
    fps: float

    @property
    def bytes_per_s(self) -> float:
        return sum(self.bytes_per_frame) / (len(self.bytes_per_frame) / self.fps)


def transmit(images: list[np.ndarray], fps: float = 30.0, codec: str = "h264", decode: bool = True,
             bitrate: int | None = None, crf: int | None = None) -> Transmitted:
    """Encode the 8-bit RGB images as one stream at fps (a keyframe first, then as the live encoder
    decides; capped at `bitrate`, by default the live sessions' cap; x264 at `crf`, by default the
    encoder's) and, unless decode is False, decode them again."""
    encoder = FrameEncoder(codec, bitrate=bitrate, frame_rate=fps, crf=crf)
    decoder = av.CodecContext.create(codec, "r") if decode else None
    frames, sizes = [], []
    for k, image in enumerate(images):
        packets = encoder.encode(with_code(image, k), pts=int(k * 90_000 / fps))
        if len(packets) != 1:  # zerolatency: one packet per frame, in, out
            raise RuntimeError(f"frame {k}: the encoder gave {len(packets)} packets")
        sizes.append(packets[0].size)
        if decoder is not None:
            decoded = [f for p in packets for f in decoder.decode(p.packet)]
            rgb = decoded[-1].reformat(format="rgb24", src_colorspace=YUV_MATRIX[codec]).to_ndarray()
            frames.append(rgb[: image.shape[0], : image.shape[1]].copy())
    return Transmitted(frames, sizes, fps)


def transmit_irradiance(images: list[np.ndarray], fps: float = 30.0, codec: str = "h264", decode: bool = True,
                        bitrate: int | None = None) -> Transmitted:
    """8-bit RGB irradiance images as a live session streams them (srssis.stream.layout: its layout
    and CRF), and, decoded, back as RGB images of their own size (what the client un-tiles)."""
    kind = layout.stream_layout()
    sent = transmit([layout.to_video(i, kind) for i in images], fps, codec, decode, bitrate, crf=layout.stream_crf())
    if decode:
        sent.frames = [layout.from_video(f, i.shape[1], i.shape[0], kind) for f, i in zip(sent.frames, images)]
    return sent
