// History spatial filter (HistoryFilterPass): after each update, every display pixel of the history
// gets the joint bilateral mean of its 3 x 3 neighbours' texels, written at the same camera: the
// history's hits are one pixel's point each (sharp, noisy), and the SR pass's filter estimate of a
// xk sample spans 3k pixels (smooth, blurred); a one-pixel window denoises the hits and keeps edges.
// A neighbour counts where it is the centre's surface (historyAgrees), by its paths, by the
// Gaussian of the SR's inner window (minus its value at 1.5 pixels), and by a range term: where its
// luminance differs from the centre's beyond spatialRange times the centre's noise (1 / sqrt(paths),
// relative), a shadow edge, it counts less. The weight written is the mean's effective paths,
// (sum a w)^2 / sum a^2 w. The raw history stays what the next update accumulates onto.
// NumPy twin: srssis.twin.history.spatial.
precision highp float;
precision highp int;

#include "packing.glsl"
#include "history.glsl"

uniform float spatialSigma; // display pixels; 0: the history as it is
uniform float spatialRange; // in the centre's noise; 0: no range term

layout(location = 0) out highp uvec4 outPacked;

const float HALF_MAX = 65504.0;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  uvec4 centre = texelFetch(history, p, 0);
  float dp = uintBitsToFloat(centre.x);
  float cw = unpackHalf2x16(centre.w).y;
  if (!(dp > 0.0) || spatialSigma <= 0.0) {
    outPacked = centre;
    return;
  }
  vec3 np = octDecode(unpackUnorm2x16(centre.y) * 2.0 - 1.0);
  float lc = dot(vec3(unpackHalf2x16(centre.z), unpackHalf2x16(centre.w).x), historyLuminance);
  float s2 = 2.0 * spatialSigma * spatialSigma, edge = exp(-2.25 / s2);
  vec2 g = vec2(1.0, exp(-1.0 / s2)) - edge; // at 0 and 1 pixel
  float noise = spatialRange > 0.0 && cw > 0.0 ? sqrt(cw) / spatialRange : 0.0;
  float sw = 0.0, sw2 = 0.0;
  vec3 si = vec3(0.0);
  for (int dy = -1; dy <= 1; dy++) {
    for (int dx = -1; dx <= 1; dx++) {
      ivec2 q = p + ivec2(dx, dy);
      if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, historySize))) continue;
      uvec4 t = texelFetch(history, q, 0);
      vec2 bw = unpackHalf2x16(t.w);
      if (!(bw.y > 0.0) || !historyAgrees(uintBitsToFloat(t.x), octDecode(unpackUnorm2x16(t.y) * 2.0 - 1.0), dp, np)) continue;
      vec3 I = vec3(unpackHalf2x16(t.z), bw.x);
      float lq = dot(I, historyLuminance);
      float r = abs(lc - lq) / max(max(lc, lq), 1e-6) * noise;
      float a = g[abs(dx)] * g[abs(dy)] * exp(-r * r);
      sw += a * bw.y;
      sw2 += a * a * bw.y;
      si += a * bw.y * I;
    }
  }
  vec3 mean = sw > 0.0 ? si / sw : vec3(0.0);
  float total = sw2 > 0.0 ? min(sw * sw / sw2, HALF_MAX) : 0.0;
  outPacked = uvec4(centre.x, centre.y, packHalf2x16(mean.rg), packHalf2x16(vec2(mean.b, total)));
}
