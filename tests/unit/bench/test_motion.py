"""The motion table's pure parts: the live loop's timeline (which samples each display frame
shows, and with what weight) and the seen/unseen split of a frame's pixels."""

import math

import numpy as np
import pytest

from srssis.bench import motion
from srssis.bench.motion import Shown, Tally, geometry_frame, judged_frames, pose_frame, seen_masks, shown_at, timeline
from srssis.camera import Camera
from srssis.render.sampler import Sample
from srssis.twin.superres import ViewBuffers


def test_a_frame_shows_the_newest_arrived_sample_and_the_one_before_it():
    # 30 fps, 4 samples/s, 250 ms: sample k starts at k/4 s and arrives at k/4 + 0.25 s
    at = lambda frame: shown_at(frame, 30, 4, 0.25)  # noqa: E731
    assert at(7) == Shown(7, pytest.approx(7 / 30), None, None, 1.0)  # 0.233 s: nothing has arrived
    assert (at(8).newer, at(8).older, at(8).alpha) == (0, None, 1.0)  # the first sample alone, shown as it is
    assert (at(15).newer, at(15).older) == (1, 0) and at(15).alpha == pytest.approx(0.0)  # 0.5 s: sample 1 just arrived
    assert at(16).alpha == pytest.approx((16 / 30 - 0.5) * 4)  # eq. 11: blending towards the newer over 1/rate
    assert (at(22).newer, at(22).older) == (1, 0) and at(22).alpha == pytest.approx((22 / 30 - 0.5) * 4)
    assert (at(23).newer, at(23).older) == (2, 1)  # 0.767 s: sample 2 (due at 0.75 s) is there
    assert at(23).alpha == pytest.approx((23 / 30 - 0.75) * 4)


def test_the_weight_grows_from_nought_to_one_between_two_arrivals():
    # 2 samples/s at 30 fps: sample 1 arrives at 0.6 s, sample 2 at 1.1 s
    between = [shown_at(f, 30, 2, 0.1) for f in range(18, 33)]
    assert all((s.newer, s.older) == (1, 0) for s in between)
    alphas = [s.alpha for s in between]
    assert alphas[0] == pytest.approx(0.0) and all(b > a for a, b in zip(alphas, alphas[1:])) and alphas[-1] < 1
    assert shown_at(33, 30, 2, 0.1).newer == 2


def test_a_sample_due_exactly_at_a_frame_is_shown_by_it():
    # 13/30 − 0.1 is 1/3 in exact arithmetic, a hair under it in floating point
    s = shown_at(13, 30, 3, 0.1)
    assert (s.newer, s.older) == (1, 0) and s.alpha == pytest.approx(0.0, abs=1e-6)
    assert shown_at(0, 30, 4, 0.0).newer == 0  # no latency: the first frame shows the first sample


def test_the_server_renders_the_pose_the_client_last_sent():
    assert [pose_frame(k, 4, 30) for k in range(5)] == [0, 7, 15, 22, 30]
    assert [pose_frame(k, 3, 30) for k in range(4)] == [0, 10, 20, 30]  # 10/30 s exactly: that frame's pose


def test_judged_frames_spread_from_the_first_arrival_to_the_end():
    assert judged_frames(30, 30, 4, 0.25, 3) == [8, 18, 29]
    assert judged_frames(120, 30, 4, 0.25, 6) == [8, 30, 52, 75, 97, 119]
    assert judged_frames(30, 30, 4, 0.25, 1) == [8]
    assert judged_frames(10, 30, 4, 0.25, 4) == [8, 9]  # a short path holds fewer
    assert judged_frames(5, 30, 4, 0.25, 3) == []  # the path ends before anything arrives
    frames = timeline(120, 30, 4, 0.25, 6)
    assert [f.frame for f in frames] == [8, 30, 52, 75, 97, 119] and all(f.newer is not None for f in frames)
    assert max(f.newer for f in frames) == 14  # at 3.967 s sample 15 (due at 4.0 s) is not there yet
    with pytest.raises(ValueError):
        timeline(30, 30, 0, 0.25, 3)


