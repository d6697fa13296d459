// The SR pass's depth pre-pass (SuperResolutionPass): depth only, colour writes off.
precision highp float;

layout(location = 0) out vec4 outColor;

void main() {
  outColor = vec4(0.0);
}
