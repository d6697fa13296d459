// The sample viewpoint's G-buffer: world normal and view-space depth (metres); cleared to 0,
// so depth 0 means no geometry.
precision highp float;

in vec3 vWorldNormal;
in float vViewDepth;

layout(location = 0) out vec4 outColor;

void main() {
  vec3 n = normalize(vWorldNormal) * (gl_FrontFacing ? 1.0 : -1.0);
  outColor = vec4(n, vViewDepth);
}
