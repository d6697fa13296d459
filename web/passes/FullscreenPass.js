// Base of the full-screen passes (as three.js examples/jsm/postprocessing's Pass + FullScreenQuad):
// one RawShaderMaterial, the shared full-screen vertex shader and a fragment shader of the
// subclass's own, named in `static fragmentShader`. `static shaders` is what a pass needs loaded
// (web/pipeline.js collects it from every pass); a pass with targets of its own sizes them in
// setSize and frees them in dispose.
import * as THREE from 'three';
import { FullScreenQuad } from 'three/addons/postprocessing/Pass.js';
import { shaderSource } from '../shaders.js';

export const FULLSCREEN_VERTEX = 'fullscreen.vert.glsl';

export class FullscreenPass {
  static fragmentShader = null;

  static get shaders() {
    return [FULLSCREEN_VERTEX, this.fragmentShader];
  }

  constructor(shaders, uniforms) {
    const pass = this.constructor;
    this.material = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: shaderSource(shaders, FULLSCREEN_VERTEX, pass),
      fragmentShader: shaderSource(shaders, pass.fragmentShader, pass),
      uniforms,
      depthTest: false,
      depthWrite: false,
    });
    this.quad = new FullScreenQuad(this.material);
  }

  get uniforms() {
    return this.material.uniforms;
  }

  // Draws the quad into target (null: the canvas); the target stays bound.
  draw(renderer, target) {
    renderer.setRenderTarget(target);
    this.quad.render(renderer);
  }

  dispose() {
    this.material.dispose();
    this.quad.dispose();
  }
}
