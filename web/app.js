// The SRSSIS client's view loop: options, the camera and its controls, samples in (still or live),
// a frame drawn whenever something changed. web/main.js makes the App and defines window.srssis;
// the passes are web/pipeline.js's, the sample sources web/sources/'s.
import * as THREE from 'three';
import { cameraKey, cameraState, setViewCamera, targetAhead } from './camera.js';
import { viewFromBounds } from './first-view.js';
import { Navigation } from './navigation.js';
import { defaultPose } from './scene.js';
import { textureFromEncoded } from './samples.js';
import { createPipeline, createRenderer, sampleSize } from './pipeline.js';
import { canvasSize } from './options.js';
import { StillSampleSource } from './sources/still.js';
import { LiveSampleSource } from './sources/live.js';
import { SessionController } from './sources/session-controller.js';
import { ViewStats } from './stats.js';
import { createUi } from './ui.js';
import { MotionResolution } from './motion-resolution.js';

// Options the running live session takes from the page at once (the "options" message), by the
// page's name and the message's; mode and codec need a new session (the panel's reconnect).
const LIVE_OPTIONS = { scale: 'scale', targetRate: 'target_rate', maxSpp: 'max_spp', denoise: 'denoise', accumulate: 'accumulate', predict: 'predict', jitter: 'jitter', sun: 'sun' };

export class App {
  // What main.js loaded: shared/constants.json, shared/protocol.json, the page's options, the
  // pipeline's shaders, the scene (loadScene's), and the canvas.
  init({ constants, protocol, options, shaders, loaded, canvas, status }) {
    Object.assign(this, { constants, protocol, options, loaded, canvas, status, scene: loaded.scene });
    this.renderer = createRenderer(this.canvas);
    this.camera = new THREE.PerspectiveCamera();
    this.pipeline = createPipeline({ renderer: this.renderer, scene: loaded, shaders, constants });
    this.samples = this.pipeline.samples;
    this.still = new StillSampleSource(this.options.scene);
    this.session = new SessionController({ protocol, open: (handlers) => this.openSession(handlers), onFrame: (t, m) => this.onLiveFrame(t, m),
      onOpen: () => { this.lastPose = null; this.syncLiveOptions(); this.sendPose(); this.loop(); }, onError: (e) => this.setStatus(`live: ${e.message}`),
      onEvent: (name, detail) => this.onSessionEvent(name, detail) });
    this.viewStats = new ViewStats();
    this.motion = new MotionResolution(this.renderer.getContext(), constants.motion_resolution, this.options.motionFps);
    Object.assign(this, { pixelFrame: null, reference: null, lastPose: null, lastFrameMessage: undefined, looping: false, dirty: false, drawnCameraKey: null, movedAt: -Infinity, pending: null, ui: null, fullNext: false, sharpenTimer: null });
    this.resize();
    const size = new THREE.Box3().setFromObject(this.scene).getSize(new THREE.Vector3()).length();
    this.controls = new Navigation(this.camera, this.canvas, { frame: () => this.frameScene(), speed: THREE.MathUtils.clamp(size / 6, 0.5, 20) });
    // after the controls: their constructor turns the camera toward their target, the origin.
    // The scene's first camera ("default" where one is so named), else a view from its bounds.
    this.setCamera(defaultPose(loaded) || viewFromBounds(this.scene));
    this.controls.addEventListener('change', () => this.requestFrame());
    this.controls.addEventListener('end', () => this.options.auto && this.options.source === 'still' && this.requestSample().catch((e) => this.setStatus(`still: ${e.message}`)));
    addEventListener('resize', () => { this.resize(); this.requestFrame(); });
    this.pipeline.setOptions(this.options);
    if (this.options.ui) this.ui = createUi(this);
    // the first frame (its shaders compiled, seconds for a heavy scene on a software GPU) before the
    // live session: the server gives up an offer the page does not answer within answer_timeout_s
    const first = this.requestFrame();
    if (this.options.auto) {
      if (this.options.source === 'live') first.then(() => this.connect()).catch((e) => this.setStatus(`live: ${e.message}`));
      else this.requestSample().catch((e) => this.setStatus(`still: ${e.message}`));
    } else this.status.set('idle', `${this.options.scene} loaded; no samples until asked (auto=0)`);
  }

  // what the view loop measures, and the live session's counters
  get stats() {
    return { ...this.viewStats?.values, ...this.session?.stats, framesDrawn: this.pipeline?.framesDrawn ?? 0 }; // framesDrawn: canvas frames so far
  }

  get live() {
    return this.session?.source ?? null;
  }

  setStatus(text) {
    this.status.error(text);
  }

