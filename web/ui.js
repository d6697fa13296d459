// lil-gui controls and the stats overlay.
import GUI from '/vendor/lil-gui/lil-gui.esm.js';

export function createUi(app) {
  const o = app.options;
  const gui = new GUI({ title: 'SRSSIS' });
  const set = (key) => (value) => app.setOptions({ [key]: value });
  gui.add(o, 'view', ['final', 'irradiance', 'albedo', 'filter', 'error']).onChange(set('view'));
  gui.add(o, 'scale', [2, 3, 4, 6]).name('magnification').onChange((v) => { app.setOptions({ scale: Number(v) }); app.requestSample(); });
  gui.add(o, 'spp', 1, 1024, 1).name('sample spp');
  gui.add(o, 'msaa').name('MSAA 4x').onChange(set('msaa'));
  gui.add(o, 'auto').name('sample on camera rest');
  gui.add({ sample: () => app.requestSample() }, 'sample').name('sample now');
  const live = gui.addFolder('live session');
  live.add(o, 'mode', ['srssis', 'pixel']).name('mode (pixel = baseline)');
  live.add(o, 'codec', ['h264', 'vp8']);
  live.add(o, 'targetRate', 0.5, 30, 0.5).name('target sample rate');
  live.add(o, 'maxSpp', 1, 4096, 1).name('spp when resting');
  // these two change the running session at once (app.setOptions sends the options message)
  live.add(o, 'denoise', app.constants.denoise.methods).name('denoise (server)').onChange(set('denoise'));
  live.add(o, 'accumulate').name('accumulate (server)').onChange(set('accumulate'));
  live.add({ connect: () => app.connect().catch((e) => app.setStatus(`live: ${e.message}`)) }, 'connect').name('connect / apply');
  live.add({ disconnect: () => app.disconnect() }, 'disconnect');
  const filter = gui.addFolder('filter (paper defaults)');
  filter.add(o, 'outer').name('outer filter').onChange(set('outer'));
  filter.add(o, 'interpolate').name('interpolation').onChange(set('interpolate'));
  filter.add(o, 'alpha', 0, 1, 0.01).name('interpolation α').onChange(set('alpha'));
  filter.add(o, 'sigma', 0.3, 1.5, 0.05).onChange(set('sigma'));
  filter.add(o, 'normal_power', 1, 128, 1).name('normal power').onChange(set('normal_power'));
  filter.add(o, 'depth_base', 0.01, 1, 0.01).name('depth base').onChange(set('depth_base'));
  filter.add(o, 'depth_slope', 0, 1, 0.01).name('depth slope').onChange(set('depth_slope'));
  filter.add(o, 'outer_distance_px', 4, 64, 1).name('outer reach (px)').onChange(set('outer_distance_px'));
  filter.add(o, 'outer_weight', 0, 1, 0.01).name('outer tap weight').onChange(set('outer_weight'));
  filter.close();

  const overlay = document.getElementById('stats');
  return {
    refresh: () => gui.controllersRecursive().forEach((c) => c.updateDisplay()),
    update(stats) {
      if (!overlay) return;
      const age = stats.sampleAgeMs == null ? '–' : `${(stats.sampleAgeMs / 1000).toFixed(1)} s`;
      const latency = stats.latencyMs == null ? '–' : `${Math.round(stats.latencyMs)} ms`;
      overlay.textContent = `${stats.width}×${stats.height}  frame ${stats.frameMs.toFixed(1)} ms  ` +
        `sample age ${age}  ${stats.sampleRate.toFixed(1)} samples/s  spp ${stats.spp}  render ${Math.round(stats.renderMs)} ms  ` +
        `denoise ${stats.denoiseMs.toFixed(1)} ms  history ${Math.round(stats.historySpp)} spp  ` +
        `${Math.round(stats.kbps)} kbit/s  latency ${latency}  frames ${stats.framesReceived}/${stats.framesMatched}/${stats.framesDropped} ` +
        `(received/matched/dropped)  ${stats.connection}`;
    },
  };
}
