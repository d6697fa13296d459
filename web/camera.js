// The shared camera state (shared/camera.schema.json) <-> THREE.PerspectiveCamera.
import * as THREE from 'three';

// width, height: the image the camera renders (a sample's size), needed only by a jittered state
// (shared/camera.schema.json "jitter": the projection offset by sub-texel steps, x right, y up).
export function applyCameraState(camera, state, width, height) {
  camera.matrixAutoUpdate = false;
  camera.matrixWorld.fromArray(state.matrixWorld);
  camera.matrix.copy(camera.matrixWorld); // cameras used here have no parent
  camera.matrixWorldInverse.copy(camera.matrixWorld).invert();
  camera.matrix.decompose(camera.position, camera.quaternion, camera.scale);
  camera.fov = state.fov;
  camera.aspect = state.aspect;
  camera.near = state.near;
  camera.far = state.far;
  const [jx, jy] = state.jitter || [0, 0];
  if (jx || jy) camera.setViewOffset(width, height, jx, -jy, width, height); // updates the projection
  else camera.clearViewOffset();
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

export function cameraFromState(state, width, height) {
  return applyCameraState(new THREE.PerspectiveCamera(), state, width, height);
}

// World points -> WebGL window coordinates (origin bottom-left, pixel centres at +0.5), z in [0, 1].
export function projectToWindow(state, points, width, height) {
  const camera = cameraFromState(state, width, height);
  const v = new THREE.Vector3();
  return points.map(([x, y, z]) => {
    v.set(x, y, z).project(camera);
    return [((v.x + 1) * width) / 2, ((v.y + 1) * height) / 2, (v.z + 1) / 2];
  });
}

// A view camera on a canvas of width x height: the state's pose and lens, the canvas's aspect,
// its matrices recomposed from position/quaternion/scale from now on (controls may move it).
export function setViewCamera(camera, state, width, height) {
  applyCameraState(camera, { ...state, jitter: null }); // a view is never jittered
  camera.aspect = width / height;
  camera.updateProjectionMatrix();
  camera.matrixAutoUpdate = true;
  return camera;
}

// A point `distance` ahead of the camera (an orbit target that keeps the camera's view).
export function targetAhead(camera, distance = 3) {
  const forward = new THREE.Vector3(0, 0, -1).applyQuaternion(camera.quaternion);
  return camera.position.clone().add(forward.multiplyScalar(distance));
}

// A key that changes whenever the camera's pose or fov does.
export function cameraKey(camera) {
  camera.updateMatrixWorld();
  return camera.matrixWorld.elements.join(',') + camera.fov;
}
