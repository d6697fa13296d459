// The SR pass's vertex shader, for its depth pre-pass and its shading pass alike: the same
// gl_Position in both (invariant), so the shading pass's depth test <= finds the pre-pass's depth.
// The world normal from three.js's normalMatrix ((view * model)^-T): the view's rotation is
// orthonormal, so model^-T = transpose(view) * normalMatrix, with no inverse per vertex.
invariant gl_Position;

out vec3 vWorldPosition;
out vec3 vWorldNormal;
out vec2 vUv;

void main() {
  vec4 world = modelMatrix * vec4(position, 1.0);
  vWorldPosition = world.xyz;
  vWorldNormal = normalize(transpose(mat3(viewMatrix)) * (normalMatrix * normal));
  vUv = uv;
  gl_Position = projectionMatrix * viewMatrix * world;
}
