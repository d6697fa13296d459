// Super-resolution forward pass (paper sec. 3.3-3.5, Alg. 1 with line 10 fixed, eq. 5-8, 11-12).
// Per fragment: reproject into the two latest samples, joint bilateral filter of their irradiance
// (inner 3x3 window + self-adaptive outer ring), interpolate, add the sun the client draws
// (sun.glsl), colour = emissive + albedo * I, with albedo and emissive integrated over the pixel's
// footprint (footprint.glsl).
// Work that cannot change the result is skipped (`conditional`): the older sample is filtered only
// where it is used, the ring stops once it can no longer outweigh the inner window. Skipping is by
// leaving loops (the samples, the taps), which a SIMD rasterizer such as SwiftShader does for a
// whole quad at once; a branch's masked-off side it runs anyway. Per tap: one fetch, a few
// multiplies for eq. 7, one exp2 for eq. 8; per pixel and sample one acos.
// NumPy twin: backend/srssis/twin/superres.py (filter_sample, blend_samples), twin/footprint.py,
// twin/history.py (the display-resolution history, blended in), twin/sun.py (the sun, added last).
precision highp float;
precision highp int;
precision highp sampler2D;
precision highp usampler2DArray;

#include "common.glsl"
#include "footprint.glsl"
#include "packing.glsl"
#include "history.glsl"
#include "centres.glsl"
#include "sun.glsl"

in vec3 vWorldPosition;
in vec3 vWorldNormal;
in vec2 vUv;

// material (linear); HAS_MAP, HAS_EMISSIVE_MAP: defines of the material's program
uniform vec3 baseColor;
uniform sampler2D map;
uniform vec3 emissiveColor;
uniform sampler2D emissiveMap;

// samples, index 0 the newer (k), 1 the older (k-1): both packed in one array (sample_pack.frag.glsl)
uniform usampler2DArray samples;
uniform int sampleCount; // 0, 1 or 2
uniform int sampleLayer[2];
uniform ivec2 sampleSize[2];
uniform mat4 sampleViewProjection[2];
uniform mat4 sampleView[2];
uniform vec3 samplePosition[2];
uniform vec3 meanIrradiance;

// filter parameters (shared/constants.json "superres")
uniform float sigma;
uniform float normalPower;
uniform float normalFloor;
uniform float depthBase;
uniform float depthSlope;
uniform bool outerEnabled;
uniform float outerDistancePx;
uniform float outerWeight;
uniform float magnification;
uniform bool interpolate;
uniform bool conditional;    // skip work that changes no pixel
uniform float ringBoundMargin;
uniform float alpha;
uniform float noWeightEpsilon;
uniform float historyFilterWeight; // what the filter's estimate counts for beside the history (history.glsl)
uniform float historySpp; // the newest sample's paths per texel: what one exact hit of it weighs

// 0 colour, 1 world position, 2 normal, 3 albedo, 4 emissive, 5 irradiance, 6 filter class,
// 7 (uv, material index, 1), 8 (dFdx(uv), dFdy(uv)): what the albedo's footprint taps start from,
// 9 (the chosen centre's offset, how, the lighting centre as 3 (y + 1) + x + 1; COMPOSE only), 10 (inverse view depth, its dFdx and dFdy,
// material index + 1), 11 the sun's irradiance (sun.glsl; 0 where off); in COMPOSE programs 2, 7, 8 and 10 are the fragment's own, 0, 3 and 4 as it
// is drawn, the others the chosen centre's
uniform int outputMode;
uniform int materialIndex;

layout(location = 0) out vec4 outColor;
// for COMPOSE, the centres' surface and irradiance (centres.glsl); targets without them drop them
layout(location = 1) out vec4 outSurface;
layout(location = 2) out vec4 outIrradiance;

const int RING_TAPS = 16;
uniform ivec2 ringOffsets[RING_TAPS]; // the two sparse diamonds, at the magnification's reach (twin: outer_offsets)

// eq. 7: max(floor, dot^power), a back-facing sample normal as dot = 0; power 2^NORMAL_SQUARINGS
// (a define of the program) by repeated squaring: exact, and far cheaper than pow's exp2(log2()).
float normalWeight(float d) {
  float x = max(d, 0.0);
#if NORMAL_SQUARINGS < 0
  x = pow(x, normalPower);
#else
  for (int i = 0; i < NORMAL_SQUARINGS; ++i) x *= x; // a constant bound: unrolled
#endif
  return max(normalFloor, x);
}

// What a tap needs of its pixel and sample.
struct Ctx {
  ivec2 size;
  int layer;
  vec3 n;
  float dp;
  float depthScale2; // log2(e) / (depthBase + depthSlope * angle): eq. 8 as exp2, the angle the pixel's
};

