// Client cost (the paper's Table 3): the frame time of three clients of one scene, from one camera,
// on one canvas, in one page, timed interleaved so that machine noise hits all of them alike.
//
//   srssis    the SRSSIS client's per-frame work, with its own classes set up as App.init does:
//             SuperResolutionPass (forward pass, joint bilateral + outer filter of two decoded
//             samples, MSAA as App configures it) into its MSAA target, then PresentPass (final view).
//   unlit     the cheapest rasterizer client: the glTF's base colour and map (MeshBasicMaterial) in
//             a forward pass into a target made like the SR pass's one, then three.js's OutputPass
//             (sRGB only).
//   standard  three.js lighting the scene itself: the GLTFLoader's MeshStandardMaterials as loaded,
//             the glTF's own lights off and 8 shadow-casting spot lights on (every mesh casts and
//             receives, PCF shadow maps re-rendered every frame as three.js does by default), into
//             the same kind of target, then OutputPass with ACES filmic tone mapping.
//   standard_static (only when asked for) the same, its shadow maps rendered once and kept.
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
//
// All three use three.js's usual MSAA pipeline (a multisampled half-float target, resolved, then a
// full-screen output pass to the canvas), so they differ in the forward pass only. A frame's time is
// the wall time from an idle pipeline to the end of a 1-pixel readPixels of the canvas (SwiftShader
// has no timer queries); where EXT_disjoint_timer_query_webgl2 exists its GPU time is taken too
// and reported as the frame time.
import * as THREE from 'three';
import { OutputPass } from 'three/addons/postprocessing/OutputPass.js';
import { applyCameraState, cameraState } from '../camera.js';
import { loadScene } from '../scene.js';
import { loadShaders } from '../shaders.js';
import { SampleStore, StillSampleSource } from '../samples.js';
import { DecodePass } from '../passes/DecodePass.js';
import { SampleGBufferPass } from '../passes/SampleGBufferPass.js';
import { OUTPUT, SuperResolutionPass } from '../passes/SuperResolutionPass.js';
import { PresentPass, VIEW } from '../passes/PresentPass.js';

const SHADERS = ['fullscreen.vert.glsl', 'decode.frag.glsl', 'sample_gbuffer.vert.glsl', 'sample_gbuffer.frag.glsl',
  'superres.vert.glsl', 'superres.frag.glsl', 'present.frag.glsl'];

export const METHODS = {
  srssis: 'srssis (SR + present)',
  unlit: 'unlit albedo forward',
  standard: 'three.js MeshStandardMaterial, 8 shadowed lights',
  standard_static: 'three.js MeshStandardMaterial, 8 shadowed lights, static shadow maps',
};
const DEFAULT_METHODS = ['srssis', 'unlit', 'standard'];
const LIGHTS = 8;

const nextTask = () => new Promise((resolve) => setTimeout(resolve, 0));

function quantile(values, q) {
  if (!values.length) return null;
  const s = [...values].sort((a, b) => a - b);
  const x = (s.length - 1) * q;
  const lo = Math.floor(x);
  const hi = Math.ceil(x);
  return s[lo] + (s[hi] - s[lo]) * (x - lo);
}

function toBase64(typed) {
  const bytes = new Uint8Array(typed.buffer, typed.byteOffset, typed.byteLength);
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(s);
}

// A copy of the glTF's scene graph: its own objects, the same geometry, materials and textures.
function copyOf(gltfScene) {
  const scene = new THREE.Scene();
  scene.add(gltfScene.clone(true));
  scene.updateMatrixWorld(true);
  return scene;
}

function unlitScene(gltfScene) {
  const scene = copyOf(gltfScene);
  const materials = new Map();
  scene.traverse((o) => {
    if (!o.isMesh) return;
    const m = o.material;
    if (!materials.has(m)) materials.set(m, new THREE.MeshBasicMaterial({ color: m.color ? m.color.clone() : new THREE.Color(1, 1, 1), map: m.map || null, side: m.side }));
    o.material = materials.get(m);
  });
  return scene;
}

