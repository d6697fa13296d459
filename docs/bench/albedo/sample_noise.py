"""How much of Table 1's srssis figure is the sample's noise (docs/bench/albedo.md).

Run from the repository root, after a bench run has cached the view's references:
    .venv/bin/python docs/bench/albedo/sample_noise.py room 2 256,2048 ["{'sigma': 1.0}"]
Prints, per sample spp, the client's PSNR against the reference through H.264 and from the
encoder's input bytes; the optional last argument is client options (window.srssis.setOptions).
"""
import ast
import math
import sys
import tempfile
from pathlib import Path

from srssis.bench import quality
from srssis.bench.client import sample_message
from srssis.bench.harness import chromium, serving
from srssis.bench.metrics import psnr
from srssis.bench.references import CEILING_SEEDS, cached_spp
from srssis.bench.run import Settings, bench_scene
from srssis.render.sampler import Sampler
from srssis.stream.sample_io import encode_sample

SIZE = 256


def main(scene_name: str, scale: float, spps: list[int], options: dict) -> None:
    scene = bench_scene(scene_name, Settings(scenes=[scene_name], out=Path("."), pose_names=["default"]))
    view = scene.view("default", SIZE, SIZE)
    sampler = Sampler(scene.data)
    cached = [set(cached_spp(view.path, view.aspect_camera, SIZE, SIZE, seed=s)) for s in CEILING_SEEDS]
    ref, _ = quality.reference(view.path, view.aspect_camera, SIZE, SIZE, max(cached[0] & cached[1]))
    with tempfile.TemporaryDirectory() as profile, chromium(Path(profile)) as context, serving(default_scene=scene_name) as server:
        page = context.new_page()
        quality.open_view(page, server, view)
        w = math.ceil(SIZE / scale)
        camera = view.aspect_camera.with_aspect(1)
        page.evaluate("(o) => window.srssis.setOptions(o)", {"scale": scale, "msaa": True, **options})
        for spp in spps:
            sample = quality.render_sample(sampler, view, camera, w, w, spp, quality.SAMPLE_SEED)
            through_codec = quality.show_samples(page, view.scene, [quality.streamed_sample(sample, view.scene, "h264")[0]])
            encoded, _ = encode_sample(sample)
            lossless = quality.show_samples(page, view.scene, [sample_message(sample, view.scene, encoded=encoded)])
            print(f"{spp} spp: H.264 {psnr(through_codec, ref):.2f} dB, encoder input {psnr(lossless, ref):.2f} dB", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], float(sys.argv[2]), [int(x) for x in sys.argv[3].split(",")],
         ast.literal_eval(sys.argv[4]) if len(sys.argv) > 4 else {})