// One tap (one fetch): its weight (0 outside the sample or on a texel without geometry) and weighted
// irradiance added to the sums.
void tap(Ctx c, ivec2 s, float spatial, inout float wsum, inout vec3 isum) {
  bool inside = all(greaterThanEqual(s, ivec2(0))) && all(lessThan(s, c.size));
  uvec4 texel = texelFetch(samples, ivec3(clamp(s, ivec2(0), c.size - 1), c.layer), 0);
  float ds = uintBitsToFloat(texel.x);
  vec3 ns = octDecode(unpackUnorm2x16(texel.y) * 2.0 - 1.0);
  float w = inside && ds > 0.0 ? spatial * normalWeight(dot(ns, c.n)) * exp2(-abs(ds - c.dp) * c.depthScale2) : 0.0; // eq. 7 x eq. 8
  wsum += w;
  isum += w * vec3(unpackHalf2x16(texel.z), unpackHalf2x16(texel.w).x);
}

// Alg. 1 for sample k; returns the filter class, writes the irradiance estimate.
int filterSample(int k, vec3 P, vec3 n, out vec3 I) {
  I = vec3(0.0);
  vec4 clip = sampleViewProjection[k] * vec4(P, 1.0);
  if (clip.w <= 1e-6) return FILTER_NONE;
  vec3 ndc = clip.xyz / clip.w;
  if (abs(ndc.x) > 1.0 || abs(ndc.y) > 1.0) return FILTER_NONE;
  Ctx c;
  c.size = sampleSize[k];
  c.layer = sampleLayer[k];
  c.n = n;
  c.dp = -(sampleView[k] * vec4(P, 1.0)).z;
  c.depthScale2 = 1.4426950408889634 / (depthBase + depthSlope * acos(clamp(dot(n, normalize(samplePosition[k] - P)), -1.0, 1.0)));
  vec2 u = (ndc.xy * 0.5 + 0.5) * vec2(c.size);
  ivec2 base = ivec2(floor(u));

  // the inner window, its Gaussian separable (3 weights per axis, minus its value at 1.5 texels);
  // written out: every pixel takes all 9 taps, a loop would only add its own cost
  float s2 = 2.0 * sigma * sigma, edge = exp(-2.25 / s2);
  vec2 d = u - (vec2(base) + 0.5);
  vec3 tx = d.x - vec3(-1.0, 0.0, 1.0), ty = d.y - vec3(-1.0, 0.0, 1.0);
  vec3 gx = max(exp(-tx * tx / s2) - edge, 0.0), gy = max(exp(-ty * ty / s2) - edge, 0.0);
  float wi = 0.0, wo = 0.0;
  vec3 ii = vec3(0.0), io = vec3(0.0);
  tap(c, base + ivec2(-1, -1), gx.x * gy.x, wi, ii);
  tap(c, base + ivec2(0, -1), gx.y * gy.x, wi, ii);
  tap(c, base + ivec2(1, -1), gx.z * gy.x, wi, ii);
  tap(c, base + ivec2(-1, 0), gx.x * gy.y, wi, ii);
  tap(c, base, gx.y * gy.y, wi, ii);
  tap(c, base + ivec2(1, 0), gx.z * gy.y, wi, ii);
  tap(c, base + ivec2(-1, 1), gx.x * gy.z, wi, ii);
  tap(c, base + ivec2(0, 1), gx.y * gy.z, wi, ii);
  tap(c, base + ivec2(1, 1), gx.z * gy.z, wi, ii);

  // the ring; conditional: it stops once it can no longer outweigh the inner window (twin:
  // _ring_sum), its partial sum then <= wi, so Alg. 1's test below fails as the full ring's would
  float tapBound = outerWeight * max(1.0, normalFloor) * ringBoundMargin; // the most a ring tap weighs (twin: ring_tap_bound)
  int ring = outerEnabled ? RING_TAPS : 0;
  for (int t = 0; t < ring; t++) {
    if (conditional && wo + float(RING_TAPS - t) * tapBound <= wi) break;
    tap(c, base + ringOffsets[t], outerWeight, wo, io);
  }
  int cls = wi > noWeightEpsilon ? FILTER_INNER : FILTER_NONE;
  float w = wi;
  vec3 acc = ii;
  if (wo > wi && wo > noWeightEpsilon) {
    cls = FILTER_OUTER;
    w += wo;
    acc += io;
  }
  if (cls != FILTER_NONE) I = acc / max(w, noWeightEpsilon);
  return cls;
}

vec3 classColour(int cls) {
  return cls == FILTER_OUTER ? vec3(1.0, 0.55, 0.0) : (cls == FILTER_INNER ? vec3(0.1, 0.75, 0.2) : vec3(0.85, 0.1, 0.1));
}

// A texture over the pixel: the footprint's taps; in COMPOSE programs, which use it at edges only,
// one trilinear lookup.
vec3 materialTexel(sampler2D tex, vec2 uvDx, vec2 uvDy) {
#if COMPOSE
  return footprintTap(tex, vUv, uvDx, uvDy);
#else
  return footprintMean(tex, vUv, uvDx, uvDy);
#endif
}

void materialAt(vec2 uvDx, vec2 uvDy, out vec3 albedo, out vec3 emissive) {
#if HAS_MAP
  albedo = baseColor * materialTexel(map, uvDx, uvDy);
#else
  albedo = baseColor;
#endif
#if HAS_EMISSIVE_MAP
  emissive = emissiveColor * materialTexel(emissiveMap, uvDx, uvDy);
#else
  emissive = emissiveColor;
#endif
}

