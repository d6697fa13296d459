// The sample store: sample frames (encoded irradiance + metadata) come in from a source
// (web/sources/), the two latest are kept decoded with their G-buffers, ready for the
// super-resolution pass.
import * as THREE from 'three';
import { cameraFromState } from './camera.js';

export async function textureFromEncoded(encoded) {
  const blob = await (await fetch(encoded)).blob();
  // Raw bytes: no colour-space conversion, no premultiplication, rows as stored (top first).
  const bitmap = await createImageBitmap(blob, { colorSpaceConversion: 'none', premultiplyAlpha: 'none', imageOrientation: 'none' });
  const texture = new THREE.Texture(bitmap);
  texture.flipY = false;
  texture.colorSpace = THREE.NoColorSpace;
  texture.minFilter = THREE.NearestFilter;
  texture.magFilter = THREE.NearestFilter;
  texture.generateMipmaps = false;
  texture.needsUpdate = true;
  return texture;
}

export class SampleStore {
  // onClear: called when the store is emptied (what was built from its samples goes too)
  constructor(decodePass, gbufferPass, onClear = () => {}) {
    this.decodePass = decodePass;
    this.gbufferPass = gbufferPass;
    this.onClear = onClear;
    this.frames = []; // [older, newer]
    this.received = 0;
  }

  // sample: {meta, encoded, mean_irradiance}; becomes the newer frame, the newer one the older.
  async push(renderer, scene, sample) {
    const texture = await textureFromEncoded(sample.encoded);
    const frame = this.pushTexture(renderer, scene, texture, sample.meta);
    texture.dispose();
    return frame;
  }

  // An encoded sample already in a texture (a PNG, or a live video frame with the image at its top-left).
  pushTexture(renderer, scene, texture, meta) {
    const slot = this.frames.length ? 1 - this.frames[this.frames.length - 1].slot : 0;
    const camera = cameraFromState(meta.camera, meta.width, meta.height);
    const irradiance = this.decodePass.render(renderer, slot, texture, meta);
    const gbuffer = this.gbufferPass.render(renderer, slot, scene, camera, meta.width, meta.height);
    const now = performance.now();
    const interval = this.newer ? now - this.newer.arrival : null;
    const frame = { slot, meta, camera, irradiance, gbuffer, meanIrradiance: meta.mean_irradiance || [0, 0, 0], arrival: now, interval };
    this.frames = [...this.frames.filter((f) => f.slot !== slot), frame].slice(-2);
    this.received += 1;
    return frame;
  }

  get newer() {
    return this.frames[this.frames.length - 1] || null;
  }

  get older() {
    return this.frames.length > 1 ? this.frames[0] : null;
  }

  clear() {
    this.frames = [];
    this.onClear();
  }
}
