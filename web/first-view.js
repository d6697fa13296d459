// A view that shows the scene, for a glTF without cameras and for "frame the scene" (F): from its
// bounds. Where the bounds enclose their centre (rays from it hit something every way: a closed
// room), the camera stands inside: at eye height over the floor below the centre, backed up
// against the wall behind, looking along the horizontal axis with the most free space. Otherwise
// it looks at the bounding sphere from the front, a little above, far enough to see all of it.
import * as THREE from 'three';
import { cameraState } from './camera.js';

const FOV = 50;
const EYE_HEIGHT = 1.6; // scene units above the floor: glTF's are metres
const WALL_CLEARANCE = 0.5; // kept between the camera and the wall behind it (at most half the room)
const AXES = [[1, 0, 0], [-1, 0, 0], [0, 0, 1], [0, 0, -1]].map((v) => new THREE.Vector3(...v));
const UP = new THREE.Vector3(0, 1, 0);
const DOWN = new THREE.Vector3(0, -1, 0);

// Distances from `origin` to the first surface along each direction (either side of it counts),
// Infinity where nothing is hit within `far`.
function freeDistances(scene, origin, directions, far) {
  const sides = [];
  scene.traverse((o) => o.isMesh && [o.material].flat().forEach((m) => { sides.push([m, m.side]); m.side = THREE.DoubleSide; }));
  try {
    const ray = new THREE.Raycaster();
    ray.far = far;
    return directions.map((d) => {
      ray.set(origin, d);
      const hit = ray.intersectObject(scene, true)[0];
      return hit ? hit.distance : Infinity;
    });
  } finally {
    sides.forEach(([m, side]) => { m.side = side; });
  }
}

function state(position, target, near, far) {
  const camera = new THREE.PerspectiveCamera(FOV, 1, near, far);
  camera.position.copy(position);
  camera.up.set(0, 1, 0);
  camera.lookAt(target);
  return cameraState(camera);
}

// The inside view, or null where the bounds' centre is not enclosed.
export function interiorView(scene, box = new THREE.Box3().setFromObject(scene)) {
  const size = box.getSize(new THREE.Vector3());
  const far = 2 * size.length();
  const centre = box.getCenter(new THREE.Vector3());
  const [up, down, ...around] = freeDistances(scene, centre, [UP, DOWN, ...AXES], far);
  if (![up, down, ...around].every(Number.isFinite)) return null;
  const floor = centre.y - down;
  const eye = new THREE.Vector3(centre.x, floor + Math.min(EYE_HEIGHT, 0.6 * (up + down)), centre.z);
  const free = freeDistances(scene, eye, AXES, far).map((d) => (Number.isFinite(d) ? d : far));
  const ahead = free.indexOf(Math.max(...free));
  const behind = ahead ^ 1; // AXES come in opposite pairs
  const back = Math.max(0, free[behind] - Math.min(WALL_CLEARANCE, free[behind] / 2));
  const position = eye.clone().addScaledVector(AXES[behind], back);
  const reach = free[ahead] + back;
  // level, a little down (the floor in view), at the far wall
  const target = position.clone().addScaledVector(AXES[ahead], reach).add(new THREE.Vector3(0, -0.15 * reach, 0));
  return state(position, target, Math.min(0.05, reach / 100), far);
}

// Outside the bounds, all of them in view.
export function exteriorView(box) {
  const centre = box.getCenter(new THREE.Vector3());
  const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 1e-3);
  const distance = (1.1 * radius) / Math.sin(THREE.MathUtils.degToRad(FOV / 2));
  const position = centre.clone().addScaledVector(new THREE.Vector3(0, 0.35, 1).normalize(), distance);
  return state(position, centre, Math.max(radius / 1000, 0.2 * (distance - radius)), distance + 2 * radius);
}

export function viewFromBounds(scene) {
  const box = new THREE.Box3().setFromObject(scene);
  if (box.isEmpty()) return state(new THREE.Vector3(0, 0, 5), new THREE.Vector3(), 0.05, 100);
  return interiorView(scene, box) || exteriorView(box);
}