// 8 spot lights on a ring high in the scene's bounding box, aimed at a point low in its middle, so
// that inside a room (cornell, room) they light it rather than its outer walls.
function standardScene(gltfScene, { lights = LIGHTS, shadowMapSize = 512 } = {}) {
  const scene = copyOf(gltfScene);
  scene.traverse((o) => {
    if (o.isLight) o.visible = false; // the glTF's own lights: exactly `lights` lights shine
    if (o.isMesh) { o.castShadow = true; o.receiveShadow = true; }
  });
  const box = new THREE.Box3().setFromObject(scene); // meshes only: lights and cameras have no geometry
  const size = box.getSize(new THREE.Vector3());
  const centre = box.getCenter(new THREE.Vector3());
  const diagonal = size.length();
  const aim = new THREE.Vector3(centre.x, box.min.y + 0.25 * size.y, centre.z);
  const added = [];
  for (let k = 0; k < lights; k++) {
    const a = (2 * Math.PI * (k + 0.5)) / lights;
    // candela: with 8 of them, diffuse surfaces at mid-distance come out mid-grey after ACES
    const light = new THREE.SpotLight(0xffffff, 0.15 * diagonal * diagonal, 0, Math.PI / 3, 0.3, 2);
    light.name = `bench-spot-${k}`;
    light.position.set(centre.x + 0.38 * size.x * Math.cos(a), box.min.y + 0.8 * size.y, centre.z + 0.38 * size.z * Math.sin(a));
    light.target.position.copy(aim);
    light.castShadow = true;
    light.shadow.mapSize.set(shadowMapSize, shadowMapSize);
    light.shadow.bias = -0.0005;
    light.shadow.normalBias = 0.004 * diagonal;
    light.shadow.camera.near = 0.01 * diagonal;
    light.shadow.camera.far = 2 * diagonal;
    scene.add(light, light.target);
    added.push(light);
  }
  scene.updateMatrixWorld(true);
  return { scene, lights: added, box: { min: box.min.toArray(), max: box.max.toArray() } };
}

// One scene's three clients on the page's renderer.
class Bench {
  static async create(renderer, constants, shaders, sceneName, options) {
    const loaded = await loadScene(`/scenes/${encodeURIComponent(sceneName)}.glb`);
    return new Bench(renderer, constants, shaders, sceneName, loaded, options);
  }

  constructor(renderer, constants, shaders, sceneName, loaded, { shadowMapSize = 512 } = {}) {
    this.renderer = renderer;
    this.constants = constants;
    this.sceneName = sceneName;
    this.loaded = loaded;
    this.shadowMapSize = shadowMapSize;
    // The baselines' copies first: the SR pass swaps the materials of the scene it is given.
    this.unlit = unlitScene(loaded.gltf.scene);
    this.standard = standardScene(loaded.gltf.scene, { shadowMapSize });
    // The SRSSIS client, as App.init sets it up.
    this.scene = loaded.scene;
    this.camera = new THREE.PerspectiveCamera();
    const env = loaded.info.extras?.environment;
    this.background = env?.type === 'constant' ? env.color.map((c) => c * (env.strength ?? 1)) : [0, 0, 0];
    this.backgroundColour = new THREE.Color().setRGB(...this.background); // linear, like the present pass's
    this.decodePass = new DecodePass(shaders);
    this.gbufferPass = new SampleGBufferPass(shaders);
    this.srPass = new SuperResolutionPass(this.scene, shaders);
    const anisotropy = renderer.capabilities.getMaxAnisotropy();
    this.scene.traverse((o) => o.isMesh && ['map', 'emissiveMap'].forEach((k) => {
      const t = o.material.uniforms?.[k]?.value;
      if (t && t.anisotropy !== anisotropy) { t.anisotropy = anisotropy; t.needsUpdate = true; }
    }));
    this.presentPass = new PresentPass(shaders, constants.display);
    this.samples = new SampleStore(this.decodePass, this.gbufferPass);
    this.source = new StillSampleSource(sceneName);
    this.sampleMessages = [];
    const sr = constants.superres;
    this.srOptions = Object.fromEntries(Object.entries(sr).filter(([k]) => !k.startsWith('_')));
    this.srPass.setParams(this.srOptions);
    this.alpha = 1; // App's alpha without a live session (options.alpha, default 1)
    this.srPass.setAlpha(this.alpha);
    // three.js's output passes: tone mapping and sRGB from the renderer's settings at render time
    this.unlitOutput = new OutputPass();
    this.standardOutput = new OutputPass();
    this.target = null;
    this.config = null;
  }

