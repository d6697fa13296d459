// Frame timing for the client-cost bench (client-cost.js): methods drawn interleaved in rounds.
// A frame's time is the wall time from an idle pipeline to the end of a 1-pixel readPixels of the
// canvas (SwiftShader has no timer queries); where EXT_disjoint_timer_query_webgl2 exists its GPU
// time is taken too and reported as the frame time.
import * as THREE from 'three';

const nextTask = () => new Promise((resolve) => setTimeout(resolve, 0));

export function quantile(values, q) {
  if (!values.length) return null;
  const s = [...values].sort((a, b) => a - b);
  const x = (s.length - 1) * q;
  const lo = Math.floor(x);
  const hi = Math.ceil(x);
  return s[lo] + (s[hi] - s[lo]) * (x - lo);
}

// Warm-up frames for every method first (shader compilation, shadow map allocation and the first
// shadow render), then `rounds` rounds, each running every method for `frames` timed frames (the
// order rotating from round to round), after one untimed frame at each switch. draw(method) draws
// one display frame ending on the canvas. Returns the timing fields of the bench's result, and
// per method {ms, p90, frame_ms, wall_ms, submit_ms, gpu_ms, disjoint, …, first_frame_ms, calls,
// triangles, programs}.
export async function timeMethods(r, draw, { methods, frames = 20, rounds = 3, warmup = 3 }) {
  const gl = r.getContext();
  const timer = gl.getExtension('EXT_disjoint_timer_query_webgl2');
  const pixel = new Uint8Array(4);
  const sync = () => { r.setRenderTarget(null); gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel); };
  const per = Object.fromEntries(methods.map((m) => [m, { wall: [], submit: [], queries: [], gpu: [], disjoint: 0 }]));
  const info = {};
  const compileMs = {};
  r.info.autoReset = false;
  try {
    for (const m of methods) {
      const t0 = performance.now();
      if (m === 'standard_static') r.shadowMap.needsUpdate = true; // its maps: rendered once, here
      for (let k = 0; k < Math.max(1, warmup); k++) {
        r.info.reset();
        draw(m);
        sync();
        if (k === 0) compileMs[m] = performance.now() - t0;
      }
      info[m] = { calls: r.info.render.calls, triangles: r.info.render.triangles, programs: r.info.programs.length };
      await nextTask();
    }
    const overhead = [];
    const orders = [];
    for (let round = 0; round < rounds; round++) {
      const order = methods.map((_, k) => methods[(k + round) % methods.length]);
      orders.push(order);
      for (const m of order) {
        const p = per[m];
        draw(m); // the switch: caches and state of the other method's frames
        sync();
        for (let f = 0; f < frames; f++) {
          const query = timer ? gl.createQuery() : null;
          const t0 = performance.now();
          if (query) gl.beginQuery(timer.TIME_ELAPSED_EXT, query);
          draw(m);
          if (query) gl.endQuery(timer.TIME_ELAPSED_EXT);
          const t1 = performance.now();
          sync();
          const t2 = performance.now();
          p.submit.push(t1 - t0);
          p.wall.push(t2 - t0);
          if (query) p.queries.push(query);
        }
        await nextTask();
      }
      for (let f = 0; f < frames; f++) { // what the readPixels sync costs by itself
        const t0 = performance.now();
        sync();
        overhead.push(performance.now() - t0);
      }
      await nextTask();
    }
    if (timer) await collectQueries(gl, timer, per);
    // GPU time where every timed frame of every method has one, else wall time for all
    const useGpu = !!timer && methods.every((m) => per[m].gpu.length === per[m].wall.length && per[m].gpu.every((v) => v != null));
    const result = {
      orders,
      timer_query: !!timer,
      timing: useGpu ? 'gpu: EXT_disjoint_timer_query_webgl2 TIME_ELAPSED' : 'wall: idle pipeline to the end of a 1-pixel readPixels',
      sync_ms: quantile(overhead, 0.5),
      methods: {},
    };
    for (const m of methods) {
      const p = per[m];
      const frameMs = useGpu ? p.gpu : p.wall;
      result.methods[m] = {
        ms: quantile(frameMs, 0.5), p90: quantile(frameMs, 0.9), frame_ms: frameMs,
        wall_ms: p.wall, submit_ms: p.submit, gpu_ms: timer ? p.gpu : null, disjoint: p.disjoint,
        wall_median_ms: quantile(p.wall, 0.5), submit_median_ms: quantile(p.submit, 0.5), first_frame_ms: compileMs[m], ...info[m],
      };
    }
    return result;
  } finally {
    r.info.autoReset = true;
  }
}

// Timer query results arrive only once the page has returned to the event loop; they are kept in
// frame order, a frame the GPU timer marked disjoint as null.
async function collectQueries(gl, timer, per) {
  const pending = Object.values(per).flatMap((p) => {
    p.gpu = p.queries.map(() => null);
    return p.queries.map((q, k) => [p, q, k]);
  });
  const deadline = performance.now() + 5000;
  let disjoint = false;
  while (pending.length && performance.now() < deadline) {
    await new Promise((resolve) => requestAnimationFrame(resolve));
    disjoint = disjoint || gl.getParameter(timer.GPU_DISJOINT_EXT);
    for (let i = pending.length - 1; i >= 0; i--) {
      const [p, q, k] = pending[i];
      if (!gl.getQueryParameter(q, gl.QUERY_RESULT_AVAILABLE)) continue;
      if (disjoint) p.disjoint += 1;
      else p.gpu[k] = gl.getQueryParameter(q, gl.QUERY_RESULT) / 1e6;
      gl.deleteQuery(q);
      pending.splice(i, 1);
    }
  }
  pending.forEach(([, q]) => gl.deleteQuery(q));
  for (const p of Object.values(per)) p.queries = [];
}

export function rendererInfo(renderer) {
  const gl = renderer.getContext();
  const debug = gl.getExtension('WEBGL_debug_renderer_info');
  return {
    vendor: gl.getParameter(gl.VENDOR),
    renderer: gl.getParameter(gl.RENDERER),
    unmasked_vendor: debug ? gl.getParameter(debug.UNMASKED_VENDOR_WEBGL) : null,
    unmasked_renderer: debug ? gl.getParameter(debug.UNMASKED_RENDERER_WEBGL) : null,
    version: gl.getParameter(gl.VERSION),
    max_samples: gl.getParameter(gl.MAX_SAMPLES),
    max_anisotropy: renderer.capabilities.getMaxAnisotropy(),
    timer_query: !!gl.getExtension('EXT_disjoint_timer_query_webgl2'),
    extensions: gl.getSupportedExtensions(),
    three: THREE.REVISION,
  };
}
