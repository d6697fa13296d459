"""The aiortc/aioice patches (srssis.serve.rtc_compat) against the installed versions, no browser:
if an upgrade moves what they patch, these fail instead of the live tests hanging."""

import asyncio
import struct

import aioice
import aioice.ice
import pytest
from aiortc import RTCPeerConnection, RTCRtpSender
from aiortc.rtp import RTCP_PSFB_FIR, RTCP_PSFB_PLI, RtcpPsfbPacket

from srssis.serve.rtc_compat import (DTLS_DATAGRAM_BYTES, dtls_datagrams, dtls_records, on_keyframe_request,
                                     use_ice_hosts, whole_dtls_records)


@pytest.fixture
def restore_aioice(monkeypatch):
    """use_ice_hosts replaces a module global: put aioice's own back after the test."""
    monkeypatch.setattr(aioice.ice, "get_host_addresses", aioice.ice.get_host_addresses)


def test_the_listed_ice_hosts_are_exactly_the_host_addresses(restore_aioice):
    use_ice_hosts(["127.0.0.1", "10.9.8.7"])
    assert aioice.ice.get_host_addresses(use_ipv4=True, use_ipv6=True) == ["127.0.0.1", "10.9.8.7"]


def test_an_ice_connection_gathers_the_listed_host_candidates(restore_aioice):
    """The patched name is the one aioice's candidate gathering calls: 127.0.0.1, which aioice
    itself leaves out, becomes the only host candidate."""
    use_ice_hosts(["127.0.0.1"])

    async def gather():
        connection = aioice.Connection(ice_controlling=True)
        try:
            await connection.gather_candidates()
            return [(c.type, c.host) for c in connection.local_candidates]
        finally:
            await connection.close()

    assert asyncio.run(gather()) == [("host", "127.0.0.1")]


def test_no_listed_hosts_keep_aioices_own_choice(restore_aioice):
    own = aioice.ice.get_host_addresses
    use_ice_hosts([])
    assert aioice.ice.get_host_addresses is own


class _Transport:
    """What RTCRtpSender reads of its DTLS transport when it is built."""

    state = "new"


@pytest.mark.parametrize("fmt", [RTCP_PSFB_PLI, RTCP_PSFB_FIR], ids=["PLI", "FIR"])
def test_a_keyframe_request_reaches_the_session(fmt):
    """A simulated PLI/FIR through aiortc's own RTCP handling calls back, and aiortc's own answer
    (its keyframe flag) still happens."""

    async def request() -> tuple[bool, list]:
        sender = RTCRtpSender("video", _Transport())
        calls = []
        hooked = on_keyframe_request(sender, lambda: calls.append("keyframe"))
        await sender._handle_rtcp_packet(RtcpPsfbPacket(fmt=fmt, ssrc=1, media_ssrc=sender._ssrc))
        assert sender._RTCRtpSender__force_keyframe  # aiortc's own handling ran too
        return hooked, calls

    assert asyncio.run(request()) == (True, ["keyframe"])


def test_without_the_private_hook_keyframe_requests_are_refused_loudly(caplog):
    class OtherSender:
        pass

    assert on_keyframe_request(OtherSender(), lambda: None) is False
    assert "keyframe requests" in caplog.text


# --- DTLS: whole records, classical key shares -----------------------------------------------

def _record(content_type: int, body: bytes) -> bytes:
    return bytes([content_type, 0xFE, 0xFD, 0, 0]) + bytes(6) + struct.pack("!H", len(body)) + body


def _unified(body: bytes) -> bytes:
    return bytes([0b00101100, 0x12, 0x34]) + struct.pack("!H", len(body)) + body  # S and L set


def test_dtls_records_are_found_whole_in_both_header_forms():
    records = [_record(22, b"h" * 256), _record(22, b"x" * 33), _unified(b"c" * 90), _record(21, b"a" * 2)]
    assert dtls_records(b"".join(records)) == records


def test_datagrams_hold_whole_records_and_never_exceed_the_limit():
    records = [_record(22, bytes([i]) * 250) for i in range(14)]  # 3.7 kB, like a post-quantum ClientHello
    datagrams = dtls_datagrams(b"".join(records), limit=1200)
    assert b"".join(datagrams) == b"".join(records)
    assert all(len(d) <= 1200 for d in datagrams) and len(datagrams) == 4
    assert [r for d in datagrams for r in dtls_records(d)] == records


@pytest.fixture
def sent_datagrams(monkeypatch, restore_aioice):
    """Every DTLS datagram (first byte 20–63, RFC 7983) that aioice sends, by connection."""
    use_ice_hosts(["127.0.0.1"])
    sent = []
    send = aioice.Connection.send

    async def recording(self, data):
        if data and 20 <= data[0] <= 63:
            sent.append(data)
        return await send(self, data)

    monkeypatch.setattr(aioice.Connection, "send", recording)
    return sent


def test_two_aiortc_peers_connect_with_whole_records_in_small_datagrams(sent_datagrams):
    """One peer is the DTLS client, the other the server. Before the fix the data channel never
    opened (records cut at 1,500 bytes, the rest left in OpenSSL's BIO)."""
    whole_dtls_records()

    async def connect():
        offerer, answerer = RTCPeerConnection(), RTCPeerConnection()
        try:
            channel = offerer.createDataChannel("control")
            opened = asyncio.Event()
            channel.on("open", opened.set)
            await offerer.setLocalDescription(await offerer.createOffer())
            await answerer.setRemoteDescription(offerer.localDescription)
            await answerer.setLocalDescription(await answerer.createAnswer())
            await offerer.setRemoteDescription(answerer.localDescription)
            await asyncio.wait_for(opened.wait(), 15)
        finally:
            await offerer.close()
            await answerer.close()

    asyncio.run(connect())
    handshake = sent_datagrams[:4]
    assert len(handshake) == 4
    assert max(len(d) for d in sent_datagrams) <= DTLS_DATAGRAM_BYTES
    for datagram in sent_datagrams:
        assert b"".join(dtls_records(datagram)) == datagram
        assert all(len(r) >= 13 for r in dtls_records(datagram))  # no header cut off
    assert len(handshake[0]) < 600  # the ClientHello, without a post-quantum key share (3.3 kB)
