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
"""

from __future__ import annotations

import logging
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
