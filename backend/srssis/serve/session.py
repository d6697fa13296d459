"""Live sessions: one WebRTC peer per client, poses up and frame metadata down the "control" data
channel, sample frames down one video track. Each session's sampler renders the latest pose at a
rate and spp that adapt to measured render time, refines a resting view in steps of the same
time budget, and goes quiet once it has converged."""

from __future__ import annotations

import asyncio
import logging
import math
import time
import uuid
from dataclasses import dataclass, field

import numpy as np
from aiortc import MediaStreamTrack, RTCPeerConnection, RTCRtpSender, RTCSessionDescription

from srssis.stream import codec

from srssis.serve import protocol

from srssis import conventions
from srssis.stream.display import to_display
from srssis.serve.protocol import BadMessage, OptionsMessage, PoseMessage
from srssis.stream.sample_io import encode_sample, sample_meta
from srssis.stream.encoder import VIDEO_CLOCK, FrameEncoder, with_code

log = logging.getLogger(__name__)

MOVING_SPP_RANGE = (1, 64)
SENT_IMAGES_KEPT = 8
CONNECT_TIMEOUT_S = 30.0


def use_ice_hosts(hosts: list[str]) -> None:
    """Offer exactly these addresses as host candidates (aioice leaves 127.0.0.1 out, so a machine
    with only `lo` would offer none)."""
    import aioice.ice

    if hosts:
        aioice.ice.get_host_addresses = lambda use_ipv4=True, use_ipv6=True: list(hosts)


class PacketTrack(MediaStreamTrack):
    """A video track fed with already encoded packets (aiortc passes them through)."""

    kind = "video"

    def __init__(self):
        super().__init__()
        self._queue: asyncio.Queue = asyncio.Queue()

    def push(self, packet) -> None:
        self._queue.put_nowait(packet)

    async def recv(self):
        return await self._queue.get()


@dataclass
class SessionOptions:
    scene: str
    scene_path: str
    width: int  # display size
    height: int
    mode: str = "srssis"  # or "pixel": full-resolution tone-mapped radiance, the paper's baseline
    codec: str = "h264"
    scale: float = 4.0
    target_rate: float = 4.0  # sample frames per second while the camera moves
    max_spp: int = 256  # a resting view is refined up to this, then the stream goes quiet
    bitrate: int = field(default_factory=lambda: conventions.constants()["stream"]["bitrate_bps"])

    def sample_size(self) -> tuple[int, int]:
        if self.mode == "pixel":
            return self.width, self.height
        return max(1, math.ceil(self.width / self.scale)), max(1, math.ceil(self.height / self.scale))


class ErrorLimiter:
    """At most `per_second` error messages back to a client; the rest are only counted."""

    def __init__(self, per_second: float):
        self.per_second, self.tokens, self.stamp, self.suppressed = per_second, per_second, time.monotonic(), 0

    def allow(self) -> bool:
        now = time.monotonic()
        self.tokens = min(self.per_second, self.tokens + (now - self.stamp) * self.per_second)
        self.stamp = now
        if self.tokens >= 1:
            self.tokens -= 1
            return True
        self.suppressed += 1
        return False


