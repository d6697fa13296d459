"""One framer per mode, on synthetic samples: irradiance mapped with the frame's own Imax, or
tone-mapped radiance; and the video out that numbers, encodes and describes each frame."""

import json

import av
import numpy as np
import pytest

from srssis.camera import Camera
from srssis.serve.protocol import PoseMessage
from srssis.serve.session.framing import FRAMERS, SENT_IMAGES_KEPT, IrradianceFramer, RadianceFramer, VideoOut
from srssis.stream import codec, layout
from srssis.stream.display import to_display
from srssis.stream.encoder import read_code

POSE = PoseMessage(type="pose", seq=7, camera=Camera.look_at((0, 1, 3), (0, 1, 0)), t=1234.5)


def test_the_modes_are_the_framers():
    assert set(FRAMERS) == {"srssis", "pixel"}
    assert FRAMERS["srssis"].sample_size(192, 144, 4) == (48, 36) and FRAMERS["srssis"].sample_size(190, 10, 4) == (48, 3)
    assert FRAMERS["pixel"].sample_size(192, 144, 4) == (192, 144)


def test_the_irradiance_framer_maps_irradiance_with_the_frames_own_imax(make_sample):
    sample = make_sample()
    picture, meta = IrradianceFramer().frame(sample, "cornell")
    assert meta["layout"] == layout.stream_layout()
    image = layout.from_video(picture, sample.width, sample.height, meta["layout"])
    assert image.dtype == np.uint8 and image.shape == (sample.height, sample.width, 3)
    mapping = codec.Mapping(imax=meta["imax"], a=meta["a"], b=meta["b"])
    assert mapping == codec.mapping_for(codec.adaptive_imax(sample.irradiance, sample.valid))  # this frame's own Imax
    assert np.array_equal(image, codec.encode(sample.irradiance, mapping))
    assert meta["imax"] > 1 and np.allclose(codec.decode(image, mapping), sample.irradiance, rtol=0.05, atol=0.01)
    assert (meta["scene"], meta["spp"], meta["width"]) == ("cornell", sample.spp, sample.width)


def test_the_radiance_framer_sends_what_the_client_would_show(make_sample):
    sample = make_sample()
    image, meta = RadianceFramer().frame(sample, "cornell")
    assert np.array_equal(image, to_display(sample.radiance))
    assert meta["imax"] == 1.0 and meta["b"] == 1.0  # bytes are display values: the linear map


def test_video_out_numbers_encodes_and_describes_each_frame(make_sample):
    out = VideoOut(FRAMERS["srssis"], "cornell", "h264", bitrate=1_500_000, frame_rate=4.0)
    decoder = av.CodecContext.create("h264", "r")
    for seq in range(SENT_IMAGES_KEPT + 2):
        packets, text = out.encode(make_sample(seed=seq), POSE, render_ms=3.456, converged=seq > 0)
        message = json.loads(text)
        assert (message["type"], message["seq"], message["pose_seq"], message["pose_t"]) == ("frame", seq, 7, 1234.5)
        assert message["meta"]["mode"] == "srssis" and message["meta"]["render_ms"] == 3.46
        assert message["meta"]["total_render_ms"] == 12.0 and message["converged"] == (seq > 0)
        assert message["bytes"] == sum(p.size for p in packets) > 0
        frames = [f for p in packets for f in decoder.decode(p)]
        assert [read_code(f.to_ndarray(format="rgb24")) for f in frames] == [seq]  # the pixels name their message
        out.sent()
    assert sorted(out.sent_images) == list(range(2, SENT_IMAGES_KEPT + 2))  # the last few, as encoded


@pytest.mark.parametrize("mode", ["srssis", "pixel"])
def test_the_frame_meta_names_the_mode(make_sample, mode):
    _, text = VideoOut(FRAMERS[mode], "cornell", "vp8", bitrate=500_000, frame_rate=4.0).encode(make_sample(), POSE, 1.0, False)
    assert json.loads(text)["meta"]["mode"] == mode


def test_the_frame_meta_has_the_denoise_time_the_history_and_the_sessions_options(make_sample):
    out = VideoOut(FRAMERS["srssis"], "cornell", "h264", bitrate=1_500_000, frame_rate=4.0)
    _, text = out.encode(make_sample(spp=8), POSE, 1.0, False, session={"accumulate": True})
    meta = json.loads(text)["meta"]
    assert (meta["denoise"], meta["denoise_ms"], meta["history_spp"], meta["accumulate"]) == ("off", 0.0, 8.0, True)


def test_a_planar_picture_holds_each_channel_as_a_grey_tile(make_sample):
    """Grey tiles have flat chroma, so 4:2:0 cannot move one channel's value into another's."""
    sample = make_sample()
    rgb, _ = IrradianceFramer().frame(sample, "cornell")
    rgb = layout.from_video(rgb, sample.width, sample.height, layout.stream_layout())
    picture = layout.to_video(rgb, layout.PLANAR)
    assert picture.shape == (sample.height, 3 * sample.width, 3)
    assert (picture == picture[..., :1]).all()  # R = G = B: grey
    assert np.array_equal(picture[:, sample.width : 2 * sample.width, 0], rgb[..., 1])
    assert np.array_equal(layout.from_video(picture, sample.width, sample.height, layout.PLANAR), rgb)
    assert np.array_equal(layout.from_video(rgb, sample.width, sample.height, layout.RGB), rgb)
