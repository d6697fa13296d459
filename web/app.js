// The SRSSIS client: wires scene, samples and passes together, and exposes window.srssis.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { applyCameraState, cameraState } from './camera.js';
import { loadScene } from './scene.js';
import { loadShaders } from './shaders.js';
import { SampleStore, StillSampleSource, textureFromEncoded } from './samples.js';
import { DecodePass } from './passes/DecodePass.js';
import { SampleGBufferPass } from './passes/SampleGBufferPass.js';
import { OUTPUT, SuperResolutionPass } from './passes/SuperResolutionPass.js';
import { PresentPass, VIEW } from './passes/PresentPass.js';
import { CodeReadPass, PixelStreamPass } from './passes/StreamPasses.js';
import { LiveSampleSource } from './net.js';
import { createUi } from './ui.js';

const SHADERS = ['fullscreen.vert.glsl', 'decode.frag.glsl', 'sample_gbuffer.vert.glsl', 'sample_gbuffer.frag.glsl',
  'superres.vert.glsl', 'superres.frag.glsl', 'present.frag.glsl', 'code.frag.glsl', 'blit.frag.glsl'];

const FIRST_FRAME_TIMEOUT_MS = 15000;

// view name -> [forward-pass output, present mode, exposure gain]
const VIEWS = {
  final: [OUTPUT.colour, VIEW.final, 1],
  irradiance: [OUTPUT.irradiance, VIEW.final, 'auto'], // exposed so the mean irradiance shows mid-grey
  albedo: [OUTPUT.albedo, VIEW.albedo, 1],
  filter: [OUTPUT.filter, VIEW.filter, 1],
  error: [OUTPUT.colour, VIEW.error, 1],
};

function toBase64(typed) {
  const bytes = new Uint8Array(typed.buffer, typed.byteOffset, typed.byteLength);
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(s);
}

function optionsFromQuery(constants, defaultScene) {
  const q = new URLSearchParams(location.search);
  const num = (k, d) => (q.has(k) ? Number(q.get(k)) : d);
  const flag = (k, d) => (q.has(k) ? q.get(k) !== '0' && q.get(k) !== 'false' : d);
  const sr = constants.superres;
  return {
    scene: q.get('scene') || defaultScene,
    width: num('width', 0),
    height: num('height', 0),
    scale: num('scale', 2),
    spp: num('spp', 16),
    msaa: flag('msaa', true),
    view: q.get('view') || 'final',
    alpha: num('alpha', 1),
    auto: flag('auto', true),
    source: q.get('source') || 'live', // 'live' (WebRTC) or 'still' (POST /api/sample)
    mode: q.get('mode') || 'srssis', // or 'pixel': the paper's pixel-streaming baseline
    codec: q.get('codec') || 'h264',
    targetRate: num('rate', 4),
    maxSpp: num('maxspp', 256),
    ui: flag('ui', true),
    ...Object.fromEntries(Object.entries(sr).filter(([k]) => !k.startsWith('_'))),
    outer: flag('outer', sr.outer),
    interpolate: flag('interp', sr.interpolate),
  };
}

