"""A live session's sampling decisions, without a browser or an event loop: the spp budget from
the measured cost, refinement up to max_spp, quiet at convergence, a fresh start on a new pose."""

from types import SimpleNamespace

import pytest

from srssis.camera import Camera
from srssis.serve.protocol import OptionsMessage, PingMessage, PoseMessage
from srssis.serve.session.options import SessionOptions
from srssis.serve.session.scheduler import FIRST_SPP, MOVING_SPP_RANGE, Render, Resend, Scheduler

W, H, SCALE = 192, 144, 4
PIXELS = (W // SCALE) * (H // SCALE)


def _options(**kw) -> SessionOptions:
    return SessionOptions(**{"scene": "cornell", "scene_path": "cornell.glb", "width": W, "height": H, "scale": SCALE, **kw})


def _pose(seq: int, x: float = 0.0) -> PoseMessage:
    return PoseMessage(type="pose", seq=seq, camera=Camera.look_at((x, 1, 3), (0, 1, 0)))


def _render(scheduler: Scheduler, step: Render, ms_per_path: float = 1e-3):
    """What the session does with a Render step: the sample it gets (spp added up), the measured
    cost, and the sample sent."""
    spp = step.spp + (step.previous.spp if step.previous is not None else 0)
    sample = SimpleNamespace(camera=step.camera, width=step.width, height=step.height, spp=spp)
    scheduler.measured(ms_per_path * step.spp * step.width * step.height, step.spp, step.width * step.height)
    scheduler.sent(sample)
    return sample


def test_no_pose_no_work():
    scheduler = Scheduler(_options())
    assert scheduler.next() is None
    assert scheduler.receive(PingMessage(type="ping")) is False and scheduler.next() is None


def test_the_first_sample_takes_the_first_spp_then_the_budget_from_the_measured_cost():
    scheduler = Scheduler(_options(target_rate=4))
    scheduler.receive(_pose(0))
    step = scheduler.next()
    assert isinstance(step, Render) and step.spp == FIRST_SPP and step.previous is None
    assert (step.width, step.height) == (W // SCALE, H // SCALE)
    scheduler.measured(100.0, 4, PIXELS)  # 100 ms for 4 spp: a 250 ms frame affords 10
    assert scheduler.budget_spp(PIXELS) == 10
    scheduler.measured(50.0, 4, PIXELS)  # the cost is the mean of the last measure and this one
    assert scheduler.cost_ms_per_path == pytest.approx(0.5 * (100 + 50) / (4 * PIXELS))
    assert scheduler.budget_spp(PIXELS) == int(250 / 75 * 4)


@pytest.mark.parametrize("ms_for_4_spp,expected", [(1e-3, MOVING_SPP_RANGE[1]), (1e5, MOVING_SPP_RANGE[0])], ids=["cheap", "dear"])
def test_the_budget_is_clamped_to_the_spp_range(ms_for_4_spp, expected):
    scheduler = Scheduler(_options())
    scheduler.measured(ms_for_4_spp, 4, PIXELS)
    assert scheduler.budget_spp(PIXELS) == expected


def test_a_resting_view_is_refined_up_to_max_spp_never_beyond_then_goes_quiet():
    scheduler = Scheduler(_options(target_rate=4, max_spp=20))
    scheduler.receive(_pose(0))
    scheduler.measured(250.0, 8, PIXELS)  # a frame's budget is 8 spp
    spps, refined = [], []
    while (step := scheduler.next()) is not None:
        refined.append(step.previous is not None)
        spps.append(_render(scheduler, step, ms_per_path=250.0 / (8 * PIXELS)).spp)
    assert spps == [8, 16, 20] and refined == [False, True, True]  # the last step only what is left
    assert scheduler.converged(scheduler.sample)
    assert scheduler.next() is None  # quiet


def test_a_converged_view_sends_its_last_frame_again_when_a_keyframe_is_due():
    scheduler = Scheduler(_options(max_spp=4))
    scheduler.receive(_pose(0))
    last = _render(scheduler, scheduler.next())
    assert scheduler.next(keyframe_due=False) is None
    step = scheduler.next(keyframe_due=True)
    assert isinstance(step, Resend) and step.sample is last and step.pose.seq == 0


def test_a_new_pose_starts_afresh_and_older_poses_are_ignored():
    scheduler = Scheduler(_options(max_spp=4))
    scheduler.receive(_pose(5))
    _render(scheduler, scheduler.next())
    assert scheduler.next() is None  # converged
    assert scheduler.receive(_pose(3, x=1.0)) is False  # late: coalesced away
    assert scheduler.next() is None
    assert scheduler.receive(_pose(6, x=0.5)) is True
    step = scheduler.next()
    assert isinstance(step, Render) and step.previous is None and step.pose.seq == 6
    assert step.camera == _pose(6, x=0.5).camera.with_aspect(W / H)


def test_changed_options_start_afresh_at_the_new_sample_size():
    scheduler = Scheduler(_options(max_spp=4))
    scheduler.receive(_pose(0))
    _render(scheduler, scheduler.next())
    assert scheduler.receive(OptionsMessage(type="options", scale=2, max_spp=64)) is True
    step = scheduler.next()
    assert step.previous is None and (step.width, step.height) == (W // 2, H // 2)
    assert scheduler.options.max_spp == 64 and scheduler.options.target_rate == 4.0  # unset: unchanged


def test_pixel_mode_samples_at_the_display_size():
    scheduler = Scheduler(_options(mode="pixel"))
    scheduler.receive(_pose(0))
    step = scheduler.next()
    assert (step.width, step.height) == (W, H)


@pytest.mark.parametrize("change", [{"denoise": "off"}, {"accumulate": False}])
def test_denoise_or_accumulate_changed_renders_the_view_again(change):
    scheduler = Scheduler(_options(max_spp=4))
    scheduler.receive(_pose(0))
    _render(scheduler, scheduler.next())
    assert scheduler.next() is None  # converged
    assert scheduler.receive(OptionsMessage(type="options", **change)) is True
    step = scheduler.next()
    assert isinstance(step, Render) and step.previous is None
    assert all(getattr(scheduler.options, k) == v for k, v in change.items())
    assert scheduler.options.scale == SCALE  # unset: unchanged


def test_a_sample_decided_before_an_options_change_is_sent_but_not_refined():
    scheduler = Scheduler(_options(max_spp=64))
    scheduler.receive(_pose(0))
    step = scheduler.next()  # rendering with denoise oidn ...
    scheduler.receive(OptionsMessage(type="options", denoise="off"))  # ... when the client turns it off
    spp = step.spp
    scheduler.sent(SimpleNamespace(camera=step.camera, width=step.width, height=step.height, spp=spp), step)
    again = scheduler.next()
    assert again.previous is None and again.options_version == scheduler.options_version  # afresh, not refined
    sample = SimpleNamespace(camera=again.camera, width=again.width, height=again.height, spp=again.spp)
    scheduler.sent(sample, again)
    assert scheduler.next().previous is sample  # decided after the change: refined


def test_a_new_view_takes_no_more_than_max_spp_however_cheap():
    scheduler = Scheduler(_options(max_spp=6))
    scheduler.measured(1.0, 64, PIXELS)  # cheap: the budget is the range's top
    scheduler.receive(_pose(0))
    step = scheduler.next()
    assert scheduler.budget_spp(PIXELS) == MOVING_SPP_RANGE[1] and step.spp == 6 and step.previous is None
    _render(scheduler, step)
    assert scheduler.next() is None  # converged at once
