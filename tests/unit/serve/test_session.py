"""A live session without a browser: its options, the manager that owns the sessions, the loop
(on a fake peer and a fake render service: metadata before each frame, refinement, quiet at
convergence, a keyframe at rest, faults answered), and the real peer's offer."""

import asyncio
import json
from functools import partial

import pytest

from srssis.render import jitter
from pydantic import ValidationError

from srssis.camera import Camera
from srssis.serve.protocol import OPTION_RANGES, PROTOCOL
from srssis.serve.session import LiveSession, SessionManager, SessionOptions, SessionRequest
from srssis.serve.session.peer import Peer

CAMERA = Camera.look_at((0, 1, 3), (0, 1, 0))
POSE = json.dumps({"type": "pose", "seq": 0, "camera": CAMERA.model_dump(), "t": 10.0})


def _options(**kw) -> SessionOptions:
    return SessionOptions.from_request(SessionRequest(scene="cornell", width=96, height=64, **kw), "/scenes/cornell.glb")


def test_session_options_are_the_request_plus_the_scene_file():
    assert set(SessionOptions.model_fields) == set(SessionRequest.model_fields) | {"scene_path"}
    options = _options(mode="pixel", max_spp=32)
    assert (options.scene, options.scene_path, options.mode, options.max_spp, options.scale) == ("cornell", "/scenes/cornell.glb", "pixel", 32, 4.0)
    assert options.bitrate == 1_500_000  # shared/constants.json's stream bitrate


def test_session_request_ranges_are_the_shared_protocols():
    limits = PROTOCOL["limits"]["session"]
    SessionRequest(scene="cornell", width=limits["width"]["maximum"], height=limits["height"]["minimum"])
    for bad in ({"width": limits["width"]["maximum"] + 1}, {"height": limits["height"]["minimum"] - 1},
                {"scale": OPTION_RANGES["scale"]["maximum"] * 2}, {"target_rate": 0}, {"max_spp": 0},
                {"bitrate": limits["bitrate"]["maximum"] + 1}, {"scale": float("nan")}, {"codec": "mjpeg"}, {"mode": "video"}):
        with pytest.raises(ValidationError):
            SessionRequest(**{"scene": "cornell", "width": 64, "height": 64, **bad})


def test_changed_options_are_validated_again():
    options = _options()
    options.scale = 2
    with pytest.raises(ValidationError):
        options.scale = 1e9


class FakePeer:
    """The peer's interface, in memory: what went down the channel and the track, in order."""

    def __init__(self, codec, on_open, on_message, on_keyframe, on_gone):
        self.on_open, self.on_message, self.on_keyframe, self.on_gone = on_open, on_message, on_keyframe, on_gone
        self.out: list = []  # ("text", dict) and ("packets", n)
        self.connection_state, self.channel_state, self.closed = "new", "none", False
        self.count: int | None = None  # the transport's counter (None: not readable)

    def transport_count(self) -> int | None:
        return self.count

    async def offer(self) -> str:
        return "v=0 fake offer"

    async def accept(self, sdp: str) -> None:
        self.connection_state, self.channel_state = "connected", "open"

    def send(self, text: str) -> None:
        self.out.append(("text", json.loads(text)))

    def push(self, packets) -> None:
        self.out.append(("packets", len(packets)))

    async def close(self) -> None:
        self.closed, self.connection_state = True, "closed"

    def messages(self, kind: str) -> list[dict]:
        return [m for what, m in self.out if what == "text" and m["type"] == kind]


class FakeService:
    """The render service's live interface: synthetic samples, spp adding up on refinement."""

    def __init__(self, make_sample, fail: bool = False):
        self.make_sample, self.jobs, self.fail = make_sample, [], fail

    def live_share(self, owner=None) -> float:
        return 1.0

    async def sample(self, job, previous=None, owner=None, history=None):
        self.jobs.append((job, previous))
        if self.fail:
            raise RuntimeError("the renderer fell over")
        spp = job.spp + (previous.spp if previous is not None else 0)
        return self.make_sample(job.width, job.height, spp, job.camera, seed=job.seed)


async def _until(predicate, timeout: float = 20.0) -> None:
    deadline = asyncio.get_running_loop().time() + timeout
    while not predicate():
        assert asyncio.get_running_loop().time() < deadline, "timed out"
        await asyncio.sleep(0.01)


async def _open(service, **options):
    manager = SessionManager(service, max_sessions=2, session_factory=partial(LiveSession, peer_factory=FakePeer))
    session, sdp = await manager.open(_options(**options))
    assert sdp == "v=0 fake offer" and manager.get(session.id) is session
    await session.accept("v=0 fake answer")
    session.peer.on_open()
    return manager, session, session.peer


