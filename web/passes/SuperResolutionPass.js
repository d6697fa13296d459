// Super-resolution forward pass: the scene rasterized at display resolution with MSAA, every
// visible fragment lit by the joint bilateral filter of the two latest samples' irradiance. The pass
// draws a scene of its own: the glTF scene's static meshes merged, one per material (merge.js),
// each with its ShaderMaterial. Optionally (`prepass`, off by default) a depth pre-pass first (a
// trivial fragment shader), then the SR shader with depth test <=, so that only the front-most
// surface is shaded (the same image: the same vertex shader, its gl_Position invariant). Measured
// in SwiftShader (Table 3) it costs more than the overdraw it saves in every bench scene: there the
// raster, not the shading of hidden fragments, dominates what a second pass adds.
// `centres` (shared/constants.json superres.centres): with MSAA, the scene is shaded once per pixel
// at its centre into a target without MSAA (colour, surface, irradiance), then drawn into the MSAA
// target by programs of the same shader with COMPOSE and none of the SR maths: a fragment takes its
// own centre's colour where that centre saw its surface, else its own material lit by a
// neighbouring centre's irradiance (centres.glsl).
import * as THREE from 'three';
import { shaderSource } from '../shaders.js';
import { readTargetFloats } from '../readback.js';
import { floatTarget } from './targets.js';
import { mergedMeshes } from './merge.js';

// uv: (u, v, material index, 1); uv_derivatives: (dFdx(uv), dFdy(uv)), for the twin of the albedo's taps
// centre: (the chosen centre's offset in pixels, how: centres.glsl CENTRE_*), COMPOSE programs only;
// inverse_depth: (1 / view depth, its dFdx, dFdy)
export const OUTPUT = { colour: 0, position: 1, normal: 2, albedo: 3, emissive: 4, irradiance: 5, filter: 6, uv: 7, uv_derivatives: 8, centre: 9, inverse_depth: 10, sun: 11 };

const PARAM_UNIFORMS = {
  sigma: 'sigma',
  normal_power: 'normalPower',
  normal_floor: 'normalFloor',
  depth_base: 'depthBase',
  depth_slope: 'depthSlope',
  outer: 'outerEnabled',
  outer_distance_px: 'outerDistancePx',
  outer_weight: 'outerWeight',
  interpolate: 'interpolate',
  conditional: 'conditional',
  ring_bound_margin: 'ringBoundMargin',
  no_weight_epsilon: 'noWeightEpsilon',
  texture_taps: 'textureTaps',
  texture_texels_per_tap: 'textureTexelsPerTap',
  texture_lod_bias: 'textureLodBias',
  centre_depth_tolerance: 'centreDepthTolerance',
  centre_slope_tolerance: 'centreSlopeTolerance',
  centre_uv_tolerance: 'centreUvTolerance',
  centre_normal_cos: 'centreNormalCos',
};

// The samples' uniforms, index 0 the newer, 1 the older (superres.frag.glsl).
function sampleUniforms() {
  const u = { meanIrradiance: { value: new THREE.Vector3() }, magnification: { value: 2 }, alpha: { value: 1 }, outputMode: { value: 0 } };
  Object.assign(u, {
    samples: { value: null }, sampleCount: { value: 0 }, sampleLayer: { value: [0, 0] }, sampleSize: { value: [1, 1, 1, 1] },
    sampleViewProjection: { value: [new THREE.Matrix4(), new THREE.Matrix4()] }, sampleView: { value: [new THREE.Matrix4(), new THREE.Matrix4()] },
    samplePosition: { value: [new THREE.Vector3(), new THREE.Vector3()] },
  });
  for (const name of Object.values(PARAM_UNIFORMS)) u[name] = { value: 0 };
  u.ringOffsets = { value: new Array(32).fill(0) };
  Object.assign(u, { centreColour: { value: null }, centreSurface: { value: null }, centreIrradiance: { value: null } });
  return u;
}

