// Passes on the live video frame itself: reading the sequence code it carries, and showing it as
// is (pixel-streaming mode). Neither has a size of its own.
import * as THREE from 'three';
import { FullscreenPass } from './FullscreenPass.js';

export class CodeReadPass extends FullscreenPass {
  static fragmentShader = 'code.frag.glsl';

  // stream: shared/constants.json "stream"
  constructor(shaders, stream) {
    super(shaders, {
      frame: { value: null }, codeRows: { value: stream.code_rows }, codeBits: { value: stream.code_bits },
      calibrationRows: { value: stream.calibration_rows }, calibrationPatches: { value: stream.calibration.length },
    });
    this.bits = stream.code_bits;
    this.codes = 2 ** stream.code_bits; // distinct codes: sequence numbers are read modulo this
    this.calibration = stream.calibration;
    this.width = this.bits + this.calibration.length;
    this.target = new THREE.WebGLRenderTarget(this.width, 1, { depthBuffer: false });
    this.pixels = new Uint8Array(this.width * 4);
    this.colourError = null; // the largest byte error on the calibration patches of the last frame read
  }

  // The frame's sequence number (modulo `codes`); sets colourError.
  read(renderer, texture) {
    this.uniforms.frame.value = texture;
    this.draw(renderer, this.target);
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
    super.dispose();
  }
}

export class PixelStreamPass extends FullscreenPass {
  static fragmentShader = 'blit.frag.glsl';

  constructor(shaders) {
    super(shaders, { frame: { value: null }, contentSize: { value: new THREE.Vector2(1, 1) } });
  }

  render(renderer, texture, width, height) {
    this.uniforms.frame.value = texture;
    this.uniforms.contentSize.value.set(width, height);
    this.draw(renderer, null);
  }
}
