"""A live session's sampling decisions, without a browser or an event loop: the spp budget from
the measured cost, refinement up to max_spp, quiet at convergence, a fresh start on a new pose."""

from types import SimpleNamespace

import pytest

from srssis.camera import Camera
from srssis.render import jitter
from srssis.serve.protocol import OptionsMessage, PingMessage, PoseMessage, ShownMessage
from srssis.serve.session.options import SessionOptions
from srssis.serve.session.cost import CostMemory, RenderCost
from srssis.serve.session.scheduler import FIRST_SPP, MAX_RESENDS, MOVING_SPP_RANGE, SHOWN_WAIT_S, Render, Resend, Scheduler

W, H, SCALE = 192, 144, 4
PIXELS = (W // SCALE) * (H // SCALE)


def _options(**kw) -> SessionOptions:
    """A session's options; jitter off but where a test turns it on (one grid: refinement is the plain progressive one)."""
    return SessionOptions(**{"scene": "cornell", "scene_path": "cornell.glb", "width": W, "height": H, "scale": SCALE, "jitter": False, **kw})


def _pose(seq: int, x: float = 0.0) -> PoseMessage:
    return PoseMessage(type="pose", seq=seq, camera=Camera.look_at((x, 1, 3), (0, 1, 0)))


def _render(scheduler: Scheduler, step: Render, ms_per_path: float = 1e-3, seq: int | None = None):
    """What the session does with a Render step: the sample it gets (spp added up), the measured
    cost, and the sample sent (in frame `seq`)."""
    spp = step.spp + (step.previous.spp if step.previous is not None else 0)
    sample = SimpleNamespace(camera=step.camera, width=step.width, height=step.height, spp=spp)
    scheduler.measured(ms_per_path * step.spp * step.width * step.height, step.spp, step.width * step.height)
    scheduler.sent(sample, step, seq=seq)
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


@pytest.mark.parametrize("scale", [2, 3])
def test_a_resting_view_is_refined_in_a_cycle_of_jittered_grids(scale):
    """Jittered samples at rest: after the view's first sample (jittered as every new view is, and
    no grid's), every refinement renders the grid with the fewest paths, in the cycle's order,
    each refining its own grid's last sample, until every grid of the k × k cycle has max_spp;
    then quiet (a keyframe: the last one again)."""
    scheduler = Scheduler(_options(target_rate=4, max_spp=16, scale=scale, jitter=True))
    pixels = (W // scale) * (H // scale)
    scheduler.receive(_pose(0))
    scheduler.measured(250.0, 8, pixels)  # a frame's budget is 8 spp
    steps = []
    while (step := scheduler.next()) is not None:
        steps.append(step)
        _render(scheduler, step, ms_per_path=250.0 / (8 * pixels))
    cycle = jitter.sequence(scale)
    # 8 spp each: the first sample, every grid once, then every grid again (to 16), in the cycle's order
    assert [tuple(s.camera.jitter) for s in steps] == [cycle[0]] + list(cycle) + list(cycle)
    assert [s.grid for s in steps] == [False] + [True] * (2 * len(cycle))
    assert set(scheduler.grids) == set(cycle) and all(scheduler.grids[g].spp == 16 for g in cycle)
    assert steps[1].previous is None  # the first sample's paths are no grid's: its grid starts afresh
    assert all(s.previous is None or tuple(s.previous.camera.jitter) == tuple(s.camera.jitter) for s in steps)  # each refines its own
    assert scheduler.converged(scheduler.sample) and scheduler.next() is None
    assert isinstance(scheduler.next(keyframe_due=True), Resend)
    scheduler.receive(_pose(1, x=0.5))  # a new pose: one fresh sample, jittered by the cycle's next offset
    step = scheduler.next()
    assert step.previous is None and not step.grid and scheduler.grids == {}
    assert tuple(step.camera.jitter) == jitter.offset(1, scale)


def test_a_moving_camera_s_samples_step_through_the_jitter_cycle():
    """As TAA jitters every frame: each new view has the cycle's next offset, its paths over the
    whole texel (no grid), so that the display history's hits land on every pixel of a texel in turn."""
    scheduler = Scheduler(_options(target_rate=4, max_spp=64, scale=4, jitter=True, predict="off"))
    seen = []
    for seq in range(20):
        scheduler.receive(_pose(seq, x=0.1 * seq))
        step = scheduler.next()
        assert step.previous is None and not step.grid
        seen.append(tuple(step.camera.jitter))
        _render(scheduler, step, ms_per_path=1e-4)
    cycle = jitter.sequence(4)
    assert seen == [cycle[k % len(cycle)] for k in range(20)]
    assert scheduler.grids == {}  # none of them is a resting grid
    off = Scheduler(_options(target_rate=4, max_spp=64, scale=4, jitter=False, predict="off"))
    off.receive(_pose(0))
    assert not off.next().camera.jittered


class _Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def _rest_through_the_cycle(scheduler, clock):
    """Renders a resting view's cycle to max_spp, one frame per step; the frames' seqs by grid."""
    scheduler.receive(_pose(0))
    scheduler.measured(1.0, 64, PIXELS)  # cheap: every grid in one render
    seqs, seq = {}, 0
    while isinstance(step := scheduler.next(), Render):
        sample = _render(scheduler, step, ms_per_path=1e-6, seq=seq)
        seqs[tuple(sample.camera.jitter)] = seq
        seq, clock.t = seq + 1, clock.t + 0.1
    return seqs, step, seq


def test_a_grid_whose_frame_the_page_did_not_show_goes_again():
    """The page's video skips frames it cannot keep up with; at rest a skipped grid would leave its
    display pixels out of the history. Once the cycle is done, every grid's last frame that no
    shown message answered within SHOWN_WAIT_S goes again (oldest first), at most MAX_RESENDS times."""
    clock = _Clock()
    scheduler = Scheduler(_options(max_spp=16, scale=2, jitter=True), clock=clock)
    seqs, step, seq = _rest_through_the_cycle(scheduler, clock)
    cycle = jitter.sequence(2)
    assert step is None and set(cycle) <= set(seqs)  # done rendering: quiet, as a page that never says expects
    scheduler.receive(ShownMessage(type="shown", seq=seqs[cycle[0]]))  # the page shows one...
    skipped = [g for g in cycle[1:] if g != cycle[2]]
    scheduler.receive(ShownMessage(type="shown", seq=seqs[cycle[2]]))  # ...and another; two were skipped
    assert scheduler.next() is None and 0 < scheduler.wake_in() <= SHOWN_WAIT_S  # not yet: they may be on their way
    clock.t += SHOWN_WAIT_S
    assert scheduler.wake_in() == 0.0

    def sent_again(grid):
        nonlocal seq
        step = scheduler.next()
        assert isinstance(step, Resend) and tuple(step.sample.camera.jitter) == grid
        scheduler.sent(step.sample, step, seq=seq)
        seq += 1

    sent_again(skipped[0])  # the longest waiting first
    assert scheduler.next() is None and scheduler.wake_in() == pytest.approx(SHOWN_WAIT_S)  # awaited before the next goes
    assert scheduler.receive(ShownMessage(type="shown", seq=seq - 1)) is True  # it came: the next goes now
    sent_again(skipped[1])
    for _ in range(MAX_RESENDS - 1):  # this one never comes: it goes again MAX_RESENDS times in all, no more
        clock.t += SHOWN_WAIT_S
        sent_again(skipped[1])
    clock.t += SHOWN_WAIT_S
    assert scheduler.next() is None and scheduler.wake_in() is None


def test_a_slow_page_is_given_longer_before_a_frame_goes_again():
    clock = _Clock()
    scheduler = Scheduler(_options(max_spp=16, scale=2, jitter=True), clock=clock)
    seqs, _, _ = _rest_through_the_cycle(scheduler, clock)
    cycle = jitter.sequence(2)
    clock.t += 3.0  # the page shows the first grid's frame 3 s or more after it went
    scheduler.receive(ShownMessage(type="shown", seq=seqs[cycle[0]]))
    assert scheduler.shown_wait_s == pytest.approx(2 * (clock.t - 100.1))  # twice its delay
    assert scheduler.next() is None and scheduler.wake_in() > 2.0  # the others may still be on their way
    clock.t += 100.0
    assert scheduler.shown_wait_s <= 10.0 and isinstance(scheduler.next(), Resend)


def test_a_page_that_never_says_what_it_showed_gets_each_frame_once():
    clock = _Clock()
    scheduler = Scheduler(_options(max_spp=16, scale=2, jitter=True), clock=clock)
    _, step, _ = _rest_through_the_cycle(scheduler, clock)
    clock.t += 10 * SHOWN_WAIT_S
    assert step is None and scheduler.next() is None and scheduler.wake_in() is None


def test_a_new_view_forgets_the_unshown_grids():
    clock = _Clock()
    scheduler = Scheduler(_options(max_spp=16, scale=2, jitter=True), clock=clock)
    _, _, seq = _rest_through_the_cycle(scheduler, clock)
    scheduler.receive(ShownMessage(type="shown", seq=seq + 100))  # a seq never sent: nothing shown
    scheduler.receive(_pose(1, x=0.5))
    clock.t += SHOWN_WAIT_S
    step = scheduler.next()
    assert isinstance(step, Render) and step.previous is None and scheduler.unshown == {}


def test_jitter_off_and_pixel_mode_refine_one_grid():
    for options in (_options(jitter=False), _options(mode="pixel", jitter=True)):
        scheduler = Scheduler(options)
        assert scheduler.cycle() == ()


def test_a_jitter_the_client_sends_is_not_rendered():
    for on in (True, False):
        scheduler = Scheduler(_options(predict="off", jitter=on))
        pose = _pose(0)
        scheduler.receive(pose.model_copy(update={"camera": pose.camera.with_jitter((0.5, 0.5))}))
        rendered = scheduler.next().camera
        assert tuple(rendered.jitter) == (jitter.offset(0, SCALE) if on else (0.0, 0.0))  # the server's own grid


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


def _share_one_thread(timed_with_the_wait: bool, remembered: bool, ms_per_path: float = 2.9e-3,
                      joins_ms: float = 3000.0, until_ms: float = 8000.0):
    """Two moving sessions on one render thread, first come first served; the second joins at
    `joins_ms`. Each is timed by its own render and plans for its share (live.py, service.live_share)
    or, `timed_with_the_wait`, by its render and its wait with the whole thread (as before); the
    second shares the first's cost model where `remembered` (CostMemory). At `ms_per_path` a session
    alone affords about 20 spp at 10 frames/s. The spp of each one's frames after the join."""
    memory, active = CostMemory(), ["a"]
    share = (lambda: 1.0) if timed_with_the_wait else (lambda: 1.0 / len(active))
    model = (lambda: memory.model("cornell")) if remembered else (lambda: None)
    schedulers = {"a": Scheduler(_options(target_rate=10), share=share, cost=model()), "b": None}
    asks, free, spp = {"a": 0.0, "b": joins_ms}, 0.0, {"a": [], "b": []}
    while min(asks.values()) <= until_ms:
        name = min(asks, key=asks.get)
        if schedulers[name] is None:
            active.append(name)
            schedulers[name] = Scheduler(_options(target_rate=10), share=share, cost=model())
        scheduler = schedulers[name]
        scheduler.receive(_pose(len(spp[name]), x=len(spp[name])))  # moving: a new view each frame
        step = scheduler.next()
        asked, render_ms = asks[name], ms_per_path * step.spp * step.width * step.height
        free = max(free, asked) + render_ms
        scheduler.measured(free - asked if timed_with_the_wait else render_ms, step.spp, step.width * step.height)
        if asked >= joins_ms:
            spp[name].append(step.spp)
        asks[name] = free
    return spp


def test_timed_with_the_wait_a_second_session_kept_the_small_share_it_started_with():
    before = _share_one_thread(timed_with_the_wait=True, remembered=False)
    assert before["b"][0] == FIRST_SPP and min(before["a"][-4:]) > 3 * max(before["b"][-4:]), before


@pytest.mark.parametrize("remembered", [True, False], ids=["remembered cost", "first spp"])
def test_two_sessions_split_the_render_thread_evenly(remembered):
    split = _share_one_thread(timed_with_the_wait=False, remembered=remembered)
    first, second = split["a"], split["b"]
    assert second[0] == (9 if remembered else FIRST_SPP)  # remembered: at once the first's cost, half the thread
    for a, b in zip(first, second[1:]):  # then, either way, both at half the thread each
        assert 8 <= a <= 10 and 8 <= b <= 10, split


def test_the_cost_memory_forgets_the_least_recently_used_model():
    memory = CostMemory(size=2)
    a = memory.model("a")
    a.add(1.0, 1)
    memory.model("b")
    assert memory.model("a") is a  # shared: every session of a key plans with the same model
    memory.model("c")
    assert memory.model("a") is a and memory.model("b").per_path_ms is None
    assert memory.model("d", start=3.0).per_path_ms == 3.0  # a new key plans from the cost it is told


def _side_by_side(shared: bool, fixed_ms: float = 40.0, ms_per_path: float = 2e-3, frames: int = 10):
    """Two moving sessions taking turns on one thread, each planning for half of it at 8 frames/s;
    a render costs `fixed_ms` (launch, denoiser) plus `ms_per_path` a path. The second joined when
    the machine was three times slower: its own model starts there. The spp of their frames."""
    memory = CostMemory()
    first = Scheduler(_options(target_rate=8), share=lambda: 0.5, cost=memory.model("cornell") if shared else None)
    first.measured(fixed_ms + ms_per_path * 8 * PIXELS, 8, PIXELS)
    slow = (3 * (fixed_ms + ms_per_path * 8 * PIXELS)) / (8 * PIXELS)
    second = Scheduler(_options(target_rate=8), share=lambda: 0.5,
                       cost=memory.model("cornell") if shared else RenderCost(slow))
    spp = {"first": [], "second": []}
    for frame in range(frames):
        for name, scheduler in (("first", first), ("second", second)):
            scheduler.receive(_pose(frame, x=frame))
            step = scheduler.next()
            scheduler.measured(fixed_ms + ms_per_path * step.spp * PIXELS, step.spp, PIXELS)
            spp[name].append(step.spp)
    return spp


def test_sessions_side_by_side_plan_the_same_spp_from_one_cost_model():
    """Each with its own model, the one that began at a slow moment stayed at 2 spp beside 6: at
    few paths the fixed part makes each look dearer, and the budget rounded down keeps it there
    (e2e/test_live.py saw 1 spp beside 3). One model for both: the same spp every frame."""
    apart = _side_by_side(shared=False)
    assert all(b < a / 2 for a, b in zip(apart["first"], apart["second"])), apart
    together = _side_by_side(shared=True)
    assert together["first"] == together["second"], together


def test_busy_workers_lower_the_rate_a_session_is_told_it_gets():
    shares = [1.0]
    scheduler = Scheduler(_options(target_rate=8), share=lambda: shares[0])
    assert scheduler.affordable_rate(PIXELS) == 8  # nothing measured yet: the target
    scheduler.measured(100.0, 1, PIXELS)  # 1 spp takes 100 ms: 10 a second alone
    assert scheduler.affordable_rate(PIXELS) == 8
    shares[0] = 0.25  # the workers shared among 4 sessions: 1 spp every 400 ms
    assert scheduler.affordable_rate(PIXELS) == pytest.approx(2.5)
    assert scheduler.budget_spp(PIXELS) == MOVING_SPP_RANGE[0]


def _moving_pose(seq: int, t_ms: float) -> PoseMessage:
    """A camera dollying sideways at 1 m/s (0.001 m per ms)."""
    return PoseMessage(type="pose", seq=seq, t=t_ms, camera=Camera.look_at((0.001 * t_ms, 1, 3), (0.001 * t_ms, 1, 0)))


def test_predicting_renders_where_the_camera_will_be_and_its_exact_pose_once_it_stops():
    clock = _Clock()
    scheduler = Scheduler(_options(target_rate=4, predict="linear"), clock=clock)
    for seq, t in enumerate((0.0, 33.0)):
        scheduler.receive(_moving_pose(seq, t))
        clock.t += 0.033
    clock.t -= 0.023  # 10 ms after the last pose came
    scheduler.last_render_ms = 40.0
    step = scheduler.next()
    ahead_ms = 10.0 + 40.0 + 250.0  # since it came, the render, one sample interval
    assert step.camera.position[0] == pytest.approx(0.001 * (33.0 + ahead_ms))
    clock.t += 0.3  # no pose for 300 ms: the camera has stopped where it was last seen
    assert scheduler.next().camera.position[0] == pytest.approx(0.033)
    still = Scheduler(_options(target_rate=4, predict="off"), clock=clock)  # predict off: the pose itself
    for seq, t in enumerate((0.0, 33.0)):
        still.receive(_moving_pose(seq, t))
    assert still.next().camera.position[0] == pytest.approx(0.033)


def test_one_stalled_render_does_not_sink_the_budget():
    cost = RenderCost()
    for _ in range(4):
        cost.add(60.0, 30)  # 2 ms per path
    cost.add(274.0, 21)  # one render the machine stalled
    assert cost.per_path_ms == 2.0 and cost.paths_within(62.0) == 31.0
    cost.add(274.0, 21)
    assert cost.per_path_ms == 2.0  # two of five: still the median of the others