// normal_power as squarings (2^k, k <= 6: the shader's NORMAL_SQUARINGS), or -1 (pow)
function squarings(power) {
  const k = Math.log2(power);
  return power >= 1 && Number.isInteger(k) && k <= 6 ? k : -1;
}

// The outer ring's offsets (twin: outer_offsets): diamonds at Manhattan distance R and R / 2 texels,
// R = outer_distance_px / magnification, rounded half to even as the twin's round, at least 4.
function ringOffsets(distancePx, magnification, out) {
  const x = distancePx / magnification;
  const rounded = Math.abs(x % 1) === 0.5 ? 2 * Math.round(x / 2) : Math.round(x);
  const reach = Math.max(4, rounded);
  let k = 0;
  for (const r of [reach, Math.floor(reach / 2)]) {
    const h = Math.max(1, Math.floor(r / 2));
    for (const v of [r, 0, -r, 0, 0, r, 0, -r, h, r - h, -h, r - h, h, h - r, -h, h - r]) out[k++] = v;
  }
  return out;
}

export class SuperResolutionPass {
  static shaders = ['superres.vert.glsl', 'superres.frag.glsl', 'depth.frag.glsl'];

  // sharedUniforms: HistoryPass's and SunShadowPass's, shared by every material (history.glsl, sun.glsl)
  constructor(scene, shaders, sharedUniforms = {}) {
    [this.vertexShader, this.fragmentShader, this.depthShader] = SuperResolutionPass.shaders.map((n) => shaderSource(shaders, n, SuperResolutionPass));
    this.uniforms = { ...sampleUniforms(), ...sharedUniforms };
    this.prepass = false;
    this.centres = false;
    this.materials = new Map(); // glTF material -> its ShaderMaterial
    this.composeMaterials = new Map(); // glTF material -> its ShaderMaterial with COMPOSE (centres)
    this.depthMaterials = new Map(); // side -> the pre-pass's material
    this.view = new THREE.Scene(); // the SR shader's meshes
    this.depthView = new THREE.Scene(); // the same geometry, the pre-pass's materials
    this.composeView = new THREE.Scene(); // the same geometry, the COMPOSE materials
    this.geometries = [];
    for (const { geometry, source, matrix, merged } of mergedMeshes(scene)) {
      if (merged) this.geometries.push(geometry);
      const material = this.materialFor(source);
      const views = [[this.view, material], [this.depthView, this.depthMaterialFor(material.side)], [this.composeView, this.materialFor(source, true)]];
      views.forEach(([view, m]) => {
        const mesh = new THREE.Mesh(geometry, m);
        mesh.matrixAutoUpdate = false;
        mesh.matrix.copy(matrix);
        mesh.frustumCulled = !merged; // a merged mesh spans the scene
        view.add(mesh);
      });
    }
    [this.view, this.depthView, this.composeView].forEach((v) => v.updateMatrixWorld(true));
    this.target = null;
    this.centreTargets = new Map(); // an MSAA target -> the target its centres are shaded into
    this.readTarget = null;
    this.setSize(1, 1, 4);
  }

  depthMaterialFor(side) {
    if (!this.depthMaterials.has(side)) {
      this.depthMaterials.set(side, new THREE.ShaderMaterial({
        glslVersion: THREE.GLSL3, vertexShader: this.vertexShader, fragmentShader: this.depthShader, side, colorWrite: false,
      }));
    }
    return this.depthMaterials.get(side);
  }

