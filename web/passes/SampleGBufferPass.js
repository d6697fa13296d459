// Sample G-buffer pass: rasterizes world normal and view depth from a sample's camera at the
// sample's resolution, so pixel (i, j) is the server's ray (i, H - 1 - j) (WebGL rows run up).
import * as THREE from 'three';
import { shaderSource } from '../shaders.js';
import { floatTarget } from './targets.js';

export class SampleGBufferPass {
  static shaders = ['sample_gbuffer.vert.glsl', 'sample_gbuffer.frag.glsl'];

  constructor(shaders, slots = 2) {
    const [vertex, fragment] = SampleGBufferPass.shaders;
    this.material = new THREE.ShaderMaterial({
      glslVersion: THREE.GLSL3,
      vertexShader: shaderSource(shaders, vertex, SampleGBufferPass),
      fragmentShader: shaderSource(shaders, fragment, SampleGBufferPass),
      side: THREE.DoubleSide, // Mitsuba's rays hit both sides of a surface
    });
    this.targets = Array.from({ length: slots }, () => floatTarget(1, 1, { depthBuffer: true }));
    this.clear = new THREE.Color(0, 0, 0);
  }

  setSize(slot, width, height) {
    this.targets[slot].setSize(width, height);
  }

  render(renderer, slot, scene, camera, width, height) {
    this.setSize(slot, width, height);
    const previous = { override: scene.overrideMaterial, background: scene.background, alpha: renderer.getClearAlpha() };
    const clearColor = renderer.getClearColor(new THREE.Color());
    scene.overrideMaterial = this.material;
    scene.background = null;
    renderer.setClearColor(this.clear, 0);
    renderer.setRenderTarget(this.targets[slot]);
    renderer.clear();
    renderer.render(scene, camera);
    renderer.setRenderTarget(null);
    renderer.setClearColor(clearColor, previous.alpha);
    scene.overrideMaterial = previous.override;
    scene.background = previous.background;
    return this.targets[slot].texture;
  }

  dispose() {
    this.targets.forEach((t) => t.dispose());
    this.material.dispose();
  }
}
