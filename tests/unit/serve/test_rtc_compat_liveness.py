"""The liveness and data-channel hooks of srssis.serve.rtc_compat against the installed aiortc and
aioice, no browser: the transport counter moves while a real peer is there and stops when it goes
without a word; text that is not UTF-8, a malformed channel-open and a failing listener each cost
one message, not the connection; a send that outlives the association ends quietly."""

import asyncio
import logging

import aioice.ice
import pytest
from aiortc import RTCPeerConnection
from aiortc.rtcsctptransport import WEBRTC_DCEP, WEBRTC_STRING, DataChunk
from OpenSSL import SSL

from srssis.serve.rtc_compat import quiet_sends_after_stop, tolerate_bad_text, transport_activity, use_ice_hosts, whole_dtls_records


@pytest.fixture
def loopback(monkeypatch):
    monkeypatch.setattr(aioice.ice, "get_host_addresses", aioice.ice.get_host_addresses)
    use_ice_hosts(["127.0.0.1"])
    whole_dtls_records()  # two aiortc peers connect only with it (see rtc_compat)


async def _until(predicate, timeout: float = 20.0) -> None:
    deadline = asyncio.get_running_loop().time() + timeout
    while not predicate():
        assert asyncio.get_running_loop().time() < deadline, "timed out"
        await asyncio.sleep(0.02)


def test_the_transport_counter_moves_while_the_peer_talks_and_stops_when_it_is_gone(loopback):
    async def scenario():
        server, client = RTCPeerConnection(), RTCPeerConnection()
        server.createDataChannel("control")
        await server.setLocalDescription(await server.createOffer())
        count = transport_activity(server)
        assert count is not None and count() == 0
        channels = []
        client.on("datachannel", channels.append)
        await client.setRemoteDescription(server.localDescription)
        await client.setLocalDescription(await client.createAnswer())
        await server.setRemoteDescription(client.localDescription)
        try:
            await _until(lambda: channels and channels[0].readyState == "open")
            seen = [count()]
            for _ in range(5):  # what the peer sends moves it: here data-channel messages
                channels[0].send("ping")
                await asyncio.sleep(0.1)
                seen.append(count())
            assert seen[0] > 0 and all(b > a for a, b in zip(seen, seen[1:])), seen
            # the peer vanishes without a word (no DTLS alert, no SCTP abort): its sockets just close
            await client.sctp.transport.transport._connection.close()  # aioice's sockets (test only)
            await asyncio.sleep(0.2)
            still = count()
            await asyncio.sleep(1.0)
            assert count() == still
        finally:
            await client.close()
            await server.close()

    asyncio.run(scenario())


def test_without_the_private_connection_there_is_no_counter_and_a_warning(caplog):
    class NoTransport:
        sctp = None

        def getTransceivers(self):
            return []

    assert transport_activity(NoTransport()) is None
    assert "liveness rests on the data channel" in caplog.text


def test_bad_text_a_bad_channel_open_and_a_failing_listener_cost_one_message(caplog):
    async def scenario():
        pc = RTCPeerConnection()
        channel = pc.createDataChannel("control")
        sctp = pc.sctp
        sctp._data_channels[7] = channel  # as if negotiated on stream 7
        got = []
        channel.on("message", got.append)
        with pytest.raises(UnicodeDecodeError):  # aiortc's own handling: this ends the connection
            await sctp._data_channel_receive(7, WEBRTC_STRING, b"\xff\xfe")
        assert tolerate_bad_text(sctp)
        await sctp._data_channel_receive(7, WEBRTC_STRING, b"\xff\xfe")
        await sctp._data_channel_receive(7, WEBRTC_STRING, "ok".encode())
        assert got == [b"\xff\xfe", "ok"]  # the session answers bytes with an error (protocol.parse_up)
        # DATA_CHANNEL_OPEN whose label is not UTF-8: dropped, logged
        await sctp._data_channel_receive(8, WEBRTC_DCEP, bytes([3, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0]) + b"\xff\xfe")
        assert 8 not in sctp._data_channels
        channel.on("message", lambda message: 1 / 0)  # a listener that fails
        await sctp._data_channel_receive(7, WEBRTC_STRING, b"again")
        assert got[-1] == "again"
        await pc.close()

    with caplog.at_level(logging.WARNING):
        asyncio.run(scenario())
    assert caplog.text.count("data-channel message dropped") == 2


def test_without_the_private_method_bad_text_is_refused_loudly(caplog):
    class OtherTransport:
        pass

    assert tolerate_bad_text(OtherTransport()) is False
    assert "not UTF-8" in caplog.text


def _queued_chunk() -> DataChunk:
    chunk = DataChunk()
    chunk.user_data = b"pose" * 25
    chunk._book_size, chunk._sent_count, chunk._retransmit, chunk._abandoned, chunk._in_flight = len(chunk.user_data), 0, False, False, False
    return chunk


def test_a_send_that_outlives_the_association_ends_quietly_and_one_before_fails_as_it_did():
    """What a vanished peer's retransmission task meets when the session closes (aiortc #1040)."""
    async def shut_down(_chunk):
        raise SSL.Error([("SSL routines", "", "protocol is shutdown")])

    async def scenario():
        pc = RTCPeerConnection()
        pc.createDataChannel("control")
        sctp = pc.sctp
        sctp._send_chunk = shut_down
        sctp._association_state = sctp.State.CLOSED
        sctp._outbound_queue.append(_queued_chunk())
        with pytest.raises(SSL.Error):  # aiortc's own: a task nobody awaits, logged with its traceback
            await type(sctp)._transmit(sctp)
        assert quiet_sends_after_stop(sctp)
        sctp._outbound_queue.append(_queued_chunk())
        task = asyncio.ensure_future(sctp._transmit())  # as aiortc's retransmission timer starts it
        await asyncio.wait([task])
        assert task.exception() is None
        sctp._association_state = sctp.State.ESTABLISHED
        sctp._outbound_queue.append(_queued_chunk())
        with pytest.raises(SSL.Error):  # while the association is up, a failure is still one
            await sctp._transmit()
        sctp._association_state = sctp.State.CLOSED
        await pc.close()

    asyncio.run(scenario())


def test_without_the_private_send_a_warning_says_so(caplog):
    class OtherTransport:
        pass

    assert quiet_sends_after_stop(OtherTransport()) is False
    assert "_transmit" in caplog.text
