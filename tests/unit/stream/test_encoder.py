"""The sample video stream: frame codes and colours survive the real encoders and decoders."""

import av
import numpy as np
import pytest

from srssis import conventions
from srssis.stream.encoder import FrameEncoder, frame_size, read_calibration, read_code, with_code

MATRIX = {"h264": "ITU709", "vp8": "ITU601"}


def _decode_all(codec, packets):
    dec = av.CodecContext.create(codec, "r")
    return [f.reformat(format="rgb24", src_colorspace=MATRIX[codec]).to_ndarray() for p in packets for f in dec.decode(p.packet)]


@pytest.mark.parametrize("codec", ["h264", "vp8"])
@pytest.mark.parametrize("size", [(100, 75), (33, 20), (150, 150)])
def test_codes_and_flat_colours_survive_the_codec(codec, size):
    w, h = size
    rng = np.random.default_rng(1)
    enc = FrameEncoder(codec, bitrate=1_500_000)
    seqs = [0, 1, 2, 65535, 65536 + 7, 12345]
    images, packets = [], []
    for i, seq in enumerate(seqs):
        img = np.empty((h, w, 3), np.uint8)
        img[:] = rng.integers(20, 236, 3)  # a flat colour per frame
        images.append(img)
        packets += enc.encode(with_code(img, seq), pts=i * 3000)
    decoded = _decode_all(codec, packets)
    assert len(decoded) == len(seqs)
    for seq, img, frame in zip(seqs, images, decoded):
        assert frame.shape[:2] == frame_size(w, h)[::-1]
        assert read_code(frame) == seq % 65536
        expected = np.array(conventions.constants()["stream"]["calibration"])
        assert np.abs(read_calibration(frame).astype(int) - expected).max() <= (4 if codec == "h264" else 6)
        inner = frame[2 : h - 2, 2 : w - 2].astype(int)
        # H.264 (the default) within 4 levels through swscale both ways (Chromium: 2, see e2e); VP8 (the fallback) quantizes its P-frames harder
        assert np.abs(inner - img[0, 0].astype(int)).max() <= (4 if codec == "h264" else 6)


def test_encoder_reports_its_bytes_and_keyframes():
    enc = FrameEncoder("h264", keyframe_interval=3)
    img = np.full((60, 80, 3), 128, np.uint8)
    packets = [p for i in range(6) for p in enc.encode(with_code(img, i), pts=i * 3000)]
    assert [p.keyframe for p in packets] == [True, False, False, True, False, False]
    assert enc.bytes_out == sum(p.size for p in packets) > 0


def test_unknown_codec_is_refused():
    with pytest.raises(ValueError, match="unknown codec"):
        FrameEncoder("mjpeg")
