// Super-resolution forward pass (paper sec. 3.3-3.5, Alg. 1 with line 10 fixed, eq. 5-8, 11-12).
// Per fragment: reproject into the two latest samples, joint bilateral filter of their irradiance
// (inner 3x3 window + self-adaptive outer ring), interpolate, colour = emissive + albedo * I, with
// albedo and emissive integrated over the pixel's footprint (footprint.glsl).
// NumPy twin: backend/srssis/twin/superres.py (filter_sample, blend_samples), twin/footprint.py.
precision highp float;
precision highp sampler2D;

#include "common.glsl"
#include "footprint.glsl"

in vec3 vWorldPosition;
in vec3 vWorldNormal;
in vec2 vUv;

// material (linear)
uniform vec3 baseColor;
uniform bool hasMap;
uniform sampler2D map;
uniform vec3 emissiveColor;
uniform bool hasEmissiveMap;
uniform sampler2D emissiveMap;

// samples: 0 = older (k-1), 1 = newer (k)
uniform bool hasSample0;
uniform bool hasSample1;
uniform sampler2D irradiance0;
uniform sampler2D irradiance1;
uniform sampler2D gbuffer0;
uniform sampler2D gbuffer1;
uniform mat4 sampleViewProjection0;
uniform mat4 sampleViewProjection1;
uniform mat4 sampleView0;
uniform mat4 sampleView1;
uniform vec3 samplePosition0;
uniform vec3 samplePosition1;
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
uniform float alpha;
uniform float noWeightEpsilon;

// 0 colour, 1 world position, 2 normal, 3 albedo, 4 emissive, 5 irradiance, 6 filter class,
// 7 (uv, material index, 1), 8 (dFdx(uv), dFdy(uv)): what the albedo's footprint taps start from
uniform int outputMode;
uniform int materialIndex;

layout(location = 0) out vec4 outColor;

float windowGaussian(float t) {
  float s2 = 2.0 * sigma * sigma;
  return max(exp(-t * t / s2) - exp(-2.25 / s2), 0.0);
}

// eq. 7 x eq. 8; a back-facing sample normal counts as dot = 0.
float edgeStop(vec3 ns, float ds, vec3 np, float dp, float cosView) {
  float wn = max(normalFloor, pow(max(dot(ns, np), 0.0), normalPower));
  float wd = exp(-abs(ds - dp) / (depthBase + depthSlope * acos(cosView)));
  return wn * wd;
}

struct Ctx {
  vec2 u;
  ivec2 base;
  ivec2 size;
  vec3 np;
  float dp;
  float cosView;
};

void accumulate(sampler2D irr, sampler2D gbuf, Ctx c, ivec2 s, float spatial, inout float wsum, inout vec3 isum) {
  if (any(lessThan(s, ivec2(0))) || any(greaterThanEqual(s, c.size))) return;
  vec4 g = texelFetch(gbuf, s, 0);
  if (g.w <= 0.0) return;
  float w = spatial * edgeStop(g.xyz, g.w, c.np, c.dp, c.cosView);
  wsum += w;
  isum += w * texelFetch(irr, s, 0).rgb;
}

void ringTaps(sampler2D irr, sampler2D gbuf, Ctx c, int r, inout float wsum, inout vec3 isum) {
  int h = max(1, r / 2);
  ivec2 taps[8] = ivec2[8](ivec2(r, 0), ivec2(-r, 0), ivec2(0, r), ivec2(0, -r),
                           ivec2(h, r - h), ivec2(-h, r - h), ivec2(h, -(r - h)), ivec2(-h, -(r - h)));
  for (int k = 0; k < 8; k++) accumulate(irr, gbuf, c, c.base + taps[k], outerWeight, wsum, isum);
}

