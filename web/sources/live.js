// The live sample source: a WebRTC session with the server. Poses go up the "control" data
// channel, frame metadata comes down it, sample frames come down the video track. Every video
// frame carries its own sequence number (a code strip under the image, read on the GPU), so a
// decoded frame is applied with the metadata sent for that very frame, or not at all: the source
// reads each frame's code itself (through the CodeReadPass it is given), matches it to the
// metadata and emits onFrame(texture, message) for a matched frame only, counting what it sees.
// The reconnect policy is not here: see session-controller.js. The session's secret token (from
// POST /api/session) is kept here, in memory, and sent on its answer and DELETE.
import * as THREE from 'three';
import { bearer, operatorHeaders, refusal } from './access.js';

const ICE_WAIT_MS = 5000; // what ICE gathered by then is offered
const CHANNEL_OPEN_TIMEOUT_MS = 20000;
const KEPT_SEQS = 64; // metadata awaiting its frame, and applied seqs remembered, at most
const POSE_RESENDS = 3; // a pose of a view the server has already converged is answered by no frame

function waitForIce(pc) {
  if (pc.iceGatheringState === 'complete') return Promise.resolve();
  return new Promise((resolve) => {
    const check = () => pc.iceGatheringState === 'complete' && resolve();
    pc.addEventListener('icegatheringstatechange', check);
    setTimeout(resolve, ICE_WAIT_MS);
  });
}

export class LiveSampleSource {
  // handlers: onFrame(texture, message) for a matched frame; onMessage(message) for every valid
  // message; onState(state) for 'open', 'failed', 'disconnected' and 'closed'.
  // protocol: shared/protocol.json, whose "down" messages' required fields are checked on arrival
  // codePass, renderer: read each frame's code (codePass.codes distinct codes: seqs modulo that)
  constructor({ scene, mode, codec, width, height, scale, targetRate, maxSpp, denoise, accumulate, predict, jitter, sun, protocol, codePass, renderer, onFrame, onMessage, onState }) {
    Object.assign(this, { scene, mode, codec, width, height, scale, targetRate, maxSpp, denoise, accumulate, predict, jitter, sun, protocol, codePass, renderer, onFrame, onMessage, onState });
    this.codes = codePass.codes;
    this.invalid = 0;
    this.metas = new Map(); // seq -> frame message, until its video frame is shown
    this.counts = { received: 0, matched: 0, dropped: 0, late: 0, duplicates: 0, skipped: 0 };
    this.lastApplied = null; // a gap in applied seqs: frames the video never presented (a busy page)
    this.applied = new Set(); // recent seqs: a callback that sees an applied frame again is no loss
    this.pending = null; // the frame shown now, whose metadata has not arrived yet
    // Frames the video moved past before their metadata came: the data channel and the video track
    // are separate paths, and a busy server or page can deliver a frame's metadata after the next
    // frame. Its metadata then counts the frame late; a later frame's coming first counts it dropped.
    this.overtaken = new Set();
    this.lastMetaSeq = null; // the seq of the latest metadata that came
    this.texture = null;
    this.poseSeq = 0;
    this.lastPose = null; // { text, seq, resends }: the latest pose sent, as sent
    this.answeredPoseSeq = -1; // the latest pose a frame was made for
    this.state = 'new';
  }

