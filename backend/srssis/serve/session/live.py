"""One live session: it ties a peer connection (peer.py), the sampling decisions (scheduler.py)
and the video out (framing.py) together, renders through the shared render service, and ends
itself when the client goes away: a closed channel or connection, or what its watchdog
(liveness.py) says (no answer, no connection or no pose in time; a transport gone silent)."""

from __future__ import annotations

import asyncio
import functools
import logging
import os
import time
import uuid
from collections import Counter
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import numpy as np

from srssis.render import denoise as denoising
from srssis.render import jitter
from srssis.render import sun as sun_modes
from srssis.render.accumulate import History
from srssis.render.sampler import spp_within
from srssis.render.service import NoWorkers, SampleJob
from srssis.serve import protocol
from srssis.serve.protocol import BadMessage
from srssis.serve.session.framing import VideoOut
from srssis.serve.session.limits import ErrorLimiter, MessageRate
from srssis.serve.session.liveness import Watchdog
from srssis.serve.session.options import SessionOptions
from srssis.serve.session.peer import Peer
from srssis.serve.session.cost import CostMemory
from srssis.serve.session.scheduler import Render, Scheduler

log = logging.getLogger(__name__)

NO_WORKERS_RETRY_S = 1.0  # with no render worker up (srssis.render.ray_workers), a session asks again this often

# Every session's video encoding, off the event loop: a few threads made once and kept (asyncio's
# default executor grows by one thread whenever all are busy, so its size after a soak depended on
# the load's peaks), one per core at most.
ENCODE_THREADS = min(4, os.cpu_count() or 1)
ENCODING = ThreadPoolExecutor(max_workers=ENCODE_THREADS, thread_name_prefix="srssis-encode")


