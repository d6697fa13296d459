"""How close a decoded live frame must come to what went into the server's encoder (test_live.py,
test_live_denoise.py).

Every channel travels as luma (the planar layout: srssis.stream.layout), so every channel of every
pixel comes back close. Measured through PyAV at CRF 20, cornell 80x60 to 128x128: median 1 level,
99th percentile 6-7, at most 11-14, bias -0.5. In the rgb layout 4:2:0 chroma moved colour by up to
75-89 levels along edges. A wrong matrix or range would leave a cast ((200, 100, 50) read as (209,
107, 46) with BT.601 for BT.709)."""

import numpy as np


def assert_decoded_close(received: np.ndarray, sent: np.ndarray, bias_levels: float = 1.0) -> None:
    """received, sent: H x W x 3 bytes (as floats) of the same frame; bias_levels: the most any
    channel's mean may move (an inter frame's is larger than a keyframe's)."""
    assert received.shape == sent.shape
    err = np.abs(received - sent)
    assert np.median(err) <= 1.5 and np.percentile(err, 99) <= 10 and err.max() <= 32, (np.percentile(err, [50, 99]), err.max())
    bias = (received - sent).mean(axis=(0, 1))
    assert np.abs(bias).max() <= bias_levels, bias
