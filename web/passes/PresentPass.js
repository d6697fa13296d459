// Present pass: resolved forward-pass colour -> canvas, through the display transform the
// server's radiance.png uses, or a diagnostic view.
import * as THREE from 'three';
import { FullScreenQuad } from 'three/addons/postprocessing/Pass.js';

export const VIEW = { final: 0, albedo: 1, filter: 2, error: 3 };

export class PresentPass {
  constructor(shaders, display) {
    this.material = new THREE.RawShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: shaders['fullscreen.vert.glsl'],
      fragmentShader: shaders['present.frag.glsl'],
      uniforms: {
        colour: { value: null },
        reference: { value: null },
        background: { value: new THREE.Vector3() },
        exposure: { value: display.exposure },
        viewMode: { value: VIEW.final },
        errorGain: { value: 4 },
      },
      depthTest: false,
      depthWrite: false,
    });
    this.quad = new FullScreenQuad(this.material);
    this.exposure = display.exposure;
  }

  setSize() {} // draws to whatever target it is given, at its size

  // gain scales the exposure: 0.5 shows irradiance as a 50 % grey surface would reflect it
  render(renderer, colourTexture, { viewMode = VIEW.final, background = [0, 0, 0], reference = null, target = null, gain = 1 } = {}) {
    const u = this.material.uniforms;
    u.exposure.value = this.exposure * gain;
    u.colour.value = colourTexture;
    u.viewMode.value = viewMode;
    u.background.value.fromArray(background);
    u.reference.value = reference;
    renderer.setRenderTarget(target);
    this.quad.render(renderer);
  }

  dispose() {
    this.material.dispose();
    this.quad.dispose();
  }
}
