"""Quality of the real client against converged Mitsuba references (cached on disk, see
srssis.bench.references): the shader in headless Chromium, samples through the real H.264 codec, the
shared display transform."""

from srssis.bench import albedo, outer, quality
from srssis.bench.rows import ALBEDO_CENTRES, ALBEDO_FOOTPRINT, ALBEDO_MSAA, ALBEDO_ONE_TAP
from srssis.scene.gltf import load_gltf
from srssis.bench.metrics import psnr
from srssis.render.sampler import Sampler
from srssis.scene import registry


def _view(scene: str, size: int, camera=None) -> quality.View:
    path = registry.builtin_path(scene)
    return quality.View(scene, path, "default", camera or load_gltf(path).poses["default"], size, size)


def test_cornell_x2_against_a_converged_reference(page, server):
    view = _view("cornell", 96)
    sampler = Sampler(view.path)
    quality.open_view(page, server, view)
    case = quality.magnified_case(page, sampler, view, 2, 1024, quality.SAMPLE_SEED, "h264")
    rows, _, noise, _ = quality.judge(view, [case], 1024, 2048)  # 2048 per seed where 1024 stands < 6 dB above
    by = {r["method"]: r for r in rows}
    ours, centre, bilinear = (by[m]["psnr"] for m in (quality.SRSSIS, quality.NO_MSAA, quality.BILINEAR))
    print(f"cornell x2: SRSSIS {ours:.2f} dB (MSAA), {centre:.2f} dB (centre), bilinear {bilinear:.2f} dB, "
          f"bicubic radiance {by[quality.BICUBIC]['psnr']:.2f}, EASU {by[quality.EASU]['psnr']:.2f}, ceiling {noise['ceiling']:.2f} dB")
    assert ours >= 30.0
    assert noise["ceiling"] >= ours + 6.0
    assert centre > bilinear  # same pixel-centre footing, same inputs
    assert 0.8 < by[quality.SRSSIS]["ssim"] <= 1 and 0 < by[quality.SRSSIS]["flip"] < 0.2
    assert by[quality.SRSSIS]["flip"] < by[quality.BICUBIC]["flip"]  # G-buffer edges against blurred radiance


# The outer filter's gain is on the pixels the sample never saw, above the noise of both: the same
# sample and reference judge on and off, so the reference's noise adds to both errors alike.
# Measured (room, x2, on - off): 160² with 512 spp for both +0.12 dB in 115 s; 128² with these
# +0.15 dB in 31 s (a CI-time cut; 128 and 64 spp: +0.11 dB).
SAMPLE_SPP_1M, REFERENCE_SPP_1M = 256, 128


def test_outer_filter_helps_after_a_1m_lateral_move(page, server):
    size, scale = 128, 2
    present = _view("room", size)
    sampler = Sampler(present.path)
    quality.open_view(page, server, present)
    before = outer.MOVES["1 m lateral"](present.aspect_camera)  # where the sample was taken
    sample = quality.render_sample(sampler, present, before, size // scale, size // scale, SAMPLE_SPP_1M, quality.SAMPLE_SEED)
    message, *_ = quality.streamed_sample(sample, "room", "h264")
    reference, _ = quality.reference(present.path, present.aspect_camera, size, size, REFERENCE_SPP_1M)
    on = psnr(quality.show_samples(page, "room", [message], scale=scale, outer=True), reference)
    off = psnr(quality.redraw(page, outer=False), reference)
    print(f"room, 1 m lateral, x2: outer on {on:.2f} dB, off {off:.2f} dB")
    assert on > off


def test_room_albedo_is_the_references_with_the_footprint_taps(page, server):
    """The texture-filtering table's producer on the textured room: the client's albedo with its
    footprint taps against the reference's box-filtered albedo, far above one lookup per pixel."""
    view = _view("room", 160)
    sampler = Sampler(view.path)
    quality.open_view(page, server, view)
    rows = albedo.measure(page, view, sampler, spp=512)
    by = {(r["method"], r["readout"]): r for r in rows}
    print("room albedo, 160²: " + ", ".join(f"{m} {o}: {r['psnr']:.2f} dB" for (m, o), r in by.items())
          + f"; ceiling {rows[0]['ceiling']:.2f} dB")
    taps, one = by[ALBEDO_FOOTPRINT, ALBEDO_MSAA], by[ALBEDO_ONE_TAP, ALBEDO_MSAA]
    assert taps["psnr"] >= 33.0 and taps["psnr"] >= one["psnr"] + 6.0
    assert by[ALBEDO_FOOTPRINT, ALBEDO_CENTRES]["psnr"] >= by[ALBEDO_ONE_TAP, ALBEDO_CENTRES]["psnr"] + 3.0
    assert all(r["mean_difference"] < 0.01 for r in rows)  # no colour-space or UV slip
    assert taps["ceiling"] >= taps["psnr"] + 6.0
    assert page.evaluate("() => window.srssis.options.texture_taps") > 1  # the client's default is back