class LiveSession:
    """Poses up and frame metadata down the "control" channel, sample frames down the video track.
    `on_closed(session)` is called once, when it has closed."""

    def __init__(self, options: SessionOptions, service, on_closed: Callable[["LiveSession"], None] = lambda s: None,
                 peer_factory=Peer, costs: CostMemory | None = None):
        self.id = uuid.uuid4().hex[:12]
        self.options, self.service, self.on_closed = options, service, on_closed
        self.costs = costs if costs is not None else CostMemory()  # shared by the server's sessions
        self.scheduler = Scheduler(options, cost=self.costs.model(self._cost_key), share=functools.partial(service.live_share, self.id))
        self.video = VideoOut(options.framer, options.scene, options.codec, options.bitrate, frame_rate=max(options.target_rate, 1.0))
        self.peer = peer_factory(options.codec, on_open=self._hello, on_message=self.receive,
                                 on_keyframe=self._keyframe_requested, on_gone=self._gone)
        self.messages, self.errors = MessageRate(), ErrorLimiter()
        self.started = time.monotonic()
        self.watchdog = Watchdog()
        self.heard: Counter = Counter()  # messages by type, for the log line of a session that never went live
        self.last_refusal = ""
        self.keyframe_requested = False
        self.history: History | None = None  # the last sample sent, for the next one to accumulate onto
        self._sent_meta: dict | None = None  # what the last rendered frame's metadata added (a resend repeats it)
        self.closed = False
        self._wake = asyncio.Event()
        self._tasks: list[asyncio.Task] = []

    @property
    def frames_sent(self) -> int:
        return self.video.seq

    def sent_image(self, seq: int) -> np.ndarray | None:
        """Frame `seq` exactly as it went into the video encoder, while it is among the last few."""
        return self.video.sent_images.get(seq)

    def summary(self) -> dict:
        return {"id": self.id, "scene": self.options.scene, "mode": self.options.mode, "frames": self.frames_sent,
                "state": self.peer.connection_state}

    # --- signalling ---------------------------------------------------------------------------
    async def offer(self) -> str:
        sdp = await self.peer.offer()
        self._tasks.append(asyncio.create_task(self._watch()))  # from now on: the answer is due
        return sdp

    async def accept(self, answer_sdp: str) -> None:
        await self.peer.accept(answer_sdp)
        self.watchdog.answered()
        self._tasks.append(asyncio.create_task(self._run()))

    # --- messages -----------------------------------------------------------------------------
    def _hello(self) -> None:
        self.watchdog.opened()
        o = self.options
        self.peer.send(protocol.hello_message(self.id, o.codec, self.video.encoder.bitrate, o.mode, o.denoise, o.accumulate,
                                              o.predict, self._sun))

    def receive(self, raw) -> None:
        """One message from the client, as it came off the channel. It never raises (it runs inside
        aiortc's receive loop, where an exception would end the connection): whatever is wrong with
        a message is an `error` reply, and the session goes on."""
        try:
            self.watchdog.heard()
            if self.messages.flooding():
                return self._reject("too many messages: ignored")
            try:
                message = protocol.parse_up(raw)
            except BadMessage as exc:
                self.heard["refused"] += 1
                self.last_refusal = str(exc)[:300]
                return self._reject(str(exc))
            self.heard[message.type] += 1
            if isinstance(message, protocol.PoseMessage):
                self.watchdog.heard(pose=True)
            if self.scheduler.receive(message):
                self._wake.set()
            if isinstance(message, protocol.OptionsMessage):  # the size, denoiser: another model, from this cost
                self.scheduler.cost = self.costs.model(self._cost_key, start=self.scheduler.cost_ms_per_path)
            if isinstance(message, protocol.OptionsMessage) and not self.options.accumulate:
                self.history = None  # accumulation off: what was accumulated so far is dropped
        except Exception:  # a bug of ours: still one message, not the session
            log.exception("session %s: a message could not be handled", self.id)
            self._reject("the server could not handle this message")

    def _reject(self, why: str, code: str | None = None) -> None:
        if self.errors.allow():
            self.peer.send(protocol.error_message(why, code))

    def _keyframe_requested(self) -> None:
        """The browser lost a frame: the next frame is a keyframe, or the last again if at rest."""
        self.keyframe_requested = True
        self._wake.set()

    # --- sampling -----------------------------------------------------------------------------
    @property
    def _accumulating(self) -> bool:
        """Whether samples accumulate onto the last one (only irradiance does: not pixel mode)."""
        return self.options.accumulate and self.options.framer.streams_irradiance

    @property
    def _sun(self) -> str:
        """Where the samples' directional lights are drawn (srssis.render.sun): a pixel stream's are in it."""
        return self.options.sun if self.options.framer.streams_irradiance else sun_modes.SAMPLE

    async def _run(self) -> None:
        loop = asyncio.get_running_loop()
        try:
            while not self.closed:
                await self._wake.wait()
                self._wake.clear()
                if self.scheduler.pose is None:
                    continue
                if self.keyframe_requested:
                    self.keyframe_requested = False
                    self.video.force_keyframe()
                step = self.scheduler.next(keyframe_due=self.video.keyframe_due)
                if step is None:  # converged: quiet until the pose or the options change,
                    self._wake_after(self.scheduler.wake_in())  # or a grid's unshown frame is due again
                    continue
                try:
                    sample = await self._render(step) if isinstance(step, Render) else step.sample
                except NoWorkers as exc:  # every render worker is gone: say so, and try again shortly
                    log.warning("session %s: %s", self.id, exc)
                    self._reject(str(exc), code="no_workers")
                    await asyncio.sleep(NO_WORKERS_RETRY_S)
                    self._wake.set()
                    continue
                if self.closed:
                    continue
                self.scheduler.sent(sample, step, seq=self.video.seq)
                self.history = History.of(sample) if self._accumulating else None
                # a resend's metadata is its first sending's: the page sees the same sample again
                if isinstance(step, Render) or self._sent_meta is None:
                    self._sent_meta = {"accumulate": self._accumulating, "predict": self.options.predict,
                                       "frame_spp": self.scheduler.last_spp,
                                       "rendered_at": round(time.time(), 3),  # the server's clock: sessions' frames in one order
                                       "rate": round(self.scheduler.affordable_rate(sample.width * sample.height), 2)}
                packets, text = await loop.run_in_executor(ENCODING, self.video.encode, sample, step.pose,
                                                           self.scheduler.last_render_ms, self.scheduler.converged(sample),
                                                           self._sent_meta)
                self.peer.send(text)  # the metadata first: the frame it describes follows on the track
                self.peer.push(packets)
                self.video.sent()
                self._wake.set()  # refine (or render the pose that arrived meanwhile)
        except asyncio.CancelledError:
            pass
        except Exception:  # a session's fault must not reach the others
            log.exception("session %s failed", self.id)
            self._reject("the server's sampler failed for this session")
            await self.close()

    def _wake_after(self, seconds: float | None) -> None:
        if seconds is not None and not self.closed:
            asyncio.get_running_loop().call_later(seconds, self._wake.set)

    async def _render(self, step: Render):
        """One render on the shared render thread(s), in the service's turn (live first, sessions
        round-robin), timed for the cost model by its own render and denoising time (the wait for
        its turn is the other sessions' share: scheduler.py). No job costs more than one pass of
        live render work (PASS_COST path samples, at least 1 spp)."""
        pixels = step.width * step.height
        spp = min(step.spp, spp_within(pixels))
        denoise = self.options.denoise if self.options.framer.streams_irradiance else denoising.OFF
        job = SampleJob(scene_path=self.options.scene_path, camera=step.camera, width=step.width, height=step.height,
                        spp=spp, seed=self.video.seq, denoise=denoise, sun=self._sun,
                        footprint=jitter.footprint(self.options.scale) if step.grid else 0.0)
        # a jittered grid's first sample starts clean: reprojected from another grid, it would be blurred
        history = self.history if step.previous is None and self._accumulating and not step.grid else None
        sample = await self.service.sample(job, previous=step.previous, owner=self.id, history=history)
        before = step.previous.render_ms if step.previous is not None else 0.0  # a refined sample's sums every pass
        self.scheduler.measured(sample.render_ms - before + sample.denoise_ms, spp, pixels)
        return sample

    @property
    def _cost_key(self) -> tuple:
        return (self.options.scene_path, self.options.mode, self.options.denoise, self.options.sample_size())

    # --- lifecycle ----------------------------------------------------------------------------
    def _gone(self) -> None:
        asyncio.ensure_future(self.close())

    async def _watch(self) -> None:
        """Releases a session whose client never answers, connects or sends a pose in time, or
        whose peer has vanished without closing (a killed browser, a lost network): its transport
        falls silent (liveness.py). A page whose main thread is busy is still there."""
        while not self.closed:
            await asyncio.sleep(self.watchdog.interval)
            reason = self.watchdog.check(self.peer.transport_count())
            if reason is not None:
                log.info("session %s: %s: closing", self.id, reason)
                await self.close()

    async def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        for task in self._tasks:
            if task is not asyncio.current_task():
                task.cancel()
        self.scheduler.sample = self.history = None  # their arrays can go now
        # what it got to, for the rare session that connects and never delivers a frame
        try:
            rtp = await self.peer.rtp_sent()
        except Exception:  # noqa: BLE001 - only for the log line
            rtp = None
        reached = (f"{time.monotonic() - self.started:.1f} s; connection {self.peer.connection_state}, channel "
                   f"{self.peer.channel_state}, pose {'received' if self.scheduler.pose else 'never received'}, "
                   f"RTP packets sent {rtp if rtp is not None else 'none (sender not started)'}, "
                   f"messages heard {dict(self.heard) or 'none'}"
                   + (f", the last refused: {self.last_refusal}" if self.last_refusal else ""))
        try:
            await self.peer.close()
        finally:
            self.video.sent_images.clear()
            self._tasks = []
            self.on_closed(self)
        log.info("session %s closed after %d frames (%s)", self.id, self.frames_sent, reached)
