// Scene inspector page: loads /scenes/NAME.glb (?scene=NAME) and exposes what it found as
// window.srssisInspect for tests and scripts. Lit by three.js (a hemisphere and an ambient light
// besides the scene's punctual ones), not path traced.
import * as THREE from 'three';
import { loadScene, previewRenderer } from './scene.js';
import { viewFromBounds } from './first-view.js';
import { cameraFromState, projectToWindow } from './camera.js';

const params = new URLSearchParams(location.search);
const name = params.get('scene') || 'cornell';
const size = Number(params.get('size') || 384);
const status = document.getElementById('status');

async function main() {
  const { scene, poses, info } = await loadScene(`/scenes/${encodeURIComponent(name)}.glb`);
  // three.js cannot light with an emissive surface (the area lights of cornell and room): a sky
  // and ambient light show every surface's colour (the scene's own punctual lights add to them)
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 1.2), new THREE.AmbientLight(0xffffff, 0.4));
  const pose = poses.default || Object.values(poses)[0] || viewFromBounds(scene);
  const renderer = previewRenderer(document.getElementById('view'), size, size);
  if (pose) renderer.render(scene, cameraFromState({ ...pose, aspect: 1 }));
  document.getElementById('info').textContent = JSON.stringify({ scene: name, ...info, poses: Object.keys(poses) }, null, 2);
  status.textContent = `${name}: ${info.triangles} triangles`;
  return { name, info, poses, projectToWindow };
}

window.srssisInspect = main().catch((error) => {
  status.textContent = `error: ${error.message}`;
  throw error;
});
