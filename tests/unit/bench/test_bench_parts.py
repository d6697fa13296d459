"""The bench's own pieces, without a browser: the video round trip, poses files, the camera path,
the seen-pixel mask, and the image metrics."""

import json

import numpy as np
import pytest

from srssis import SrssisError
from srssis.bench.latency import new_views
from srssis.bench.path import bench_path
from srssis.bench.run import load_poses
from srssis.bench.video import transmit
from srssis.camera import Camera
from srssis.scene.gltf import load_gltf
from srssis.bench.metrics import flip, ssim
from srssis.scene import registry
from srssis.twin.superres import SampleFrame, ViewBuffers, seen_by_sample


def _gradient(h=50, w=70):
    y, x = np.mgrid[0:h, 0:w]
    return np.stack([x * 3, y * 4, (x + y) * 2], -1).clip(0, 255).astype(np.uint8)


def test_transmit_returns_each_frame_decoded_and_its_size():
    image = _gradient()
    sent = transmit([image, image, 255 - image])
    assert [f.shape for f in sent.frames] == [image.shape] * 3
    assert sent.bytes_per_frame[0] > sent.bytes_per_frame[1]  # a keyframe, then a P frame of the same image
    error = np.abs(sent.frames[0].astype(int) - image).max(-1)
    assert np.percentile(error, 99) <= 6  # the last rows too: the code strip starts on its own macroblock row
    assert np.abs(sent.frames[2].astype(int) - (255 - image)).mean() < 2
    assert sent.bytes_per_s == pytest.approx(sum(sent.bytes_per_frame) / (3 / 30))


def test_poses_file_takes_states_and_look_ats(tmp_path):
    state = Camera.look_at((0, 1, 3), (0, 1, 0), fov=50).model_dump()
    path = tmp_path / "poses.json"
    path.write_text(json.dumps({"poses": {"a": state, "b": {"eye": [1, 2, 3], "target": [0, 0, 0], "fov": 40}}}))
    poses = load_poses(path)
    assert list(poses) == ["a", "b"] and poses["b"].fov == 40
    assert np.allclose(poses["b"].position, [1, 2, 3])
    path.write_text(json.dumps({"bad": {"eye": [1, 2, 3]}}))
    with pytest.raises(SrssisError, match="pose 'bad'"):
        load_poses(path)
    path.write_text("[1, 2")
    with pytest.raises(SrssisError, match="not valid JSON"):
        load_poses(path)


def test_bench_path_has_the_asked_length_and_starts_at_the_path_or_pose():
    scene = load_gltf(registry.resolve("cornell"))
    cams = bench_path(scene, scene.poses, fps=30, seconds=2)
    assert len(cams) == 60
    scene.camera_paths.clear()  # a user scene without a path: dolly from its one pose
    pose = scene.poses["default"]
    cams = bench_path(scene, {"p": pose}, fps=30, seconds=3)
    assert len(cams) == 90 and np.allclose(cams[0].position, pose.position)
    assert np.isclose(max(np.linalg.norm(c.position - pose.position) for c in cams), 0.5, atol=0.02)


def test_latency_times_only_poses_that_show_a_new_view():
    a = Camera.look_at((0, 0, 5), (0, 0, 0), fov=60, aspect=1.0)
    b = Camera.look_at((1, 0, 5), (0, 0, 0), fov=60, aspect=1.0)
    nearer_clip = a.model_copy(update={"near": a.near * 1.0001})  # snapped to the same clip planes
    # the opening view again, a repeat, and a camera whose sample is the same view: none is timed
    assert new_views(a, [a, nearer_clip, b, b, a], 96, 96) == [b, a]


def _plane_view(z_far=5.0, n=32):
    """A view of the plane z = 0 from (0, 0, z_far): every pixel covered, normals +z."""
    cam = Camera.look_at((0, 0, z_far), (0, 0, 0), fov=60, aspect=1.0)
    s = (np.arange(n) + 0.5) / n * 2 - 1
    t = np.tan(np.radians(30)) * z_far
    x, y = np.meshgrid(s * t, s * t)
    pos = np.stack([x, y, np.zeros_like(x)], -1)
    nrm = np.broadcast_to([0.0, 0.0, 1.0], pos.shape).copy()
    ones = np.ones_like(pos)
    return cam, ViewBuffers(pos, nrm, ones, 0 * ones, np.ones((n, n), bool))


def test_seen_by_sample_marks_out_of_frame_and_occluded_pixels():
    cam, view = _plane_view()
    depth = np.full((16, 16), 5.0)
    frame = SampleFrame(cam, np.zeros((16, 16, 3)), np.concatenate([np.zeros((16, 16, 3)), depth[..., None]], -1))
    assert seen_by_sample(view, frame).all()
    occluded = frame.gbuffer.copy()
    occluded[:, :8, 3] = 2.0  # something 3 m nearer hides the left half
    seen = seen_by_sample(view, SampleFrame(cam, frame.irradiance, occluded))
    assert not seen[:, :14].any() and seen[:, 18:].all()
    moved = cam.model_copy(update={"matrixWorld": Camera.look_at((2.5, 0, 5), (2.5, 0, 0), fov=60).matrixWorld})
    seen = seen_by_sample(view, SampleFrame(moved, frame.irradiance, frame.gbuffer))
    assert 0.2 < seen.mean() < 0.8 and not seen[:, 0].any()


def test_ssim_and_flip_rank_a_worse_image_lower():
    rng = np.random.default_rng(1)
    ref = rng.random((48, 48, 3))
    slight, strong = (np.clip(ref + s * rng.standard_normal(ref.shape), 0, 1) for s in (0.02, 0.2))
    assert ssim(ref, ref) == pytest.approx(1.0) and ssim(ref, slight) > ssim(ref, strong)
    assert flip(ref, ref)[0] == 0 and 0 < flip(ref, slight)[0] < flip(ref, strong)[0]
    assert flip(ref, strong)[1].shape[:2] == (48, 48)
