// Render targets the passes share the shape of: exact float texels, no filtering, no colour space.
import * as THREE from 'three';

export function floatTarget(width, height, options = {}) {
  return new THREE.WebGLRenderTarget(width, height, {
    type: THREE.FloatType,
    format: THREE.RGBAFormat,
    minFilter: THREE.NearestFilter,
    magFilter: THREE.NearestFilter,
    generateMipmaps: false,
    depthBuffer: false,
    ...options,
  });
}
