// Client cost (the paper's Table 3): the frame time of three clients of one scene, from one camera,
// on one canvas, in one page, timed interleaved so that machine noise hits all of them alike.
//
//   srssis    the SRSSIS client's per-frame work, from the app's own pipeline (web/pipeline.js):
//             SuperResolutionPass (forward pass, joint bilateral + outer filter of two decoded
//             samples, MSAA as the app configures it) into its MSAA target, then PresentPass.
//   srssis_prepass the same after a depth pre-pass: only the front-most
//             fragments shaded, at the cost of a second raster of the scene.
//   srssis_no_history the same without reading the display history (HistoryPass), as the paper's
//             client: what reading it costs each frame.
//   history_update the history's update pass alone (once per sample that arrives, not per frame).
//   unlit     the cheapest rasterizer client: the glTF's base colour and map (MeshBasicMaterial) in
//             a forward pass into a target made like the SR pass's one, then three.js's OutputPass.
//   standard  three.js lighting the scene itself: the GLTFLoader's MeshStandardMaterials, the glTF's
//             own lights off and 8 shadow-casting spot lights on (PCF shadow maps re-rendered every
//             frame, as three.js does by default), the same kind of target, OutputPass with ACES.
//   standard_static (only when asked for) the same, its shadow maps rendered once and kept.
// (baselines.js builds the last three; timing.js times them.)
//
// Page API (window.clientCost, once window.clientCostReady resolves; ?scene=NAME picks the scene):
//   measure({scene, width, height, scale = 2, msaa = true, spp = 16, samples, frames = 20, rounds = 3,
//            warmup = 3, methods = ['srssis', 'unlit', 'standard'], shadowMapSize = 512})
//     -> {srssis_ms, unlit_ms, standard_ms, methods: {id: {label, ms, p90, frame_ms, wall_ms, gpu_ms,
//         submit_ms, calls, triangles, first_frame_ms}}, timing, sync_ms, samples, lights, renderer, extensions}
//     (samples: sample messages as the server sends them; without, two are asked of POST /api/sample,
//     seeds 0 and 1, from the same camera)
//   prepare(options), render(method, options) -> {width, height, data: RGBA base64, row 0 at the top},
//   readBuffer(name) (the SR pass's float outputs, rows bottom-up), sampleMessages(), getCamera(),
//   setCamera(state), rendererInfo(). Options left out keep the current ones.
import * as THREE from 'three';
import { cameraState, setViewCamera } from '../camera.js';
import { defaultPose, loadScene } from '../scene.js';
import { loadShaders } from '../shaders.js';
import { SHADERS, createPipeline, createRenderer, sampleSize } from '../pipeline.js';
import { StillSampleSource } from '../sources/still.js';
import { takeOperatorToken } from '../sources/access.js';
import { Baselines } from './baselines.js';
import { rendererInfo, timeMethods } from './timing.js';

export const METHODS = {
  srssis: 'srssis (SR + present)',
  srssis_prepass: 'srssis (SR + present), depth pre-pass',
  srssis_forward: 'srssis (SR + present), every MSAA fragment shaded',
  srssis_centres: 'srssis (SR + present), shaded at pixel centres, MSAA resolved from them',
  srssis_no_history: 'srssis (SR + present), display history not read',
  srssis_no_sun: 'srssis (SR + present), the client sun off',
  history_update: 'history update pass (once per sample)',
  unlit: 'unlit albedo forward',
  standard: 'three.js MeshStandardMaterial, 8 shadowed lights',
  standard_static: 'three.js MeshStandardMaterial, 8 shadowed lights, static shadow maps',
};

// the methods that set the SR pass's `centres`; the others draw as the app is configured
const CENTRES = { srssis_forward: false, srssis_centres: true };

// One scene's three clients on the page's renderer.
class Bench {
  static async create(renderer, constants, shaders, sceneName, options) {
    const loaded = await loadScene(`/scenes/${encodeURIComponent(sceneName)}.glb`);
    return new Bench(renderer, constants, shaders, sceneName, loaded, options);
  }

