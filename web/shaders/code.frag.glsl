// Reads the sequence number a video frame carries in its bottom rows (srssis.stream.read_code):
// fragment i of a bits x 1 target samples cell i at the strip's middle row.
precision highp float;
precision highp sampler2D;

uniform sampler2D frame;
uniform int codeRows;
uniform int codeBits;

out vec4 outColor;

void main() {
  ivec2 size = textureSize(frame, 0);
  int i = int(gl_FragCoord.x);
  int x = int((float(i) + 0.5) * float(size.x) / float(codeBits));
  int y = size.y - codeRows / 2;  // texture rows run top-down, as the video's
  vec3 c = texelFetch(frame, ivec2(x, y), 0).rgb;
  outColor = vec4(vec3((c.r + c.g + c.b) / 3.0 > 0.5 ? 1.0 : 0.0), 1.0);
}
