// The client's render pipeline, one for the app (web/app.js) and the bench (web/bench/client-cost.js):
// the passes, the store of the two latest samples, and the final draw.
//   a sample in:   encoded 8-bit texture --DecodePass--> float irradiance (one target per slot)
//                  the scene from the sample's camera --SampleGBufferPass--> normal + view depth
//                  both --SamplePackPass--> one RGBA32UI texel, in the slot's layer of one array
//   the history:   the first whole frame after a sample came, the scene --HistoryPass--> the display-resolution
//                  irradiance history (the newest sample's texels splatted where they land)
//                  --HistoryFilterPass--> its hits filtered over each pixel's neighbours
//   a frame out:   the scene --SuperResolutionPass (MSAA, history mixed in)--> colour --PresentPass--> canvas
//   live video:    CodeReadPass reads each frame's sequence code; PixelStreamPass shows a pixel frame
// A new pass: list its GLSL in `static shaders` (a full-screen one extends FullscreenPass and names
// its `static fragmentShader`), add its class to PASSES and build it in Pipeline's constructor.
import * as THREE from 'three';
import { environmentColour } from './scene.js';
import { SampleStore } from './samples.js';
import { readCanvas, readTargetFloats, toBase64 } from './readback.js';
import { DecodePass } from './passes/DecodePass.js';
import { SampleGBufferPass } from './passes/SampleGBufferPass.js';
import { SamplePackPass } from './passes/SamplePackPass.js';
import { OUTPUT, SuperResolutionPass } from './passes/SuperResolutionPass.js';
import { PresentPass, VIEW } from './passes/PresentPass.js';
import { HistoryPass } from './passes/HistoryPass.js';
import { SunShadowPass } from './passes/SunShadowPass.js';
import { CodeReadPass, PixelStreamPass } from './passes/StreamPasses.js';

export const PASSES = [DecodePass, SampleGBufferPass, SamplePackPass, HistoryPass, SunShadowPass, SuperResolutionPass, PresentPass, CodeReadPass, PixelStreamPass];
export const SHADERS = [...new Set(PASSES.flatMap((pass) => pass.shaders))]; // for loadShaders
const MSAA_SAMPLES = 4; // the forward pass's, when MSAA is on

// view name -> [forward-pass output, present mode, exposure gain]
export const VIEWS = {
  final: [OUTPUT.colour, VIEW.final, 1],
  irradiance: [OUTPUT.irradiance, VIEW.final, 'auto'], // exposed so the mean irradiance shows mid-grey
  albedo: [OUTPUT.albedo, VIEW.albedo, 1],
  filter: [OUTPUT.filter, VIEW.filter, 1],
  error: [OUTPUT.colour, VIEW.error, 1],
};

// The filter constants' defaults (shared/constants.json "superres", comments left out).
export function superresDefaults(constants) {
  return Object.fromEntries(Object.entries(constants.superres).filter(([k]) => !k.startsWith('_')));
}

// A sample's resolution for a canvas of width x height at magnification scale.
export function sampleSize(width, height, scale) {
  return [Math.max(1, Math.ceil(width / scale)), Math.max(1, Math.ceil(height / scale))];
}

export function createRenderer(canvas) {
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.autoClear = false;
  return renderer;
}

// scene: what loadScene gives; shaders: loadShaders(SHADERS); constants: shared/constants.json
export function createPipeline({ renderer, scene, shaders, constants }) {
  return new Pipeline(renderer, scene, shaders, constants);
}

