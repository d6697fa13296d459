"""Every patch this server makes to aiortc and aioice, in one place. Each one reaches into the
library where it has no public hook, so each is checked against the installed versions by a unit
test (tests/unit/serve/test_rtc_compat.py) that fails, rather than the live tests silently hanging,
when an upgrade moves the name it patches. Written against aioice 0.15.1 and aiortc 1.16.0 (the
facts in shared/FACTS.md hold for aiortc 1.16–1.17).

- `use_ice_hosts`: aioice's host candidates leave 127.0.0.1 out (`aioice.ice.get_host_addresses`
  skips it), so on a machine whose only interface is `lo` the server offers no candidate at all
  and ICE never completes. aioice has no setting for the addresses, and aiortc none to pass one
  through, so the module-level function that `Connection.gather_candidates` calls is replaced,
  for the whole process, by one returning exactly the listed addresses.
- `on_keyframe_request`: the server encodes its frames itself and passes the packets through
  aiortc, which therefore never runs an encoder of its own. aiortc answers the browser's PLI/FIR
  (RTCP "picture lost, send a keyframe") only by setting a private flag for that encoder, so
  without this hook a PLI is ignored and a client that lost a packet sees a broken picture until
  the next periodic keyframe (or, at rest, never: a converged view sends nothing more).
  `RTCRtpSender._handle_rtcp_packet` calls `self._send_keyframe()` on PLI/FIR; that method is
  wrapped to call back as well.
- `whole_dtls_records`: the OpenSSL bundled with `cryptography` offers a post-quantum hybrid key
  share (X25519MLKEM768), so a DTLS ClientHello is about 3.3 kB and a DTLS 1.3 server flight
  2.1 kB. aiortc hands OpenSSL's output to the network in 1,500-byte slices read from a memory
  BIO (`RTCDtlsTransport._write_ssl`, once per call), so records were cut in two across
  datagrams, or left behind in the BIO until the next retransmission. A DTLS peer reads each
  datagram on its own (RFC 9147 §4.3: a record never spans datagrams), so Chromium dropped the
  pieces: aiortc as DTLS client never connected (nor did two aiortc peers), and as DTLS server
  1 handshake in 146 never completed. Fixed at the root, as other stacks do: the key-share
  groups are the classical X25519 and P-256 (`SSL_CTX_set1_curves_list`, so a ClientHello is
  about 300 bytes and a server flight about 1 kB), and everything OpenSSL wrote is drained and
  sent as datagrams of whole records, at most `DTLS_DATAGRAM_BYTES` each.
- `transport_activity`: a session's liveness must not rest on the page's main thread (its pings
  stall for seconds behind a long task), so the server watches what the browser's network stack
  sends on its own: ICE checks, answers to the server's consent checks, and every other datagram
  (RTCP reports, DTLS, SCTP). aioice counts all three per candidate pair (its public
  `Connection.get_statistics()`), but aiortc exposes no way to the aioice `Connection` under its
  `RTCIceTransport` but the private `_connection`; read-only, nothing is patched.
- `tolerate_bad_text`: aiortc decodes a text message (SCTP PPID 51) with `bytes.decode("utf8")`
  inside `RTCSctpTransport._data_channel_receive`, so a peer sending bytes that are not UTF-8, or
  a malformed channel-open request, raises inside aiortc's receive loop and ends the whole
  connection. That method is wrapped on the session's transport: such text reaches the channel as
  bytes (which the session answers with an `error`), and any other failure in it drops that one
  message, logged, instead of the connection.
- `quiet_sends_after_stop`: a peer that vanished leaves SCTP chunks to retransmit, and aiortc's
  retransmission timer starts `RTCSctpTransport._transmit` as a task nobody awaits. When the
  session then closes, `RTCPeerConnection.close()` stops the association and then the DTLS
  transport; that task, still sending, meets the shut-down TLS object (`SSL.Error: protocol is
  shutdown`) or the closed transport (`ConnectionError`), and asyncio logs "Task exception was
  never retrieved" with a traceback (aiortc issue #1040). `_transmit` is wrapped on the session's
  transport: once the association is closed, such a failure ends the send quietly; before, it
  propagates as it did.
"""

