"""The aiortc/aioice patches (srssis.serve.rtc_compat) against the installed versions, no browser:
if an upgrade moves what they patch, these fail instead of the live tests hanging."""

import asyncio

import aioice
import aioice.ice
import pytest
from aiortc import RTCRtpSender
from aiortc.rtp import RTCP_PSFB_FIR, RTCP_PSFB_PLI, RtcpPsfbPacket

from srssis.serve.rtc_compat import on_keyframe_request, use_ice_hosts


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