  constructor(renderer, constants, shaders, sceneName, loaded, { shadowMapSize = 512 } = {}) {
    Object.assign(this, { renderer, sceneName, loaded, shadowMapSize });
    this.defaultMethods = constants.client_cost.default_methods; // shared/constants.json, as the bench's
    this.sunMode = constants.sun.session_default; // the samples' sun, as a live session's
    this.pipeline = createPipeline({ renderer, scene: loaded, shaders, constants }); // the SRSSIS client, as the app's
    this.samples = this.pipeline.samples;
    this.baselines = new Baselines(loaded.gltf.scene, { shadowMapSize, background: this.pipeline.background });
    this.camera = new THREE.PerspectiveCamera();
    this.source = new StillSampleSource(sceneName);
    this.sampleMessages = [];
    this.alpha = 1; // the app's alpha without a live session (options.alpha, default 1)
    this.config = null;
  }

  // Canvas size, magnification, MSAA and camera (given, else the scene's default pose), as the app sets them.
  configure({ width, height, scale = 2, msaa = true, camera = null }) {
    const key = JSON.stringify({ width, height, scale, msaa, camera });
    if (this.config?.key === key) return false;
    this.pipeline.setSize(width, height, msaa);
    this.renderer.domElement.style.width = `${width}px`;
    this.renderer.domElement.style.height = `${height}px`;
    this.pipeline.setOptions({ scale });
    this.baselines.setSize(this.pipeline.srPass.target);
    const pose = camera || defaultPose(this.loaded);
    if (!pose) throw new Error(`scene ${this.sceneName} has no pose: give a camera`);
    this.setCamera(pose, width, height);
    this.config = { key, width, height, scale, msaa };
    this.samples.clear();
    this.sampleMessages = [];
    return true;
  }

  setCamera(state, width = this.config.width, height = this.config.height) {
    setViewCamera(this.camera, state, width, height);
  }

  // Real samples from the server (POST /api/sample, as the app's requestSample), from this camera.
  async requestSamples({ spp = 16, seeds = [0, 1] } = {}) {
    const [w, h] = sampleSize(this.config.width, this.config.height, this.config.scale);
    const state = { ...cameraState(this.camera), aspect: w / h };
    const messages = [];
    for (const seed of seeds) messages.push(await this.source.request(state, w, h, { spp, seed, sun: this.sunMode }));
    return this.loadSamples(messages);
  }

  // Sample messages ({meta, encoded, mean_irradiance}) as the server sends them, oldest first.
  async loadSamples(messages) {
    for (const m of messages) await this.pipeline.loadSample(m);
    this.sampleMessages = [...this.sampleMessages, ...messages].slice(-2);
    return this.samples.frames.map((f) => f.meta);
  }

  // One display frame of a method, ending on the canvas.
  draw(method) {
    const r = this.renderer;
    if (method === 'history_update') return this.updateHistory();
    if (!method.startsWith('srssis')) return this.baselines.draw(r, method, this.camera);
    r.toneMapping = THREE.NoToneMapping; // the app leaves three.js's defaults
    r.shadowMap.enabled = false;
    const sr = this.pipeline.srPass;
    sr.setPrepass(method === 'srssis_prepass'); // render state only: no new program
    const centres = sr.centres;
    if (method in CENTRES) sr.centres = CENTRES[method];
    const history = this.pipeline.historyPass.uniforms.historyOn;
    const on = history.value;
    if (method === 'srssis_no_history') history.value = false; // a uniform: no new program
    this.pipeline.drawFinal({ camera: this.camera, alpha: this.alpha, sun: method !== 'srssis_no_sun' }); // view 'final', no live session
    history.value = on;
    sr.centres = centres;
  }

  // The history takes the newest sample in again (the weights grow to their cap: the same work).
  updateHistory() {
    const { historyPass, samples, packPass, srPass } = this.pipeline;
    if (samples.newer) historyPass.update(this.renderer, this.camera, samples.newer, packPass.texture, srPass.uniforms.magnification.value);
  }

