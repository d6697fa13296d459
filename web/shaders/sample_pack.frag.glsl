// Both halves of a sample in one texel, so that each filter tap fetches once (SamplePackPass):
// x: view depth (float bits, 0 = no geometry), y: world normal, octahedral, 2 x 16-bit unorm,
// z, w: irradiance as half floats (r, g), (b, 0). NumPy twin: srssis.twin.superres.pack_sample.
precision highp float;
precision highp int;

#include "packing.glsl"

uniform sampler2D irradiance;
uniform sampler2D gbuffer;
uniform ivec2 size; // the sample's own; texels of the layer beyond it: no geometry

layout(location = 0) out highp uvec4 outPacked;

void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  if (any(greaterThanEqual(p, size))) {
    outPacked = uvec4(0u);
    return;
  }
  vec4 g = texelFetch(gbuffer, p, 0);
  vec3 irr = texelFetch(irradiance, p, 0).rgb;
  outPacked = uvec4(floatBitsToUint(g.w), packUnorm2x16(octEncode(g.xyz) * 0.5 + 0.5), packHalf2x16(irr.rg), packHalf2x16(vec2(irr.b, 0.0)));
}