def test_a_session_refines_a_resting_view_then_goes_quiet(make_sample):
    async def scenario():
        manager, session, peer = await _open(FakeService(make_sample), max_spp=16, jitter=False)
        peer.on_message(POSE)
        await _until(lambda: any(m["converged"] for m in peer.messages("frame")))
        await asyncio.sleep(0.2)
        frames = peer.messages("frame")
        assert [m["meta"]["spp"] for m in frames] == [4, 16]  # 4 first, then the rest of the budget, capped
        assert [m["seq"] for m in frames] == [0, 1] and all(m["pose_seq"] == 0 and m["pose_t"] == 10.0 for m in frames)
        kinds = [what for what, _ in peer.out]
        assert kinds == ["text", "text", "packets", "text", "packets"]  # hello, then each frame's metadata before its packets
        assert peer.messages("hello")[0]["session"] == session.id and session.frames_sent == 2
        assert session.sent_image(1) is not None and session.sent_image(2) is None
        assert manager.summary() == [{"id": session.id, "scene": "cornell", "mode": "srssis", "frames": 2, "state": "connected"}]
        await session.close()
        assert peer.closed and manager.get(session.id) is None and len(manager) == 0

    asyncio.run(scenario())


def test_a_resting_view_is_refined_in_jittered_grids_then_goes_quiet(make_sample):
    """With jitter (the default), each refinement is the next grid of the cycle: its frame's camera
    says the jitter, and the view has converged once every grid has max_spp."""
    async def scenario():
        service = FakeService(make_sample)
        _, session, peer = await _open(service, max_spp=4, scale=2)
        peer.on_message(POSE)
        await _until(lambda: any(m["converged"] for m in peer.messages("frame")))
        await asyncio.sleep(0.2)
        frames = peer.messages("frame")
        grids = [tuple(m["meta"]["camera"].get("jitter", (0.0, 0.0))) for m in frames]
        assert grids == [jitter.offset(0, 2), *jitter.sequence(2)]  # the view's first, jittered as every new view
        assert [m["converged"] for m in frames] == [False] * 4 + [True]
        # a grid's paths spread over the display pixel its texel centres land on; the view's first sample's do not
        assert [job.footprint for job, _ in service.jobs] == [0.0] + [0.5] * 4
        await session.close()

    asyncio.run(scenario())


def test_a_keyframe_request_at_rest_sends_the_last_frame_again(make_sample):
    async def scenario():
        _, session, peer = await _open(FakeService(make_sample), max_spp=4, jitter=False)
        peer.on_message(POSE)
        await _until(lambda: len(peer.messages("frame")) == 1)
        peer.on_keyframe()
        await _until(lambda: len(peer.messages("frame")) == 2)
        again = peer.messages("frame")[1]
        assert again["seq"] == 1 and again["meta"]["spp"] == 4 and again["converged"]
        await session.close()

    asyncio.run(scenario())


def test_bad_messages_are_answered_with_errors_at_a_limited_rate(make_sample):
    async def scenario():
        _, session, peer = await _open(FakeService(make_sample))
        for _ in range(10):
            peer.on_message("not json")
        errors = peer.messages("error")
        assert len(errors) == PROTOCOL["limits"]["errors_per_second"] and "not JSON" in errors[0]["message"]
        assert session.errors.suppressed == 10 - len(errors)
        await session.close()

    asyncio.run(scenario())


def test_a_failing_sampler_ends_only_its_own_session(make_sample):
    async def scenario():
        manager, session, peer = await _open(FakeService(make_sample, fail=True))
        other = (await manager.open(_options()))[0]
        peer.on_message(POSE)
        await _until(lambda: session.closed)
        assert "sampler failed" in peer.messages("error")[0]["message"]
        assert manager.get(session.id) is None and manager.get(other.id) is other
        await manager.close_all()
        assert len(manager) == 0

    asyncio.run(scenario())


def test_the_manager_refuses_beyond_its_limit_and_forgets_a_session_whose_offer_failed(make_sample):
    class NoOffer(FakePeer):
        async def offer(self):
            raise ValueError("no offer")

    async def scenario():
        manager = SessionManager(FakeService(make_sample), max_sessions=1, session_factory=partial(LiveSession, peer_factory=NoOffer))
        with pytest.raises(ValueError):
            await manager.open(_options())
        assert len(manager) == 0 and not manager.full()
        manager.session_factory = partial(LiveSession, peer_factory=FakePeer)
        await manager.open(_options())
        assert manager.full()
        await manager.close_all()

    asyncio.run(scenario())


@pytest.mark.parametrize("codec,mime", [("h264", "H264"), ("vp8", "VP8")])
def test_the_peer_offers_a_send_only_video_track_of_one_codec_and_the_channel(codec, mime):
    async def offer():
        peer = Peer(codec, on_open=lambda: None, on_message=lambda raw: None, on_keyframe=lambda: None, on_gone=lambda: None)
        assert peer.connection_state == "new" and peer.channel_state == "none"  # nothing built before the offer
        try:
            return await peer.offer()
        finally:
            await peer.close()

    sdp = asyncio.run(offer())
    video = sdp.split("m=video")[1].split("m=application")[0]
    assert "a=sendonly" in video and f" {mime}/90000" in video
    assert all(f" {other}/90000" not in video for other in {"H264", "VP8"} - {mime})
    assert "m=application" in sdp and "webrtc-datachannel" in sdp