class App {
  async init() {
    const [constants, protocol, health] = await Promise.all(['/shared/constants.json', '/shared/protocol.json', '/api/health'].map((u) => fetch(u).then((r) => r.json())));
    this.constants = constants;
    this.protocol = protocol;
    this.options = optionsFromQuery(constants, health.default_scene);
    const [shaders, loaded] = await Promise.all([loadShaders(SHADERS), loadScene(`/scenes/${encodeURIComponent(this.options.scene)}.glb`)]);
    this.loaded = loaded;
    this.scene = loaded.scene;
    this.canvas = document.getElementById('view');
    this.renderer = new THREE.WebGLRenderer({ canvas: this.canvas, antialias: false, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    this.renderer.autoClear = false;
    this.camera = new THREE.PerspectiveCamera();
    this.background = this.environmentColour();
    this.decodePass = new DecodePass(shaders);
    this.gbufferPass = new SampleGBufferPass(shaders);
    this.srPass = new SuperResolutionPass(this.scene, shaders);
    // the references average textures over each pixel: trilinear alone blurs or aliases more
    const anisotropy = this.renderer.capabilities.getMaxAnisotropy();
    this.scene.traverse((o) => o.isMesh && ['map', 'emissiveMap'].forEach((k) => {
      const t = o.material.uniforms?.[k]?.value;
      if (t && t.anisotropy !== anisotropy) { t.anisotropy = anisotropy; t.needsUpdate = true; }
    }));
    this.presentPass = new PresentPass(shaders, this.constants.display);
    this.codePass = new CodeReadPass(shaders, this.constants.stream);
    this.pixelPass = new PixelStreamPass(shaders);
    this.live = null;
    this.pixelFrame = null;
    this.samples = new SampleStore(this.decodePass, this.gbufferPass);
    this.source = new StillSampleSource(this.options.scene);
    this.reference = null;
    this.stats = { frameMs: 0, sampleAgeMs: null, samplesReceived: 0, spp: 0, renderMs: 0, width: 0, height: 0,
      sampleRate: 0, kbps: 0, latencyMs: null, framesReceived: 0, framesMatched: 0, framesDropped: 0, framesSkipped: 0, colourError: null, errors: 0, connection: 'none' };
    this.resize();
    this.controls = new OrbitControls(this.camera, this.canvas);
    // after the controls: their constructor turns the camera toward their target, the origin
    this.setCamera(loaded.poses.default || Object.values(loaded.poses)[0] || this.fallbackPose());
    this.controls.addEventListener('change', () => this.requestFrame());
    this.controls.addEventListener('end', () => this.options.auto && this.requestSample());
    addEventListener('resize', () => { this.resize(); this.requestFrame(); });
    this.applyOptions();
    if (this.options.ui) this.ui = createUi(this);
    if (this.options.auto) {
      if (this.options.source === 'live') this.connect().catch((e) => this.setStatus(`live: ${e.message}`));
      else this.requestSample();
    }
    this.requestFrame();
  }

  setStatus(text) {
    document.getElementById('status').textContent = text;
  }

  // --- live session ----------------------------------------------------------------------------
  async connect(options = {}) {
    this.disconnect();
    Object.assign(this.options, options);
    const [w, h] = this.size();
    this.samples.clear();
    this.pixelFrame = null;
    Object.assign(this.stats, { framesReceived: 0, framesMatched: 0, framesDropped: 0, framesSkipped: 0, latencyMs: null, connection: 'connecting' });
    this.live = new LiveSampleSource({
      scene: this.options.scene, mode: this.options.mode, codec: this.options.codec, width: w, height: h,
      scale: this.options.scale, targetRate: this.options.targetRate, maxSpp: this.options.maxSpp, protocol: this.protocol,
      onFrame: (texture, lookup) => this.onLiveFrame(texture, lookup),
      onMessage: (m) => this.onLiveMessage(m),
      onState: (state) => this.onLiveState(state),
    });
    const live = this.live;
    await live.connect();
    this.stats.connection = 'open';
    // A session that connects but never delivers a frame (seen rarely here, under load) is
    // treated as dropped: start a new one rather than wait on it forever.
    setTimeout(() => {
      if (this.live === live && live.counts.received === 0) this.connect().catch((e) => this.setStatus(`live: ${e.message}`));
    }, FIRST_FRAME_TIMEOUT_MS);
    this.lastPose = null;
    this.sendPose();
    this.loop();
    const pingMs = 1000 * (this.protocol.limits.ping_interval_s);
    this.pinger = setInterval(() => this.live?.send({ type: 'ping', t: performance.now() }), pingMs);
    return this.live.session;
  }

  // A dropped session (not one we ended) is reopened after a moment, with the same options.
  onLiveState(state) {
    this.stats.connection = state;
    if (['failed', 'disconnected', 'closed'].includes(state) && this.live && !this.live.ending) {
      const dropped = this.live;
      setTimeout(() => {
        if (this.live === dropped) this.connect().catch((e) => this.setStatus(`live: ${e.message}`));
      }, 2000);
    }
  }

  disconnect() {
    if (this.live) this.live.ending = true;
    clearInterval(this.pinger);
    this.live?.close();
    this.live = null;
    this.stats.connection = 'none';
  }

  onLiveMessage(message) {
    if (message.type === 'error') this.stats.errors += 1;
    if (message.type === 'frame') this.stats.kbps = message.kbps;
  }

  onLiveFrame(texture, lookup) {
    const seq = this.codePass.read(this.renderer, texture);
    this.stats.colourError = this.codePass.colourError;
    const message = lookup(seq);
    const c = this.live.counts; // distinct frames: a callback that saw a frame again is not another
    Object.assign(this.stats, { framesReceived: c.received - c.duplicates, framesMatched: c.matched, framesDropped: c.dropped, framesSkipped: c.skipped });
    if (!message) return;
    const meta = message.meta;
    if (this.options.mode === 'pixel') {
      this.pixelFrame = { texture, meta, arrival: performance.now() };
    } else {
      const frame = this.samples.pushTexture(this.renderer, this.scene, texture, meta);
      if (frame.interval) this.sampleInterval = this.sampleInterval ? 0.7 * this.sampleInterval + 0.3 * frame.interval : frame.interval;
      this.srPass.setSamples(this.samples.older, this.samples.newer);
    }
    this.stats.samplesReceived += 1;
    this.stats.sampleRate = this.sampleInterval ? 1000 / this.sampleInterval : 0;
    this.stats.spp = meta.spp;
    this.stats.renderMs = meta.render_ms;
    // latency (eq. 13): from a pose sent to the first frame shown for it; refinements do not count
    if (message.pose_t != null && message.pose_seq !== this.lastPoseSeqShown) this.stats.latencyMs = performance.now() - message.pose_t;
    this.lastPoseSeqShown = message.pose_seq;
    this.lastFrameMessage = message;
    this.dirty = true;
    this.requestFrame();
  }

  sendPose() {
    if (!this.live) return;
    const state = this.getCamera();
    const key = JSON.stringify(state);
    if (key === this.lastPose) return;
    if (this.live.sendPose(state, performance.now())) this.lastPose = key;
  }

  // While live: one pose up per display frame at most (coalesced), and interpolation needs redraws.
  loop() {
    if (!this.live || this.looping) return;
    this.looping = true;
    const tick = () => {
      if (!this.live) { this.looping = false; return; }
      this.sendPose();
      // redraw only while something changes: the camera, or the interpolation between samples
      const moving = this.getCameraKey() !== this.drawnCameraKey;
      const blending = this.options.interpolate && this.interpolationAlpha() < 1;
      if (moving || blending || this.dirty) this.requestFrame().then(() => requestAnimationFrame(tick));
      else requestAnimationFrame(tick);
    };
    requestAnimationFrame(tick);
  }

  getCameraKey() {
    this.camera.updateMatrixWorld();
    return this.camera.matrixWorld.elements.join(',') + this.camera.fov;
  }

  interpolationAlpha() {
    const newer = this.samples.newer;
    if (!this.live || !newer || !this.sampleInterval) return this.options.alpha;
    return Math.min((performance.now() - newer.arrival) / this.sampleInterval, 1); // eq. 11
  }

  environmentColour() {
    const env = this.loaded.info.extras?.environment;
    return env?.type === 'constant' ? env.color.map((c) => c * (env.strength ?? 1)) : [0, 0, 0];
  }

  fallbackPose() {
    const box = new THREE.Box3().setFromObject(this.scene);
    const c = box.getCenter(new THREE.Vector3());
    const cam = new THREE.PerspectiveCamera(50, 1, 0.05, 1000);
    cam.position.copy(c).add(new THREE.Vector3(0, 0, box.getSize(new THREE.Vector3()).length()));
    cam.lookAt(c);
    return cameraState(cam);
  }

  orbitTarget() {
    const forward = new THREE.Vector3(0, 0, -1).applyQuaternion(this.camera.quaternion);
    return this.camera.position.clone().add(forward.multiplyScalar(3));
  }

  size() {
    const w = this.options.width || this.canvas.clientWidth || innerWidth;
    const h = this.options.height || this.canvas.clientHeight || innerHeight;
    return [Math.max(1, Math.round(w)), Math.max(1, Math.round(h))];
  }

  resize() {
    const [w, h] = this.size();
    this.renderer.setSize(w, h, false);
    this.srPass.setSize(w, h, this.options.msaa ? 4 : 0);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
  }

  sampleSize() {
    const [w, h] = this.size();
    return [Math.max(1, Math.ceil(w / this.options.scale)), Math.max(1, Math.ceil(h / this.options.scale))];
  }

  setCamera(state) {
    applyCameraState(this.camera, state);
    // OrbitControls turns the camera to its target with camera.up every frame: the camera's own
    // up keeps a rolled pose rolled (with the world's up, the roll would be lost on the next frame)
    this.camera.up.set(0, 1, 0).applyQuaternion(this.camera.quaternion);
    const [w, h] = this.size();
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.camera.matrixAutoUpdate = true;
    if (this.controls) this.controls.target.copy(this.orbitTarget());
    this.sendPose(); // now, not only on the next display frame (a hidden tab gets few)
    this.requestFrame();
  }

  getCamera() {
    return cameraState(this.camera);
  }

  applyOptions() {
    this.srPass.setParams(this.options);
    this.srPass.setMagnification(this.options.scale);
    this.srPass.setAlpha(this.options.alpha);
  }

  setOptions(options) {
    const resize = ['width', 'height', 'msaa'].some((k) => k in options && options[k] !== this.options[k]);
    Object.assign(this.options, options);
    if (resize) this.resize();
    this.applyOptions();
    this.ui?.refresh();
    this.requestFrame();
    return { ...this.options };
  }

  async requestSample({ spp = this.options.spp, seed = 0 } = {}) {
    const [w, h] = this.sampleSize();
    const state = { ...this.getCamera(), aspect: w / h };
    return this.loadSample(await this.source.request(state, w, h, { spp, seed }));
  }

  async loadSample(sample) {
    const frame = await this.samples.push(this.renderer, this.scene, sample);
    this.srPass.setSamples(this.samples.older, this.samples.newer);
    this.stats.samplesReceived = this.samples.received;
    this.stats.spp = frame.meta.spp;
    this.stats.renderMs = frame.meta.render_ms;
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
      if (this.pixelFrame) this.pixelPass.render(this.renderer, this.pixelFrame.texture, this.pixelFrame.meta.width, this.pixelFrame.meta.height);
      this.stats.frameMs = performance.now() - t0;
      this.ui?.update(this.stats);
      return;
    }
    this.srPass.setAlpha(this.interpolationAlpha());
    this.drawnCameraKey = this.getCameraKey();
    this.dirty = false;
    const [output, present, viewGain] = VIEWS[this.options.view] || VIEWS.final;
    const gain = viewGain === 'auto' ? this.autoGain() : viewGain;
    this.srPass.setSamples(this.samples.older, this.samples.newer);
    const colour = this.srPass.render(this.renderer, this.camera, output);
    this.presentPass.render(this.renderer, colour, { viewMode: present, background: output === OUTPUT.colour ? this.background : [0, 0, 0], reference: this.reference, gain });
    this.stats.frameMs = performance.now() - t0;
    this.stats.sampleAgeMs = this.samples.newer ? performance.now() - this.samples.newer.arrival : null;
    [this.stats.width, this.stats.height] = this.size();
    this.ui?.update(this.stats);
  }

  autoGain() {
    const [r, g, b] = this.samples.newer?.meanIrradiance || [1, 1, 1];
    const luminance = 0.2126 * r + 0.7152 * g + 0.0722 * b;
    return luminance > 0 ? 0.18 / luminance : 1;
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

  readPixels() {
    const gl = this.renderer.getContext();
    const [w, h] = this.size();
    const data = new Uint8Array(w * h * 4);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, data);
    const flipped = new Uint8Array(data.length); // image convention: row 0 at the top
    for (let y = 0; y < h; y++) flipped.set(data.subarray((h - 1 - y) * w * 4, (h - y) * w * 4), y * w * 4);
    return { width: w, height: h, data: toBase64(flipped) };
  }

  readBuffer(name) {
    const [w, h] = this.size();
    return { width: w, height: h, data: toBase64(this.srPass.read(this.renderer, this.camera, OUTPUT[name])) };
  }

  readSampleBuffers(which = 'newer') {
    const frame = this.samples[which];
    if (!frame) return null;
    const { width, height } = frame.meta;
    const read = (target) => {
      const out = new Float32Array(width * height * 4);
      this.renderer.readRenderTargetPixels(target, 0, 0, width, height, out);
      return toBase64(out);
    };
    return { width, height, meta: frame.meta, irradiance: read(this.decodePass.targets[frame.slot]), gbuffer: read(this.gbufferPass.targets[frame.slot]) };
  }
}

const app = new App();
const ready = app.init();
window.srssis = {
  ready,
  app,
  get stats() { return { ...app.stats }; },
  get options() { return { ...app.options }; },
  poses: () => ({ ...app.loaded.poses }),
  setCamera: (state) => app.setCamera(state),
  getCamera: () => app.getCamera(),
  setOptions: (options) => app.setOptions(options),
  requestSample: (options) => app.requestSample(options),
  loadSample: (sample) => app.loadSample(sample),
  clearSamples: () => { app.samples.clear(); app.requestFrame(); },
  setReference: (url) => app.setReference(url),
  renderFrame: () => app.requestFrame(),
  readPixels: () => app.readPixels(),
  readBuffer: (name) => app.readBuffer(name),
  readSampleBuffers: (which) => app.readSampleBuffers(which),
  connect: (options) => app.connect(options),
  disconnect: () => app.disconnect(),
  sendRaw: (text) => app.live?.send(text),
};
ready.catch((error) => {
  document.getElementById('status').textContent = `error: ${error.message}`;
  console.error(error);
});
