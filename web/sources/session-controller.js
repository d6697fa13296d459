// The live session's lifecycle and reconnect policy around LiveSampleSource (live.js): one
// current source at a time; events from any other (a replaced or ended one) are ignored. A
// session that connects but shows no frame within FIRST_FRAME_TIMEOUT_MS (seen rarely here, under
// load) is replaced by a new one rather than waited on forever; one that drops (not one we ended)
// is reopened after REOPEN_MS, with the options of the moment. A server that is full (503) or a
// client over its quota (429) is asked again after its Retry-After, backing off (doubling, at most
// shared/protocol.json limits.session.retry_max_s) until it takes the session; so is a server that
// cannot be reached, and, EXPIRED_RETRIES times, one that released its offer before the page
// answered it. Every step is told to onEvent(name, detail), for the page's status line.
const FIRST_FRAME_TIMEOUT_MS = 15000;
const REOPEN_MS = 2000;
const DROPPED = ['failed', 'disconnected', 'closed'];
const RETRIED = [503, 429];
const EXPIRED_RETRIES = 3; // a page too slow to answer within answer_timeout_s every time: say so, don't loop
const NO_FRAMES = { framesReceived: 0, framesMatched: 0, framesLate: 0, framesDropped: 0, framesSkipped: 0, colourError: null };

// Whether a failed connect is worth trying again: the server is busy, or not reachable (fetch's
// TypeError), or its offer expired before the answer (the first tries).
const retryable = (error, expired) => RETRIED.includes(error?.status) || (error instanceof TypeError && error.status === undefined)
  || (error?.expired === true && expired <= EXPIRED_RETRIES);

export class SessionController {
  // open(handlers): a new, unconnected LiveSampleSource with these handlers; onOpen(source) once it
  // is connected; onFrame(texture, message) for its matched frames; onError(error) for a failed
  // reconnection; onEvent(name, detail): 'connecting' {attempt}, 'open', 'hello' {message},
  // 'retry' {error, inS, attempt}, 'lost' {state, inS}, 'replaced' {why}, 'refused' {error},
  // 'no-workers' {message}, 'workers-back', 'closed'; protocol: shared/protocol.json (the ping interval, the retry limits).
  constructor({ open, onOpen, onFrame, onError, onEvent = () => {}, protocol }) {
    Object.assign(this, { open, onOpen, onFrame, onError, onEvent });
    this.pingMs = 1000 * protocol.limits.ping_interval_s;
    this.retryS = protocol.limits.session.retry_after_s ?? 2;
    this.retryMaxS = protocol.limits.session.retry_max_s ?? 30;
    this.source = null; // the current source
    this.latest = null; // the latest source, current or not: its counts stay in the stats
    this.attempt = null; // the current connect() call (a token), while it runs or waits to retry
    this.wake = null; // ends a wait between retries at once (disconnect, another connect)
    this.connection = 'none';
    this.errors = 0;
    this.kbps = 0;
    this.retries = 0; // refusals retried, over the page's life
    this.noWorkers = false; // the server said it has no render worker, and no frame has come since
    this.settings = { denoise: null, accumulate: null, predict: null, sun: null }; // the session's, as its hello and then its frames say
  }

  get stats() {
    return { ...(this.latest?.stats || NO_FRAMES), kbps: this.kbps, errors: this.errors, connection: this.connection, retries: this.retries, ...this.settings };
  }

