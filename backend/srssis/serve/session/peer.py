"""A session's WebRTC side (aiortc): one peer connection with a send-only video track, fed with
packets the server encoded itself, and the "control" data channel. Signalling: the server offers
and the browser answers, so aiortc takes the DTLS server role (before `rtc_compat.whole_dtls_records`,
aiortc as DTLS client never connected to Chromium; both roles connect now, and a test holds
both). The peer connection is built on `offer()`, not before."""

from __future__ import annotations

import asyncio
from typing import Callable

from aiortc import MediaStreamTrack, RTCPeerConnection, RTCRtpSender, RTCSessionDescription

from srssis.serve import protocol
from srssis.serve.rtc_compat import (on_keyframe_request, quiet_sends_after_stop, tolerate_bad_text, transport_activity,
                                     whole_dtls_records)

whole_dtls_records()  # before any peer connection exists: see rtc_compat

MIME = {"h264": "video/H264", "vp8": "video/VP8"}
GONE = ("failed", "closed", "disconnected")


class PacketTrack(MediaStreamTrack):
    """A video track fed with already encoded packets (aiortc passes them through)."""

    kind = "video"

    def __init__(self):
        super().__init__()
        self.queue: asyncio.Queue = asyncio.Queue()

    def push(self, packet) -> None:
        self.queue.put_nowait(packet)

    async def recv(self):
        return await self.queue.get()


class Peer:
    """The peer connection of one session. Calls back: `on_open()` when the data channel opens,
    `on_message(raw)` for each message on it, `on_keyframe()` when the browser asks for a keyframe
    and `on_gone()` when the channel or the connection closes or fails."""

    def __init__(self, codec: str, on_open: Callable[[], None], on_message: Callable, on_keyframe: Callable[[], None],
                 on_gone: Callable[[], None]):
        self.codec = codec
        self.on_open, self.on_message, self.on_keyframe, self.on_gone = on_open, on_message, on_keyframe, on_gone
        self.pc: RTCPeerConnection | None = None
        self.track = PacketTrack()
        self.channel = None
        self._activity = None  # srssis.serve.rtc_compat.transport_activity, once offered

    @property
    def connection_state(self) -> str:
        return self.pc.connectionState if self.pc is not None else "new"

    @property
    def channel_state(self) -> str:
        return self.channel.readyState if self.channel is not None else "none"

    async def offer(self) -> str:
        """The server's SDP offer: the video track (only the session's codec) and the channel."""
        self.pc = RTCPeerConnection()
        self.pc.on("connectionstatechange", self._on_state)
        self.channel = self.pc.createDataChannel(protocol.PROTOCOL["channel"])
        self.channel.on("message", self.on_message)
        self.channel.on("open", self.on_open)
        self.channel.on("close", self.on_gone)
        tolerate_bad_text(self.pc.sctp)  # text that is not UTF-8 is answered, not the end of the connection
        quiet_sends_after_stop(self.pc.sctp)  # a vanished peer's retransmissions end with the session, not in a traceback
        transceiver = self.pc.addTransceiver(self.track, direction="sendonly")
        codecs = [c for c in RTCRtpSender.getCapabilities("video").codecs if c.mimeType == MIME[self.codec]]
        transceiver.setCodecPreferences(codecs)  # before setRemoteDescription, or aiortc ignores it
        on_keyframe_request(transceiver.sender, lambda: self.on_keyframe())  # the callback of the moment: see close()
        await self.pc.setLocalDescription(await self.pc.createOffer())
        self._activity = transport_activity(self.pc)
        return self.pc.localDescription.sdp

    async def accept(self, answer_sdp: str) -> None:
        """The browser's answer: ICE, DTLS and SCTP then go their way."""
        await self.pc.setRemoteDescription(RTCSessionDescription(sdp=answer_sdp, type="answer"))

    def transport_count(self) -> int | None:
        """What the browser's network stack has sent so far (ICE checks, consent answers, RTCP,
        DTLS, SCTP): it changes while the peer is there, whatever its page's main thread does.
        None where it cannot be read."""
        return self._activity() if self._activity is not None else None

    async def rtp_sent(self) -> int | None:
        """RTP packets of the video track sent so far (aiortc's outbound-rtp stats); None before
        the sender has started."""
        if self.pc is None:
            return None
        for transceiver in self.pc.getTransceivers():
            for stats in (await transceiver.sender.getStats()).values():
                if stats.type == "outbound-rtp":
                    return stats.packetsSent
        return None

    def _on_state(self) -> None:
        if self.pc.connectionState in GONE:
            self.on_gone()

    def send(self, text: str) -> None:
        if self.channel is not None and self.channel.readyState == "open":
            self.channel.send(text)

    def push(self, packets: list) -> None:
        for packet in packets:
            self.track.push(packet)

    async def close(self) -> None:
        """Closes the connection and lets go of the session: aiortc's objects form reference
        cycles that only the cyclic collector frees, so nothing in them may keep the session (its
        encoder, its frames) alive until it runs."""
        if self.pc is not None:
            await self.pc.close()
            self.pc.remove_all_listeners()
        if self.channel is not None:
            self.channel.remove_all_listeners()
        self.on_open = self.on_keyframe = self.on_gone = _ignore
        self.on_message = _ignore
        while not self.track.queue.empty():  # packets never sent
            self.track.queue.get_nowait()


def _ignore(*_args) -> None:
    pass
