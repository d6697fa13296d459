// History pass (beyond the paper): a display-resolution irradiance history. When a sample arrives,
// the scene is rasterized once at the display camera (no MSAA, pixel centres) and every pixel's
// point adds the newest sample's texel it falls in to what the history had for that point
// (history_update.frag.glsl), into the other of two RGBA32UI targets. The SR pass then reads the
// history by world position (history.glsl) and mixes it with its filter's estimate, so jittered
// samples at rest converge to full-resolution irradiance, and surfaces seen before keep their light
// when the newest sample cannot see them. NumPy twin: srssis.twin.history.
import * as THREE from 'three';
import { shaderSource } from '../shaders.js';

export class HistoryPass {
  static shaders = ['superres.vert.glsl', 'history_update.frag.glsl'];

  // settings: shared/constants.json "history"
  constructor(shaders, settings) {
    [this.vertexShader, this.fragmentShader] = HistoryPass.shaders.map((n) => shaderSource(shaders, n, HistoryPass));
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
      historyFilterWeight: { value: settings.filter_weight },
    };
    this.updateUniforms = {
      samples: { value: null }, hasSample: { value: false }, sampleLayer: { value: 0 }, sampleSize: { value: [1, 1] },
      sampleViewProjection: { value: new THREE.Matrix4() }, sampleView: { value: new THREE.Matrix4() },
      magnification: { value: 2 }, radiusPx: { value: settings.radius_px }, maxWeight: { value: settings.max_weight },
    };
    this.materials = new Map(); // side -> the update's material
    this.view = new THREE.Scene();
    this.targets = [];
    this.current = 0;
    this.integrated = null; // the sample frame the history last took in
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
        uniforms: { ...this.uniforms, ...this.updateUniforms },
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
    this.uniforms.historySize.value = [width, height];
    this.reset();
  }

  reset() {
    this.uniforms.historyOn.value = false;
    this.uniforms.history.value = this.targets[this.current].texture;
    this.integrated = null;
  }

  setEnabled(on) {
    if (on === this.enabled) return;
    this.enabled = on;
    this.reset();
  }

  // Takes in `frame` (the store's newest: {slot, meta, camera}) seen from the display `camera`:
  // the update reads the current target and writes the other, which becomes the history.
  update(renderer, camera, frame, packed, magnification) {
    const u = this.updateUniforms;
    u.samples.value = packed;
    u.hasSample.value = true;
    u.sampleLayer.value = frame.slot;
    u.sampleSize.value = [frame.meta.width, frame.meta.height];
    u.sampleViewProjection.value.multiplyMatrices(frame.camera.projectionMatrix, frame.camera.matrixWorldInverse);
    u.sampleView.value.copy(frame.camera.matrixWorldInverse);
    u.magnification.value = magnification;
    const next = this.targets[1 - this.current];
    renderer.setRenderTarget(next);
    const clear = [renderer.getClearColor(new THREE.Color()), renderer.getClearAlpha()];
    renderer.setClearColor(0x000000, 0); // an integer target: three clears it with these as words
    renderer.clear();
    renderer.setClearColor(...clear);
    renderer.render(this.view, camera);
    renderer.setRenderTarget(null);
    this.current = 1 - this.current;
    const h = this.uniforms;
    h.history.value = next.texture;
    h.historyOn.value = true;
    camera.updateMatrixWorld();
    h.historyViewProjection.value.multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse);
    h.historyView.value.copy(camera.matrixWorldInverse);
    this.integrated = frame;
  }

  // The history's texels as [depth, normal (oct, packed), irradiance rg, irradiance b + weight] words, rows bottom-up.
  read(renderer) {
    const target = this.targets[this.current];
    const out = new Uint32Array(target.width * target.height * 4);
    renderer.readRenderTargetPixels(target, 0, 0, target.width, target.height, out);
    return { width: target.width, height: target.height, data: out };
  }

  dispose() {
    this.targets.forEach((t) => t.dispose());
    this.materials.forEach((m) => m.dispose());
  }
}
