// A texture integrated over the pixel's footprint, as the reference path tracer's box filter
// integrates it (README "The client"): taps on an nx x ny grid spread over the pixel by the UV's
// screen derivatives, nx and ny chosen per axis for the footprint's length in texels, each tap a
// trilinear lookup at the mip level of its share of the footprint, their mean returned.
// NumPy twin: backend/srssis/twin/footprint.py (footprint_mean).
uniform int textureTaps;            // most taps per screen axis; 1: one tap, the hardware's own filtering
uniform float textureTexelsPerTap;  // a tap per this many texels of footprint, per axis
uniform float textureLodBias;       // added to each tap's mip level (trilinear's kernel spans twice its level's texel)

int tapCount(float texels) {
  return clamp(int(ceil(texels / textureTexelsPerTap)), 1, textureTaps);
}

// One trilinear lookup at the mip level of the footprint's longer axis: isotropic, as GL filters
// without anisotropy (SwiftShader's anisotropic filtering takes up to 16 such lookups).
vec3 footprintTap(sampler2D tex, vec2 uv, vec2 dx, vec2 dy) {
  vec2 size = vec2(textureSize(tex, 0));
  return textureLod(tex, uv, log2(max(max(length(dx * size), length(dy * size)), 1e-6))).rgb;
}

vec3 footprintMean(sampler2D tex, vec2 uv, vec2 dx, vec2 dy) {
  if (textureTaps <= 1) return textureGrad(tex, uv, dx, dy).rgb; // the derivatives given: valid off uniform control flow too
  vec2 size = vec2(textureSize(tex, 0));
  int nx = tapCount(length(dx * size));
  int ny = tapCount(length(dy * size));
  vec2 tdx = dx / float(nx), tdy = dy / float(ny);
  float lod = log2(max(max(length(tdx * size), length(tdy * size)), 1e-6)) + textureLodBias;
  vec2 first = uv - 0.5 * (dx + dy) + 0.5 * (tdx + tdy);
  vec3 sum = vec3(0.0);
  for (int j = 0; j < ny; j++) {
    for (int i = 0; i < nx; i++) sum += textureLod(tex, first + float(i) * tdx + float(j) * tdy, lod).rgb;
  }
  return sum / float(nx * ny);
}
