// The live session's lifecycle and reconnect policy around LiveSampleSource (live.js): one
// current source at a time; events from any other (a replaced or ended one) are ignored. A
// session that connects but shows no frame within FIRST_FRAME_TIMEOUT_MS (seen rarely here, under
// load) is replaced by a new one rather than waited on forever; one that drops (not one we ended)
// is reopened after REOPEN_MS, with the options of the moment.
const FIRST_FRAME_TIMEOUT_MS = 15000;
const REOPEN_MS = 2000;
const DROPPED = ['failed', 'disconnected', 'closed'];
const NO_FRAMES = { framesReceived: 0, framesMatched: 0, framesDropped: 0, framesSkipped: 0, colourError: null };

export class SessionController {
  // open(handlers): a new, unconnected LiveSampleSource with these handlers; onOpen(source) once it
  // is connected; onFrame(texture, message) for its matched frames; onError(error) for a failed
  // reconnection; protocol: shared/protocol.json (the ping interval).
  constructor({ open, onOpen, onFrame, onError, protocol }) {
    Object.assign(this, { open, onOpen, onFrame, onError });
    this.pingMs = 1000 * protocol.limits.ping_interval_s;
    this.source = null; // the current source
    this.latest = null; // the latest source, current or not: its counts stay in the stats
    this.connection = 'none';
    this.errors = 0;
    this.kbps = 0;
    this.settings = { denoise: null, accumulate: null }; // the session's, as its hello and then its frames say
  }

  get stats() {
    return { ...(this.latest?.stats || NO_FRAMES), kbps: this.kbps, errors: this.errors, connection: this.connection, ...this.settings };
  }

  // Replaces any session with a new one; resolves with its id once connected.
  async connect() {
    this.disconnect();
    const source = this.open({
      onFrame: (texture, message) => source === this.source && this.onFrame(texture, message),
      onMessage: (message) => source === this.source && this.onMessage(message),
      onState: (state) => source === this.source && this.onState(source, state),
    });
    this.source = source;
    this.latest = source;
    this.connection = 'connecting';
    await source.connect();
    if (source !== this.source) return source.session; // replaced or ended meanwhile
    this.connection = 'open';
    setTimeout(() => source.counts.received === 0 && this.reopen(source), FIRST_FRAME_TIMEOUT_MS);
    this.onOpen(source);
    this.pinger = setInterval(() => this.source?.send({ type: 'ping', t: performance.now() }), this.pingMs);
    return source.session;
  }

  disconnect() {
    clearInterval(this.pinger);
    const source = this.source;
    this.source = null; // first: what it reports while closing is no longer heard
    source?.close();
    this.connection = 'none';
  }

  // A new session in place of `source`, if that is still the current one.
  reopen(source) {
    if (source === this.source) this.connect().catch((e) => this.onError(e));
  }

  onState(source, state) {
    this.connection = state;
    if (DROPPED.includes(state)) setTimeout(() => this.reopen(source), REOPEN_MS);
  }

  onMessage(message) {
    if (message.type === 'error') this.errors += 1;
    if (message.type === 'frame') this.kbps = message.kbps;
    // denoise and accumulate: the hello's settings, then what each frame was made with
    const said = message.type === 'frame' ? message.meta : message.type === 'hello' ? message : {};
    for (const key of Object.keys(this.settings)) if (key in said) this.settings[key] = said[key];
  }
}
