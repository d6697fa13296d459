// Encoded 8-bit sample (image rows top-down, as streamed) -> float irradiance, rows bottom-up
// like every WebGL target, so texel (x, y) lines up with the sample G-buffer.
precision highp float;
precision highp sampler2D;

#include "common.glsl"

uniform sampler2D encoded;
uniform float mapA;
uniform float mapB;
uniform ivec2 contentSize;  // the image at the top-left of the texture (a video frame has padding and a code strip)
uniform bool planar;        // the channels as grey tiles [R | G | B], each contentSize (srssis.stream.layout)

out vec4 outColor;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec2 q = ivec2(p.x, contentSize.y - 1 - p.y);
  vec3 texel = texelFetch(encoded, q, 0).rgb;
  if (planar) { // a grey tile's green: the channel as luma (twin: srssis.stream.layout.from_video)
    texel = vec3(texel.g, texelFetch(encoded, q + ivec2(contentSize.x, 0), 0).g, texelFetch(encoded, q + ivec2(2 * contentSize.x, 0), 0).g);
  }
  vec3 bytes = floor(texel * 255.0 + 0.5);
  outColor = vec4(decodeIrradiance(bytes, mapA, mapB), 1.0);
}