class Pipeline {
  constructor(renderer, loaded, shaders, constants) {
    this.renderer = renderer;
    this.scene = loaded.scene;
    this.background = environmentColour(loaded.info);
    this.decodePass = new DecodePass(shaders);
    this.gbufferPass = new SampleGBufferPass(shaders);
    this.packPass = new SamplePackPass(shaders);
    this.historyPass = new HistoryPass(shaders, constants.history, constants.display.luminance);
    this.sunPass = new SunShadowPass(this.scene, constants.sun);
    this.srPass = new SuperResolutionPass(this.scene, shaders, { ...this.historyPass.uniforms, ...this.sunPass.uniforms });
    this.historyPass.attach(this.srPass.view);
    this.historyPass.setSize(1, 1, renderer);
    this.presentPass = new PresentPass(shaders, constants.display);
    this.luminanceWeights = constants.display.luminance;
    this.codePass = new CodeReadPass(shaders, constants.stream);
    this.pixelPass = new PixelStreamPass(shaders);
    this.samples = new SampleStore(this.decodePass, this.gbufferPass, () => this.historyPass.reset());
    this.framesDrawn = 0; // frames drawn on the canvas (drawFinal, drawPixels): a resting page draws none
    this.srPass.setParams(superresDefaults(constants));
    renderer.initRenderTarget(this.packPass.target); // bound before any sample: three's float stand-in would fail every draw
    this.setSamples();
    // the references average textures over each pixel: trilinear alone blurs or aliases more
    const anisotropy = renderer.capabilities.getMaxAnisotropy();
    this.srPass.materials.forEach((m) => ['map', 'emissiveMap'].forEach((k) => {
      const t = m.uniforms[k].value;
      if (t && t.anisotropy !== anisotropy) { t.anisotropy = anisotropy; t.needsUpdate = true; }
    }));
  }

  // The canvas's size in pixels and the forward pass's MSAA.
  setSize(width, height, msaa) {
    this.renderer.setSize(width, height, false);
    this.srPass.setSize(width, height, msaa ? MSAA_SAMPLES : 0);
    this.historyPass.setSize(width, height, this.renderer);
  }

  // Any of the filter constants, `scale` (the magnification), `alpha` (interpolation), `prepass`
  // (true: the SR pass after a depth pre-pass, only the front-most fragments shaded) and `history`
  // (the display-resolution irradiance history, HistoryPass; off: the paper's two samples alone).
  setOptions(options) {
    this.srPass.setParams(options);
    if ('scale' in options) this.srPass.setMagnification(options.scale);
    if ('alpha' in options) this.srPass.setAlpha(options.alpha);
    if ('history' in options) this.historyPass.setEnabled(!!options.history);
  }

  // A sample message ({meta, encoded, mean_irradiance}) becomes the newer sample.
  async loadSample(sample) {
    return this.packed(await this.samples.push(this.renderer, this.scene, sample));
  }

  // An encoded sample already in a texture (a live video frame, the image at its top-left).
  pushTexture(texture, meta) {
    return this.packed(this.samples.pushTexture(this.renderer, this.scene, texture, meta));
  }

  // A new sample frame packed into its slot's layer (SamplePackPass), the SR pass told.
  packed(frame) {
    this.packPass.pack(this.renderer, this.samples.frames, frame.slot);
    this.setSamples();
    return frame;
  }

  // The SR pass told of the two latest samples; the client's sun on where the newer left it out
  // (and `sun` allows it: the client-cost bench's frame without it).
  setSamples(sun = true) {
    const newer = this.samples.newer;
    this.sunPass.setEnabled(sun && newer?.meta.sun === 'client');
    if (this.sunPass.uniforms.sunOn.value) this.sunPass.render(this.renderer);
    this.srPass.setSamples(this.samples.older, newer, this.packPass.texture);
  }

  // The history takes in the newest sample once, seen from the first camera that draws it.
  updateHistory(camera) {
    const newer = this.samples.newer;
    if (!this.historyPass.enabled || !newer || newer === this.historyPass.integrated) return;
    this.historyPass.update(this.renderer, camera, newer, this.packPass.texture, this.srPass.uniforms.magnification.value);
  }