  // The view from the scene's bounds (first-view.js): inside a closed room, else all of it in view.
  frameScene() {
    this.setCamera(viewFromBounds(this.scene));
  }

  connect(options = {}) {
    Object.assign(this.options, options);
    this.ui?.refresh();
    return this.session.connect();
  }

  // The live session's steps in words (status.js); the session's hello says what it really uses.
  onSessionEvent(name, detail) {
    if (name === 'hello') {
      const { mode, codec } = detail.message;
      const differs = (mode && mode !== this.options.mode) || (codec && codec !== this.options.codec);
      if (differs) this.setOptions({ ...(mode && { mode }), ...(codec && { codec }) });
      return;
    }
    this.status.session(name, detail, this.options);
  }

  disconnect() {
    this.session.disconnect();
    this.status.session('closed', {}, this.options);
  }

  // A new session's source, with the options and canvas size of the moment.
  openSession(handlers) {
    const [width, height] = this.size();
    this.samples.clear();
    this.pixelFrame = null;
    this.viewStats.reset(this.options.mode === 'pixel');
    this.liveSettings = Object.fromEntries(Object.keys(LIVE_OPTIONS).map((k) => [k, this.options[k]])); // what it opens with
    const { codePass } = this.pipeline; // scene, mode, codec, scale, targetRate, maxSpp, denoise, accumulate: from the options
    return new LiveSampleSource({ ...this.options, width, height, protocol: this.protocol, codePass, renderer: this.renderer, ...handlers });
  }

  // The running session's LIVE_OPTIONS made the page's (an options message for those that differ
  // from what it was opened with or last sent); a new session opens with them anyway.
  syncLiveOptions() {
    const given = this.liveSettings;
    const changed = given ? Object.keys(LIVE_OPTIONS).filter((k) => this.options[k] !== given[k]) : [];
    const message = Object.fromEntries(changed.map((k) => [LIVE_OPTIONS[k], this.options[k]]));
    if (changed.length && this.live?.sendOptions(message)) changed.forEach((k) => { given[k] = this.options[k]; });
  }

  // A frame whose own code named its metadata.
  onLiveFrame(texture, message) {
    this.live?.sendShown(message.seq); // this frame is here (a skipped one goes again)
    const pixel = this.options.mode === 'pixel';
    // the status first: a repeated frame also says the stream goes on (after a no-workers error, say)
    this.status.frame(message.meta, this.liveSettings?.maxSpp ?? this.options.maxSpp, message.converged, pixel,
      this.liveSettings?.targetRate ?? this.options.targetRate);
    // the sample shown, sent again (a keyframe the server repeats at rest): nothing new to draw
    if (JSON.stringify(message.meta) === JSON.stringify((pixel ? this.pixelFrame : this.samples.newer)?.meta)) return;
    const arrival = performance.now();
    const interval = pixel && this.pixelFrame ? arrival - this.pixelFrame.arrival : undefined; // between pixel frames
    if (pixel) this.pixelFrame = { texture, meta: message.meta, arrival };
    const frame = pixel ? { interval } : this.pipeline.pushTexture(texture, message.meta);
    this.viewStats.liveFrame(message, frame?.interval);
    this.lastFrameMessage = message;
    this.dirty = true;
    this.requestFrame();
  }

  sendPose() {
    if (!this.live) return;
    const state = this.getCamera();
    const key = JSON.stringify(state);
    if (key !== this.lastPose && this.live.sendPose(state, performance.now())) this.lastPose = key;
  }

