// Read-back for tests, scripts and the bench: what is on the canvas or in a target, as base64.
// Conventions: readCanvas gives the image convention (row 0 at the top); float target reads are
// as WebGL stores them (row 0 at the bottom).

export function toBase64(typed) {
  const bytes = new Uint8Array(typed.buffer, typed.byteOffset, typed.byteLength);
  let s = '';
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(s);
}

// The canvas's 8-bit RGBA pixels (width x height from its bottom-left corner), row 0 at the top.
export function readCanvas(renderer, width, height) {
  const gl = renderer.getContext();
  const data = new Uint8Array(width * height * 4);
  renderer.setRenderTarget(null);
  gl.readPixels(0, 0, width, height, gl.RGBA, gl.UNSIGNED_BYTE, data);
  const flipped = new Uint8Array(data.length);
  for (let y = 0; y < height; y++) flipped.set(data.subarray((height - 1 - y) * width * 4, (height - y) * width * 4), y * width * 4);
  return { width, height, data: toBase64(flipped) };
}

// A float RGBA target's texels, rows bottom-up.
export function readTargetFloats(renderer, target, width = target.width, height = target.height) {
  const out = new Float32Array(width * height * 4);
  renderer.readRenderTargetPixels(target, 0, 0, width, height, out);
  return out;
}
