// The page's options from its query string (README "The client"), the filter constants'
// defaults from shared/constants.json "superres".
import { superresDefaults } from './pipeline.js';

export function optionsFromQuery(constants, defaultScene, search = location.search) {
  const q = new URLSearchParams(search);
  const num = (k, d) => (q.has(k) ? Number(q.get(k)) : d);
  const flag = (k, d) => (q.has(k) ? q.get(k) !== '0' && q.get(k) !== 'false' : d);
  const sr = constants.superres;
  return {
    scene: q.get('scene') || defaultScene,
    width: num('width', 0),
    height: num('height', 0),
    scale: num('scale', 2),
    spp: num('spp', 16),
    msaa: flag('msaa', true),
    view: q.get('view') || 'final',
    alpha: num('alpha', 1),
    auto: flag('auto', true),
    source: q.get('source') || 'live', // 'live' (WebRTC) or 'still' (POST /api/sample)
    mode: q.get('mode') || 'srssis', // or 'pixel': the paper's pixel-streaming baseline
    codec: q.get('codec') || 'h264',
    targetRate: num('rate', 4),
    maxSpp: num('maxspp', 256),
    // the live session's server-side cleaning (README "Denoising and accumulation"): changed live
    denoise: q.get('denoise') || constants.denoise.session_default, // one of constants.denoise.methods
    accumulate: flag('accumulate', true),
    ui: flag('ui', true),
    ...superresDefaults(constants),
    outer: flag('outer', sr.outer),
    interpolate: flag('interp', sr.interpolate),
  };
}

// The canvas size: the options' fixed width and height, else the canvas's on the page.
export function canvasSize(options, canvas) {
  const w = options.width || canvas.clientWidth || innerWidth;
  const h = options.height || canvas.clientHeight || innerHeight;
  return [Math.max(1, Math.round(w)), Math.max(1, Math.round(h))];
}