def test_lag_grows_with_latency():
    fast, slow = (timeline(120, 30, 4, latency, 6) for latency in (0.0, 0.5))
    age = lambda s: s.time - pose_frame(s.newer, 4, 30) / 30  # noqa: E731
    assert np.mean([age(s) for s in slow]) > np.mean([age(s) for s in fast]) + 0.4


# --- seen and unseen -----------------------------------------------------------------------------

N = 16


def _plane(z_far=5.0, n=N):
    """The camera looking at the plane z = 0 from (0, 0, z_far), and the display's buffers of it
    (rows bottom-up, as WebGL reads them): every pixel covered but the bottom row."""
    cam = Camera.look_at((0, 0, z_far), (0, 0, 0), fov=60, aspect=1.0)
    s = (np.arange(n) + 0.5) / n * 2 - 1
    t = np.tan(np.radians(30)) * z_far
    x, y = np.meshgrid(s * t, s * t)
    pos = np.stack([x, y, np.zeros_like(x)], -1)
    nrm = np.broadcast_to([0.0, 0.0, 1.0], pos.shape).copy()
    covered = np.ones((n, n), bool)
    covered[0] = False  # the bottom row: no geometry
    return cam, ViewBuffers(pos, nrm, np.ones_like(pos), 0 * pos, covered)


def _sample(cam, depth):
    """A sample of the plane (rows top-down) with the view depths given."""
    h, w = depth.shape
    zeros = np.zeros((h, w, 3), np.float32)
    normal = np.broadcast_to(np.float32([0, 0, 1]), (h, w, 3)).copy()
    return Sample(camera=cam, width=w, height=h, spp=1, seed=0, passes=1, radiance=zeros, emission=zeros, albedo=zeros,
                  depth=depth.astype(np.float32), normal=normal, position=zeros, render_ms=0.0)