  // While live: one pose up per display frame at most (coalesced), and interpolation needs redraws.
  loop() {
    if (!this.live || this.looping) return;
    this.looping = true;
    const tick = () => {
      if (!this.live) { this.looping = false; return; }
      this.sendPose();
      // redraw only while something changes: the camera, or the interpolation between samples
      const moving = cameraKey(this.camera) !== this.drawnCameraKey;
      const blending = this.options.interpolate && this.interpolationAlpha() < 1;
      if (moving || blending || this.dirty) this.requestFrame().then(() => requestAnimationFrame(tick));
      else requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  interpolationAlpha() {
    const newer = this.samples.newer;
    const interval = this.viewStats.sampleInterval;
    if (!this.live || !newer || !interval) return this.options.alpha;
    return Math.min((performance.now() - newer.arrival) / interval, 1); // eq. 11
  }

  size() {
    return canvasSize(this.options, this.canvas);
  }

  resize() {
    const [w, h] = this.size();
    this.pipeline.setSize(w, h, this.options.msaa);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  setCamera(state) {
    setViewCamera(this.camera, state, ...this.size());
    // OrbitControls turns the camera to its target with camera.up every frame: the camera's own
    // up keeps a rolled pose rolled (with the world's up, the roll would be lost on the next frame)
    this.camera.up.set(0, 1, 0).applyQuaternion(this.camera.quaternion);
    if (this.controls) this.controls.target.copy(targetAhead(this.camera));
    this.sendPose(); // now, not only on the next display frame (a hidden tab gets few)
    this.requestFrame();
  }

  getCamera() {
    return cameraState(this.camera);
  }

  setOptions(options) {
    const resize = ['width', 'height', 'msaa'].some((k) => k in options && options[k] !== this.options[k]);
    Object.assign(this.options, options);
    if ('motionFps' in options) this.motion.setFps(options.motionFps);
    this.syncLiveOptions();
    if (resize) this.resize();
    this.pipeline.setOptions(this.options);
    this.ui?.refresh();
    this.requestFrame();
    return { ...this.options };
  }

  async requestSample({ spp = this.options.spp, seed = 0 } = {}) {
    const [w, h] = sampleSize(...this.size(), this.options.scale);
    const state = { ...this.getCamera(), aspect: w / h };
    return this.loadSample(await this.still.request(state, w, h, { spp, seed }));
  }

  async loadSample(sample) {
    const frame = await this.pipeline.loadSample(sample);
    this.viewStats.sample(frame.meta, this.samples.received);
    if (!this.live) this.status.set('still', `still sample: ${frame.meta.spp} spp, ${frame.meta.width}×${frame.meta.height}`);
    this.requestFrame();
    return frame.meta;
  }

  async setReference(url) {
    this.reference = url ? await textureFromEncoded(url) : null;
    this.ui?.refresh();
    this.requestFrame();
  }

  draw() {
    const t0 = performance.now();
    if (this.options.mode === 'pixel' && this.live) {
      // until its first frame, nothing: not the view before it (black, the status line says why)
      if (this.pixelFrame) this.pipeline.drawPixels(this.pixelFrame);
      else { this.renderer.setRenderTarget(null); this.renderer.setClearColor(0x000000, 1); this.renderer.clear(); }
      this.viewStats.drawn(performance.now() - t0, { newer: this.pixelFrame, size: this.pixelFrame ? [this.pixelFrame.meta.width, this.pixelFrame.meta.height] : [0, 0] });
    } else {
      const alpha = this.interpolationAlpha();
      const key = cameraKey(this.camera);
      const now = performance.now();
      if (key !== this.drawnCameraKey && this.drawnCameraKey !== null) this.movedAt = now; // the first frame is no move
      const renderScale = this.motion.scaleFor(!this.rested(now) && !this.fullNext);
      this.drawnCameraKey = key;
      this.dirty = false;
      this.fullNext = false;
      const view = this.options.view === 'error' && !this.reference ? 'final' : this.options.view; // error: needs a reference
      this.pipeline.drawFinal({ camera: this.camera, view, alpha, reference: this.reference, renderScale });
      this.motion.submitted(renderScale);
      if (renderScale < 1) this.sharpenAtRest();
      this.viewStats.drawn(performance.now() - t0, { newer: this.samples.newer, size: this.size(), renderScale });
    }
    this.ui?.update(this.stats);
  }

  // Whether the camera has rested rest_ms and the GPU has finished the smaller frames: while it
  // works on one, the main thread can be held in a GL call for as long, and the camera moves queued
  // behind it would look like rest. Until then a frame is a moving one: a sample that comes between
  // two moves is not drawn whole (and taken into the history) mid-turn.
  rested(now = performance.now()) {
    const smallerOnGpu = this.viewStats.values.renderScale < 1 && this.motion.busy;
    return now - this.movedAt >= this.constants.motion_resolution.rest_ms && !smallerOnGpu;
  }

  // A frame drawn with fewer pixels is drawn again whole once the camera has rested.
  sharpenAtRest() {
    clearTimeout(this.sharpenTimer);
    this.sharpenTimer = setTimeout(() => {
      if (cameraKey(this.camera) !== this.drawnCameraKey) return; // still moving: its own frames follow
      if (this.viewStats.values.renderScale === 1) return; // a whole frame came since
      if (!this.rested()) return this.sharpenAtRest();
      this.dirty = true;
      this.requestFrame();
    }, this.constants.motion_resolution.rest_ms);
  }

  // full: this frame at full resolution even if the camera moved (window.srssis.renderFrame: what
  // tests and the bench read back is the whole image)
  requestFrame({ full = false } = {}) {
    if (full) this.fullNext = true;
    if (this.pending) return this.pending;
    this.pending = new Promise((resolve) => requestAnimationFrame(() => {
      this.pending = null;
      this.controls?.update();
      this.draw();
      resolve();
    }));
    return this.pending;
  }
}
