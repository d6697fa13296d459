"""DTLS with Chromium in the role the live sessions do not use: the browser offers, aiortc answers
and so is the DTLS client. Before `rtc_compat.whole_dtls_records` this never connected (aiortc cut
its 3.3 kB post-quantum ClientHello into 1,500-byte slices, which Chromium drops); the server-offer
role, where aiortc is the DTLS server, is what every live test uses."""

import asyncio
import threading

import pytest
from aiortc import RTCPeerConnection, RTCSessionDescription

from srssis.serve.rtc_compat import use_ice_hosts, whole_dtls_records

OFFER = """async () => {
  const pc = new RTCPeerConnection();
  window.pc = pc;
  const channel = pc.createDataChannel('control');
  window.echo = new Promise((resolve) => { channel.onmessage = (m) => resolve(m.data); });
  channel.onopen = () => channel.send('ping');
  await pc.setLocalDescription(await pc.createOffer());
  await new Promise((resolve) => {
    if (pc.iceGatheringState === 'complete') resolve();
    pc.onicegatheringstatechange = () => pc.iceGatheringState === 'complete' && resolve();
    setTimeout(resolve, 5000);
  });
  return pc.localDescription.sdp;
}"""
ECHO_WITHIN_10_S = "() => Promise.race([window.echo, new Promise((r) => setTimeout(() => r(null), 10000))])"


@pytest.fixture
def loop():
    loop = asyncio.new_event_loop()
    thread = threading.Thread(target=loop.run_forever, daemon=True)
    thread.start()
    yield loop
    loop.call_soon_threadsafe(loop.stop)
    thread.join(timeout=5)


async def _answer(offer_sdp: str) -> tuple[RTCPeerConnection, str]:
    pc = RTCPeerConnection()

    @pc.on("datachannel")
    def echo(channel):
        channel.on("message", lambda message: channel.send(f"pong:{message}"))

    await pc.setRemoteDescription(RTCSessionDescription(sdp=offer_sdp, type="offer"))
    await pc.setLocalDescription(await pc.createAnswer())
    return pc, pc.localDescription.sdp


def test_aiortc_as_dtls_client_connects_to_chromium(browser, loop, monkeypatch):
    import aioice.ice

    monkeypatch.setattr(aioice.ice, "get_host_addresses", aioice.ice.get_host_addresses)
    use_ice_hosts(["127.0.0.1"])
    whole_dtls_records()
    page = browser.new_page()
    try:
        for _ in range(3):
            page.goto("about:blank")
            offer = page.evaluate(OFFER)
            pc, answer = asyncio.run_coroutine_threadsafe(_answer(offer), loop).result(20)
            try:
                page.evaluate("(sdp) => window.pc.setRemoteDescription({type: 'answer', sdp})", answer)
                assert page.evaluate(ECHO_WITHIN_10_S) == "pong:ping"
                assert pc.sctp.transport.state == "connected"
            finally:
                asyncio.run_coroutine_threadsafe(pc.close(), loop).result(10)
    finally:
        page.close()