  // Canvas size, magnification, MSAA and camera (given, else the scene's default pose), as
  // App.resize and App.setCamera do them.
  configure({ width, height, scale = 2, msaa = true, camera = null }) {
    const key = JSON.stringify({ width, height, scale, msaa, camera });
    if (this.config?.key === key) return false;
    const r = this.renderer;
    r.setSize(width, height, false);
    r.domElement.style.width = `${width}px`;
    r.domElement.style.height = `${height}px`;
    this.srPass.setSize(width, height, msaa ? 4 : 0);
    this.srPass.setMagnification(scale);
    // the baselines' target is made like the SR pass's own (format, MSAA samples, depth, filters)
    const t = this.srPass.target;
    this.target?.dispose();
    this.target = new THREE.WebGLRenderTarget(t.width, t.height, {
      type: t.texture.type, samples: t.samples, depthBuffer: t.depthBuffer, minFilter: t.texture.minFilter, magFilter: t.texture.magFilter,
    });
    const pose = camera || this.loaded.poses.default || Object.values(this.loaded.poses)[0];
    if (!pose) throw new Error(`scene ${this.sceneName} has no pose: give a camera`);
    this.setCamera(pose, width, height);
    this.config = { key, width, height, scale, msaa };
    this.samples.clear();
    this.sampleMessages = [];
    return true;
  }

  setCamera(state, width = this.config.width, height = this.config.height) {
    applyCameraState(this.camera, state);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    this.camera.matrixAutoUpdate = true;
  }

  sampleSize() {
    const { width, height, scale } = this.config;
    return [Math.max(1, Math.ceil(width / scale)), Math.max(1, Math.ceil(height / scale))];
  }

  // Real samples from the server (POST /api/sample, as App.requestSample), from this camera.
  async requestSamples({ spp = 16, seeds = [0, 1] } = {}) {
    const [w, h] = this.sampleSize();
    const state = { ...cameraState(this.camera), aspect: w / h };
    const messages = [];
    for (const seed of seeds) messages.push(await this.source.request(state, w, h, { spp, seed }));
    return this.loadSamples(messages);
  }

  // Sample messages ({meta, encoded, mean_irradiance}) as the server sends them, oldest first.
  async loadSamples(messages) {
    for (const m of messages) await this.samples.push(this.renderer, this.scene, m);
    this.sampleMessages = [...this.sampleMessages, ...messages].slice(-2);
    this.srPass.setSamples(this.samples.older, this.samples.newer);
    return this.samples.frames.map((f) => f.meta);
  }

  // One display frame of a method, ending on the canvas.
  draw(method) {
    const r = this.renderer;
    if (method === 'srssis') { // App.draw, view 'final', no live session
      r.toneMapping = THREE.NoToneMapping; // App leaves three.js's defaults
      r.shadowMap.enabled = false;
      this.srPass.setAlpha(this.alpha);
      this.srPass.setSamples(this.samples.older, this.samples.newer);
      const colour = this.srPass.render(r, this.camera, OUTPUT.colour);
      this.presentPass.render(r, colour, { viewMode: VIEW.final, background: this.background, reference: null, gain: 1 });
      return;
    }
    const standard = method === 'standard' || method === 'standard_static';
    if (!standard && method !== 'unlit') throw new Error(`unknown method ${method}`);
    const scene = standard ? this.standard.scene : this.unlit;
    r.shadowMap.enabled = standard;
    r.shadowMap.autoUpdate = method !== 'standard_static';
    if (method === 'standard_static' && this.standard.lights.some((l) => !l.shadow.map)) r.shadowMap.needsUpdate = true;
    r.toneMapping = standard ? THREE.ACESFilmicToneMapping : THREE.NoToneMapping;
    r.setRenderTarget(this.target);
    r.setClearColor(this.backgroundColour, 1);
    r.clear();
    r.render(scene, this.camera);
    const output = standard ? this.standardOutput : this.unlitOutput;
    output.renderToScreen = true;
    output.render(r, null, this.target);
  }