  // The server offers (video track + data channel) and the browser answers: see srssis.serve.session.
  async connect() {
    const response = await fetch('/api/session', {
      method: 'POST',
      headers: { 'Content-Type': 'application/json', ...operatorHeaders() },
      body: JSON.stringify({
        scene: this.scene, mode: this.mode, codec: this.codec, width: this.width, height: this.height,
        scale: this.scale, target_rate: this.targetRate, max_spp: this.maxSpp,
        ...(this.denoise !== undefined && { denoise: this.denoise }), ...(this.accumulate !== undefined && { accumulate: this.accumulate }),
        ...(this.predict !== undefined && { predict: this.predict }), ...(this.jitter !== undefined && { jitter: this.jitter }),
        ...(this.sun !== undefined && { sun: this.sun }),
      }),
    });
    if (!response.ok) throw await refusal(response, 'session');
    const offer = await response.json();
    this.session = offer.session;
    this.token = offer.token;
    if (this.closed) return this.release(); // closed while it was being opened
    this.pc = new RTCPeerConnection();
    this.pc.onconnectionstatechange = () => ['failed', 'disconnected', 'closed'].includes(this.pc.connectionState) && this.setState(this.pc.connectionState);
    const opened = new Promise((resolve, reject) => {
      this.pc.ondatachannel = (e) => {
        this.channel = e.channel;
        this.channel.onmessage = (m) => this.onChannelMessage(m.data);
        this.channel.onclose = () => this.setState('closed');
        if (this.channel.readyState === 'open') resolve();
        else this.channel.onopen = () => resolve();
      };
      setTimeout(() => reject(new Error('the data channel did not open')), CHANNEL_OPEN_TIMEOUT_MS);
    });
    opened.catch(() => {}); // awaited below; a connect that fails before that must not leave it unhandled
    this.video = document.createElement('video');
    this.video.muted = true;
    this.video.playsInline = true;
    this.pc.ontrack = (e) => {
      this.video.srcObject = new MediaStream([e.track]);
      this.video.play().catch(() => {});
      this.video.requestVideoFrameCallback((now, meta) => this.onVideoFrame(now, meta));
    };
    await this.pc.setRemoteDescription({ type: 'offer', sdp: offer.sdp });
    await this.pc.setLocalDescription(await this.pc.createAnswer());
    await waitForIce(this.pc);
    const answered = await fetch(`/api/session/${this.session}/answer`, {
      method: 'POST',
      headers: { 'Content-Type': 'application/json', ...bearer(this.token) },
      body: JSON.stringify({ sdp: this.pc.localDescription.sdp, type: 'answer' }),
    });
    // 404: the server released the session it offered, unanswered for too long (a page whose main
    // thread a heavy scene held): a new session is worth trying, not a refusal
    if (!answered.ok) throw Object.assign(await refusal(answered, 'answer'), { expired: answered.status === 404 });
    await opened;
    this.setState('open');
  }

  setState(state) {
    this.state = state;
    this.onState?.(state);
  }

  onChannelMessage(text) {
    let message;
    try {
      message = JSON.parse(text);
    } catch {
      message = null;
    }
    const spec = message && this.protocol?.down?.[message.type];
    if (!spec || !spec.required.every((k) => k in message)) {
      this.invalid += 1; // not a message of the protocol: ignored
      return;
    }
    if (message.type === 'frame' && Number.isInteger(message.pose_seq)) this.answeredPoseSeq = Math.max(this.answeredPoseSeq, message.pose_seq);
    const seq = message.type === 'frame' && Number.isInteger(message.seq) && message.meta ? message.seq % this.codes : null;
    if (seq !== null && !this.cameLate(seq)) {
      this.lastMetaSeq = seq;
      this.settleOvertaken();
      this.metas.set(seq, message);
      if (this.metas.size > KEPT_SEQS) this.metas.delete(this.metas.keys().next().value); // never matched: gone
    }
    this.onMessage?.(message);
    if (seq !== null && this.pending === seq) this.applyCurrentFrame(); // it came first
  }

  onVideoFrame() {
    if (this.state === 'closed') return;
    this.video.requestVideoFrameCallback((now, meta) => this.onVideoFrame(now, meta));
    this.counts.received += 1;
    this.applyCurrentFrame();
  }

  // Uploads whatever frame the video holds now and applies it if its code names known metadata.
  applyCurrentFrame() {
    if (!this.texture) {
      this.texture = new THREE.VideoTexture(this.video); // sized by videoWidth/videoHeight, re-uploadable
      this.texture.colorSpace = THREE.NoColorSpace;
      this.texture.flipY = false; // rows as the video stores them: top first
      this.texture.minFilter = THREE.NearestFilter;
      this.texture.magFilter = THREE.NearestFilter;
      this.texture.generateMipmaps = false;
    }
    this.texture.needsUpdate = true; // uploads whatever frame the video holds now: its code says which
    const message = this.match(this.codePass.read(this.renderer, this.texture));
    if (message) this.onFrame?.(this.texture, message);
  }

