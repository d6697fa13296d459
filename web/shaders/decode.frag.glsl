// Encoded 8-bit sample (image rows top-down, as streamed) -> float irradiance, rows bottom-up
// like every WebGL target, so texel (x, y) lines up with the sample G-buffer.
precision highp float;
precision highp sampler2D;

#include "common.glsl"

uniform sampler2D encoded;
uniform float mapA;
uniform float mapB;
uniform ivec2 contentSize;  // the image at the top-left of the texture (a video frame has padding and a code strip)

out vec4 outColor;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec3 bytes = floor(texelFetch(encoded, ivec2(p.x, contentSize.y - 1 - p.y), 0).rgb * 255.0 + 0.5);
  outColor = vec4(decodeIrradiance(bytes, mapA, mapB), 1.0);
}