  readPixels() {
    const gl = this.renderer.getContext();
    const { width: w, height: h } = this.config;
    const data = new Uint8Array(w * h * 4);
    this.renderer.setRenderTarget(null);
    gl.readPixels(0, 0, w, h, gl.RGBA, gl.UNSIGNED_BYTE, data);
    const flipped = new Uint8Array(data.length); // image convention: row 0 at the top
    for (let y = 0; y < h; y++) flipped.set(data.subarray((h - 1 - y) * w * 4, (h - y) * w * 4), y * w * 4);
    return { width: w, height: h, data: toBase64(flipped) };
  }

  // A float readout of the SR forward pass at pixel centres (no MSAA), rows bottom-up (App.readBuffer).
  readBuffer(name) {
    const { width, height } = this.config;
    return { width, height, data: toBase64(this.srPass.read(this.renderer, this.camera, OUTPUT[name])) };
  }

  // Timing: warm-up frames for every method first (shader compilation, shadow map allocation and
  // the first shadow render), then `rounds` rounds, each running every method for `frames` timed
  // frames (the order rotating from round to round), after one untimed frame at each switch.
  async measure({ frames = 20, rounds = 3, warmup = 3, methods = DEFAULT_METHODS } = {}) {
    const r = this.renderer;
    const gl = r.getContext();
    const timer = gl.getExtension('EXT_disjoint_timer_query_webgl2');
    const pixel = new Uint8Array(4);
    const sync = () => { r.setRenderTarget(null); gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel); };
    const per = Object.fromEntries(methods.map((m) => [m, { wall: [], submit: [], queries: [], gpu: [], disjoint: 0 }]));
    const info = {};
    const compileMs = {};
    r.info.autoReset = false;
    try {
      for (const m of methods) {
        const t0 = performance.now();
        if (m === 'standard_static') r.shadowMap.needsUpdate = true; // its maps: rendered once, here
        for (let k = 0; k < Math.max(1, warmup); k++) {
          r.info.reset();
          this.draw(m);
          sync();
          if (k === 0) compileMs[m] = performance.now() - t0;
        }
        info[m] = { calls: r.info.render.calls, triangles: r.info.render.triangles, programs: r.info.programs.length };
        await nextTask();
      }
      const overhead = [];
      const orders = [];
      for (let round = 0; round < rounds; round++) {
        const order = methods.map((_, k) => methods[(k + round) % methods.length]);
        orders.push(order);
        for (const m of order) {
          const p = per[m];
          this.draw(m); // the switch: caches and state of the other method's frames
          sync();
          for (let f = 0; f < frames; f++) {
            const query = timer ? gl.createQuery() : null;
            const t0 = performance.now();
            if (query) gl.beginQuery(timer.TIME_ELAPSED_EXT, query);
            this.draw(m);
            if (query) gl.endQuery(timer.TIME_ELAPSED_EXT);
            const t1 = performance.now();
            sync();
            const t2 = performance.now();
            p.submit.push(t1 - t0);
            p.wall.push(t2 - t0);
            if (query) p.queries.push(query);
          }
          await nextTask();
        }
        for (let f = 0; f < frames; f++) { // what the readPixels sync costs by itself
          const t0 = performance.now();
          sync();
          overhead.push(performance.now() - t0);
        }
        await nextTask();
      }
      if (timer) await this.collectQueries(gl, timer, per);
      // GPU time where every timed frame of every method has one, else wall time for all
      const useGpu = !!timer && methods.every((m) => per[m].gpu.length === per[m].wall.length && per[m].gpu.every((v) => v != null));
      const result = {
        scene: this.sceneName, width: this.config.width, height: this.config.height, scale: this.config.scale,
        msaa_samples: this.srPass.target.samples, frames, rounds, warmup, orders,
        timer_query: !!timer,
        timing: useGpu ? 'gpu: EXT_disjoint_timer_query_webgl2 TIME_ELAPSED' : 'wall: idle pipeline to the end of a 1-pixel readPixels',
        sync_ms: quantile(overhead, 0.5),
        samples: this.samples.frames.map((f) => ({ width: f.meta.width, height: f.meta.height, spp: f.meta.spp, seed: f.meta.seed ?? null })),
        lights: { count: this.standard.lights.length, type: 'SpotLight', shadow_map_size: this.shadowMapSize, shadow_type: r.shadowMap.type, bounds: this.standard.box },
        methods: {},
      };
      for (const m of methods) {
        const p = per[m];
        const frameMs = useGpu ? p.gpu : p.wall;
        result.methods[m] = {
          label: METHODS[m], ms: quantile(frameMs, 0.5), p90: quantile(frameMs, 0.9), frame_ms: frameMs,
          wall_ms: p.wall, submit_ms: p.submit, gpu_ms: timer ? p.gpu : null, disjoint: p.disjoint,
          wall_median_ms: quantile(p.wall, 0.5), submit_median_ms: quantile(p.submit, 0.5), first_frame_ms: compileMs[m], ...info[m],
        };
        result[`${m}_ms`] = result.methods[m].ms;
      }
      return result;
    } finally {
      r.info.autoReset = true;
    }
  }

  // Timer query results arrive only once the page has returned to the event loop; they are kept
  // in frame order, a frame the GPU timer marked disjoint as null.
  async collectQueries(gl, timer, per) {
    const pending = Object.values(per).flatMap((p) => {
      p.gpu = p.queries.map(() => null);
      return p.queries.map((q, k) => [p, q, k]);
    });
    const deadline = performance.now() + 5000;
    let disjoint = false;
    while (pending.length && performance.now() < deadline) {
      await new Promise((resolve) => requestAnimationFrame(resolve));
      disjoint = disjoint || gl.getParameter(timer.GPU_DISJOINT_EXT);
      for (let i = pending.length - 1; i >= 0; i--) {
        const [p, q, k] = pending[i];
        if (!gl.getQueryParameter(q, gl.QUERY_RESULT_AVAILABLE)) continue;
        if (disjoint) p.disjoint += 1;
        else p.gpu[k] = gl.getQueryParameter(q, gl.QUERY_RESULT) / 1e6;
        gl.deleteQuery(q);
        pending.splice(i, 1);
      }
    }
    pending.forEach(([, q]) => gl.deleteQuery(q));
    for (const p of Object.values(per)) p.queries = [];
  }

  dispose() {
    this.srPass.dispose();
    this.target?.dispose();
    this.unlitOutput.dispose();
    this.standardOutput.dispose();
    this.standard.lights.forEach((l) => l.shadow.map?.dispose());
  }
}

