// Scene loading: the very GLB the server renders, through three.js's GLTFLoader.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { cameraState } from './camera.js';

export async function loadScene(url) {
  const gltf = await new GLTFLoader().loadAsync(url);
  // A THREE.Scene (GLTFLoader gives a Group): only a Scene honours overrideMaterial.
  const scene = new THREE.Scene();
  scene.add(gltf.scene);
  scene.updateMatrixWorld(true);
  return { gltf, scene, poses: posesOf(gltf), info: describe(gltf) };
}

// The scene's default pose: the one named "default", else its first, else null.
export function defaultPose(loaded) {
  return loaded.poses.default || Object.values(loaded.poses)[0] || null;
}

// The background radiance (linear RGB) of the scene's constant environment, else black.
export function environmentColour(info) {
  const env = info.extras?.environment;
  return env?.type === 'constant' ? env.color.map((c) => c * (env.strength ?? 1)) : [0, 0, 0];
}

// glTF cameras are the scene's named poses, as on the server (srssis.scene.gltf).
function posesOf(gltf) {
  const poses = {};
  for (const camera of gltf.cameras) {
    const node = camera.parent && camera.parent.isObject3D && !camera.name ? camera.parent : camera;
    poses[node.name || camera.name || `camera${Object.keys(poses).length}`] = cameraState(camera);
  }
  return poses;
}

function describe(gltf) {
  let triangles = 0;
  let meshes = 0;
  const lights = { point: 0, spot: 0, directional: 0 };
  const textures = new Set();
  gltf.scene.traverse((object) => {
    if (object.isMesh) {
      meshes += 1;
      const g = object.geometry;
      triangles += (g.index ? g.index.count : g.attributes.position.count) / 3;
      const m = object.material;
      for (const map of [m.map, m.emissiveMap]) if (map) textures.add(map.uuid);
    }
    if (object.isPointLight) lights.point += 1;
    if (object.isSpotLight) lights.spot += 1;
    if (object.isDirectionalLight) lights.directional += 1;
  });
  return { triangles, meshes, lights, textures: textures.size, extras: gltf.scene.userData.srssis || null };
}

// A preview with three.js's own direct lighting (not SRSSIS: no global illumination).
export function previewRenderer(canvas, width, height) {
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(width, height, false);
  renderer.toneMapping = THREE.ACESFilmicToneMapping;
  return renderer;
}