  // One ShaderMaterial per glTF material (and one with COMPOSE); the sample uniforms are the same
  // objects in all of them.
  materialFor(source, compose = false) {
    const materials = compose ? this.composeMaterials : this.materials;
    if (!materials.has(source)) {
      const emissive = (source.emissive || new THREE.Color(0, 0, 0)).clone().multiplyScalar(source.emissiveIntensity ?? 1);
      materials.set(source, new THREE.ShaderMaterial({
        glslVersion: THREE.GLSL3,
        vertexShader: this.vertexShader,
        fragmentShader: this.fragmentShader,
        side: source.side,
        defines: { // a program per kind: no masked texture code
          HAS_MAP: source.map ? 1 : 0, HAS_EMISSIVE_MAP: source.emissiveMap ? 1 : 0, NORMAL_SQUARINGS: squarings(this.uniforms.normalPower.value), COMPOSE: compose ? 1 : 0,
        },
        depthWrite: compose || !this.prepass, // the pre-pass wrote the depth; depth test <= keeps its surfaces
        uniforms: {
          ...this.uniforms,
          materialIndex: { value: materials.size }, // its place in this.materials (OUTPUT.uv)
          baseColor: { value: (source.color || new THREE.Color(1, 1, 1)).clone() },
          hasMap: { value: !!source.map }, // (for readers of the materials: the shader has HAS_MAP)
          map: { value: source.map || null },
          emissiveColor: { value: emissive },
          hasEmissiveMap: { value: !!source.emissiveMap },
          emissiveMap: { value: source.emissiveMap || null },
        },
      }));
    }
    return materials.get(source);
  }

  // The filter constants (PARAM_UNIFORMS' keys), `prepass` (true: a depth pre-pass first) and
  // `centres` (true: with MSAA, shade the pixel centres first, then resolve MSAA from them).
  setParams(params) {
    for (const [key, name] of Object.entries(PARAM_UNIFORMS)) {
      if (key in params) this.uniforms[name].value = params[key];
    }
    if ('prepass' in params) this.setPrepass(!!params.prepass);
    if ('centres' in params) this.centres = !!params.centres;
    this.updateDerived();
  }

  // What the shader takes precomputed: the ring's offsets (uniforms), the normal power's squarings
  // (a define: a new program when it changes).
  updateDerived() {
    const u = this.uniforms;
    ringOffsets(u.outerDistancePx.value, u.magnification.value, u.ringOffsets.value);
    const sq = squarings(u.normalPower.value);
    [...this.materials.values(), ...this.composeMaterials.values()].forEach((m) => {
      if (m.defines.NORMAL_SQUARINGS === sq) return;
      m.defines.NORMAL_SQUARINGS = sq;
      m.needsUpdate = true;
    });
  }

  setPrepass(on) {
    if (on === this.prepass) return;
    this.prepass = on;
    this.materials.forEach((m) => { m.depthWrite = !on; }); // render state: no new program
  }

  setMagnification(scale) {
    this.uniforms.magnification.value = scale;
    this.updateDerived();
  }

  setAlpha(alpha) {
    this.uniforms.alpha.value = alpha;
  }

  // samples: [older, newer], either may be null; each {slot, irradiance, gbuffer, camera, meta,
  // meanIrradiance}; packed: the SamplePackPass's array texture (a layer per slot)
  setSamples(older, newer, packed) {
    const u = this.uniforms;
    const frames = [newer, older].filter(Boolean);
    u.samples.value = packed;
    u.sampleCount.value = frames.length;
    frames.forEach((s, k) => {
      u.sampleLayer.value[k] = s.slot;
      u.sampleSize.value[2 * k] = s.meta.width;
      u.sampleSize.value[2 * k + 1] = s.meta.height;
      u.sampleViewProjection.value[k].multiplyMatrices(s.camera.projectionMatrix, s.camera.matrixWorldInverse);
      u.sampleView.value[k].copy(s.camera.matrixWorldInverse);
      u.samplePosition.value[k].setFromMatrixPosition(s.camera.matrixWorld);
    });
    u.meanIrradiance.value.fromArray(frames[0]?.meanIrradiance || [0, 0, 0]);
  }

  setSize(width, height, msaaSamples) {
    if (this.target && this.target.width === width && this.target.height === height && this.target.samples === msaaSamples) return;
    this.target?.dispose();
    this.readTarget?.dispose();
    this.centreTargets.forEach((t) => t.dispose());
    this.centreTargets.clear();
    this.target = this.forwardTarget(width, height, msaaSamples);
    this.readTarget = floatTarget(width, height, { depthBuffer: true });
    this.scaled?.dispose();
    this.scaled = null; // the target of the last lower render scale (resolution while moving)
  }

