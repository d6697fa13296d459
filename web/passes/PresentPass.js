// Present pass: resolved forward-pass colour -> canvas, through the display transform the
// server's radiance.png uses, or a diagnostic view. Draws to whatever target it is given, at its
// size (so it has no setSize).
import * as THREE from 'three';
import { FullscreenPass } from './FullscreenPass.js';

export const VIEW = { final: 0, albedo: 1, filter: 2, error: 3 };

export class PresentPass extends FullscreenPass {
  static fragmentShader = 'present.frag.glsl';

  constructor(shaders, display) {
    super(shaders, {
      colour: { value: null },
      reference: { value: null },
      background: { value: new THREE.Vector3() },
      exposure: { value: display.exposure },
      viewMode: { value: VIEW.final },
      errorGain: { value: 4 },
    });
    this.exposure = display.exposure;
  }

  // gain scales the exposure: 0.5 shows irradiance as a 50 % grey surface would reflect it
  render(renderer, colourTexture, { viewMode = VIEW.final, background = [0, 0, 0], reference = null, target = null, gain = 1 } = {}) {
    const u = this.uniforms;
    u.exposure.value = this.exposure * gain;
    u.colour.value = colourTexture;
    u.viewMode.value = viewMode;
    u.background.value.fromArray(background);
    u.reference.value = reference;
    this.draw(renderer, target);
  }
}