  // One frame on the canvas from the two latest samples: the forward pass, then present.
  // renderScale < 1: the forward pass draws that share of the pixels per axis, and the canvas's
  // drawing buffer takes that size, which the page's CSS stretches over the same place (resolution
  // while moving, web/motion-resolution.js): a present pass over the whole canvas cost 26-34 ms
  // at 600² here, the display transform or not, as much as a 210² cornell SR pass; such a frame
  // takes no sample into the history, whose update costs a full-resolution pass over the scene and
  // its filter: the first whole frame takes the newest in.
  drawFinal({ camera, view = 'final', alpha = 1, reference = null, renderScale = 1, sun = true }) {
    const [output, present, viewGain] = VIEWS[view] || VIEWS.final;
    const gain = viewGain === 'auto' ? this.autoGain() : viewGain;
    this.srPass.setAlpha(alpha);
    this.setSamples(sun); // the store may have been cleared
    if (renderScale === 1) this.updateHistory(camera);
    const target = this.srPass.targetAt(renderScale);
    const colour = this.srPass.render(this.renderer, camera, output, target);
    const background = output === OUTPUT.colour ? this.background : [0, 0, 0];
    this.fitCanvas(target);
    this.presentPass.render(this.renderer, colour, { viewMode: present, background, reference, gain });
    this.framesDrawn += 1;
  }

  // The canvas's drawing buffer at the size of `target` (the display's: srPass.target).
  fitCanvas({ width, height }) {
    const canvas = this.renderer.domElement; // pixel ratio 1: its size is the drawing buffer's
    if (canvas.width !== width || canvas.height !== height) this.renderer.setSize(width, height, false);
  }

  // A pixel-streaming frame ({texture, meta}) on the canvas as it came.
  drawPixels(frame) {
    this.fitCanvas(this.srPass.target);
    this.pixelPass.render(this.renderer, frame.texture, frame.meta.width, frame.meta.height);
    this.framesDrawn += 1;
  }

  autoGain() {
    const irradiance = this.samples.newer?.meanIrradiance || [1, 1, 1];
    const luminance = irradiance.reduce((sum, c, i) => sum + c * this.luminanceWeights[i], 0);
    return luminance > 0 ? 0.18 / luminance : 1;
  }

  // The final 8-bit image on the canvas, row 0 at the top, at the canvas's size (a frame drawn
  // smaller while moving: that frame's).
  readPixels() {
    const { width, height } = this.renderer.domElement;
    return readCanvas(this.renderer, width, height);
  }

  // A float readout of a forward-pass output (OUTPUT's names) at pixel centres, rows bottom-up.
  readBuffer(camera, name) {
    const { width, height } = this.srPass.readTarget;
    return { width, height, data: toBase64(this.srPass.read(this.renderer, camera, OUTPUT[name])) };
  }

  // The MSAA pass over centre-shaded colours (SuperResolutionPass `centres`), one output read at pixel
  // centres without MSAA: the centres shaded from the camera, the fragments from it moved by `offset`
  // pixels (x right, y up), so that every fragment lies off its centre as an MSAA sample does.
  readComposed(camera, name, [dx, dy] = [0.3, 0.15]) {
    const { width, height } = this.srPass.readTarget;
    const moved = camera.clone();
    moved.setViewOffset(width, height, dx, -dy, width, height); // its window from the top left
    const data = this.srPass.readComposed(this.renderer, moved, camera, OUTPUT[name]);
    return { width, height, data: toBase64(data) };
  }

  // A sample's decoded irradiance and G-buffer ('newer' or 'older'), rows bottom-up, and its meta.
  readSampleBuffers(which = 'newer') {
    const frame = this.samples[which];
    if (!frame) return null;
    const { width, height } = frame.meta;
    const read = (target) => toBase64(readTargetFloats(this.renderer, target, width, height));
    return { width, height, meta: frame.meta, irradiance: read(this.decodePass.targets[frame.slot]), gbuffer: read(this.gbufferPass.targets[frame.slot]) };
  }

  // The history's packed texels (HistoryPass.read: raw, or `filtered` as the SR pass reads it) in
  // base64, rows bottom-up, and whether it is on.
  readHistory(filtered = false) {
    const { width, height, data } = this.historyPass.read(this.renderer, filtered);
    return { width, height, on: this.historyPass.uniforms.historyOn.value, data: toBase64(data) };
  }

  dispose() {
    [this.decodePass, this.gbufferPass, this.packPass, this.historyPass, this.sunPass, this.srPass, this.presentPass, this.codePass, this.pixelPass].forEach((p) => p.dispose());
  }
}