  // Half floats: MSAA needs a renderable multisample format; 11 bits of mantissa are far below one
  // display step after tone mapping.
  forwardTarget(width, height, samples) {
    return new THREE.WebGLRenderTarget(width, height, {
      type: THREE.HalfFloatType, samples, depthBuffer: true, minFilter: THREE.LinearFilter, magFilter: THREE.LinearFilter,
    });
  }

  // The target for a frame at `scale` of the display's pixels per axis (web/motion-resolution.js):
  // the display-sized one at 1, else one of its own size (kept while the scale stays), so that its
  // clear costs what its pixels do, and without MSAA (the canvas takes its size, CSS stretches it).
  targetAt(scale) {
    const { width, height } = this.target;
    const w = Math.max(1, Math.round(width * scale)), h = Math.max(1, Math.round(height * scale));
    if (w >= width && h >= height) return this.target;
    if (this.scaled?.width !== w || this.scaled?.height !== h) {
      this.scaled?.dispose(); // no centre target: without MSAA, render() shades it directly
      this.scaled = this.forwardTarget(w, h, 0);
    }
    return this.scaled;
  }

  // The target, without MSAA, that an MSAA target's centres are shaded into: their colour and
  // irradiance in half floats as the forward target's, their surface (outSurface) in floats.
  centreTargetFor(target) {
    if (!this.centreTargets.has(target)) {
      const centre = new THREE.WebGLRenderTarget(target.width, target.height, {
        type: THREE.HalfFloatType, count: 3, depthBuffer: true, minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter, generateMipmaps: false,
      });
      centre.textures[1].type = THREE.FloatType;
      this.centreTargets.set(target, centre);
    }
    return this.centreTargets.get(target);
  }

  render(renderer, camera, outputMode = OUTPUT.colour, target = this.target) {
    if (!this.centres || !target.samples) return this.draw(renderer, camera, outputMode, target, this.view);
    return this.compose(renderer, camera, camera, outputMode, target);
  }

  // The centres shaded from centreCamera, then the COMPOSE programs from camera into target.
  compose(renderer, camera, centreCamera, outputMode, target) {
    const centre = this.centreTargetFor(target);
    this.draw(renderer, centreCamera, outputMode, centre, this.view);
    [this.uniforms.centreColour.value, this.uniforms.centreSurface.value, this.uniforms.centreIrradiance.value] = centre.textures;
    return this.draw(renderer, camera, outputMode, target, this.composeView);
  }

  draw(renderer, camera, outputMode, target, view) {
    this.uniforms.outputMode.value = outputMode;
    renderer.setRenderTarget(target);
    renderer.setClearColor(0x000000, 0);
    renderer.clear();
    if (this.prepass && view === this.view) renderer.render(this.depthView, camera);
    renderer.render(view, camera);
    renderer.setRenderTarget(null);
    return target.texture;
  }

  // A float readout of one output at pixel centres (no MSAA), rows bottom-up.
  read(renderer, camera, outputMode) {
    this.render(renderer, camera, outputMode, this.readTarget);
    return readTargetFloats(renderer, this.readTarget);
  }

  // The COMPOSE programs' output at pixel centres (no MSAA), over centres shaded from centreCamera:
  // from a camera offset by a fraction of a pixel, every fragment lies off its centre.
  readComposed(renderer, camera, centreCamera, outputMode) {
    this.compose(renderer, camera, centreCamera, outputMode, this.readTarget);
    return readTargetFloats(renderer, this.readTarget);
  }

  dispose() {
    [...this.materials.values(), ...this.composeMaterials.values()].forEach((m) => m.dispose());
    this.centreTargets.forEach((t) => t.dispose());
    this.depthMaterials.forEach((m) => m.dispose());
    this.geometries.forEach((g) => g.dispose());
    this.target?.dispose();
    this.readTarget?.dispose();
    this.scaled?.dispose();
  }
}
