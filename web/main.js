// Boots the client page (index.html): loads the shared constants, the page's options, the
// pipeline's shaders and the scene, starts the App, and defines window.srssis (README "Automation").
import { App } from './app.js';
import { parseOptions } from './options.js';
import { SHADERS } from './pipeline.js';
import { loadScene } from './scene.js';
import { loadShaders } from './shaders.js';
import { showFatal, StatusLine } from './status.js';
import { takeOperatorToken } from './sources/access.js';

takeOperatorToken(); // first: ?token= leaves the address bar before anything else can see it

const fetchJson = (url) => fetch(url).then((r) => (r.ok ? r.json() : Promise.reject(new Error(`${url}: HTTP ${r.status}`))));
const status = new StatusLine();

// A page that cannot go on says why, in words, and where to go instead.
class Fatal extends Error {}

async function load() {
  const [constants, protocol, health, scenes] = await Promise.all(['/shared/constants.json', '/shared/protocol.json', '/api/health', '/api/scenes'].map(fetchJson));
  const { options, problems } = parseOptions(constants, protocol, health.default_scene);
  if (options.view === 'error') problems.push('view=error needs a reference image (window.srssis.setReference(url)): showing the final image until one is set');
  if (!scenes.some((s) => s.name === options.scene)) {
    showFatal(`There is no scene "${options.scene.slice(0, 80)}" on this server`, 'Pick one of the scenes below (the link keeps the page\'s other settings).', scenes);
    throw new Fatal(`unknown scene "${options.scene.slice(0, 80)}"; known: ${scenes.map((s) => s.name).join(', ')}`);
  }
  status.noticeList('Some of the page\'s settings (its address) could not be used as given:', problems, { ms: 20000, kind: 'warn' });
  status.set('loading', `loading ${options.scene}…`);
  const sceneUrl = `/scenes/${encodeURIComponent(options.scene)}.glb`;
  const [shaders, loaded] = await Promise.all([loadShaders(SHADERS), loadScene(sceneUrl).catch((error) => {
    showFatal(`The scene "${options.scene}" could not be loaded`, `${sceneUrl}: ${error.message}`, scenes);
    throw new Fatal(`scene ${options.scene}: ${error.message}`);
  })]);
  return { constants, protocol, options, problems, shaders, loaded, status, canvas: document.getElementById('view') };
}

const app = new App();
// A refused or failed request is on the page (the status line), not only in the caller's promise.
const shown = (promise, what) => promise.catch((error) => { app.setStatus(`${what}: ${error.message}`); throw error; });
const ready = load().then((page) => app.init(page));
window.srssis = {
  ready,
  app,
  get stats() { return { ...app.stats }; },
  get options() { return { ...app.options }; },
  // the page's words: the status line's state and text, the states it went through, the notice shown
  get status() { return { state: status.state, text: status.text, history: [...status.history], notice: status.noticeText }; },
  poses: () => ({ ...app.loaded.poses }),
  setCamera: (state) => app.setCamera(state),
  getCamera: () => app.getCamera(),
  setOptions: (options) => app.setOptions(options),
  requestSample: (options) => shown(app.requestSample(options), 'still'),
  loadSample: (sample) => app.loadSample(sample),
  clearSamples: () => { app.samples.clear(); app.requestFrame(); },
  setReference: (url) => app.setReference(url),
  renderFrame: () => app.requestFrame({ full: true }),
  readPixels: () => app.pipeline.readPixels(),
  readBuffer: (name) => app.pipeline.readBuffer(app.camera, name),
  readComposed: (name, offset) => app.pipeline.readComposed(app.camera, name, offset),
  readSampleBuffers: (which) => app.pipeline.readSampleBuffers(which),
  readHistory: (filtered = false) => app.pipeline.readHistory(filtered),
  connect: (options) => shown(app.connect(options), 'live'),
  disconnect: () => app.disconnect(),
  setNavigation: (mode) => app.controls.setMode(mode), // 'orbit' or 'walk'
  frameScene: () => app.frameScene(),
  sendRaw: (text) => app.live?.send(text),
};
// A closed tab (or one navigated away) ends its session now: otherwise it went on rendering until
// the server noticed the silence (seconds), taking a share of the render thread from the others.
window.addEventListener('pagehide', () => app.disconnect());
ready.catch((error) => {
  status.error(`error: ${error.message}`);
  if (!(error instanceof Fatal)) console.error(error);
});
