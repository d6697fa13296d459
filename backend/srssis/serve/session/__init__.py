"""Live sessions, one WebRTC peer per client: poses up and frame metadata down the "control" data
channel, sample frames down one video track. Each session renders the latest pose at a rate and
spp that adapt to measured render time, refines a resting view in steps of the same time budget,
and goes quiet once it has converged.

- `options`: the session request (POST /api/session) and the options built from it;
- `scheduler`: the sampling decisions (spp budget, refine or start afresh, converged);
- `limits`: flood and error-reply limits per client;
- `framing`: one framer per mode (irradiance, pixel radiance) and the video out;
- `peer`: the aiortc peer connection (every aiortc/aioice patch is in `srssis.serve.rtc_compat`);
- `live`: one session, tying those together; `manager`: the sessions of a server.
"""

from srssis.serve.session.live import LiveSession
from srssis.serve.session.manager import SessionManager
from srssis.serve.session.options import SessionOptions, SessionRequest

__all__ = ["LiveSession", "SessionManager", "SessionOptions", "SessionRequest"]
