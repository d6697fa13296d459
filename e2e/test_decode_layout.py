"""The decode pass against its NumPy twin, in both layouts (srssis.stream.layout): a planar picture
(the channels as grey tiles) decodes to the same irradiance as the colour picture of the same bytes,
and both to srssis.stream.codec.decode of those bytes."""

import numpy as np
import pytest

from srssis.bench.client import open_client, read_sample_buffers, sample_message
from srssis.render.sampler import Sampler
from srssis.scene import registry
from srssis.scene.gltf import load_gltf
from srssis.stream import codec, layout
from srssis.stream.sample_io import encode_sample

SCENE, W, H = "cornell", 48, 36


@pytest.mark.parametrize("kind", [layout.PLANAR, layout.RGB])
def test_the_decode_pass_reads_each_layout_as_its_twin(page, server, kind):
    data = load_gltf(registry.builtin_path(SCENE))
    sample = Sampler(data).render(data.poses["default"].with_aspect(W / H), W, H, spp=4, seed=0)
    encoded, mapping = encode_sample(sample)
    picture = layout.to_video(encoded, kind)
    assert np.array_equal(layout.from_video(picture, W, H, kind), encoded)
    message = sample_message(sample, SCENE, encoded=picture)
    message["meta"]["layout"] = kind
    open_client(page, server, scene=SCENE, width=2 * W, height=2 * H, scale=2)
    page.evaluate("(m) => window.srssis.loadSample(m)", message)
    irradiance, _, meta = read_sample_buffers(page, "newer")
    assert (meta["width"], meta["height"]) == (W, H)
    twin = codec.decode(layout.from_video(picture, W, H, kind), mapping)
    np.testing.assert_allclose(np.flipud(irradiance[..., :3]), twin, rtol=1e-5, atol=1e-6)
    assert twin.std() > 0  # a lit picture: the tiles' channels differ