from __future__ import annotations

import logging
import struct
from typing import Callable

log = logging.getLogger(__name__)


def use_ice_hosts(hosts: list[str]) -> None:
    """Offer exactly these addresses as host candidates, in every peer connection of this process
    (an empty list keeps aioice's own choice)."""
    import aioice.ice

    if hosts:
        listed = list(hosts)
        aioice.ice.get_host_addresses = lambda use_ipv4=True, use_ipv6=True: list(listed)


def on_keyframe_request(sender, callback: Callable[[], None]) -> bool:
    """Calls `callback()` whenever the remote peer asks `sender` (an aiortc RTCRtpSender) for a
    keyframe (PLI or FIR), after aiortc's own handling. False, with a warning, where this aiortc
    has no such hook (keyframe requests are then ignored: the periodic keyframes still come)."""
    original = getattr(sender, "_send_keyframe", None)
    if original is None:
        log.warning("this aiortc has no RTCRtpSender._send_keyframe: keyframe requests (PLI/FIR) are ignored")
        return False

    def requested() -> None:
        original()
        callback()

    sender._send_keyframe = requested
    return True


DTLS_GROUPS = b"X25519:P-256"
DTLS_DATAGRAM_BYTES = 1200  # below any path MTU WebRTC meets; OpenSSL's records here are ≤ 256 bytes


def dtls_records(data: bytes) -> list[bytes]:
    """The DTLS records in a stream of them (what OpenSSL wrote to its memory BIO), whole. Headers:
    content types 20–31 have the 13-byte DTLS 1.2 header (length in its last two bytes); 32–63
    are DTLS 1.3's unified header (RFC 9147 §4: 0b001CSLEE; C, a connection id, is never
    negotiated here; S, a 16-bit sequence number; L, a length). Anything else, or a record with
    no length, runs to the end."""
    records, i = [], 0
    while i < len(data):
        first, size = data[i], len(data) - i
        if 20 <= first <= 31 and size >= 13:
            size = min(size, 13 + struct.unpack_from("!H", data, i + 11)[0])
        elif 32 <= first <= 63 and not first & 0x10 and first & 0x04:
            header = 1 + (2 if first & 0x08 else 1)
            if size >= header + 2:
                size = min(size, header + 2 + struct.unpack_from("!H", data, i + header)[0])
        records.append(data[i : i + size])
        i += size
    return records


def dtls_datagrams(data: bytes, limit: int = DTLS_DATAGRAM_BYTES) -> list[bytes]:
    """Whole records packed into datagrams of at most `limit` bytes (a record longer than that,
    which OpenSSL does not write here, goes alone rather than cut)."""
    datagrams, current = [], b""
    for record in dtls_records(data):
        if current and len(current) + len(record) > limit:
            datagrams.append(current)
            current = b""
        current += record
    return datagrams + ([current] if current else [])


def whole_dtls_records() -> None:
    """Classical key shares and whole-record datagrams for every DTLS transport of this process
    (idempotent)."""
    from aiortc import rtcdtlstransport
    from cryptography.hazmat.bindings.openssl.binding import Binding
    from OpenSSL import SSL

    certificate, transport = rtcdtlstransport.RTCCertificate, rtcdtlstransport.RTCDtlsTransport
    if getattr(transport, "_srssis_whole_records", False):
        return
    create_context = certificate._create_ssl_context

    def classical_context(self, srtp_profiles):
        context = create_context(self, srtp_profiles)
        if Binding.lib.SSL_CTX_set1_curves_list(context._context, DTLS_GROUPS) != 1:
            raise RuntimeError(f"OpenSSL refused the DTLS groups {DTLS_GROUPS!r}")
        return context

    async def write_whole_records(self) -> None:
        written = []
        while True:
            try:
                chunk = self._ssl.bio_read(65536)
            except SSL.Error:  # WantReadError: the BIO is empty
                break
            if not chunk:
                break
            written.append(chunk)
        for datagram in dtls_datagrams(b"".join(written)):
            await self.transport._send(datagram)
            # aiortc's own counters (getStats), name-mangled in the class
            self._RTCDtlsTransport__tx_bytes += len(datagram)
            self._RTCDtlsTransport__tx_packets += 1

    certificate._create_ssl_context = classical_context
    transport._write_ssl = write_whole_records
    transport._srssis_whole_records = True


