// The page's options from its query string (README "The client"), validated once, here, against
// shared/: ranges from protocol.json (the session's and the options message's), choices from
// constants.json (codecs, modes, denoise methods) and the pipeline's views. A value that is not
// valid falls back to its default (or, out of range, to the nearest allowed value), and a problem
// in words says so: the page shows them (main.js). The filter constants' defaults come from
// constants.json "superres".
import { superresDefaults, VIEWS } from './pipeline.js';

const SOURCES = ['live', 'still'];
// query parameters the page reads besides the option keys they set (token: sources/access.js)
const OTHER_KEYS = ['token'];

// The query keys and how each is read: [option key, kind, default, extra].
function spec(constants, protocol, defaultScene) {
  const up = protocol.up.options.properties;
  const session = protocol.limits.session;
  const size = [0, session.width.maximum]; // 0: the window's size
  return {
    scene: ['scene', 'text', defaultScene],
    width: ['width', 'size', 0, size], height: ['height', 'size', 0, [0, session.height.maximum]],
    scale: ['scale', 'number', 2, [up.scale.minimum, up.scale.maximum]],
    spp: ['spp', 'integer', 16, [1, constants.limits.max_spp]],
    msaa: ['msaa', 'flag', true],
    view: ['view', 'choice', 'final', Object.keys(VIEWS)],
    alpha: ['alpha', 'number', 1, [0, 1]],
    auto: ['auto', 'flag', true],
    source: ['source', 'choice', 'live', SOURCES], // 'live' (WebRTC) or 'still' (POST /api/sample)
    mode: ['mode', 'choice', 'srssis', constants.stream.modes], // 'pixel': the paper's pixel-streaming baseline
    codec: ['codec', 'choice', 'h264', constants.stream.codecs],
    rate: ['targetRate', 'number', 4, [up.target_rate.exclusiveMinimum ?? up.target_rate.minimum, up.target_rate.maximum], 'exclusive'],
    maxspp: ['maxSpp', 'integer', 256, [up.max_spp.minimum, up.max_spp.maximum]],
    // the live session's server-side cleaning (README "Denoising and accumulation"): changed live
    denoise: ['denoise', 'choice', constants.denoise.session_default, constants.denoise.methods],
    accumulate: ['accumulate', 'flag', true],
    predict: ['predict', 'choice', 'linear', up.predict.enum], // samples where the camera will be (srssis.predict); 'off': at the pose
    jitter: ['jitter', 'flag', true], // a resting view refined in jittered sample grids, each new view jittered (srssis.render.jitter), kept by the history
    sun: ['sun', 'choice', constants.sun.session_default, constants.sun.modes], // 'client': the directional light drawn here with a shadow map (srssis.render.sun)
    // frames per second to hold while the camera moves, by drawing fewer pixels (motion-resolution.js); 0: off
    motionfps: ['motionFps', 'number', constants.motion_resolution.fps, [0, 60]],
    ui: ['ui', 'flag', true],
    outer: ['outer', 'flag', constants.superres.outer],
    interp: ['interpolate', 'flag', constants.superres.interpolate],
    centres: ['centres', 'flag', constants.superres.centres], // with MSAA: shade pixel centres once, resolve MSAA from them (centres.glsl)
    history: ['history', 'flag', constants.history.enabled], // the display-resolution irradiance history (HistoryPass)
  };
}

const FLAGS = { 1: true, true: true, yes: true, on: true, '': true, 0: false, false: false, no: false, off: false };

// One query value read as its kind: [value, problem or null].
function read(text, [, kind, fallback, extra, exclusive]) {
  const keep = (why) => [fallback, `${why}: using ${JSON.stringify(fallback)}`];
  if (kind === 'text') return text ? [text, null] : keep('empty');
  if (kind === 'flag') return text.toLowerCase() in FLAGS ? [FLAGS[text.toLowerCase()], null] : keep('not 0 or 1');
  if (kind === 'choice') return extra.includes(text) ? [text, null] : keep(`not one of ${extra.join(', ')}`);
  const value = text.trim() === '' ? NaN : Number(text);
  if (!Number.isFinite(value)) return keep('not a number');
  const [lo, hi] = extra;
  let v = kind === 'number' ? value : Math.round(value);
  let why = v !== value ? `rounded to ${v}` : null;
  if (kind === 'size' && v === 0) return [0, null];
  const low = kind === 'size' ? 16 : lo;
  if (exclusive && v <= lo) [v, why] = [fallback, `not above ${lo}`];
  else if (v < low) [v, why] = [low, `below ${low}`];
  else if (v > hi) [v, why] = [hi, `above ${hi}`];
  return [v, why && `${why}: using ${v}`];
}

// {options, problems}: the page's options and, for each query value not taken as it was, a line
// naming the parameter, its value and what is used instead.
export function parseOptions(constants, protocol, defaultScene, search = location.search) {
  const q = new URLSearchParams(search);
  const keys = spec(constants, protocol, defaultScene);
  const options = {};
  const problems = [];
  for (const [param, s] of Object.entries(keys)) {
    options[s[0]] = s[2];
    if (!q.has(param)) continue;
    const [value, problem] = read(q.get(param), s);
    options[s[0]] = value;
    if (problem) problems.push(`${param}=${JSON.stringify(q.get(param)).slice(0, 40)} is ${problem}`);
  }
  for (const param of q.keys()) if (!(param in keys) && !OTHER_KEYS.includes(param)) problems.push(`unknown parameter "${param.slice(0, 30)}": ignored`);
  return { options: { ...options, ...superresDefaults(constants), outer: options.outer, interpolate: options.interpolate }, problems };
}

// The magnifications the panel offers: the paper's, and the page's own when it is another.
export const MAGNIFICATIONS = [2, 3, 4, 6];

// The canvas size: the options' fixed width and height, else the canvas's on the page.
export function canvasSize(options, canvas) {
  const w = options.width || canvas.clientWidth || innerWidth;
  const h = options.height || canvas.clientHeight || innerHeight;
  return [Math.max(1, Math.round(w)), Math.max(1, Math.round(h))];
}
