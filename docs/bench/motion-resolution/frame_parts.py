"""Where a frame drawn smaller while moving spends its time (docs/bench/motion-resolution.md).

Run from the repository root:
    .venv/bin/python docs/bench/motion-resolution/frame_parts.py room 600 0.35
A still-source page (no live session, the server idle) at size² draws its forward (SR) pass at the
given render scale, with and without the outer ring and the display history's read, and the
present pass over the whole canvas (what a smaller frame cost before it was presented at its own size), interleaved, 9 rounds. Prints each part's fastest
and median wall time (an idle pipeline to the end of a 1-pixel readPixels: SwiftShader has no
timer queries); "nothing" is that sync alone.
"""
import json
import sys

from page_fps import scene_page

ROUNDS = 9
PARTS = """async ([scale, rounds]) => {
  const app = window.srssis.app, p = app.pipeline, r = app.renderer, gl = r.getContext();
  const pixel = new Uint8Array(4);
  const sync = () => { r.setRenderTarget(null); gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, pixel); };
  const target = p.srPass.targetAt(scale);
  const sr = (options) => () => { p.setOptions(options); p.srPass.render(r, app.camera, 0, target); };
  const parts = {
    sr: sr({ outer: true, history: true }), sr_without_ring: sr({ outer: false, history: true }),
    sr_without_history: sr({ outer: true, history: false }),
    present: () => p.presentPass.render(r, target.texture), // over the whole canvas, as before 2026-12-24
    present_as_is: () => p.presentPass.render(r, target.texture, { viewMode: 2 }),
    nothing: () => {},
  };
  const times = Object.fromEntries(Object.keys(parts).map((k) => [k, []]));
  for (let i = 0; i < rounds; i++) {
    for (const [k, draw] of Object.entries(parts)) {
      draw(); sync(); // the switch: the other part's state
      const t0 = performance.now();
      draw(); sync();
      times[k].push(performance.now() - t0);
    }
  }
  p.setOptions({ outer: true, history: true });
  const fastestAndMedian = (v) => { v.sort((a, b) => a - b); return [Math.round(v[0]), Math.round(v[v.length >> 1])]; };
  return { size: [target.width, target.height], ms: Object.fromEntries(Object.entries(times).map(([k, v]) => [k, fastestAndMedian(v)])) };
}"""


def main(scene: str, size: int, scale: float) -> None:
    with scene_page(scene, size, "&source=still") as page:
        page.wait_for_timeout(3000)  # the first whole frames and the history's first update
        result = page.evaluate(PARTS, [scale, ROUNDS])
        print(f"{scene} {size}² at scale {scale} ({result['size'][0]}×{result['size'][1]}): fastest, median ms "
              + json.dumps(result["ms"]))


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), float(sys.argv[3]) if len(sys.argv) > 3 else 0.35)