  // The metadata for the frame whose code is seq, once (null: a frame seen again, or one whose
  // metadata has not come yet: it is applied when that comes, unless the video moved on first).
  match(seq) {
    if (this.pending !== null && this.pending !== seq) this.overtake(this.pending);
    if (this.applied.has(seq)) {
      this.pending = null;
      this.counts.duplicates += 1;
      return null;
    }
    const message = this.metas.get(seq);
    if (!message) {
      this.pending = seq;
      return null;
    }
    this.pending = null;
    this.metas.delete(seq);
    if (this.lastApplied !== null) this.counts.skipped += Math.max(0, ((seq - this.lastApplied + this.codes) % this.codes) - 1);
    this.lastApplied = seq;
    this.applied.add(seq);
    if (this.applied.size > KEPT_SEQS) this.applied.delete(this.applied.values().next().value);
    this.counts.matched += 1;
    return message;
  }

  overtake(seq) {
    if (this.metas.delete(seq)) {
      this.counts.late += 1; // its metadata came while the video was already showing the next frame
      return;
    }
    this.overtaken.add(seq);
    this.settleOvertaken();
    if (this.overtaken.size > KEPT_SEQS) {
      this.overtaken.delete(this.overtaken.values().next().value);
      this.counts.dropped += 1; // KEPT_SEQS frames later, its metadata has still not come
    }
  }

  // The channel is ordered and each frame's metadata goes before the frame: once a later frame's
  // metadata came, an overtaken frame's never will.
  settleOvertaken() {
    if (this.lastMetaSeq === null) return;
    for (const s of this.overtaken) {
      const after = (this.lastMetaSeq - s + this.codes) % this.codes;
      if (after > 0 && after < this.codes / 2) {
        this.overtaken.delete(s);
        this.counts.dropped += 1;
      }
    }
  }

  // Whether seq names a frame the video already moved past (its metadata is then of no use).
  cameLate(seq) {
    if (!this.overtaken.delete(seq)) return false;
    this.counts.late += 1;
    return true;
  }

  // Distinct frames: a callback that saw a frame again is not another.
  get stats() {
    const c = this.counts;
    return { framesReceived: c.received - c.duplicates, framesMatched: c.matched, framesDropped: c.dropped, framesLate: c.late, framesSkipped: c.skipped, colourError: this.codePass.colourError };
  }

  sendPose(camera, t) {
    if (this.channel?.readyState !== 'open') return false;
    const seq = this.poseSeq++;
    this.lastPose = { text: JSON.stringify({ type: 'pose', seq, camera, t }), seq, resends: 0 };
    this.channel.send(this.lastPose.text);
    return true;
  }

  // The latest pose again, as sent (its seq and time), while no frame has answered it, a few times
  // at most: a pose was seen never to reach the server's handler under load, and a camera that
  // then stays put would never be rendered. True when it was sent again.
  resendUnansweredPose() {
    const pose = this.lastPose;
    if (!pose || pose.seq <= this.answeredPoseSeq || pose.resends >= POSE_RESENDS || this.channel?.readyState !== 'open') return false;
    pose.resends += 1;
    this.channel.send(pose.text);
    return true;
  }

  // Changes options of the running session (the up "options" message: denoise, accumulate, ...);
  // the server renders the view again with them. False where the channel is not open.
  sendOptions(options) {
    if (this.channel?.readyState !== 'open') return false;
    this.channel.send(JSON.stringify({ type: 'options', ...options }));
    return true;
  }

  // Frame seq was applied (shared/protocol.json up.shown): the server sends a jitter grid again
  // that the video skipped.
  sendShown(seq) {
    this.send({ type: 'shown', seq });
  }

  send(message) {
    if (this.channel?.readyState === 'open') this.channel.send(typeof message === 'string' ? message : JSON.stringify(message));
  }

  close() {
    if (this.closed) return;
    this.closed = true;
    this.state = 'closed';
    this.channel?.close();
    this.pc?.close();
    this.video?.pause();
    this.texture?.dispose();
    this.release();
  }

  // Ends the session on the server now (its slot is free at once), once; only its owner can.
  release() {
    if (!this.token || this.released) return;
    this.released = true;
    fetch(`/api/session/${this.session}`, { method: 'DELETE', headers: bearer(this.token), keepalive: true }).catch(() => {});
  }
}
