// Sample pack pass: a sample's decoded irradiance and its G-buffer -> one RGBA32UI texel each
// (sample_pack.frag.glsl), in the layer of its slot of one 2D array texture that holds both
// samples: the SR pass's filter taps fetch once, from one sampler, the sample chosen by index. The
// array is as large as the larger sample; a smaller one's size is the SR pass's sampleSize.
import * as THREE from 'three';
import { FullscreenPass } from './FullscreenPass.js';

export class SamplePackPass extends FullscreenPass {
  static fragmentShader = 'sample_pack.frag.glsl';

  constructor(shaders, slots = 2) {
    super(shaders, { irradiance: { value: null }, gbuffer: { value: null }, size: { value: new THREE.Vector2(1, 1) } });
    this.slots = slots;
    this.target = this.makeTarget(1, 1);
  }

  makeTarget(width, height) {
    return new THREE.WebGLArrayRenderTarget(width, height, this.slots, {
      type: THREE.UnsignedIntType, format: THREE.RGBAIntegerFormat, internalFormat: 'RGBA32UI',
      minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter, generateMipmaps: false, depthBuffer: false,
    });
  }

  get texture() {
    return this.target.texture;
  }

  // frames: the store's [{slot, meta, irradiance, gbuffer}]; packs `slot`'s (all of them when the
  // array had to grow or shrink to the largest sample).
  pack(renderer, frames, slot) {
    const width = Math.max(...frames.map((f) => f.meta.width));
    const height = Math.max(...frames.map((f) => f.meta.height));
    const resized = this.target.width !== width || this.target.height !== height;
    if (resized) {
      this.target.dispose();
      this.target = this.makeTarget(width, height);
    }
    for (const f of frames) {
      if (!resized && f.slot !== slot) continue;
      const u = this.uniforms;
      u.irradiance.value = f.irradiance;
      u.gbuffer.value = f.gbuffer;
      u.size.value.set(f.meta.width, f.meta.height);
      renderer.setRenderTarget(this.target, f.slot);
      this.quad.render(renderer);
    }
    renderer.setRenderTarget(null);
    return resized;
  }

  dispose() {
    this.target.dispose();
    super.dispose();
  }
}
