// Passes on the live video frame itself: reading the sequence code it carries, and showing it as
// is (pixel-streaming mode).
import * as THREE from 'three';
import { FullScreenQuad } from 'three/addons/postprocessing/Pass.js';

export class CodeReadPass {
  constructor(shaders, stream) {
    this.bits = stream.code_bits;
    this.material = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: shaders['fullscreen.vert.glsl'],
      fragmentShader: shaders['code.frag.glsl'],
      uniforms: { frame: { value: null }, codeRows: { value: stream.code_rows }, codeBits: { value: stream.code_bits } },
      depthTest: false,
      depthWrite: false,
    });
    this.quad = new FullScreenQuad(this.material);
    this.target = new THREE.WebGLRenderTarget(this.bits, 1, { depthBuffer: false });
    this.pixels = new Uint8Array(this.bits * 4);
  }

  setSize() {}

  read(renderer, texture) {
    this.material.uniforms.frame.value = texture;
    renderer.setRenderTarget(this.target);
    this.quad.render(renderer);
    renderer.setRenderTarget(null);
    renderer.readRenderTargetPixels(this.target, 0, 0, this.bits, 1, this.pixels);
    let value = 0;
    for (let i = 0; i < this.bits; i++) value = value * 2 + (this.pixels[4 * i] > 127 ? 1 : 0);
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
