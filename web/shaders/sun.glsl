// The sun drawn by the client (SunShadowPass.js): where a sample left its directional light's direct
// light out (meta.sun "client"), E cos V / pi at the fragment, V the shadow map's over the pixel.
// NumPy twin: srssis.twin.sun.sun_light.
uniform bool sunOn;
uniform highp sampler2DShadow sunShadow;
uniform mat4 sunMatrix; // world -> the light's clip space (orthographic)
uniform vec3 sunToward; // unit, toward the light
uniform vec3 sunIrradiance; // E / pi, linear RGB
uniform float sunOffset; // world units along the normal that the lookup starts off the surface (no acne)

// V is the mean of four shadow-map compares at the pixel's 2 x 2 quarter points (pDx, pDy: the
// world position's screen derivatives), each filtered over 2 x 2 texels by the sampler: a shadow
// edge through the pixel is averaged over it, as the reference's film averages it.
vec3 sunLight(vec3 P, vec3 n, vec3 pDx, vec3 pDy) {
  float c = dot(n, sunToward);
  if (!sunOn || c <= 0.0) return vec3(0.0);
  vec3 p = P + n * sunOffset;
  float v = 0.0;
  for (int i = 0; i < 4; i++) {
    vec2 o = vec2(float(i & 1), float(i >> 1)) * 0.5 - 0.25;
    vec3 q = (sunMatrix * vec4(p + o.x * pDx + o.y * pDy, 1.0)).xyz * 0.5 + 0.5;
    v += texture(sunShadow, q);
  }
  return sunIrradiance * (c * 0.25 * v);
}
