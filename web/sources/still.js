// The still-frame source: asks the server to render one sample for a camera (POST /api/sample).
export class StillSampleSource {
  constructor(sceneName) {
    this.sceneName = sceneName;
  }

  async request(cameraState, width, height, { spp = 16, seed = 0 } = {}) {
    const response = await fetch('/api/sample', {
      method: 'POST',
      headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ scene: this.sceneName, camera: cameraState, width, height, spp, seed }),
    });
    if (!response.ok) throw new Error(`sample request failed: HTTP ${response.status} ${await response.text()}`);
    return response.json();
  }
}
