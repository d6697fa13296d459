// The stats as a collapsible panel (after Pixel Streaming's): a one-line summary that stays in
// view, and, opened, small live graphs of fps, samples/s, spp, kbit/s, latency and render ms over
// the last POINTS ticks, with the full text of window.srssis.stats under them (#stats).
const POINTS = 60;
const TICK_MS = 500;
const GRAPHS = [
  ['fps', 'fps', (s) => s.fps, 0],
  ['samples/s', 'samples', (s) => s.sampleRate, 1],
  ['spp', 'spp', (s) => s.spp, 0],
  ['kbit/s', 'kbps', (s) => s.kbps, 0],
  ['latency ms', 'latency', (s) => s.latencyMs, 0],
  ['render ms', 'render', (s) => s.renderMs, 0],
];
const W = 120;
const H = 26;

const el = (tag, attrs = {}, text = '') => Object.assign(document.createElement(tag), attrs, text ? { textContent: text } : {});
const shown = (v, digits) => (v == null || !Number.isFinite(v) ? '–' : v.toFixed(digits));

// The full text line (what tests and people read): every number of the stats.
export function statsText(s) {
  const age = s.sampleAgeMs == null ? '–' : `${(s.sampleAgeMs / 1000).toFixed(1)} s`;
  const latency = s.latencyMs == null ? '–' : `${Math.round(s.latencyMs)} ms`;
  const what = s.pixel ? 'pixel frame' : 'sample';
  const scale = s.renderScale < 1 ? `  moving at ${Math.round(100 * s.renderScale)} % resolution` : '';
  return `${s.width}×${s.height} ${what}  frame ${s.frameMs.toFixed(1)} ms${scale}  ${what} age ${age}  ${s.sampleRate.toFixed(1)} samples/s  ` +
    `spp ${s.spp}  render ${Math.round(s.renderMs)} ms  denoise ${s.denoiseMs.toFixed(1)} ms  history ${Math.round(s.historySpp)} spp  ` +
    `${Math.round(s.kbps)} kbit/s  latency ${latency}  frames ${s.framesReceived}/${s.framesMatched}/${s.framesLate}/${s.framesDropped} ` +
    `(received/matched/late/dropped)  ${s.connection}`;
}

export class StatsPanel {
  // container: the <details> element; open: whether it starts open
  constructor(container, { open = true } = {}) {
    this.container = container;
    container.open = open;
    this.summary = container.querySelector('summary .line');
    this.text = container.querySelector('#stats');
    this.series = GRAPHS.map(() => []);
    this.draws = 0;
    this.last = null;
    const graphs = container.querySelector('.graphs');
    this.cells = GRAPHS.map(([label, key]) => {
      const cell = el('div', { className: 'graph' });
      const value = el('span', { className: 'value' }, '–');
      const canvas = el('canvas', { width: W, height: H });
      canvas.dataset.graph = key;
      cell.append(el('span', { className: 'label' }, label), value, canvas);
      graphs.append(cell);
      return { value, canvas };
    });
    this.timer = setInterval(() => this.tick(), TICK_MS);
  }

  // Every frame drawn: its stats (the text line; fps counts these calls).
  update(stats) {
    this.draws += 1;
    this.latest = stats;
    if (this.text) this.text.textContent = statsText(stats);
  }

  tick() {
    const now = performance.now();
    const s = this.latest;
    if (!s) return;
    const fps = this.last ? (1000 * this.draws) / (now - this.last) : 0;
    this.draws = 0;
    this.last = now;
    const values = { ...s, fps };
    GRAPHS.forEach(([, , pick, digits], i) => {
      const v = pick(values);
      const series = this.series[i];
      series.push(v == null || !Number.isFinite(v) ? null : v);
      if (series.length > POINTS) series.shift();
      this.cells[i].value.textContent = shown(v, digits);
      if (this.container.open) this.plot(this.cells[i].canvas, series);
    });
    if (this.summary) {
      this.summary.textContent = `${shown(fps, 0)} fps · ${shown(s.sampleRate, 1)} samples/s · ${s.spp} spp · ${shown(s.kbps, 0)} kbit/s`;
    }
  }

  plot(canvas, series) {
    const g = canvas.getContext('2d');
    g.clearRect(0, 0, W, H);
    const known = series.filter((v) => v != null);
    if (!known.length) return;
    const top = Math.max(...known) * 1.1 || 1;
    g.strokeStyle = '#7fc8ff';
    g.lineWidth = 1.5;
    g.beginPath();
    let pen = false;
    series.forEach((v, i) => {
      if (v == null) { pen = false; return; }
      const x = (i / (POINTS - 1)) * (W - 1);
      const y = H - 1 - (v / top) * (H - 3);
      if (pen) g.lineTo(x, y);
      else g.moveTo(x, y);
      pen = true;
    });
    g.stroke();
  }

  dispose() {
    clearInterval(this.timer);
  }
}
