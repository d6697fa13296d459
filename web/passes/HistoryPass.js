// History pass (beyond the paper): a display-resolution irradiance history. When a sample arrives,
// the scene is rasterized once at the display camera (no MSAA, pixel centres) and every pixel's
// point adds the newest sample's texel it falls in to what the history had for that point
// (history_update.frag.glsl), into the other of two RGBA32UI targets; HistoryFilterPass then
// filters it over each pixel's neighbours. The SR pass reads that by world position (history.glsl)
// and mixes it with its filter's estimate, so jittered samples at rest converge to full-resolution
// irradiance, and surfaces seen before keep their light when the newest sample cannot see them.
// NumPy twin: srssis.twin.history.
import * as THREE from 'three';
import { shaderSource } from '../shaders.js';
import { HistoryFilterPass } from './HistoryFilterPass.js';

// A sample's view as a key: its camera (jitter included, unless another camera is given) and size.
function viewKey(meta, camera = meta.camera) {
  return JSON.stringify([camera, meta.width, meta.height]);
}

// Whether two samples' metadata describe one view (camera, jitter included, and size).
function sameView(a, b) {
  return viewKey(a) === viewKey(b);
}

// A sample's view with its jitter left out: the resting view whose jitter cycle it belongs to.
function restingViewKey(meta) {
  const { jitter, ...camera } = meta.camera;
  return viewKey(meta, camera);
}

// Whether the camera moved from the sample `last` (metadata, or none) to `meta`: their views
// differ, jitter aside (a resting view's jittered grids are one view). The history's weight then
// decays (motion_decay).
export function cameraMoved(meta, last) {
  return Boolean(last) && restingViewKey(meta) !== restingViewKey(last);
}

// How much more the filter's estimate counts while a resting view's jitter cycle of `cycle` grids
// has `grids` of them taken in (shared/constants.json history.incomplete_cycle_power); 1 once the
// camera moved: a moving view's jittered sample is no cycle's, and its hits reach the whole texel.
// Twin: srssis.twin.history.filter_boost.
export function filterBoost(grids, cycle, power, moved = false) {
  return !moved && grids > 0 && grids < cycle ? (cycle / grids) ** power : 1;
}

// The display pixels around a texel's centre ray that its hit reaches: radius_px at rest (a jitter
// cycle lands a centre on every pixel), motion_radius_texels of a texel once the camera moved (the
// centres land anywhere). Twin: srssis.twin.history.hit_radius.
export function hitRadius(magnification, moved, settings) {
  return moved ? Math.max(settings.radius_px, settings.motion_radius_texels * magnification) : settings.radius_px;
}

// What the history's weight is multiplied by before a sample's hits are added: 1 at rest; once
// the camera moved, motion_decay^((2 / k)^motion_decay_power) at magnification k (k >= 2): a
// pixel's own hit comes once in a jitter cycle of k^2 samples, so a x4 history holds its hits
// longer. Twin: srssis.twin.history.prior_decay.
export function priorDecay(magnification, moved, settings) {
  if (!moved) return 1;
  return settings.motion_decay ** ((2 / Math.max(magnification, 2)) ** settings.motion_decay_power);
}

export class HistoryPass {
  static shaders = ['superres.vert.glsl', 'history_update.frag.glsl', ...HistoryFilterPass.shaders];