  // Replaces any session with a new one; resolves with its id once connected (null if it was
  // ended or replaced before that), retrying while the server is busy; rejects on a refusal
  // that waiting does not cure (a wrong token, a bad request, an unknown scene).
  async connect() {
    this.disconnect();
    const attempt = {};
    this.attempt = attempt;
    for (let tries = 0, expired = 0; ; tries += 1) {
      try {
        return await this.connectOnce(attempt, tries);
      } catch (error) {
        if (this.attempt !== attempt) return null; // ended or replaced meanwhile: not this call's error any more
        if (error?.expired) expired += 1;
        if (!retryable(error, expired)) {
          this.connection = 'refused';
          this.attempt = null;
          this.onEvent('refused', { error });
          throw error;
        }
        const backoff = Math.min(this.retryMaxS, this.retryS * 2 ** tries) * (1 + 0.2 * Math.random());
        const inS = Math.min(this.retryMaxS, Math.max(error.retryAfter ?? 0, backoff));
        this.connection = 'waiting';
        this.retries += 1;
        this.onEvent('retry', { error, inS, attempt: tries + 1, maxS: this.retryMaxS });
        await new Promise((resolve) => {
          const timer = setTimeout(resolve, 1000 * inS);
          this.wake = () => { clearTimeout(timer); resolve(); };
        });
        this.wake = null;
        if (this.attempt !== attempt) return null;
      }
    }
  }

  async connectOnce(attempt, tries) {
    const source = this.open({
      onFrame: (texture, message) => source === this.source && this.onFrame(texture, message),
      onMessage: (message) => source === this.source && this.onMessage(message),
      onState: (state) => source === this.source && this.onState(source, state),
    });
    this.source = source;
    this.latest = source;
    this.connection = 'connecting';
    this.onEvent('connecting', { attempt: tries + 1 });
    try {
      await source.connect();
    } catch (error) {
      if (source === this.source) this.source = null;
      source.close();
      throw error;
    }
    if (source !== this.source || this.attempt !== attempt) return source.session; // replaced or ended meanwhile
    this.attempt = null;
    this.connection = 'open';
    setTimeout(() => source.counts.received === 0 && source === this.source && this.replace(source, `no frame within ${FIRST_FRAME_TIMEOUT_MS / 1000} s`), FIRST_FRAME_TIMEOUT_MS);
    this.onEvent('open', { session: source.session });
    this.onOpen(source);
    this.pinger = setInterval(() => this.ping(source), this.pingMs);
    return source.session;
  }

  // A ping; and, until the session's first frame, the page's pose again (onOpen(source) once
  // more): a first pose sent as the channel opened was seen never to reach the server's handler
  // (about 1 session in 40 under load, later pings on the same channel arriving), and a session
  // without a pose renders nothing; the server takes a repeated pose as the same view. Later, the
  // latest pose again while no frame has answered it (a few times: live.js).
  ping(source) {
    if (source !== this.source) return;
    source.send({ type: 'ping', t: performance.now() });
    if (source.counts.received === 0) this.onOpen(source);
    else source.resendUnansweredPose();
  }

  disconnect() {
    clearInterval(this.pinger);
    this.attempt = null;
    this.wake?.();
    const source = this.source;
    this.source = null; // first: what it reports while closing is no longer heard
    source?.close();
    this.connection = 'none';
  }

  // A new session in place of `source`, if that is still the current one.
  reopen(source) {
    if (source === this.source) this.connect().catch((e) => this.onError(e));
  }

  replace(source, why) {
    this.onEvent('replaced', { why });
    this.reopen(source);
  }

  onState(source, state) {
    this.connection = state;
    if (DROPPED.includes(state)) {
      this.onEvent('lost', { state, inS: REOPEN_MS / 1000 });
      setTimeout(() => this.reopen(source), REOPEN_MS);
    }
  }

  onMessage(message) {
    if (message.type === 'error') this.errors += 1;
    // every render worker gone: said once, until a frame says one is back (the session stays open)
    if (message.type === 'error' && message.code === 'no_workers' && !this.noWorkers) {
      this.noWorkers = true;
      this.onEvent('no-workers', { message: message.message });
    }
    if (message.type === 'frame' && this.noWorkers) {
      this.noWorkers = false;
      this.onEvent('workers-back', {});
    }
    if (message.type === 'frame') this.kbps = message.kbps;
    if (message.type === 'hello') this.onEvent('hello', { message });
    // denoise and accumulate: the hello's settings, then what each frame was made with
    const said = message.type === 'frame' ? message.meta : message.type === 'hello' ? message : {};
    for (const key of Object.keys(this.settings)) if (key in said) this.settings[key] = said[key];
  }
}
