// Passes on the live video frame itself: reading the sequence code it carries, and showing it as
// is (pixel-streaming mode).
import * as THREE from 'three';
import { FullScreenQuad } from 'three/addons/postprocessing/Pass.js';

export class CodeReadPass {
  constructor(shaders, stream) {
    this.bits = stream.code_bits;
    this.calibration = stream.calibration;
    this.width = this.bits + this.calibration.length;
    this.material = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: shaders['fullscreen.vert.glsl'],
      fragmentShader: shaders['code.frag.glsl'],
      uniforms: {
        frame: { value: null }, codeRows: { value: stream.code_rows }, codeBits: { value: stream.code_bits },
        calibrationRows: { value: stream.calibration_rows }, calibrationPatches: { value: stream.calibration.length },
      },
      depthTest: false,
      depthWrite: false,
    });
    this.quad = new FullScreenQuad(this.material);
    this.target = new THREE.WebGLRenderTarget(this.width, 1, { depthBuffer: false });
    this.pixels = new Uint8Array(this.width * 4);
    this.colourError = null; // the largest byte error on the calibration patches of the last frame read
  }

  setSize() {}

  read(renderer, texture) {
    this.material.uniforms.frame.value = texture;
    renderer.setRenderTarget(this.target);
    this.quad.render(renderer);
    renderer.setRenderTarget(null);
    renderer.readRenderTargetPixels(this.target, 0, 0, this.width, 1, this.pixels);
    let value = 0;
    for (let i = 0; i < this.bits; i++) value = value * 2 + (this.pixels[4 * i] > 127 ? 1 : 0);
    this.colourError = 0;
    this.calibration.forEach((colour, j) => colour.forEach((c, k) => {
      this.colourError = Math.max(this.colourError, Math.abs(this.pixels[4 * (this.bits + j) + k] - c));
    }));
    return value;
  }

  dispose() {
    this.target.dispose();
    this.material.dispose();
    this.quad.dispose();
  }
}

export class PixelStreamPass {
  constructor(shaders) {
    this.material = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: shaders['fullscreen.vert.glsl'],
      fragmentShader: shaders['blit.frag.glsl'],
      uniforms: { frame: { value: null }, contentSize: { value: new THREE.Vector2(1, 1) } },
      depthTest: false,
      depthWrite: false,
    });
    this.quad = new FullScreenQuad(this.material);
  }

  setSize() {}

  render(renderer, texture, width, height) {
    this.material.uniforms.frame.value = texture;
    this.material.uniforms.contentSize.value.set(width, height);
    renderer.setRenderTarget(null);
    this.quad.render(renderer);
  }

  dispose() {
    this.material.dispose();
    this.quad.dispose();
  }
}