def transport_activity(pc) -> Callable[[], int] | None:
    """A counter of what the remote peer has sent on `pc`'s transport (an aiortc RTCPeerConnection,
    offered): authenticated ICE checks received, answers to consent checks, and datagrams from
    the selected pair's remote address. Only its changes mean anything (pairs come and go). None,
    with a warning, where this aiortc/aioice has no such counts: liveness then rests on the data
    channel's messages alone."""
    def connections() -> list:
        transports = [pc.sctp] if pc.sctp is not None else []
        transports += [t.sender for t in pc.getTransceivers()]
        found = {}
        for transport in transports:  # RTCSctpTransport / RTCRtpSender → RTCDtlsTransport → RTCIceTransport
            ice = getattr(getattr(transport, "transport", None), "transport", None)
            connection = getattr(ice, "_connection", None)
            if connection is not None:
                found[id(connection)] = connection
        return list(found.values())

    def count() -> int:
        return sum(s.requests_received + s.responses_received + s.packets_received
                   for connection in connections() for s in connection.get_statistics())

    try:
        if not connections():
            raise AttributeError("no RTCIceTransport._connection")
        count()
    except AttributeError as exc:
        log.warning("this aiortc/aioice gives no transport counts (%s): liveness rests on the data channel", exc)
        return None
    return count


def tolerate_bad_text(sctp) -> bool:
    """Text that is not UTF-8 reaches `sctp`'s data channels as bytes, and a message aiortc fails
    to handle is dropped rather than ending the connection (see the module's notes). False, with
    a warning, where this aiortc has no such method."""
    from aiortc import rtcsctptransport

    original = getattr(sctp, "_data_channel_receive", None)
    if original is None:
        log.warning("this aiortc has no RTCSctpTransport._data_channel_receive: text that is not UTF-8 ends the connection")
        return False

    async def receive(stream_id: int, pp_id: int, data: bytes) -> None:
        if pp_id == rtcsctptransport.WEBRTC_STRING:
            try:
                data.decode("utf-8")
            except UnicodeDecodeError:
                pp_id = rtcsctptransport.WEBRTC_BINARY
        try:
            await original(stream_id, pp_id, data)
        except Exception as exc:  # noqa: BLE001 - one bad message, not the whole connection
            log.warning("data-channel message dropped (stream %d, ppid %d): %s: %s", stream_id, pp_id, type(exc).__name__, str(exc)[:200])

    sctp._data_channel_receive = receive
    return True


def quiet_sends_after_stop(sctp) -> bool:
    """A send of `sctp` that fails because the association was closed under it ends quietly (see
    the module's notes). False, with a warning, where this aiortc has no such method."""
    from OpenSSL import SSL

    original = getattr(sctp, "_transmit", None)
    if original is None or not hasattr(sctp, "_association_state"):
        log.warning("this aiortc has no RTCSctpTransport._transmit: a closed session may log aiortc's failed sends")
        return False

    async def transmit() -> None:
        try:
            await original()
        except (ConnectionError, SSL.Error) as exc:
            if sctp._association_state != type(sctp).State.CLOSED:
                raise
            log.debug("a send after the association closed: %s: %s", type(exc).__name__, exc)

    sctp._transmit = transmit
    return True
