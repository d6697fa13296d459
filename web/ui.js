// The page's controls: the lil-gui panel (each control acts on what it names: the view, the live
// session through app.setOptions, or a new session where only one can change it), the stats panel
// (stats-panel.js), and the view's legend. On a small window both panels start collapsed.
import GUI from '/vendor/lil-gui/lil-gui.esm.js';
import { MAGNIFICATIONS } from './options.js';
import { NAVIGATION_MODES } from './navigation.js';
import { StatsPanel } from './stats-panel.js';
import { VIEWS } from './pipeline.js';

const SMALL = () => innerWidth < 1000 || innerHeight < 640; // 800×600 is small, 1280×720 is not
const LEGENDS = {
  filter: [['#3c3', 'inner window (3×3 texels)'], ['#f90', 'outer ring (the inner window found little support)'], ['#e33', 'neither: the newer sample\'s mean']],
  irradiance: [[null, 'the super-resolved irradiance alone (exposed so its mean is mid-grey)']],
  albedo: [[null, 'the albedo the client rasterizes (integrated over each pixel)']],
};

export function createUi(app) {
  const o = app.options;
  const gui = new GUI({ title: 'SRSSIS' });
  const set = (key) => (value) => app.setOptions({ [key]: value });
  const reconnect = (key) => (value) => app.connect({ [key]: value }).catch(() => {}); // its status says why
  gui.add(o, 'view', Object.keys(VIEWS)).onChange((view) => {
    app.setOptions({ view });
    if (view === 'error' && !app.reference) app.status.notice('The error view needs a reference image (window.srssis.setReference(url)); showing the final image until one is set.', { kind: 'warn' });
  });
  const magnifications = [...new Set([...MAGNIFICATIONS, o.scale])].sort((a, b) => a - b);
  // the live stream's sample size (the options message), or, without a session, a still at it
  gui.add(o, 'scale', magnifications).name('magnification').onChange((v) => {
    app.setOptions({ scale: Number(v) });
    if (!app.live) app.requestSample().catch(() => {});
  });
  const nav = { mode: app.controls.mode, frame: () => app.frameScene() };
  gui.add(nav, 'mode', NAVIGATION_MODES).name('navigation (walk: WASD, drag)').onChange((m) => app.controls.setMode(m));
  gui.add(nav, 'frame').name('frame the scene (F)');
  const still = gui.addFolder('still samples (no live session)');
  still.add(o, 'spp', 1, 1024, 1).name('sample spp');
  still.add(o, 'auto').name('sample on camera rest');
  still.add({ sample: () => app.requestSample().catch(() => {}) }, 'sample').name('sample now');
  still.close();
  gui.add(o, 'msaa').name('MSAA 4x').onChange(set('msaa'));
  gui.add(o, 'centres').name('MSAA from pixel centres').onChange(set('centres')); // cheaper in heavy scenes (docs/bench/client-cost.md)
  gui.add(o, 'motionFps', 0, 60, 1).name('fps while moving (0: full res)').onChange(set('motionFps'));
  const live = gui.addFolder('live session');
  live.add(o, 'mode', app.constants.stream.modes).name('mode (pixel = baseline)').onChange(reconnect('mode'));
  live.add(o, 'codec', app.constants.stream.codecs).onChange(reconnect('codec'));
  // these change the running session at once (app.setOptions sends the options message)
  live.add(o, 'targetRate', 0.5, 30, 0.5).name('target sample rate').onChange(set('targetRate'));
  live.add(o, 'maxSpp', 1, 4096, 1).name('spp when resting').onChange(set('maxSpp'));
  live.add(o, 'denoise', app.constants.denoise.methods).name('denoise (server)').onChange(set('denoise'));
  live.add(o, 'accumulate').name('accumulate (server)').onChange(set('accumulate'));
  live.add(o, 'predict', app.protocol.up.options.properties.predict.enum).name('predict the pose (server)').onChange(set('predict'));
  live.add(o, 'jitter').name('jittered samples (server)').onChange(set('jitter'));
  live.add(o, 'sun', app.constants.sun.modes).name('sun drawn in (client: shadow map)').onChange(set('sun'));
  live.add({ connect: () => app.connect().catch(() => {}) }, 'connect').name('reconnect');
  live.add({ disconnect: () => app.disconnect() }, 'disconnect');
  const filter = gui.addFolder('filter (paper defaults)');
  filter.add(o, 'outer').name('outer filter').onChange(set('outer'));
  filter.add(o, 'interpolate').name('interpolation').onChange(set('interpolate'));
  filter.add(o, 'history').name('display history (beyond the paper)').onChange(set('history'));
  filter.add(o, 'alpha', 0, 1, 0.01).name('interpolation α').onChange(set('alpha'));
  filter.add(o, 'sigma', 0.3, 1.5, 0.05).onChange(set('sigma'));
  filter.add(o, 'normal_power', 1, 128, 1).name('normal power').onChange(set('normal_power'));
  filter.add(o, 'depth_base', 0.01, 1, 0.01).name('depth base').onChange(set('depth_base'));
  filter.add(o, 'depth_slope', 0, 1, 0.01).name('depth slope').onChange(set('depth_slope'));
  filter.add(o, 'outer_distance_px', 4, 64, 1).name('outer reach (px)').onChange(set('outer_distance_px'));
  filter.add(o, 'outer_weight', 0, 1, 0.01).name('outer tap weight').onChange(set('outer_weight'));
  filter.close();
  if (SMALL()) gui.close();
  app.controls.addEventListener('mode', ({ mode }) => { nav.mode = mode; gui.controllersRecursive().forEach((c) => c.updateDisplay()); });

  const details = document.getElementById('stats-panel');
  const panel = details ? new StatsPanel(details, { open: !SMALL() }) : null;
  if (details) details.hidden = false;
  const legend = document.getElementById('legend');
  const showLegend = () => {
    if (!legend) return;
    const rows = o.view === 'error'
      ? [[null, app.reference ? '|final − reference| × 4' : 'the error view needs a reference image (window.srssis.setReference(url)): showing the final image']]
      : LEGENDS[o.view] || [];
    legend.replaceChildren(...rows.map(([colour, text]) => {
      const row = document.createElement('div');
      if (colour) row.append(Object.assign(document.createElement('i'), { style: `background:${colour}` }));
      row.append(text);
      return row;
    }));
    legend.hidden = !rows.length;
  };
  showLegend();
  return {
    refresh: () => { gui.controllersRecursive().forEach((c) => c.updateDisplay()); showLegend(); },
    update: (stats) => panel?.update(stats),
  };
}
