// Super-resolution forward pass: the scene rasterized at display resolution with MSAA, every
// fragment lit by the joint bilateral filter of the two latest samples' irradiance. The scene
// keeps its own materials: the pass puts its ShaderMaterials on the meshes for its own render only.
import * as THREE from 'three';
import { shaderSource } from '../shaders.js';
import { readTargetFloats } from '../readback.js';
import { floatTarget } from './targets.js';

// uv: (u, v, material index, 1); uv_derivatives: (dFdx(uv), dFdy(uv)), for the twin of the albedo's taps
export const OUTPUT = { colour: 0, position: 1, normal: 2, albedo: 3, emissive: 4, irradiance: 5, filter: 6, uv: 7, uv_derivatives: 8 };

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
  no_weight_epsilon: 'noWeightEpsilon',
  texture_taps: 'textureTaps',
  texture_texels_per_tap: 'textureTexelsPerTap',
  texture_lod_bias: 'textureLodBias',
};

function sampleUniforms() {
  const u = { meanIrradiance: { value: new THREE.Vector3() }, magnification: { value: 2 }, alpha: { value: 1 }, outputMode: { value: 0 } };
  for (const k of [0, 1]) {
    u[`hasSample${k}`] = { value: false };
    u[`irradiance${k}`] = { value: null };
    u[`gbuffer${k}`] = { value: null };
    u[`sampleViewProjection${k}`] = { value: new THREE.Matrix4() };
    u[`sampleView${k}`] = { value: new THREE.Matrix4() };
    u[`samplePosition${k}`] = { value: new THREE.Vector3() };
  }
  for (const name of Object.values(PARAM_UNIFORMS)) u[name] = { value: 0 };
  return u;
}

export class SuperResolutionPass {
  static shaders = ['superres.vert.glsl', 'superres.frag.glsl'];

  constructor(scene, shaders) {
    this.scene = scene;
    [this.vertexShader, this.fragmentShader] = SuperResolutionPass.shaders.map((n) => shaderSource(shaders, n, SuperResolutionPass));
    this.uniforms = sampleUniforms();
    this.materials = new Map(); // glTF material -> its ShaderMaterial
    // {mesh, material: its ShaderMaterial, own: the mesh's material, kept while render() runs}
    this.meshes = [];
    scene.traverse((object) => object.isMesh && this.meshes.push({ mesh: object, material: this.materialFor(object.material), own: null }));
    this.target = null;
    this.readTarget = null;
    this.setSize(1, 1, 4);
  }

  // One ShaderMaterial per glTF material; the sample uniforms are the same objects in all of them.
  materialFor(source) {
    if (!this.materials.has(source)) {
      const emissive = (source.emissive || new THREE.Color(0, 0, 0)).clone().multiplyScalar(source.emissiveIntensity ?? 1);
      this.materials.set(source, new THREE.ShaderMaterial({
        glslVersion: THREE.GLSL3,
        vertexShader: this.vertexShader,
        fragmentShader: this.fragmentShader,
        side: source.side,
        uniforms: {
          ...this.uniforms,
          materialIndex: { value: this.materials.size }, // its place in this.materials (OUTPUT.uv)
          baseColor: { value: (source.color || new THREE.Color(1, 1, 1)).clone() },
          hasMap: { value: !!source.map },
          map: { value: source.map || null },
          emissiveColor: { value: emissive },
          hasEmissiveMap: { value: !!source.emissiveMap },
          emissiveMap: { value: source.emissiveMap || null },
        },
      }));
    }
    return this.materials.get(source);
  }

  setParams(params) {
    for (const [key, name] of Object.entries(PARAM_UNIFORMS)) {
      if (key in params) this.uniforms[name].value = params[key];
    }
  }

  setMagnification(scale) {
    this.uniforms.magnification.value = scale;
  }

  setAlpha(alpha) {
    this.uniforms.alpha.value = alpha;
  }

  // samples: [older, newer], either may be null; each {irradiance, gbuffer, camera, meanIrradiance}
  setSamples(older, newer) {
    [older, newer].forEach((s, k) => {
      this.uniforms[`hasSample${k}`].value = !!s;
      if (!s) return;
      this.uniforms[`irradiance${k}`].value = s.irradiance;
      this.uniforms[`gbuffer${k}`].value = s.gbuffer;
      this.uniforms[`sampleViewProjection${k}`].value.multiplyMatrices(s.camera.projectionMatrix, s.camera.matrixWorldInverse);
      this.uniforms[`sampleView${k}`].value.copy(s.camera.matrixWorldInverse);
      this.uniforms[`samplePosition${k}`].value.setFromMatrixPosition(s.camera.matrixWorld);
    });
    const mean = (newer || older)?.meanIrradiance || [0, 0, 0];
    this.uniforms.meanIrradiance.value.fromArray(mean);
  }

  setSize(width, height, msaaSamples) {
    if (this.target && this.target.width === width && this.target.height === height && this.target.samples === msaaSamples) return;
    this.target?.dispose();
    this.readTarget?.dispose();
    // Half floats: MSAA needs a renderable multisample format; 11 bits of mantissa are far below
    // one display step after tone mapping.
    this.target = new THREE.WebGLRenderTarget(width, height, {
      type: THREE.HalfFloatType, samples: msaaSamples, depthBuffer: true, minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter,
    });
    this.readTarget = floatTarget(width, height, { depthBuffer: true });
  }

  render(renderer, camera, outputMode = OUTPUT.colour, target = this.target) {
    this.uniforms.outputMode.value = outputMode;
    const background = this.scene.background;
    this.scene.background = null;
    renderer.setRenderTarget(target);
    renderer.setClearColor(0x000000, 0);
    renderer.clear();
    for (const m of this.meshes) {
      m.own = m.mesh.material;
      m.mesh.material = m.material;
    }
    try {
      renderer.render(this.scene, camera);
    } finally {
      for (const m of this.meshes) m.mesh.material = m.own;
    }
    renderer.setRenderTarget(null);
    this.scene.background = background;
    return target.texture;
  }

  // A float readout of one output at pixel centres (no MSAA), rows bottom-up.
  read(renderer, camera, outputMode) {
    this.render(renderer, camera, outputMode, this.readTarget);
    return readTargetFloats(renderer, this.readTarget);
  }

  dispose() {
    this.materials.forEach((m) => m.dispose());
    this.target?.dispose();
    this.readTarget?.dispose();
  }
}