  // settings: shared/constants.json "history"; luminance: its "display" luminance weights
  constructor(shaders, settings, luminance) {
    [this.vertexShader, this.fragmentShader] = HistoryPass.shaders.map((n) => shaderSource(shaders, n, HistoryPass));
    this.settings = settings;
    this.enabled = settings.enabled;
    // read by the SR pass's materials too (history.glsl): the same objects
    this.uniforms = {
      history: { value: null },
      historyOn: { value: false },
      historySize: { value: [1, 1] },
      historyViewProjection: { value: new THREE.Matrix4() },
      historyView: { value: new THREE.Matrix4() },
      historyDepthTolerance: { value: settings.depth_tolerance },
      historyNormalCos: { value: settings.normal_cos },
      historyFilterAgreement: { value: settings.filter_agreement },
      historyLuminance: { value: luminance },
      historyFilterWeight: { value: settings.filter_weight },
      historySpp: { value: 1 },
    };
    this.updateUniforms = {
      samples: { value: null }, hasSample: { value: false }, sampleLayer: { value: 0 }, sampleSize: { value: [1, 1] },
      sampleViewProjection: { value: new THREE.Matrix4() }, sampleView: { value: new THREE.Matrix4() },
      magnification: { value: 2 }, radiusPx: { value: settings.radius_px }, sampleSpp: { value: 1 }, maxWeight: { value: settings.max_weight }, priorDecay: { value: 1 },
    };
    this.raw = { value: null }; // the update's `history`: the raw one it accumulates onto
    this.filterPass = new HistoryFilterPass(shaders, this.uniforms, settings);
    this.materials = new Map(); // side -> the update's material
    this.view = new THREE.Scene();
    this.targets = [];
    this.current = 0;
    this.integrated = null; // the sample frame the history last took in
    this.before = null; // what the history was before it took that frame in (a refinement of it starts there)
    this.moved = false; // the camera moved between the samples of the last update (motion_decay)
    this.cycleView = null; // the resting view whose jitter grids these are (its camera without the jitter, and size)
    this.grids = new Set();
  }

  // The SR pass's scene (its merged meshes): the same geometry, drawn with the update's materials.
  attach(srView) {
    for (const mesh of srView.children) {
      const copy = new THREE.Mesh(mesh.geometry, this.materialFor(mesh.material.side));
      copy.matrixAutoUpdate = false;
      copy.matrix.copy(mesh.matrix);
      copy.frustumCulled = mesh.frustumCulled;
      this.view.add(copy);
    }
    this.view.updateMatrixWorld(true);
  }

  materialFor(side) {
    if (!this.materials.has(side)) {
      this.materials.set(side, new THREE.ShaderMaterial({
        glslVersion: THREE.GLSL3, vertexShader: this.vertexShader, fragmentShader: this.fragmentShader, side,
        uniforms: { ...this.uniforms, ...this.updateUniforms, history: this.raw },
      }));
    }
    return this.materials.get(side);
  }

  makeTarget(width, height) {
    return new THREE.WebGLRenderTarget(width, height, {
      type: THREE.UnsignedIntType, format: THREE.RGBAIntegerFormat, internalFormat: 'RGBA32UI',
      minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter, generateMipmaps: false, depthBuffer: true,
    });
  }

  // renderer: to set the targets up now (before that, three binds a float stand-in for their
  // textures, and an integer sampler on it fails every draw of the SR pass that reads it)
  setSize(width, height, renderer = null) {
    if (this.targets.length && this.targets[0].width === width && this.targets[0].height === height) return;
    this.targets.forEach((t) => t.dispose());
    this.targets = [this.makeTarget(width, height), this.makeTarget(width, height)];
    if (renderer) this.targets.forEach((t) => renderer.initRenderTarget(t));
    this.filterPass.setSize(width, height, renderer);
    this.uniforms.historySize.value = [width, height];
    this.reset();
  }

  reset() {
    this.uniforms.historyOn.value = false;
    this.point(this.current);
    this.integrated = null;
    this.before = null;
    this.moved = false;
    this.cycleView = null;
    this.grids = new Set();
    this.uniforms.historyFilterWeight.value = this.settings.filter_weight;
  }

  // Counts the resting view's jitter grids: until every grid of the cycle has come, pixels that
  // have their grid's exact hit sit beside pixels that do not yet, which showed as a dotted
  // pattern along edges; the filter's estimate counts for more meanwhile.
  trackCycle(meta, magnification) {
    const { jitter } = meta.camera;
    const view = restingViewKey(meta);
    if (view !== this.cycleView) {
      this.cycleView = view;
      this.grids = new Set();
    }
    if (jitter && (jitter[0] || jitter[1])) this.grids.add(jitter.join(','));
    const cells = Math.max(1, Math.round(magnification));
    const boost = filterBoost(this.grids.size, cells * cells, this.settings.incomplete_cycle_power, this.moved);
    this.uniforms.historyFilterWeight.value = this.settings.filter_weight * boost;
  }