function rendererInfo(renderer) {
  const gl = renderer.getContext();
  const debug = gl.getExtension('WEBGL_debug_renderer_info');
  return {
    vendor: gl.getParameter(gl.VENDOR),
    renderer: gl.getParameter(gl.RENDERER),
    unmasked_vendor: debug ? gl.getParameter(debug.UNMASKED_VENDOR_WEBGL) : null,
    unmasked_renderer: debug ? gl.getParameter(debug.UNMASKED_RENDERER_WEBGL) : null,
    version: gl.getParameter(gl.VERSION),
    max_samples: gl.getParameter(gl.MAX_SAMPLES),
    max_anisotropy: renderer.capabilities.getMaxAnisotropy(),
    timer_query: !!gl.getExtension('EXT_disjoint_timer_query_webgl2'),
    extensions: gl.getSupportedExtensions(),
    three: THREE.REVISION,
  };
}

async function main() {
  const params = new URLSearchParams(location.search);
  const status = document.getElementById('status');
  const [constants, health] = await Promise.all(['/shared/constants.json', '/api/health'].map((u) => fetch(u).then((r) => r.json())));
  const shaders = await loadShaders(SHADERS);
  const canvas = document.getElementById('view');
  // as App makes its renderer
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.autoClear = false;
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
    render: serial(async (method, options) => { const b = await prepare(options); b.draw(method); return b.readPixels(); }),
    readBuffer: serial(async (name) => bench.readBuffer(name)),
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
