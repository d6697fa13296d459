// The SRSSIS client's view loop: options, the camera and its controls, samples in (still or live),
// a frame drawn whenever something changed. web/main.js makes the App and defines window.srssis;
// the passes are web/pipeline.js's, the sample sources web/sources/'s.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { cameraKey, cameraState, framingPose, setViewCamera, targetAhead } from './camera.js';
import { defaultPose } from './scene.js';
import { textureFromEncoded } from './samples.js';
import { createPipeline, createRenderer, sampleSize } from './pipeline.js';
import { canvasSize } from './options.js';
import { StillSampleSource } from './sources/still.js';
import { LiveSampleSource } from './sources/live.js';
import { SessionController } from './sources/session-controller.js';
import { ViewStats } from './stats.js';
import { createUi } from './ui.js';

// Options the running live session takes from the page at once (the "options" message); the others
// (mode, codec, rate, ...) apply to the next session.
const LIVE_OPTIONS = ['denoise', 'accumulate'];

export class App {
  // What main.js loaded: shared/constants.json, shared/protocol.json, the page's options, the
  // pipeline's shaders, the scene (loadScene's), and the canvas.
  init({ constants, protocol, options, shaders, loaded, canvas }) {
    Object.assign(this, { constants, protocol, options, loaded, canvas, scene: loaded.scene });
    this.renderer = createRenderer(this.canvas);
    this.camera = new THREE.PerspectiveCamera();
    this.pipeline = createPipeline({ renderer: this.renderer, scene: loaded, shaders, constants });
    this.samples = this.pipeline.samples;
    this.still = new StillSampleSource(this.options.scene);
    this.session = new SessionController({ protocol, open: (handlers) => this.openSession(handlers), onFrame: (t, m) => this.onLiveFrame(t, m),
      onOpen: () => { this.lastPose = null; this.syncLiveOptions(); this.sendPose(); this.loop(); }, onError: (e) => this.setStatus(`live: ${e.message}`) });
    this.viewStats = new ViewStats();
    Object.assign(this, { pixelFrame: null, reference: null, lastPose: null, lastFrameMessage: undefined, looping: false, dirty: false, drawnCameraKey: null, pending: null, ui: null });
    this.resize();
    this.controls = new OrbitControls(this.camera, this.canvas);
    // after the controls: their constructor turns the camera toward their target, the origin
    this.setCamera(defaultPose(loaded) || framingPose(this.scene));
    this.controls.addEventListener('change', () => this.requestFrame());
    this.controls.addEventListener('end', () => this.options.auto && this.requestSample().catch((e) => this.setStatus(`still: ${e.message}`)));
    addEventListener('resize', () => { this.resize(); this.requestFrame(); });
    this.pipeline.setOptions(this.options);
    if (this.options.ui) this.ui = createUi(this);
    if (this.options.auto) {
      if (this.options.source === 'live') this.connect().catch((e) => this.setStatus(`live: ${e.message}`));
      else this.requestSample().catch((e) => this.setStatus(`still: ${e.message}`));
    }
    this.requestFrame();
  }

  // what the view loop measures, and the live session's counters
  get stats() {
    return { ...this.viewStats?.values, ...this.session?.stats };
  }

  get live() {
    return this.session?.source ?? null;
  }

  setStatus(text) {
    document.getElementById('status').textContent = text;
  }

  connect(options = {}) {
    Object.assign(this.options, options);
    return this.session.connect();
  }

  disconnect() {
    this.session.disconnect();
  }

  // A new session's source, with the options and canvas size of the moment.
  openSession(handlers) {
    const [width, height] = this.size();
    this.samples.clear();
    this.pixelFrame = null;
    this.viewStats.values.latencyMs = null;
    this.liveSettings = Object.fromEntries(LIVE_OPTIONS.map((k) => [k, this.options[k]])); // what it opens with
    const { codePass } = this.pipeline; // scene, mode, codec, scale, targetRate, maxSpp, denoise, accumulate: from the options
    return new LiveSampleSource({ ...this.options, width, height, protocol: this.protocol, codePass, renderer: this.renderer, ...handlers });
  }

  // The running session's denoise and accumulate made the options' (an options message for those
  // that differ from what it was opened with or last sent); a new session opens with them anyway.
  syncLiveOptions() {
    const given = this.liveSettings;
    const changed = given ? LIVE_OPTIONS.filter((k) => this.options[k] !== given[k]) : [];
    const message = Object.fromEntries(changed.map((k) => [k, this.options[k]]));
    if (changed.length && this.live?.sendOptions(message)) Object.assign(given, message);
  }

  // A frame whose own code named its metadata.
  onLiveFrame(texture, message) {
    const pixel = this.options.mode === 'pixel';
    if (pixel) this.pixelFrame = { texture, meta: message.meta, arrival: performance.now() };
    const frame = pixel ? null : this.pipeline.pushTexture(texture, message.meta);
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
    this.requestFrame();
    return frame.meta;
  }

  async setReference(url) {
    this.reference = url ? await textureFromEncoded(url) : null;
    this.requestFrame();
  }

  draw() {
    const t0 = performance.now();
    if (this.options.mode === 'pixel' && this.live) {
      if (this.pixelFrame) this.pipeline.drawPixels(this.pixelFrame);
      this.viewStats.drawn(performance.now() - t0);
    } else {
      const alpha = this.interpolationAlpha();
      this.drawnCameraKey = cameraKey(this.camera);
      this.dirty = false;
      this.pipeline.drawFinal({ camera: this.camera, view: this.options.view, alpha, reference: this.reference });
      this.viewStats.drawn(performance.now() - t0, { newer: this.samples.newer, size: this.size() });
    }
    this.ui?.update(this.stats);
  }

  requestFrame() {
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
