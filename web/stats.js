// The client's stats (window.srssis.stats): what the view loop measures and the samples it shows.
// The live session's counters (frames, errors, kbps, connection) and its settings (denoise,
// accumulate) are the SessionController's.

// What the server's denoising and accumulation did to a sample (its metadata; 0 from an older server).
const cleaning = (meta) => ({ denoiseMs: meta.denoise_ms ?? 0, historySpp: meta.history_spp ?? meta.spp });

export class ViewStats {
  constructor() {
    // denoiseMs: the server's denoising of the sample shown; historySpp: the mean paths per pixel
    // behind its irradiance (its own spp, plus an accumulated history's)
    // pixel: a pixel-streaming session's (width, height, sampleAgeMs are its frames')
    this.values = { frameMs: 0, sampleAgeMs: null, samplesReceived: 0, spp: 0, renderMs: 0, denoiseMs: 0, historySpp: 0, width: 0, height: 0, sampleRate: 0, latencyMs: null, pixel: false, renderScale: 1 };
    this.sampleInterval = undefined; // ms between live samples, smoothed
    this.lastPoseSeqShown = undefined;
  }

  // A new live session: its latency not measured yet; pixel: whether it streams pixels.
  reset(pixel) {
    Object.assign(this.values, { latencyMs: null, pixel, sampleAgeMs: null });
  }

  // A frame drawn in ms, and the newer sample (or pixel frame) it showed and its size.
  drawn(ms, view = null) {
    this.values.frameMs = ms;
    if (!view) return;
    this.values.renderScale = view.renderScale ?? 1; // below 1: drawn with fewer pixels while moving
    this.values.sampleAgeMs = view.newer ? performance.now() - view.newer.arrival : null;
    [this.values.width, this.values.height] = view.size;
  }

  // A sample shown: received is the count so far.
  sample(meta, received = this.values.samplesReceived + 1) {
    Object.assign(this.values, { samplesReceived: received, spp: meta.spp, renderMs: meta.render_ms, ...cleaning(meta) });
  }

  // A live frame shown; interval: ms since the sample before it (none in pixel mode).
  liveFrame(message, interval) {
    if (interval) this.sampleInterval = this.sampleInterval ? 0.7 * this.sampleInterval + 0.3 * interval : interval;
    this.values.samplesReceived += 1;
    this.values.sampleRate = this.sampleInterval ? 1000 / this.sampleInterval : 0;
    this.values.spp = message.meta.spp;
    this.values.renderMs = message.meta.render_ms;
    Object.assign(this.values, cleaning(message.meta));
    // latency (eq. 13): from a pose sent to the first frame shown for it; refinements do not count
    if (message.pose_t != null && message.pose_seq !== this.lastPoseSeqShown) this.values.latencyMs = performance.now() - message.pose_t;
    this.lastPoseSeqShown = message.pose_seq;
  }
}
