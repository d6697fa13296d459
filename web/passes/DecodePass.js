// Decode pass: an encoded 8-bit sample (eq. 9) -> float irradiance at the sample's resolution.
// Owns one target per sample slot (the two latest samples).
import * as THREE from 'three';
import { FullScreenQuad } from 'three/addons/postprocessing/Pass.js';
import { floatTarget } from './targets.js';

export class DecodePass {
  constructor(shaders, slots = 2) {
    this.material = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: shaders['fullscreen.vert.glsl'],
      fragmentShader: shaders['decode.frag.glsl'],
      uniforms: { encoded: { value: null }, mapA: { value: 1 }, mapB: { value: 1 }, contentSize: { value: new THREE.Vector2(1, 1) } },
      depthTest: false,
      depthWrite: false,
    });
    this.quad = new FullScreenQuad(this.material);
    this.targets = Array.from({ length: slots }, () => floatTarget(1, 1));
  }

  setSize(slot, width, height) {
    this.targets[slot].setSize(width, height);
  }

  render(renderer, slot, encodedTexture, meta) {
    this.setSize(slot, meta.width, meta.height);
    this.material.uniforms.encoded.value = encodedTexture;
    this.material.uniforms.mapA.value = meta.a;
    this.material.uniforms.mapB.value = meta.b;
    this.material.uniforms.contentSize.value.set(meta.width, meta.height);
    renderer.setRenderTarget(this.targets[slot]);
    this.quad.render(renderer);
    renderer.setRenderTarget(null);
    return this.targets[slot].texture;
  }

  dispose() {
    this.targets.forEach((t) => t.dispose());
    this.material.dispose();
    this.quad.dispose();
  }
}
