// Boots the client page (index.html): loads the shared constants, the page's options, the
// pipeline's shaders and the scene, starts the App, and defines window.srssis (README "Automation").
import { App } from './app.js';
import { optionsFromQuery } from './options.js';
import { SHADERS } from './pipeline.js';
import { loadScene } from './scene.js';
import { loadShaders } from './shaders.js';
import { takeOperatorToken } from './sources/access.js';

takeOperatorToken(); // first: ?token= leaves the address bar before anything else can see it

const fetchJson = (url) => fetch(url).then((r) => r.json());

async function load() {
  const [constants, protocol, health] = await Promise.all(['/shared/constants.json', '/shared/protocol.json', '/api/health'].map(fetchJson));
  const options = optionsFromQuery(constants, health.default_scene);
  const [shaders, loaded] = await Promise.all([loadShaders(SHADERS), loadScene(`/scenes/${encodeURIComponent(options.scene)}.glb`)]);
  return { constants, protocol, options, shaders, loaded, canvas: document.getElementById('view') };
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
  poses: () => ({ ...app.loaded.poses }),
  setCamera: (state) => app.setCamera(state),
  getCamera: () => app.getCamera(),
  setOptions: (options) => app.setOptions(options),
  requestSample: (options) => shown(app.requestSample(options), 'still'),
  loadSample: (sample) => app.loadSample(sample),
  clearSamples: () => { app.samples.clear(); app.requestFrame(); },
  setReference: (url) => app.setReference(url),
  renderFrame: () => app.requestFrame(),
  readPixels: () => app.pipeline.readPixels(...app.size()),
  readBuffer: (name) => app.pipeline.readBuffer(app.camera, name),
  readSampleBuffers: (which) => app.pipeline.readSampleBuffers(which),
  connect: (options) => shown(app.connect(options), 'live'),
  disconnect: () => app.disconnect(),
  sendRaw: (text) => app.live?.send(text),
};
ready.catch((error) => {
  document.getElementById('status').textContent = `error: ${error.message}`;
  console.error(error);
});
