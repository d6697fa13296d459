// What the page tells a person (issue 15): one status line (what is happening now: loading,
// connecting, waiting for the first frame, refining n / target spp, converged, or an error), a
// notice that does not block the view (a session replaced, lost or refused, and what the page does
// next; query parameters it could not take), and an error panel for what stops the page (an
// unknown scene, with the known ones as links). `history` keeps the states gone through, for tests.
import { cameraMoved } from './passes/HistoryPass.js';

const HISTORY_KEPT = 64;

const el = (tag, attrs = {}, text = '') => Object.assign(document.createElement(tag), attrs, text ? { textContent: text } : {});

export class StatusLine {
  constructor(doc = document) {
    this.line = doc.getElementById('status');
    this.noticeBox = doc.getElementById('notice');
    this.state = 'loading';
    this.text = '';
    this.history = [];
    this.timer = null;
    this.lastFrame = null; // the last frame's metadata: a jittered grid is one only if the camera did not move since
  }

  // The line: a state name (loading, connecting, waiting, first-frame, refining, converged,
  // retrying, reconnecting, no-workers, disconnected, still, error) and its words.
  set(state, text) {
    if (state !== this.state || !this.history.length) {
      this.history.push(state);
      if (this.history.length > HISTORY_KEPT) this.history.shift();
    }
    this.state = state;
    this.text = text;
    if (this.line) {
      this.line.textContent = text;
      this.line.dataset.state = state;
    }
  }

  error(text) {
    this.set('error', text);
  }

  // A live frame shown: spp of target, and whether the server says the view has converged.
  // targetRate: the samples/s asked for; the frame's meta.rate, what the server's render workers
  // afford this session now (lower when they are busy: back-pressure).
  frame(meta, target, converged, pixel = false, targetRate = null) {
    const size = `${meta.width}×${meta.height}${pixel ? ' pixels' : ' irradiance'}`;
    const behind = meta.history_spp && meta.history_spp > meta.spp ? ` (+ history: ${Math.round(meta.history_spp)} paths/pixel)` : '';
    const busy = meta.rate && targetRate && meta.rate < 0.9 * targetRate ? ` · server busy: ${meta.rate.toFixed(1)} of ${targetRate} samples/s` : '';
    if (this.state === 'connecting' || this.state === 'waiting') this.set('first-frame', `first frame: ${meta.spp} spp, ${size}${busy}`);
    else if (converged) this.set('converged', `converged: ${meta.spp} spp${behind}, ${size}`); // a move renders again
    else {
      // at rest: the cycle of grids (srssis.render.jitter); a moving view's samples are jittered too, and are none
      const grid = meta.camera?.jitter && this.lastFrame && !cameraMoved(meta, this.lastFrame) ? ', a jittered grid' : '';
      this.set('refining', `refining: ${meta.spp} / ${target} spp${grid}${behind}, ${size}${busy}`);
    }
    this.lastFrame = meta;
  }

