// The display-resolution irradiance history (web/passes/HistoryPass.js): one RGBA32UI texel per
// display pixel of the camera it was written at, packed as a sample texel is (sample_pack.frag.glsl)
// with the weight in w's second half: x view depth (float bits, 0 = empty), y octahedral normal,
// z, w irradiance (r, g), (b, weight) as half floats. Read by world position, so any later camera
// finds it. NumPy twin: srssis.twin.history (lookup). Needs packing.glsl.
precision highp usampler2D;

uniform usampler2D history;
uniform bool historyOn; // a history is written and used
uniform ivec2 historySize;
uniform mat4 historyViewProjection; // of the camera it was written at
uniform mat4 historyView;
uniform float historyDepthTolerance;
uniform float historyNormalCos;
uniform float historyFilterAgreement; // 0: the filter's share as it is
uniform vec3 historyLuminance; // shared/constants.json display.luminance

// How much of its share the filter's estimate F keeps beside a history of mean H and weight w
// (paths): within the history's noise it cleans it, beyond (an edge it blurred) the history holds.
float historyAgreement(vec3 H, float w, vec3 F) {
  if (historyFilterAgreement <= 0.0) return 1.0;
  float a = dot(H, historyLuminance), b = dot(F, historyLuminance);
  float r = abs(a - b) / max(max(a, b), 1e-6) * sqrt(max(w, 0.0)) / historyFilterAgreement;
  return exp(-r * r);
}

bool historyAgrees(float depth, vec3 normal, float expected, vec3 n) {
  return depth > 0.0 && abs(depth - expected) <= historyDepthTolerance * expected && dot(normal, n) >= historyNormalCos;
}

// The history's weight at point P (normal n), its mean irradiance in I; 0 where the nearest history
// texel is off screen, empty or another surface.
float historyLookup(vec3 P, vec3 n, out vec3 I) {
  I = vec3(0.0);
  if (!historyOn) return 0.0;
  vec4 clip = historyViewProjection * vec4(P, 1.0);
  if (clip.w <= 1e-6) return 0.0;
  ivec2 t = ivec2(floor((clip.xy / clip.w * 0.5 + 0.5) * vec2(historySize)));
  if (any(lessThan(t, ivec2(0))) || any(greaterThanEqual(t, historySize))) return 0.0;
  uvec4 texel = texelFetch(history, t, 0);
  vec2 bw = unpackHalf2x16(texel.w);
  vec3 normal = octDecode(unpackUnorm2x16(texel.y) * 2.0 - 1.0);
  if (!(bw.y > 0.0) || !historyAgrees(uintBitsToFloat(texel.x), normal, -(historyView * vec4(P, 1.0)).z, n)) return 0.0;
  I = vec3(unpackHalf2x16(texel.z), bw.x);
  return bw.y;
}