def test_an_occluder_in_the_samples_top_rows_hides_the_displays_top():
    cam, view = _plane()
    depth = np.full((8, 8), 5.0)
    covered, seen = seen_masks(view, geometry_frame(_sample(cam, depth)))
    assert covered[:-1].all() and not covered[-1].any()  # row 0 at the top: the uncovered row is the last
    assert (seen == covered).all()  # the same camera: everything covered is seen
    depth[:4] = 2.0  # something 3 m nearer in the sample's upper half
    covered, seen = seen_masks(view, geometry_frame(_sample(cam, depth)))
    # (the upper rows, short of the texel around the occluder's edge that the 3×3 depth test accepts)
    assert not seen[: N // 2 - 3].any() and seen[N // 2 : -1].all() and not seen[-1].any()


def test_a_camera_moved_up_did_not_see_the_displays_bottom():
    cam, view = _plane()
    moved = Camera.look_at((0, 2.5, 5), (0, 2.5, 0), fov=60, aspect=1.0)
    _, seen = seen_masks(view, geometry_frame(_sample(moved, np.full((8, 8), 5.0))))
    assert seen[:3].all() and not seen[-4:].any()


def test_errors_are_pooled_over_seen_and_unseen_pixels_apart():
    covered = np.ones((4, 4), bool)
    covered[0, 0] = False  # left out of both
    seen = covered.copy()
    seen[3] = False  # the last row: covered, unseen
    ref = np.full((4, 4, 3), 0.5)
    image = ref + np.where(seen[..., None], 0.01, 0.1)  # 40 dB where seen, 20 dB where not
    image[0, 0] = 0.0  # the uncovered pixel counts only in the whole frame's PSNR
    tally = Tally.empty()
    tally.add(image, ref, covered, seen)
    tally.add(image, ref, covered, seen)
    assert tally.pooled(0) == pytest.approx(40.0) and tally.pooled(1) == pytest.approx(20.0)
    assert tally.counts.tolist() == [22, 8, 8, 30] and len(tally.psnrs) == 2
    assert tally.pooled(2) == pytest.approx(20.0) and tally.fraction(2) == pytest.approx(8 / 30)
    empty = Tally.empty()
    empty.add(image, ref, covered, covered)  # nothing unseen: no figure rather than a made-up one
    assert math.isnan(empty.pooled(1))


def test_pixels_the_older_sample_saw_are_not_counted_as_unseen_by_both_and_filling_the_rest_bounds_the_gain():
    covered = np.ones((4, 4), bool)
    seen = covered.copy()
    seen[2:] = False  # the newest sample missed the last two rows
    older = np.zeros((4, 4), bool)
    older[2] = True  # the one before it saw the third
    ref = np.full((4, 4, 3), 0.5)
    image = ref + np.where(seen[..., None], 0.01, 0.1)
    tally = Tally.empty()
    tally.add(image, ref, covered, seen, older)
    assert tally.counts.tolist() == [8, 8, 4, 16] and tally.pooled(2) == pytest.approx(20.0)
    # the last row as good as the seen pixels: 4 of 16 pixels at 20 dB fewer, the third row as it was
    assert tally.filled[0] == pytest.approx(10 * math.log10(16 / (12 * 1e-4 + 4 * 1e-2)))
    assert tally.psnrs[0] < tally.filled[0]
    alone = Tally.empty()
    alone.add(image, ref, covered, seen)  # no older sample shown: every unseen pixel is unseen by both
    assert alone.counts.tolist() == [8, 8, 8, 16] and alone.filled[0] == pytest.approx(40.0)


def test_the_methods_are_the_ones_the_table_names():
    assert list(motion.SRSSIS_METHODS) == [motion.RAW, motion.DENOISED, motion.ACCUMULATED]
    assert motion.SRSSIS_METHODS[motion.ACCUMULATED] == ("oidn", True) and motion.SRSSIS_METHODS[motion.RAW][1] is False


# --- the report's table --------------------------------------------------------------------------

def _motion_row(method, scale, mean, **extra):
    return {"scene": "cornell", "method": method, "scale": scale, "width": 128, "height": 128, "spp": 16, "rate": 4.0,
            "latency_ms": 250.0, "fps": 30.0, "frames": 6, "psnr_mean": mean, "psnr_worst": mean - 1.5, "worst_time_s": 1.234,
            "psnr_seen": mean + 0.25, "psnr_unseen": mean - 4, "seen_fraction": 0.9, "psnr_unseen_by_both": mean - 6,
            "unseen_by_both_fraction": 0.04, "psnr_both_filled": mean + 0.5, "lag_ms": 400.0, "ceiling": 41.0,
            "margin_met": True, **extra}


def test_the_report_table_gives_each_method_its_gain_over_todays_srssis():
    from srssis.bench.report.motion_table import MOTION

    rows = [_motion_row(m, s, v) for s in (2.0, 4.0) for m, v in ((motion.RAW, 25.0 - s), (motion.ACCUMULATED, 31.5 - s))]
    rows.append(_motion_row(motion.PIXEL, 1.0, 18.0, margin_met=False))
    text = MOTION.markdown({"motion": rows})
    body = [[c.strip() for c in line.strip("|").split("|")] for line in text.splitlines() if line.startswith("| cornell")]
    assert [r[1:3] for r in body] == [["srssis", "×2"], [motion.ACCUMULATED, "×2"], ["srssis", "×4"],
                                      [motion.ACCUMULATED, "×4"], ["pixel streaming", "native"]]
    assert body[1][3:] == ["29.50", "+6.50", "28.00", "1.23 s", "29.75", "25.50", "90.0 %", "4.0 %", "30.00", "400 ms",
                           "41.00"]
    assert body[0][4] == "+0.00" and body[4][4] == "—"
    assert "4 samples/s, 250 ms latency, 16 spp" in text and "cornell fall short of the ceiling margin" in text
    assert "not measured" in MOTION.markdown({})


def test_a_predicted_sample_is_where_a_steady_dolly_will_be_in_the_middle_of_its_use():
    fps, rate, latency = 30.0, 4.0, 0.1  # a horizon of 0.37 s: within srssis.predict's bound
    path = [Camera.look_at((0.01 * i, 1.0, 3.0), (0.01 * i, 1.0, 0.0)) for i in range(60)]  # 0.3 m/s sideways
    k = 3
    frame = motion.pose_frame(k, rate, fps)
    got = motion.predicted_pose(path, k, rate, fps, latency)
    ahead_s = motion.arrival(k, rate, latency) - frame / fps + 1 / rate
    np.testing.assert_allclose(got.position, path[frame].position + [0.3 * ahead_s, 0, 0], atol=1e-9)
    assert motion.predicted_pose(path[:1] * 60, k, rate, fps, latency) == path[0]  # at rest: the pose itself
