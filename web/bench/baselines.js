// The client-cost bench's two baseline clients (client-cost.js): scenes of their own, made from
// the glTF's scene graph (the same geometry and textures), and how each draws a frame.
import * as THREE from 'three';
import { OutputPass } from 'three/addons/postprocessing/OutputPass.js';

export const LIGHTS = 8;

// A copy of the glTF's scene graph: its own objects, the same geometry, materials and textures
// (each baseline changes its graph: other materials, or lights and shadows).
function copyOf(gltfScene) {
  const scene = new THREE.Scene();
  scene.add(gltfScene.clone(true));
  scene.updateMatrixWorld(true);
  return scene;
}

// The glTF's base colour and map, unlit (MeshBasicMaterial).
export function unlitScene(gltfScene) {
  const scene = copyOf(gltfScene);
  const materials = new Map();
  scene.traverse((o) => {
    if (!o.isMesh) return;
    const m = o.material;
    if (!materials.has(m)) materials.set(m, new THREE.MeshBasicMaterial({ color: m.color ? m.color.clone() : new THREE.Color(1, 1, 1), map: m.map || null, side: m.side }));
    o.material = materials.get(m);
  });
  return scene;
}

// The GLTFLoader's MeshStandardMaterials as loaded, the glTF's own lights off and `lights` spot
// lights on a ring high in the scene's bounding box, aimed at a point low in its middle (so that
// inside a room, cornell or room, they light it rather than its outer walls), every mesh casting
// and receiving their shadows.
export function standardScene(gltfScene, { lights = LIGHTS, shadowMapSize = 512 } = {}) {
  const scene = copyOf(gltfScene);
  scene.traverse((o) => {
    if (o.isLight) o.visible = false; // the glTF's own lights: exactly `lights` lights shine
    if (o.isMesh) { o.castShadow = true; o.receiveShadow = true; }
  });
  const box = new THREE.Box3().setFromObject(scene); // meshes only: lights and cameras have no geometry
  const size = box.getSize(new THREE.Vector3());
  const centre = box.getCenter(new THREE.Vector3());
  const diagonal = size.length();
  const aim = new THREE.Vector3(centre.x, box.min.y + 0.25 * size.y, centre.z);
  const added = [];
  for (let k = 0; k < lights; k++) {
    const a = (2 * Math.PI * (k + 0.5)) / lights;
    // candela: with 8 of them, diffuse surfaces at mid-distance come out mid-grey after ACES
    const light = new THREE.SpotLight(0xffffff, 0.15 * diagonal * diagonal, 0, Math.PI / 3, 0.3, 2);
    light.name = `bench-spot-${k}`;
    light.position.set(centre.x + 0.38 * size.x * Math.cos(a), box.min.y + 0.8 * size.y, centre.z + 0.38 * size.z * Math.sin(a));
    light.target.position.copy(aim);
    light.castShadow = true;
    light.shadow.mapSize.set(shadowMapSize, shadowMapSize);
    light.shadow.bias = -0.0005;
    light.shadow.normalBias = 0.004 * diagonal;
    light.shadow.camera.near = 0.01 * diagonal;
    light.shadow.camera.far = 2 * diagonal;
    scene.add(light, light.target);
    added.push(light);
  }
  scene.updateMatrixWorld(true);
  return { scene, lights: added, box: { min: box.min.toArray(), max: box.max.toArray() } };
}

// Both baselines of one scene: a forward pass into a target made like the SR pass's own (format,
// MSAA samples, depth, filters), then three.js's OutputPass (tone mapping and sRGB from the
// renderer's settings at render time) to the canvas.
export class Baselines {
  constructor(gltfScene, { shadowMapSize = 512, background = [0, 0, 0] } = {}) {
    this.unlit = unlitScene(gltfScene);
    this.standard = standardScene(gltfScene, { shadowMapSize });
    this.backgroundColour = new THREE.Color().setRGB(...background); // linear, like the present pass's
    this.unlitOutput = new OutputPass();
    this.standardOutput = new OutputPass();
    this.target = null;
  }

  setSize(like) {
    this.target?.dispose();
    this.target = new THREE.WebGLRenderTarget(like.width, like.height, {
      type: like.texture.type, samples: like.samples, depthBuffer: like.depthBuffer, minFilter: like.texture.minFilter, magFilter: like.texture.magFilter,
    });
  }

  // method: 'unlit', 'standard' or 'standard_static' (its shadow maps rendered once and kept)
  draw(r, method, camera) {
    const standard = method === 'standard' || method === 'standard_static';
    if (!standard && method !== 'unlit') throw new Error(`unknown method ${method}`);
    r.shadowMap.enabled = standard;
    r.shadowMap.autoUpdate = method !== 'standard_static';
    if (method === 'standard_static' && this.standard.lights.some((l) => !l.shadow.map)) r.shadowMap.needsUpdate = true;
    r.toneMapping = standard ? THREE.ACESFilmicToneMapping : THREE.NoToneMapping;
    r.setRenderTarget(this.target);
    r.setClearColor(this.backgroundColour, 1);
    r.clear();
    r.render(standard ? this.standard.scene : this.unlit, camera);
    const output = standard ? this.standardOutput : this.unlitOutput;
    output.renderToScreen = true;
    output.render(r, null, this.target);
  }

  dispose() {
    this.target?.dispose();
    this.unlitOutput.dispose();
    this.standardOutput.dispose();
    this.standard.lights.forEach((l) => l.shadow.map?.dispose());
  }
}
