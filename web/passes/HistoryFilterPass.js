// History filter pass: the display history's hits, joint bilateral filtered over one pixel's
// neighbours (history_filter.frag.glsl), into a target of its own at the history's camera; the
// SR pass reads this one, the next update the raw history (HistoryPass). NumPy twin:
// srssis.twin.history.spatial.
import * as THREE from 'three';
import { FullscreenPass } from './FullscreenPass.js';

export class HistoryFilterPass extends FullscreenPass {
  static fragmentShader = 'history_filter.frag.glsl';

  // shared: HistoryPass's uniforms it reads (size, tolerances, luminance); settings: "history"
  constructor(shaders, shared, settings) {
    super(shaders, {
      history: { value: null }, // the raw history: not the SR pass's object, which is this pass's output
      historySize: shared.historySize,
      historyDepthTolerance: shared.historyDepthTolerance,
      historyNormalCos: shared.historyNormalCos,
      historyLuminance: shared.historyLuminance,
      spatialSigma: { value: settings.spatial_sigma_px },
      spatialRange: { value: settings.spatial_range },
    });
    this.target = null;
  }

  setSize(width, height, renderer = null) {
    if (this.target && this.target.width === width && this.target.height === height) return;
    this.target?.dispose();
    this.target = new THREE.WebGLRenderTarget(width, height, {
      type: THREE.UnsignedIntType, format: THREE.RGBAIntegerFormat, internalFormat: 'RGBA32UI',
      minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter, generateMipmaps: false, depthBuffer: false,
    });
    if (renderer) renderer.initRenderTarget(this.target);
  }

  get texture() {
    return this.target.texture;
  }

  // raw: the history target just written
  filter(renderer, raw) {
    this.uniforms.history.value = raw.texture;
    this.draw(renderer, this.target);
    renderer.setRenderTarget(null);
  }

  dispose() {
    this.target?.dispose();
    super.dispose();
  }
}
