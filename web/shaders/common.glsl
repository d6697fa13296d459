// Shared maths of the client's passes; the NumPy twin is backend/srssis/twin/superres.py and
// srssis.stream.display / srssis.stream.codec. Constants arrive as uniforms from shared/constants.json.

const int FILTER_NONE = 0;
const int FILTER_INNER = 1;
const int FILTER_OUTER = 2;

// eq. 9 in the self-consistent form: I(k) = a (b^k - 1) / 255 with k the byte value; b = 1 is the
// linear map I = a k / 255.
vec3 decodeIrradiance(vec3 bytes, float a, float b) {
  if (b == 1.0) return a * bytes / 255.0;
  float lnb = log(b);
  return (exp(bytes * lnb) - 1.0) / (255.0 * lnb);
}

// Narkowicz's ACES fit, then the sRGB transfer function (srssis.stream.display).
vec3 tonemap(vec3 x) {
  x = max(x, 0.0);
  return clamp(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}

vec3 linearToSrgb(vec3 c) {
  c = clamp(c, 0.0, 1.0);
  return mix(1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, 12.92 * c, vec3(lessThanEqual(c, vec3(0.0031308))));
}