  setEnabled(on) {
    if (on === this.enabled) return;
    this.enabled = on;
    this.reset();
  }

  // Takes in `frame` (the store's newest: {slot, meta, camera}) seen from the display `camera`:
  // the update reads the current target and writes the other, which becomes the history. A frame
  // that refines the last one taken in (its view, more paths) replaces it: it is taken in over the
  // history from before that one (the server's refinement already holds the earlier paths).
  update(renderer, camera, frame, packed, magnification) {
    const refines = this.integrated && sameView(frame.meta, this.integrated.meta) && frame.meta.spp > this.integrated.meta.spp;
    if (!refines) {
      this.before = this.readState();
      this.moved = cameraMoved(frame.meta, this.integrated?.meta);
    }
    this.setRead(this.before);
    const u = this.updateUniforms;
    u.samples.value = packed;
    u.hasSample.value = true;
    u.sampleLayer.value = frame.slot;
    u.sampleSize.value = [frame.meta.width, frame.meta.height];
    u.sampleViewProjection.value.multiplyMatrices(frame.camera.projectionMatrix, frame.camera.matrixWorldInverse);
    u.sampleView.value.copy(frame.camera.matrixWorldInverse);
    u.magnification.value = magnification;
    u.sampleSpp.value = frame.meta.spp;
    u.priorDecay.value = priorDecay(magnification, this.moved, this.settings);
    u.radiusPx.value = hitRadius(magnification, this.moved, this.settings);
    const written = 1 - this.before.index;
    renderer.setRenderTarget(this.targets[written]);
    const clear = [renderer.getClearColor(new THREE.Color()), renderer.getClearAlpha()];
    renderer.setClearColor(0x000000, 0); // an integer target: three clears it with these as words
    renderer.clear();
    renderer.setClearColor(...clear);
    renderer.render(this.view, camera);
    this.filterPass.filter(renderer, this.targets[written]);
    camera.updateMatrixWorld();
    this.setRead({ index: written, on: true, viewProjection: new THREE.Matrix4().multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse), view: camera.matrixWorldInverse.clone() });
    this.uniforms.historySpp.value = frame.meta.spp;
    this.trackCycle(frame.meta, magnification);
    this.integrated = frame;
  }

  // Which target the SR pass (and the next update) reads, and the camera it was written at.
  readState() {
    const h = this.uniforms;
    return { index: this.current, on: h.historyOn.value, viewProjection: h.historyViewProjection.value.clone(), view: h.historyView.value.clone() };
  }

  setRead({ index, on, viewProjection, view }) {
    const h = this.uniforms;
    this.point(index);
    h.historyOn.value = on;
    h.historyViewProjection.value.copy(viewProjection);
    h.historyView.value.copy(view);
  }

  // The raw history target `index` becomes the update's; the SR pass reads its filtered version.
  point(index) {
    this.current = index;
    this.raw.value = this.targets[index].texture;
    this.uniforms.history.value = this.filterPass.texture;
  }

  // The history's texels as [depth, normal (oct, packed), irradiance rg, irradiance b + weight]
  // words, rows bottom-up: the raw one (`filtered` false) or as the SR pass reads it.
  read(renderer, filtered = false) {
    const target = filtered ? this.filterPass.target : this.targets[this.current];
    const out = new Uint32Array(target.width * target.height * 4);
    renderer.readRenderTargetPixels(target, 0, 0, target.width, target.height, out);
    return { width: target.width, height: target.height, data: out };
  }

  dispose() {
    this.targets.forEach((t) => t.dispose());
    this.filterPass.dispose();
    this.materials.forEach((m) => m.dispose());
  }
}
