"""What a resting view's jitter cycle can reach at most: a full-resolution sample (x1), its paths
from each pixel's centre or spread over the pixel, shown by the client, against native pixel
streaming and x2, on one scene's default pose (docs/bench/history.md, "The atrium's gap at rest").

    .venv/bin/python docs/bench/history/full_resolution.py SIZE SCENE [SPP]
"""

import sys
from pathlib import Path

from srssis.bench import quality as Q
from srssis.bench.harness import serving
from srssis.bench.metrics import psnr
from srssis.bench.run import Settings, _browser, bench_scene
from srssis.render.sampler import Sampler


def main(size: int, scene_arg: str, spp: int = 256) -> None:
    scene = bench_scene(scene_arg, Settings(scenes=[scene_arg], out=Path("."), width=size, height=size))
    sampler = Sampler(scene.data)
    view = scene.view("default", size, size)
    images = {}
    with _browser() as context, serving(default_scene=scene.arg) as server:
        page = context.new_page()
        Q.open_view(page, server, view)
        for name, scale, footprint in (("x1, from the pixel centres", 1, 0.0), ("x1, over the pixels", 1, 1.0),
                                       ("x2, one sample", 2, 0.0), ("x2, one sample over its pixels", 2, 0.5)):
            side = size // scale
            sample = Q.render_sample(sampler, view, view.aspect_camera.with_aspect(1.0), side, side, spp, Q.SAMPLE_SEED,
                                     footprint=footprint)
            page.evaluate("(o) => window.srssis.setOptions(o)", {"scale": scale, "msaa": True})
            message, _, _, _ = Q.streamed_sample(sample, view.scene, "h264")
            images[name] = Q.show_samples(page, view.scene, [message])
        images["native pixel streaming"] = Q.native_case(sampler, view, spp, Q.SAMPLE_SEED, "h264").images[Q.NATIVE]
    ref, noise = Q.adequate_reference(view, 512, 4096, lambda r: max(psnr(i, r) for i in images.values()), sampler=sampler)
    for name, image in images.items():
        print(f"{name:28s} {psnr(image, ref):6.2f} dB")
    print(f"reference: {noise['spp']} spp, ceiling {noise['ceiling']:.2f} dB")


if __name__ == "__main__":
    main(int(sys.argv[1]), sys.argv[2], *(int(a) for a in sys.argv[3:4]))