class LiveSession:
    def __init__(self, manager: "SessionManager", options: SessionOptions):
        self.id = uuid.uuid4().hex[:12]
        self.manager, self.options = manager, options
        self.pc = RTCPeerConnection()
        self.track = PacketTrack()
        self.channel = None
        self.encoder = FrameEncoder(options.codec, bitrate=options.bitrate, frame_rate=max(options.target_rate, 1.0))
        self.pose: PoseMessage | None = None
        self.sample = None
        self.frame_seq = 0
        self.frames_sent = 0
        self.sent_images: dict[int, np.ndarray] = {}
        self.cost_ms_per_path = None  # measured render cost, for the adaptive spp
        self.last_render_ms = 0.0
        self.started = self.last_heard = time.monotonic()
        self.errors = ErrorLimiter(protocol.PROTOCOL["limits"]["errors_per_second"])
        self.messages_this_second, self.second = 0, int(time.monotonic())
        self._wake = asyncio.Event()
        self._task: asyncio.Task | None = None
        self._watchdog: asyncio.Task | None = None
        self.keyframe_requested = False
        self.heard = False  # any message yet: the silence watchdog starts with the first
        self.closed = False

    # --- signalling ---------------------------------------------------------------------------
    # The server offers and the browser answers: with aiortc answering, it takes the DTLS client
    # role and Chromium 156 never answers its handshake (measured here); offering, aiortc is the
    # DTLS server and the session connects.
    async def offer(self) -> str:
        self.pc.on("connectionstatechange", self._on_state)
        self._on_channel(self.pc.createDataChannel(protocol.PROTOCOL["channel"]))
        transceiver = self.pc.addTransceiver(self.track, direction="sendonly")
        mime = {"h264": "video/H264", "vp8": "video/VP8"}[self.options.codec]
        codecs = [c for c in RTCRtpSender.getCapabilities("video").codecs if c.mimeType == mime]
        transceiver.setCodecPreferences(codecs)
        self._on_keyframe_request(transceiver.sender)
        await self.pc.setLocalDescription(await self.pc.createOffer())
        asyncio.get_running_loop().call_later(CONNECT_TIMEOUT_S, self._close_if_unconnected)
        return self.pc.localDescription.sdp

    def _on_keyframe_request(self, sender) -> None:
        """Passed-through packets skip aiortc's encoder, so its answer to a PLI/FIR (make the next
        frame a keyframe) must be ours: the next frame, or the last again if the view is at rest."""
        original = getattr(sender, "_send_keyframe", None)
        if original is None:
            return

        def requested() -> None:
            original()
            self.keyframe_requested = True
            self._wake.set()

        sender._send_keyframe = requested

    async def accept(self, answer_sdp: str) -> None:
        await self.pc.setRemoteDescription(RTCSessionDescription(sdp=answer_sdp, type="answer"))
        self._task = asyncio.create_task(self._run())
        self._watchdog = asyncio.create_task(self._watch())

    async def _watch(self) -> None:
        """A client that vanished without closing (a killed tab) falls silent: release it. Until
        its first message the connect timeout applies instead (ICE, DTLS and SCTP take a while)."""
        timeout = protocol.PROTOCOL["limits"]["silence_timeout_s"]
        while not self.closed:
            await asyncio.sleep(1.0)
            if self.heard and time.monotonic() - self.last_heard > timeout:
                log.info("session %s silent for %.0f s: closing", self.id, timeout)
                await self.close()

    def _on_channel(self, channel) -> None:
        self.channel = channel
        channel.on("message", self._on_message)
        channel.on("open", lambda: self._send(protocol.hello_message(self.id, self.options.codec, self.encoder.bitrate, self.options.mode)))
        channel.on("close", lambda: asyncio.ensure_future(self.close()))

    async def _on_state_async(self) -> None:
        if self.pc.connectionState in ("failed", "closed", "disconnected"):
            await self.close()

    def _on_state(self) -> None:
        asyncio.ensure_future(self._on_state_async())

    def _close_if_unconnected(self) -> None:
        if not self.closed and (self.pc.connectionState != "connected" or not self.heard):
            asyncio.ensure_future(self.close())

    # --- messages -----------------------------------------------------------------------------
    def _send(self, text: str) -> None:
        if self.channel is not None and self.channel.readyState == "open":
            self.channel.send(text)

    def _flooding(self) -> bool:
        now = int(time.monotonic())
        if now != self.second:
            self.second, self.messages_this_second = now, 0
        self.messages_this_second += 1
        return self.messages_this_second > protocol.PROTOCOL["limits"]["max_messages_per_second"]

    def _reject(self, why: str) -> None:
        if self.errors.allow():
            self._send(protocol.error_message(why))

    def _on_message(self, raw) -> None:
        self.last_heard = time.monotonic()
        self.heard = True
        if self._flooding():
            return self._reject("too many messages: ignored")
        try:
            message = protocol.parse_up(raw)
        except BadMessage as exc:
            return self._reject(str(exc))
        if isinstance(message, PoseMessage):
            if self.pose is None or message.seq >= self.pose.seq:  # coalesced: only the latest matters
                self.pose = message
                self._wake.set()
        elif isinstance(message, OptionsMessage):
            for key in ("scale", "target_rate", "max_spp"):
                value = getattr(message, key)
                if value is not None:
                    setattr(self.options, key, value)
            self.sample = None
            self._wake.set()

    # --- sampling -----------------------------------------------------------------------------
    def _budget_spp(self, pixels: int) -> int:
        """The spp one frame can afford at the target rate, from the measured cost. Moving or
        resting, no render takes much longer: a new pose waits at most one frame's budget."""
        if self.cost_ms_per_path is None:
            return 4
        budget_ms = 1000.0 / self.options.target_rate
        spp = int(budget_ms / (self.cost_ms_per_path * pixels))
        return int(np.clip(spp, *MOVING_SPP_RANGE))

    def _render_job(self, camera, width, height, previous, spp):
        sampler = self.manager.service.renderer.sampler(self.options.scene_path)
        if previous is None:
            return sampler.render(camera, width, height, spp, seed=self.frame_seq)
        return sampler.refine(previous, spp)

    async def _next_sample(self):
        """The sample to send now, or None when the view has converged (nothing to send)."""
        pose = self.pose
        width, height = self.options.sample_size()
        camera = pose.camera.with_aspect(width / height)
        same_view = self.sample is not None and self.sample.camera == camera and (self.sample.width, self.sample.height) == (width, height)
        if same_view and self.sample.spp >= self.options.max_spp:
            return None
        previous = self.sample if same_view else None
        spp = self._budget_spp(width * height)
        if previous is not None:
            spp = min(spp, self.options.max_spp - previous.spp)
        t0 = time.perf_counter()
        sample = await self.manager.service.run(lambda: self._render_job(camera, width, height, previous, spp))
        ms = 1000 * (time.perf_counter() - t0)
        self.last_render_ms = ms
        cost = ms / (spp * width * height)
        self.cost_ms_per_path = cost if self.cost_ms_per_path is None else 0.5 * (self.cost_ms_per_path + cost)
        return sample

    def _encode(self, sample, pose: PoseMessage) -> tuple[list, str]:
        if self.options.mode == "pixel":
            image, meta = to_display(sample.radiance), sample_meta(sample, codec.mapping_for(1.0), self.options.scene)
        else:
            image, mapping = encode_sample(sample)
            meta = sample_meta(sample, mapping, self.options.scene)
        # render_ms: this frame's own render (a refined sample's meta would sum every pass)
        meta = {**meta, "mode": self.options.mode, "render_ms": round(self.last_render_ms, 2), "total_render_ms": meta["render_ms"]}
        seq = self.frame_seq
        self.sent_images[seq] = image  # what went into the encoder, for checking what came out
        self.sent_images.pop(seq - SENT_IMAGES_KEPT, None)
        pts = int((time.monotonic() - self.started) * VIDEO_CLOCK)
        packets = self.encoder.encode(with_code(image, seq), pts)
        size = sum(p.size for p in packets)
        kbps = 8 * self.encoder.bytes_out / max(time.monotonic() - self.started, 1e-3) / 1000
        converged = sample.spp >= self.options.max_spp
        text = protocol.frame_message(seq, pose.seq, pose.t, meta, size, kbps, converged)
        return [p.packet for p in packets], text

    async def _run(self) -> None:
        loop = asyncio.get_running_loop()
        try:
            while not self.closed:
                await self._wake.wait()
                self._wake.clear()
                if self.pose is None or self.channel is None:
                    continue
                pose = self.pose
                if self.keyframe_requested:
                    self.keyframe_requested = False
                    self.encoder.force_keyframe()
                sample = await self._next_sample()
                if sample is None and self.encoder.keyframe_due and self.sample is not None:
                    sample = self.sample  # at rest, but the client needs a decodable frame: the last, as a keyframe
                if sample is None or self.closed:
                    continue  # converged: quiet until the pose or the options change
                self.sample = sample
                packets, text = await loop.run_in_executor(None, self._encode, sample, pose)
                self._send(text)  # the metadata first: the frame it describes follows on the track
                for packet in packets:
                    self.track.push(packet)
                self.frame_seq += 1
                self.frames_sent += 1
                self._wake.set()  # refine (or render the pose that arrived meanwhile)
        except asyncio.CancelledError:
            pass
        except Exception:  # a session's fault must not reach the others
            log.exception("session %s failed", self.id)
            self._reject("the server's sampler failed for this session")
            await self.close()

    async def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        for task in (self._task, self._watchdog):
            if task is not None and task is not asyncio.current_task():
                task.cancel()
        self.sample = None
        # what it got to, for the rare session that connects and never delivers a frame
        reached = (f"{time.monotonic() - self.started:.1f} s; connection {self.pc.connectionState}, channel "
                   f"{self.channel.readyState if self.channel else 'none'}, pose {'received' if self.pose else 'never received'}")
        await self.pc.close()
        self.manager.sessions.pop(self.id, None)
        log.info("session %s closed after %d frames (%s)", self.id, self.frames_sent, reached)


class SessionManager:
    def __init__(self, service, max_sessions: int | None = None):
        self.service = service
        self.max_sessions = max_sessions or protocol.PROTOCOL["limits"]["max_sessions"]
        self.sessions: dict[str, LiveSession] = {}

    def full(self) -> bool:
        return len(self.sessions) >= self.max_sessions

    async def open(self, options: SessionOptions) -> tuple[LiveSession, str]:
        """A new session and its SDP offer."""
        session = LiveSession(self, options)
        self.sessions[session.id] = session
        try:
            return session, await session.offer()
        except BaseException:
            await session.close()
            raise

    async def close_all(self) -> None:
        await asyncio.gather(*(s.close() for s in list(self.sessions.values())), return_exceptions=True)
