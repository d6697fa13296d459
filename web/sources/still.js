// The still-frame source: asks the server to render one sample for a camera (POST /api/sample),
// with the operator token where the deployment asks for one (access.js).
import { operatorHeaders, refusal } from './access.js';

export class StillSampleSource {
  constructor(sceneName) {
    this.sceneName = sceneName;
  }

  // sun: 'client' or 'sample' (the server's default for stills when not given)
  async request(cameraState, width, height, { spp = 16, seed = 0, sun } = {}) {
    const response = await fetch('/api/sample', {
      method: 'POST',
      headers: { 'Content-Type': 'application/json', ...operatorHeaders() },
      body: JSON.stringify({ scene: this.sceneName, camera: cameraState, width, height, spp, seed, ...(sun && { sun }) }),
    });
    if (!response.ok) throw await refusal(response, 'sample');
    return response.json();
  }
}
