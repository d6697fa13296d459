// Resolved forward-pass colour -> canvas: background where nothing was drawn, then the display
// transform both halves share (srssis.stream.display), or a diagnostic view.
precision highp float;
precision highp sampler2D;

#include "common.glsl"

uniform sampler2D colour;
uniform sampler2D reference;
uniform vec3 background;
uniform float exposure;
uniform int viewMode;  // 0 tone-mapped, 1 sRGB only (albedo), 2 as is (filter classes), 3 |final - reference|
uniform float errorGain;

in vec2 vUv;
out vec4 outColor;

void main() {
  vec4 c = texelFetch(colour, ivec2(gl_FragCoord.xy), 0); // the canvas has the colour's size (a smaller frame's too)
  vec3 linear = c.rgb + (1.0 - c.a) * background;
  vec3 display;
  if (viewMode == 1) display = linearToSrgb(linear);
  else if (viewMode == 2) display = linear;
  else display = linearToSrgb(tonemap(exposure * linear));
  if (viewMode == 3) {
    vec3 ref = texture(reference, vec2(vUv.x, 1.0 - vUv.y)).rgb;  // an image: row 0 at the top
    display = clamp(abs(display - ref) * errorGain, 0.0, 1.0);
  }
  outColor = vec4(display, 1.0);
}