  // A step of the live session (sources/session-controller.js's events), in words: what happens
  // and what the page does next. options: the page's (mode, codec).
  session(name, d, options) {
    const what = options.mode === 'pixel' ? 'pixel stream' : 'irradiance stream';
    if (name === 'connecting') this.set('connecting', `connecting to the server: ${what}, ${options.codec}${d.attempt > 1 ? `, try ${d.attempt}` : ''}…`);
    else if (name === 'open') {
      if (this.retrying) this.notice(`The server took the session after ${this.retrying} ${this.retrying === 1 ? 'retry' : 'retries'}.`, { ms: 4000, tag: 'session' });
      else if (this.noticeTag === 'session') this.clearNotice(); // what went wrong before is over
      this.retrying = 0;
      this.set('waiting', 'connected: the server is rendering the first frame…');
    } else if (name === 'retry' && d.error.expired) {
      this.retrying = d.attempt;
      this.set('retrying', `answered too late: a new session in ${d.inS.toFixed(1)} s (try ${d.attempt + 1})`);
      this.notice('The page answered the server\'s offer after the server had given it up (this page was busy: a heavy scene). It opens a new session.', { kind: 'warn', tag: 'session' });
    } else if (name === 'retry') {
      const full = d.error.status === 503;
      const why = full ? 'The server is busy: it streams as many live sessions as it takes'
        : d.error.status === 429 ? 'This browser holds as many live sessions as the server allows one client' : 'The server cannot be reached';
      const wait = `${d.inS.toFixed(1)} s`;
      this.retrying = d.attempt;
      this.set('retrying', `${full ? 'server busy' : d.error.status === 429 ? 'too many sessions from here' : 'server unreachable'}: trying again in ${wait} (try ${d.attempt + 1})`);
      this.notice(`${why}${d.error.detail ? ` (“${d.error.detail.slice(0, 120)}”)` : ''}. The page tries again in ${wait}, and keeps trying, waiting longer each time (at most ${d.maxS ?? 30} s).`, { ms: 0, kind: 'warn', tag: 'session' });
    } else if (name === 'lost') {
      this.set('reconnecting', `session lost (${d.state}): reconnecting in ${d.inS} s`);
      this.notice(`The live session was lost (connection ${d.state}). The page opens a new one in ${d.inS} s; the view keeps its last frame until then.`, { kind: 'warn', tag: 'session' });
    } else if (name === 'replaced') {
      this.set('connecting', `no frame yet: opening a new session`);
      this.notice(`The session showed ${d.why}: the page replaces it with a new one.`, { kind: 'warn', tag: 'session' });
    } else if (name === 'refused') {
      this.error(`live: ${d.error.message}`);
      this.notice(`The server refused the live session: ${d.error.message}. The page does not retry this; the panel's "reconnect" tries again.`, { ms: 0, kind: 'warn', tag: 'session' });
    } else if (name === 'no-workers') {
      this.set('no-workers', 'no render worker: the session waits for one');
      this.notice(`The server has no render worker up (“${d.message.slice(0, 160)}”). The session stays open and the view keeps its last frame; rendering goes on when a worker returns.`, { ms: 0, kind: 'warn', tag: 'workers' });
    } else if (name === 'workers-back') {
      if (this.noticeTag === 'workers') this.notice('A render worker is back: the stream goes on.', { ms: 4000, tag: 'workers' });
    } else if (name === 'closed') this.set('disconnected', 'disconnected: the panel\'s "reconnect" (or srssis.connect()) opens a new session');
  }

  // A notice above the view; ms: how long it stays (0: until replaced or cleared). kind: info, warn.
  // tag: who showed it (a session notice goes when the session opens).
  notice(text, { ms = 8000, kind = 'info', tag = null } = {}) {
    if (!this.noticeBox) return;
    clearTimeout(this.timer);
    this.noticeTag = tag;
    this.noticeBox.replaceChildren(el('span', {}, text), this.closeButton());
    this.noticeBox.dataset.kind = kind;
    this.noticeBox.hidden = false;
    if (ms) this.timer = setTimeout(() => this.clearNotice(), ms);
  }

  // Several lines in one notice (the query parameters the page could not take).
  noticeList(title, lines, options) {
    if (!lines.length || !this.noticeBox) return;
    this.notice(title, options);
    const list = el('ul');
    lines.forEach((line) => list.append(el('li', {}, line)));
    this.noticeBox.insertBefore(list, this.noticeBox.lastChild);
  }

  clearNotice() {
    clearTimeout(this.timer);
    if (this.noticeBox) this.noticeBox.hidden = true;
  }

  closeButton() {
    const button = el('button', { className: 'close', title: 'dismiss' }, '×');
    button.onclick = () => this.clearNotice();
    return button;
  }

  get noticeText() {
    return this.noticeBox && !this.noticeBox.hidden ? this.noticeBox.textContent.replace(/×$/, '') : '';
  }
}

// The page cannot go on (an unknown scene, a scene that does not load): a panel in words, with
// the scenes this server has as links that keep the page's other query parameters.
export function showFatal(title, detail, scenes = []) {
  const panel = document.getElementById('fatal');
  if (!panel) return;
  const here = new URLSearchParams(location.search);
  const links = scenes.map((s) => {
    here.set('scene', s.name);
    const item = el('li');
    item.append(el('a', { href: `/?${here}` }, s.name), document.createTextNode(s.description ? `: ${s.description}` : ''));
    return item;
  });
  panel.replaceChildren(el('h2', {}, title), el('p', {}, detail));
  if (links.length) {
    const list = el('ul', { className: 'scenes' });
    list.append(...links);
    panel.append(el('p', {}, 'Scenes this server has:'), list);
  }
  panel.append(el('p', { className: 'hint' }, 'More: the server\'s status page, '));
  panel.querySelector('.hint').append(el('a', { href: '/status' }, '/status'), document.createTextNode(', and its API, '),
    el('a', { href: '/docs' }, '/docs'), document.createTextNode('.'));
  panel.hidden = false;
}
