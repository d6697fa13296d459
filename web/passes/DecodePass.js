// Decode pass: an encoded 8-bit sample (eq. 9) -> float irradiance at the sample's resolution.
// Owns one target per sample slot (the two latest samples).
import * as THREE from 'three';
import { FullscreenPass } from './FullscreenPass.js';
import { floatTarget } from './targets.js';

export class DecodePass extends FullscreenPass {
  static fragmentShader = 'decode.frag.glsl';

  constructor(shaders, slots = 2) {
    super(shaders, { encoded: { value: null }, mapA: { value: 1 }, mapB: { value: 1 }, contentSize: { value: new THREE.Vector2(1, 1) }, planar: { value: false } });
    this.targets = Array.from({ length: slots }, () => floatTarget(1, 1));
  }

  setSize(slot, width, height) {
    this.targets[slot].setSize(width, height);
  }

  render(renderer, slot, encodedTexture, meta) {
    this.setSize(slot, meta.width, meta.height);
    const u = this.uniforms;
    u.encoded.value = encodedTexture;
    u.mapA.value = meta.a;
    u.mapB.value = meta.b;
    u.contentSize.value.set(meta.width, meta.height);
    u.planar.value = meta.layout === 'planar'; // a live frame's (srssis.stream.layout); a PNG still is rgb
    this.draw(renderer, this.targets[slot]);
    renderer.setRenderTarget(null);
    return this.targets[slot].texture;
  }

  dispose() {
    this.targets.forEach((t) => t.dispose());
    super.dispose();
  }
}
