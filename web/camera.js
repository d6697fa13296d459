// The shared camera state (shared/camera.schema.json) <-> THREE.PerspectiveCamera.
import * as THREE from 'three';

export function applyCameraState(camera, state) {
  camera.matrixAutoUpdate = false;
  camera.matrixWorld.fromArray(state.matrixWorld);
  camera.matrix.copy(camera.matrixWorld); // cameras used here have no parent
  camera.matrixWorldInverse.copy(camera.matrixWorld).invert();
  camera.matrix.decompose(camera.position, camera.quaternion, camera.scale);
  camera.fov = state.fov;
  camera.aspect = state.aspect;
  camera.near = state.near;
  camera.far = state.far;
  camera.updateProjectionMatrix();
  return camera;
}

export function cameraState(camera) {
  camera.updateMatrixWorld();
  return {
    matrixWorld: camera.matrixWorld.toArray(),
    fov: camera.fov,
    aspect: camera.aspect,
    near: camera.near,
    far: camera.far,
  };
}

export function cameraFromState(state) {
  return applyCameraState(new THREE.PerspectiveCamera(), state);
}

// World points -> WebGL window coordinates (origin bottom-left, pixel centres at +0.5), z in [0, 1].
export function projectToWindow(state, points, width, height) {
  const camera = cameraFromState(state);
  const v = new THREE.Vector3();
  return points.map(([x, y, z]) => {
    v.set(x, y, z).project(camera);
    return [((v.x + 1) * width) / 2, ((v.y + 1) * height) / 2, (v.z + 1) / 2];
  });
}
