// Pixel streaming (the paper's baseline): shows the streamed, already tone-mapped image as it is.
precision highp float;
precision highp sampler2D;

uniform sampler2D frame;
uniform ivec2 contentSize;  // the image at the top-left of the video frame (padding, code strip below)

in vec2 vUv;
out vec4 outColor;

void main() {
  vec2 size = vec2(textureSize(frame, 0));
  vec2 uv = vec2(vUv.x, 1.0 - vUv.y) * vec2(contentSize) / size;  // video rows run top-down
  outColor = vec4(texture(frame, uv).rgb, 1.0);
}
