"""A live session's denoise and accumulate options, on a fake peer and a fake render service: the
hello names them, the options message changes them (validated: a bad value is an error reply and
the session goes on), each change renders the view again, and accumulation off drops the history."""

import asyncio
import json

from test_session import POSE, FakeService, _open, _until

from srssis.camera import Camera


class RecordingService(FakeService):
    """The fake service, also keeping the history each job was given."""

    def __init__(self, make_sample):
        super().__init__(make_sample)
        self.histories = []

    async def sample(self, job, previous=None, owner=None, history=None):
        self.histories.append(history)
        return await super().sample(job, previous, owner, history)


def _options_message(**fields) -> str:
    return json.dumps({"type": "options", **fields})


def test_the_hello_names_the_sessions_denoise_and_accumulate(make_sample):
    async def scenario():
        _, session, peer = await _open(FakeService(make_sample), denoise="off", accumulate=False)
        hello = peer.messages("hello")[0]
        assert (hello["denoise"], hello["accumulate"], hello["mode"]) == ("off", False, "srssis")
        await session.close()

    asyncio.run(scenario())


def test_a_bad_denoise_value_is_an_error_reply_and_the_session_goes_on(make_sample):
    async def scenario():
        service = RecordingService(make_sample)
        _, session, peer = await _open(service, max_spp=4, jitter=False)
        peer.on_message(POSE)
        await _until(lambda: len(peer.messages("frame")) == 1)
        for bad in (_options_message(denoise="bm3d"), _options_message(accumulate="no")):
            peer.on_message(bad)
        errors = [m["message"] for m in peer.messages("error")]
        assert len(errors) == 2 and "denoise" in errors[0] and "accumulate" in errors[1]
        assert (session.options.denoise, session.options.accumulate) == ("oidn", True)  # unchanged
        await asyncio.sleep(0.1)
        assert len(peer.messages("frame")) == 1  # converged: a refused message renders nothing
        moved = json.loads(POSE)
        moved.update(seq=1, camera=Camera.look_at((0.3, 1, 3), (0, 1, 0)).model_dump())
        peer.on_message(json.dumps(moved))
        await _until(lambda: len(peer.messages("frame")) == 2)
        assert not session.closed and peer.messages("frame")[1]["pose_seq"] == 1
        await session.close()

    asyncio.run(scenario())


def test_denoise_changed_renders_the_view_again_with_the_new_method(make_sample):
    async def scenario():
        service = RecordingService(make_sample)
        _, session, peer = await _open(service, max_spp=4, jitter=False)
        peer.on_message(POSE)
        await _until(lambda: len(peer.messages("frame")) == 1)
        assert service.jobs[0][0].denoise == "oidn"  # the session default (shared/constants.json)
        peer.on_message(_options_message(denoise="off"))
        await _until(lambda: len(peer.messages("frame")) == 2)  # converged before: the change alone re-renders
        job, previous = service.jobs[-1]
        assert job.denoise == "off" and previous is None and session.options.denoise == "off"
        await session.close()

    asyncio.run(scenario())


def test_accumulate_off_drops_the_history_and_on_builds_it_again(make_sample):
    async def scenario():
        service = RecordingService(make_sample)
        _, session, peer = await _open(service, max_spp=4, jitter=False)
        peer.on_message(POSE)
        await _until(lambda: len(peer.messages("frame")) == 1)
        assert session.history is not None and service.histories == [None]  # the first sample had none to start from
        assert peer.messages("frame")[0]["meta"]["accumulate"] is True
        peer.on_message(_options_message(accumulate=False))
        assert session.history is None  # dropped at once, before the next render
        await _until(lambda: len(peer.messages("frame")) == 2)
        assert service.histories[-1] is None and service.jobs[-1][1] is None  # re-rendered afresh, from nothing
        assert session.history is None and peer.messages("frame")[1]["meta"]["accumulate"] is False
        peer.on_message(_options_message(accumulate=True))
        await _until(lambda: len(peer.messages("frame")) == 3)
        assert service.histories[-1] is None and session.history is not None  # kept again from this sample on
        peer.on_message(_options_message(scale=2))  # a new view: it starts from the history
        await _until(lambda: len(peer.messages("frame")) == 4)
        assert service.histories[-1] is not None
        await session.close()

    asyncio.run(scenario())


def test_pixel_mode_neither_denoises_nor_accumulates(make_sample):
    async def scenario():
        service = RecordingService(make_sample)
        _, session, peer = await _open(service, mode="pixel", max_spp=4)
        peer.on_message(POSE)
        await _until(lambda: len(peer.messages("frame")) == 1)
        peer.on_message(_options_message(max_spp=8))
        await _until(lambda: len(peer.messages("frame")) == 2)
        assert [job.denoise for job, _ in service.jobs] == ["off", "off"] and service.histories == [None, None]
        assert session.history is None and peer.messages("frame")[0]["meta"]["accumulate"] is False
        await session.close()

    asyncio.run(scenario())


def test_the_sun_option_reaches_every_job_and_a_change_renders_the_view_again(make_sample):
    """sun: where the directional lights' direct light is computed (srssis.render.sun); the client
    draws it by default, a pixel stream always has it in its radiance, and a bad value is refused."""
    async def scenario():
        service = RecordingService(make_sample)
        _, session, peer = await _open(service, max_spp=4, jitter=False)
        assert peer.messages("hello")[0]["sun"] == "client"  # the session default (shared/constants.json sun)
        peer.on_message(POSE)
        await _until(lambda: len(peer.messages("frame")) == 1)
        assert service.jobs[0][0].sun == "client"
        peer.on_message(_options_message(sun="moon"))
        assert "sun" in peer.messages("error")[-1]["message"] and session.options.sun == "client"
        peer.on_message(_options_message(sun="sample"))
        await _until(lambda: len(peer.messages("frame")) == 2)
        job, previous = service.jobs[-1]
        assert job.sun == "sample" and previous is None and session.options.sun == "sample"
        await session.close()
        service = RecordingService(make_sample)
        _, session, peer = await _open(service, mode="pixel", max_spp=4)
        peer.on_message(POSE)
        await _until(lambda: len(peer.messages("frame")) == 1)
        assert service.jobs[0][0].sun == "sample" and peer.messages("hello")[0]["sun"] == "sample"
        await session.close()

    asyncio.run(scenario())
