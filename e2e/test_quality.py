"""Quality of the real client against converged Mitsuba references (cached on disk, see
srssis.references): the shader in headless Chromium, real samples, the shared display transform."""

from srssis.bench.quality import SAMPLE_SEED, client_image, display, measure, redraw
from srssis.gltf import load_gltf
from srssis.metrics import psnr
from srssis.references import reference_radiance, reference_sample
from srssis.scenes import registry


def test_cornell_x2_against_a_converged_reference(page, server):
    rows = {r["method"]: r for r in measure(page, server, "cornell", "default", 400, [2], ref_spp=1024, sample_spp=1024)}
    ours, centre, bilinear = (rows[m]["psnr"] for m in ("srssis", "srssis (no MSAA)", "bilinear irradiance"))
    ceiling = rows["srssis"]["ceiling"]
    print(f"cornell x2: SRSSIS {ours:.2f} dB (MSAA), {centre:.2f} dB (centre), bilinear {bilinear:.2f} dB, ceiling {ceiling:.2f} dB")
    assert ours >= 30.0
    assert ceiling >= ours + 6.0
    assert centre > bilinear  # same pixel-centre footing, same inputs


def _moved_sideways(camera, metres):
    m = camera.matrix.copy()
    m[:3, 3] += m[:3, 0] * metres
    return camera.model_copy(update={"matrixWorld": m.T.ravel().tolist()})


def test_outer_filter_helps_after_a_1m_lateral_move(page, server):
    scene, size, scale = "room", 200, 2
    start = load_gltf(registry.builtin_path(scene)).poses["default"].with_aspect(1.0)
    moved = _moved_sideways(start, 1.0)
    reference = display(reference_radiance(scene, moved, size, size, 1024))
    sample = reference_sample(scene, start, size // scale, size // scale, 1024, seed=SAMPLE_SEED)
    on = psnr(client_image(page, server, scene, moved, size, size, scale, [sample], outer=1), reference)
    off = psnr(redraw(page, outer=False), reference)
    print(f"room, 1 m lateral, x2: outer on {on:.2f} dB, off {off:.2f} dB")
    assert on > off
