// History update (HistoryPass): when a sample arrives, every display pixel's point adds the newest
// sample's texel it falls in, weighted by how near the texel's centre ray lands (a jittered sample
// at rest lands exactly on some pixels), to what the history had for that point; written at the
// display camera. NumPy twin: srssis.twin.history (direct_hits, update).
precision highp float;
precision highp int;
precision highp usampler2DArray;

#include "packing.glsl"
#include "history.glsl"

in vec3 vWorldPosition;
in vec3 vWorldNormal;
in vec2 vUv;

uniform usampler2DArray samples; // SamplePackPass's array
uniform bool hasSample;
uniform int sampleLayer;
uniform ivec2 sampleSize;
uniform mat4 sampleViewProjection;
uniform mat4 sampleView;
uniform float magnification; // display pixels per sample texel
uniform float radiusPx;
uniform float sampleSpp; // the newest sample's paths per texel: what an exact hit weighs
uniform float maxWeight; // in exact hits of the newest sample
uniform float priorDecay; // what the history's weight is multiplied by: motion_decay once the camera moved, else 1

layout(location = 0) out highp uvec4 outPacked;

// The newest sample's texel under P: its weight spp (1 - d / radius)^2 (d: display pixels from P to
// the texel's centre, 0 beyond the radius), its irradiance in I; 0 off the sample or where depth or
// normal disagree.
float directHit(vec3 P, vec3 n, out vec3 I) {
  I = vec3(0.0);
  if (!hasSample) return 0.0;
  vec4 clip = sampleViewProjection * vec4(P, 1.0);
  if (clip.w <= 1e-6) return 0.0;
  vec2 ndc = clip.xy / clip.w;
  if (abs(ndc.x) > 1.0 || abs(ndc.y) > 1.0) return 0.0;
  vec2 u = (ndc * 0.5 + 0.5) * vec2(sampleSize);
  ivec2 t = ivec2(floor(u));
  if (any(lessThan(t, ivec2(0))) || any(greaterThanEqual(t, sampleSize))) return 0.0;
  uvec4 texel = texelFetch(samples, ivec3(t, sampleLayer), 0);
  vec3 normal = octDecode(unpackUnorm2x16(texel.y) * 2.0 - 1.0);
  if (!historyAgrees(uintBitsToFloat(texel.x), normal, -(sampleView * vec4(P, 1.0)).z, n)) return 0.0;
  float d = length((u - (vec2(t) + 0.5)) * magnification);
  I = vec3(unpackHalf2x16(texel.z), unpackHalf2x16(texel.w).x);
  float w = 1.0 - min(d / radiusPx, 1.0);
  return sampleSpp * w * w;
}

void main() {
  vec3 n = normalize(vWorldNormal) * (gl_FrontFacing ? 1.0 : -1.0);
  vec3 prior, hit;
  float pw = min(historyLookup(vWorldPosition, n, prior), maxWeight * sampleSpp) * priorDecay;
  float hw = directHit(vWorldPosition, n, hit);
  float total = pw + hw;
  vec3 mean = total > 0.0 ? (prior * pw + hit * hw) / total : vec3(0.0);
  float depth = -(viewMatrix * vec4(vWorldPosition, 1.0)).z;
  outPacked = uvec4(floatBitsToUint(depth), packUnorm2x16(octEncode(n) * 0.5 + 0.5), packHalf2x16(mean.rg), packHalf2x16(vec2(mean.b, total)));
}