  async measure({ frames = 20, rounds = 3, warmup = 3, methods = this.defaultMethods } = {}) {
    // the frame without the client's sun only where it has one to draw (elsewhere it is srssis's)
    const sunOn = this.samples.newer?.meta.sun === 'client' && this.pipeline.sunPass.available;
    methods = methods.filter((m) => m !== 'srssis_no_sun' || sunOn);
    const timed = await timeMethods(this.renderer, (m) => this.draw(m), { methods, frames, rounds, warmup });
    const { width, height, scale } = this.config;
    const { lights, box } = this.baselines.standard;
    const result = {
      scene: this.sceneName, width, height, scale, msaa_samples: this.pipeline.srPass.target.samples, frames, rounds, warmup, ...timed,
      samples: this.samples.frames.map((f) => ({ width: f.meta.width, height: f.meta.height, spp: f.meta.spp, seed: f.meta.seed ?? null })),
      lights: { count: lights.length, type: 'SpotLight', shadow_map_size: this.shadowMapSize, shadow_type: this.renderer.shadowMap.type, bounds: box },
      methods: {},
    };
    for (const m of methods) {
      result.methods[m] = { label: METHODS[m], ...timed.methods[m] };
      result[`${m}_ms`] = result.methods[m].ms;
    }
    return result;
  }

  dispose() {
    this.pipeline.dispose();
    this.baselines.dispose();
  }
}

async function main() {
  takeOperatorToken(); // ?token= for a server that asks for one (README "Security")
  const params = new URLSearchParams(location.search);
  const status = document.getElementById('status');
  const [constants, health] = await Promise.all(['/shared/constants.json', '/api/health'].map((u) => fetch(u).then((r) => r.json())));
  const shaders = await loadShaders(SHADERS);
  const renderer = createRenderer(document.getElementById('view')); // as the app makes its renderer
  let bench = null;
  let busy = Promise.resolve();
  const serial = (fn) => (...args) => { const run = busy.then(() => fn(...args)); busy = run.catch(() => {}); return run; };

  // The scene's bench at this size (built on first use, rebuilt for another scene).
  // Options left out keep what the bench has (or the defaults: ?scene=, 320x240, x2, MSAA, 512).
  async function prepare(options = {}) {
    const c = bench?.config;
    const { scene, width, height, scale, msaa, shadowMapSize, spp, seeds, samples, camera } = {
      scene: bench?.sceneName || params.get('scene') || health.default_scene, width: c?.width ?? 320, height: c?.height ?? 240,
      scale: c?.scale ?? 2, msaa: c?.msaa ?? true, shadowMapSize: bench?.shadowMapSize ?? 512, spp: 16, seeds: [0, 1], samples: null,
      camera: null,
      ...Object.fromEntries(Object.entries(options || {}).filter(([, v]) => v !== undefined)),
    };
    if (!bench || bench.sceneName !== scene || bench.shadowMapSize !== shadowMapSize) {
      bench?.dispose();
      bench = null;
      bench = await Bench.create(renderer, constants, shaders, scene, { shadowMapSize });
    }
    const changed = bench.configure({ width, height, scale, msaa, camera });
    if (samples) {
      bench.samples.clear();
      bench.sampleMessages = [];
      await bench.loadSamples(samples);
    } else if (changed || bench.samples.frames.length < seeds.length) {
      await bench.requestSamples({ spp, seeds });
    }
    return bench;
  }

  const api = {
    methods: { ...METHODS },
    prepare: serial(async (options) => { const b = await prepare(options); return { scene: b.sceneName, ...b.config, samples: b.samples.frames.map((f) => f.meta) }; }),
    measure: serial(async (options = {}) => {
      status.textContent = 'measuring…';
      const b = await prepare(options);
      const result = await b.measure(options);
      result.renderer = rendererInfo(renderer);
      result.extensions = result.renderer.extensions;
      document.getElementById('result').textContent = JSON.stringify(
        Object.fromEntries(Object.entries(result.methods).map(([m, v]) => [m, { ms: v.ms, p90: v.p90, calls: v.calls }])), null, 2);
      status.textContent = `${b.sceneName} ${b.config.width}x${b.config.height}: done`;
      return result;
    }),
    // one frame of a method on the canvas, read back (row 0 at the top)
    render: serial(async (method, options) => { const b = await prepare(options); b.draw(method); return b.pipeline.readPixels(); }),
    readBuffer: serial(async (name) => bench.pipeline.readBuffer(bench.camera, name)),
    setCamera: serial(async (state) => bench.setCamera(state)),
    getCamera: () => cameraState(bench.camera),
    sampleMessages: () => bench?.sampleMessages || [],
    rendererInfo: () => rendererInfo(renderer),
    get bench() { return bench; },
  };
  window.clientCost = api;
  status.textContent = 'ready';
  return api;
}

window.clientCostReady = main().catch((error) => {
  document.getElementById('status').textContent = `error: ${error.message}`;
  throw error;
});
