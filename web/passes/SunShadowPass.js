// Sun shadow pass (beyond the paper): the scene's directional light drawn by the client. A sample
// with meta.sun "client" leaves the sun's direct light at its first hit out (srssis.render.sun); the
// SR pass adds it back per display pixel, E cos V / pi (sun.glsl), with V from this pass's shadow
// map: the scene's depth seen along the light, rendered once (the scene and its light are static),
// in an orthographic camera that just holds the scene's bounds. The shadow's hard edge is then as
// sharp as the display, where a xk sample blurs it over k pixels, and surfaces the sample did not
// see get their sunlight. NumPy twin: srssis.twin.sun (its visibility ray-traced).
import * as THREE from 'three';

// The scene's first directional light, or null.
function firstSun(scene) {
  let sun = null;
  scene.traverse((o) => { if (!sun && o.isDirectionalLight) sun = o; });
  return sun;
}

// The direction the light travels (world, unit): from the light to its target, as GLTFLoader places it.
function travelDirection(light) {
  light.updateMatrixWorld(true);
  light.target.updateMatrixWorld(true);
  const from = new THREE.Vector3().setFromMatrixPosition(light.matrixWorld);
  const to = new THREE.Vector3().setFromMatrixPosition(light.target.matrixWorld);
  return to.sub(from).normalize();
}

// An orthographic camera looking along `direction` whose box holds `bounds` (a Box3), a margin around.
function lightCamera(direction, bounds) {
  const centre = bounds.getCenter(new THREE.Vector3());
  const radius = Math.max(bounds.getSize(new THREE.Vector3()).length() / 2, 1e-3);
  const camera = new THREE.OrthographicCamera();
  camera.position.copy(centre).addScaledVector(direction, -2 * radius);
  camera.up.set(Math.abs(direction.y) < 0.99 ? 0 : 1, Math.abs(direction.y) < 0.99 ? 1 : 0, 0);
  camera.lookAt(centre);
  camera.updateMatrixWorld(true);
  const box = bounds.clone().applyMatrix4(camera.matrixWorldInverse); // the scene in the light's view
  const pad = 1e-3 * radius;
  Object.assign(camera, { left: box.min.x - pad, right: box.max.x + pad, bottom: box.min.y - pad, top: box.max.y + pad, near: -box.max.z - pad, far: -box.min.z + pad });
  camera.updateProjectionMatrix();
  return camera;
}

export class SunShadowPass {
  static shaders = [];

  // scene: the loaded THREE.Scene (the glTF's meshes and lights); settings: shared/constants.json "sun"
  constructor(scene, settings) {
    this.scene = scene;
    this.settings = settings;
    this.light = firstSun(scene);
    this.drawn = false;
    // read by the SR pass's materials (sun.glsl): the same objects
    this.uniforms = {
      sunOn: { value: false },
      sunShadow: { value: null },
      sunMatrix: { value: new THREE.Matrix4() },
      sunToward: { value: new THREE.Vector3(0, 1, 0) },
      sunIrradiance: { value: new THREE.Vector3() },
      sunOffset: { value: 0 },
    };
    if (!this.light) return;
    const direction = travelDirection(this.light);
    const bounds = new THREE.Box3().setFromObject(scene);
    this.camera = lightCamera(direction, bounds);
    const size = settings.shadow_map_size;
    const depthTexture = new THREE.DepthTexture(size, size, THREE.FloatType);
    depthTexture.compareFunction = THREE.LessEqualCompare; // a sampler2DShadow: the 2 x 2 texels compared, then filtered
    depthTexture.minFilter = depthTexture.magFilter = THREE.LinearFilter;
    this.target = new THREE.WebGLRenderTarget(size, size, { depthBuffer: true, depthTexture, generateMipmaps: false });
    this.material = new THREE.MeshBasicMaterial({ side: THREE.DoubleSide, colorWrite: false }); // any side blocks a path
    const u = this.uniforms;
    u.sunMatrix.value.multiplyMatrices(this.camera.projectionMatrix, this.camera.matrixWorldInverse);
    u.sunToward.value.copy(direction).negate();
    const c = this.light.color; // linear RGB; times the intensity (lux): the irradiance srssis.scene.to_mitsuba gives Mitsuba
    u.sunIrradiance.value.set(c.r, c.g, c.b).multiplyScalar(this.light.intensity / Math.PI);
    const texel = Math.max(this.camera.right - this.camera.left, this.camera.top - this.camera.bottom) / size;
    u.sunOffset.value = settings.normal_offset_texels * texel;
  }

  get available() {
    return Boolean(this.light);
  }

  // On where a sample left its sun to the client (meta.sun "client") and the scene has one.
  setEnabled(on) {
    this.uniforms.sunOn.value = Boolean(on) && this.available;
  }

  // The shadow map, drawn the first time it is needed (and only then: nothing in it moves).
  render(renderer) {
    if (!this.available || this.drawn) return;
    const override = this.scene.overrideMaterial;
    this.scene.overrideMaterial = this.material;
    renderer.setRenderTarget(this.target);
    renderer.clear();
    renderer.render(this.scene, this.camera);
    renderer.setRenderTarget(null);
    this.scene.overrideMaterial = override;
    // bound only once drawn: a depth texture no target has set up yet fails every draw that binds it
    // (till then three binds its own 1 x 1 stand-in)
    this.uniforms.sunShadow.value = this.target.depthTexture;
    this.drawn = true;
  }

  setSize() {} // the map's size is the light's, not the display's

  dispose() {
    this.target?.depthTexture?.dispose();
    this.target?.dispose();
    this.material?.dispose();
  }
}
