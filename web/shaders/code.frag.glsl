// Reads what a video frame carries under its image (srssis.stream.encoder.with_code): fragment i < bits
// of a (bits + patches) x 1 target is code cell i (black or white) at the strip's middle row;
// fragment bits + j is calibration patch j's centre, as decoded.
precision highp float;
precision highp sampler2D;

uniform sampler2D frame;
uniform int codeRows;
uniform int codeBits;
uniform int calibrationRows;
uniform int calibrationPatches;

out vec4 outColor;

void main() {
  ivec2 size = textureSize(frame, 0);  // texture rows run top-down, as the video's
  int i = int(gl_FragCoord.x);
  if (i < codeBits) {
    int x = int((float(i) + 0.5) * float(size.x) / float(codeBits));
    vec3 c = texelFetch(frame, ivec2(x, size.y - calibrationRows - codeRows / 2), 0).rgb;
    outColor = vec4(vec3((c.r + c.g + c.b) / 3.0 > 0.5 ? 1.0 : 0.0), 1.0);
  } else {
    int j = i - codeBits;
    int x = int((float(j) + 0.5) * float(size.x) / float(calibrationPatches));
    outColor = vec4(texelFetch(frame, ivec2(x, size.y - calibrationRows / 2), 0).rgb, 1.0);
  }
}