// Alg. 1 for one sample; returns the filter class, writes the irradiance estimate.
int filterSample(sampler2D irr, sampler2D gbuf, mat4 viewProj, mat4 view, vec3 camPos, vec3 P, vec3 n, out vec3 I) {
  I = vec3(0.0);
  vec4 clip = viewProj * vec4(P, 1.0);
  if (clip.w <= 1e-6) return FILTER_NONE;
  vec3 ndc = clip.xyz / clip.w;
  if (abs(ndc.x) > 1.0 || abs(ndc.y) > 1.0) return FILTER_NONE;
  Ctx c;
  c.size = textureSize(gbuf, 0);
  c.u = (ndc.xy * 0.5 + 0.5) * vec2(c.size);
  c.base = ivec2(floor(c.u));
  c.np = n;
  c.dp = -(view * vec4(P, 1.0)).z;
  c.cosView = clamp(dot(n, normalize(camPos - P)), -1.0, 1.0);

  float wi = 0.0;
  vec3 ii = vec3(0.0);
  for (int dy = -1; dy <= 1; dy++) {
    for (int dx = -1; dx <= 1; dx++) {
      ivec2 s = c.base + ivec2(dx, dy);
      vec2 d = c.u - (vec2(s) + 0.5);
      accumulate(irr, gbuf, c, s, windowGaussian(d.x) * windowGaussian(d.y), wi, ii);
    }
  }
  int cls = wi > noWeightEpsilon ? FILTER_INNER : FILTER_NONE;
  float w = wi;
  vec3 acc = ii;
  if (outerEnabled) {
    int reach = max(4, int(roundEven(outerDistancePx / magnification)));
    float wo = 0.0;
    vec3 io = vec3(0.0);
    ringTaps(irr, gbuf, c, reach, wo, io);
    ringTaps(irr, gbuf, c, reach / 2, wo, io);
    if (wo > wi && wo > noWeightEpsilon) {
      cls = FILTER_OUTER;
      w += wo;
      acc += io;
    }
  }
  if (cls != FILTER_NONE) I = acc / max(w, noWeightEpsilon);
  return cls;
}

vec3 classColour(int cls) {
  return cls == FILTER_OUTER ? vec3(1.0, 0.55, 0.0) : (cls == FILTER_INNER ? vec3(0.1, 0.75, 0.2) : vec3(0.85, 0.1, 0.1));
}

void main() {
  vec2 uvDx = dFdx(vUv), uvDy = dFdy(vUv); // in uniform control flow, before any branch
  vec3 n = normalize(vWorldNormal) * (gl_FrontFacing ? 1.0 : -1.0);
  vec3 albedo = baseColor * (hasMap ? footprintMean(map, vUv, uvDx, uvDy) : vec3(1.0));
  vec3 emissive = emissiveColor * (hasEmissiveMap ? footprintMean(emissiveMap, vUv, uvDx, uvDy) : vec3(1.0));

  vec3 i0 = vec3(0.0), i1 = vec3(0.0);
  int c0 = hasSample0 ? filterSample(irradiance0, gbuffer0, sampleViewProjection0, sampleView0, samplePosition0, vWorldPosition, n, i0) : FILTER_NONE;
  int c1 = hasSample1 ? filterSample(irradiance1, gbuffer1, sampleViewProjection1, sampleView1, samplePosition1, vWorldPosition, n, i1) : FILTER_NONE;
  float a = (interpolate && hasSample0) ? clamp(alpha, 0.0, 1.0) : 1.0;
  vec3 irr = c1 != FILTER_NONE ? (c0 != FILTER_NONE ? mix(i0, i1, a) : i1) : (c0 != FILTER_NONE ? i0 : meanIrradiance);

  // the pixel's mean albedo times its irradiance: irradiance is smooth over a pixel, texture is not
  vec3 colour = emissive + albedo * irr;
  vec3 outValue = colour;
  if (outputMode == 1) outValue = vWorldPosition;
  else if (outputMode == 2) outValue = n;
  else if (outputMode == 3) outValue = albedo;
  else if (outputMode == 4) outValue = emissive;
  else if (outputMode == 5) outValue = irr;
  else if (outputMode == 6) outValue = classColour(c1);
  outColor = outputMode == 7 ? vec4(vUv, float(materialIndex), 1.0) : (outputMode == 8 ? vec4(uvDx, uvDy) : vec4(outValue, 1.0));
}