// The fragment shaded (n: its normal, facing the camera): the SR maths of both samples, the
// history, the material; outputs 0-6 (main writes the others).
vec4 shade(vec2 uvDx, vec2 uvDy, vec3 n, vec3 pDx, vec3 pDy, out vec3 irradiance) {
  vec3 albedo, emissive;
  materialAt(uvDx, uvDy, albedo, emissive);

  // the newer sample (0), then the older (1) only where it is used: interpolation weighs it, or the
  // newer one found no support
  float a = (interpolate && sampleCount > 1) ? clamp(alpha, 0.0, 1.0) : 1.0;
  vec3 i0 = vec3(0.0), i1 = vec3(0.0);
  int c0 = FILTER_NONE, c1 = FILTER_NONE;
  for (int k = 0; k < sampleCount; k++) {
    vec3 I;
    int c = filterSample(k, vWorldPosition, n, I);
    if (k == 0) { c1 = c; i1 = I; } else { c0 = c; i0 = I; }
    if (conditional && c != FILTER_NONE && a >= 1.0) break;
  }
  vec3 irr = c1 != FILTER_NONE ? (c0 != FILTER_NONE ? mix(i0, i1, a) : i1) : (c0 != FILTER_NONE ? i0 : meanIrradiance);
  // the history's mean where it knows the point, beside the filter's estimate (historyFilterWeight
  // exact hits of the newest sample, less where the two disagree beyond the history's noise) where
  // a sample saw it (twin: srssis.twin.history.blend)
  vec3 hI;
  float hw = historyLookup(vWorldPosition, n, hI);
  float own = c1 != FILTER_NONE || c0 != FILTER_NONE ? historyFilterWeight * historySpp : 0.0;
  if (hw > 0.0) {
    own *= historyAgreement(hI, hw, irr);
    irr = (hI * hw + irr * own) / (hw + own);
  }
  vec3 sun = sunLight(vWorldPosition, n, pDx, pDy); // the samples and the history hold the rest
  irr += sun;

  // the pixel's mean albedo times its irradiance: irradiance is smooth over a pixel, texture is not
  irradiance = irr;
  vec3 colour = emissive + albedo * irr;
  vec3 outValue = colour;
  if (outputMode == 1) outValue = vWorldPosition;
  else if (outputMode == 3) outValue = albedo;
  else if (outputMode == 4) outValue = emissive;
  else if (outputMode == 5) outValue = irr;
  else if (outputMode == 6) outValue = classColour(c1);
  else if (outputMode == 11) outValue = sun;
  return vec4(outValue, 1.0);
}

void main() {
  vec2 uvDx = dFdx(vUv), uvDy = dFdy(vUv); // in uniform control flow, before any branch
  vec3 pDx = dFdx(vWorldPosition), pDy = dFdy(vWorldPosition);
  float inv = 1.0 / -(viewMatrix * vec4(vWorldPosition, 1.0)).z;
  vec2 dinv = vec2(dFdx(inv), dFdy(inv));
  float id = float(materialIndex + 1);
  vec3 n = normalize(vWorldNormal) * (gl_FrontFacing ? 1.0 : -1.0);
  vec4 own = outputMode == 10 ? vec4(inv, dinv, id) : (outputMode == 7 ? vec4(vUv, float(materialIndex), 1.0) : (outputMode == 2 ? vec4(n, 1.0) : vec4(uvDx, uvDy)));
#if COMPOSE
  // the MSAA pass over colours shaded at the centres (centres.glsl): no SR maths here. Its own
  // centre's colour, else its own material (one trilinear lookup) lit by the chosen centre's irradiance.
  ivec2 p = ivec2(gl_FragCoord.xy), chosen, light;
  int how = resolveCentre(p, fragmentSurface(inv, dinv, vUv, uvDx, uvDy, id, n), chosen, light);
  vec4 shown = texelFetch(centreColour, chosen, 0);
  if (how != CENTRE_OWN && (outputMode == 0 || outputMode == 3 || outputMode == 4)) { // edges only: most fragments take their centre's
    vec3 albedo, emissive;
    materialAt(uvDx, uvDy, albedo, emissive);
    shown = outputMode == 3 ? vec4(albedo, 1.0) : (outputMode == 4 ? vec4(emissive, 1.0) : vec4(emissive + albedo * texelFetch(centreIrradiance, light, 0).rgb, 1.0));
  }
  ivec2 l = light - p + 1;
  outColor = outputMode == 9 ? vec4(vec2(chosen - p), float(how), float(3 * l.y + l.x)) : shown;
#else
  vec3 irradiance;
  outColor = shade(uvDx, uvDy, n, pDx, pDy, irradiance);
  outSurface = vec4(vUv, surfaceKey(id, n), inv);
  outIrradiance = vec4(irradiance, 1.0);
#endif
  if (outputMode == 2 || outputMode == 7 || outputMode == 8 || outputMode == 10) outColor = own; // the fragment's own, in both programs
}
