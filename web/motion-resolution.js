// Resolution while moving: a moving camera's frames are drawn with fewer pixels when the full ones
// cannot keep the page's frame rate, and the view is drawn again at full resolution as soon as the
// camera rests (dynamic resolution, as game engines hold their frame rate). The super-resolution
// pass renders such a frame into a smaller target of its own, without MSAA
// (SuperResolutionPass.targetAt), presented into a canvas of its size that CSS stretches, a blur wider than
// the edge gradients MSAA would add, and MSAA multiplies what SwiftShader's SR pass costs. A
// frame's cost is the GPU's busy time for it: from its submission, or the previous frame's end if
// that came later, to its fence's signal. Neither the time between frames (the user's pace as much
// as the GPU's) nor submit-to-signal (frames queue up).
// Constants: shared/constants.json "motion_resolution".

// The render scale for the next moving frame: the full-resolution cost estimated from the last
// frame's (cost ~ pixels ~ scale^2), the scale that fits targetMs, at least minScale, at most 1,
// in steps of `step` (each new size is a new target, and small wobbles would only flicker).
export function nextScale(frameMs, frameScale, targetMs, { minScale, step }) {
  const fullMs = frameMs / (frameScale * frameScale);
  const fit = Math.sqrt(targetMs / Math.max(fullMs, 1e-6));
  const stepped = Math.floor(fit / step) * step;
  return Math.min(1, Math.max(minScale, stepped));
}

const MAX_TIMED = 4; // frames in flight with a fence at most

export class MotionResolution {
  // gl: the renderer's WebGL2 context; settings: constants.json motion_resolution; fps: the rate to
  // hold while moving (the page's motionfps), 0: always full resolution
  constructor(gl, settings, fps = settings.fps) {
    this.gl = gl;
    this.settings = settings;
    this.fps = fps;
    // Whether the last whole frame (MSAA, every pixel) kept the frame rate: only then are moving
    // frames whole (null: not measured yet, and whole frames that queue up behind a slow first one
    // cost seconds each). Smaller frames (no MSAA) estimate the cost of their own kind, which at full
    // size is below a whole frame's: their scale stays under 1, or moving frames would swing between
    // the two.
    this.wholeFits = null;
    this.scale = settings.min_scale; // for the next smaller frame: the first is the cheapest
    this.inFlight = []; // {sync, t, scale} per frame submitted, oldest first, until the GPU is done
    this.lastEnd = 0;
    this.lastFrameMs = null;
    this.polling = false;
  }

  setFps(fps) {
    this.fps = fps;
    this.wholeFits = null; // a new budget: the next whole frame tells
  }

  // The scale to draw a frame at: below 1 only while the camera moves.
  scaleFor(moving) {
    return moving && this.fps > 0 && this.wholeFits !== true ? this.scale : 1;
  }

  // Whether a timed frame is still on the GPU.
  get busy() {
    return this.inFlight.length > 0;
  }

  // A frame drawn at `scale` was just submitted: a fence after it, polled between tasks.
  submitted(scale) {
    if (!(this.fps > 0) || this.inFlight.length >= MAX_TIMED) return;
    const gl = this.gl;
    const sync = gl.fenceSync(gl.SYNC_GPU_COMMANDS_COMPLETE, 0);
    if (!sync) return;
    gl.flush();
    this.inFlight.push({ sync, t: performance.now(), scale });
    if (!this.polling) this.poll();
  }

  // Frames whose fences signalled since the last poll share the busy time since the later of the
  // previous end and the first one's submission (several can signal between two polls).
  poll() {
    const gl = this.gl;
    const done = [];
    while (this.inFlight.length && gl.getSyncParameter(this.inFlight[0].sync, gl.SYNC_STATUS) === gl.SIGNALED) {
      done.push(this.inFlight.shift());
      gl.deleteSync(done[done.length - 1].sync);
    }
    if (done.length) {
      const end = performance.now();
      this.lastFrameMs = (end - Math.max(this.lastEnd, done[0].t)) / done.length;
      this.lastEnd = end;
      const budget = 1000 / this.fps;
      if (done.every((f) => f.scale === 1)) this.wholeFits = this.lastFrameMs <= budget;
      else {
        const scale = Math.sqrt(done.reduce((sum, f) => sum + f.scale * f.scale, 0) / done.length); // their mean pixel share
        const { min_scale: minScale, step } = this.settings;
        this.scale = Math.min(nextScale(this.lastFrameMs, scale, budget, { minScale, step }), 1 - step);
      }
    }
    this.polling = this.inFlight.length > 0;
    if (this.polling) setTimeout(() => this.poll(), this.settings.poll_ms); // a fence's status changes between tasks only
  }

  dispose() {
    this.inFlight.forEach((f) => this.gl.deleteSync(f.sync));
    this.inFlight = [];
  }
}
