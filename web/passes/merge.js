// A static scene's meshes merged, one mesh per material: world transforms baked into positions
// and normals (as BufferGeometry.applyMatrix4 does), mirrored transforms' triangles rewound (three.js
// flips the front face for them), only what the SR pass's vertex shader reads (position, normal,
// uv; an attribute a mesh lacks is 0, as WebGL's default attribute value). Fewer draw calls, each
// program's uniforms set once per frame. Skinned, morphed, instanced and multi-material meshes are
// left as they are (shared, not copied).
import * as THREE from 'three';

const ATTRIBUTES = { position: 3, normal: 3, uv: 2 };

function mergeable(mesh) {
  const g = mesh.geometry;
  return !mesh.isSkinnedMesh && !mesh.isInstancedMesh && !Array.isArray(mesh.material) && !!g.attributes.position
    && !Object.keys(g.morphAttributes || {}).length && !(g.groups && g.groups.length > 1);
}

function shown(object) {
  for (let o = object; o; o = o.parent) if (!o.visible) return false;
  return true;
}

function mergedGeometry(meshes) {
  const counts = meshes.map((m) => m.geometry.attributes.position.count);
  const indexCounts = meshes.map((m, k) => (m.geometry.index ? m.geometry.index.count : counts[k]));
  const total = counts.reduce((a, b) => a + b, 0);
  const arrays = Object.fromEntries(Object.entries(ATTRIBUTES).map(([n, size]) => [n, new Float32Array(total * size)]));
  const index = new Uint32Array(indexCounts.reduce((a, b) => a + b, 0));
  const v = new THREE.Vector3();
  const normalMatrix = new THREE.Matrix3();
  let vertex = 0;
  let at = 0;
  meshes.forEach((mesh, k) => {
    const g = mesh.geometry;
    const { position, normal, uv } = g.attributes;
    normalMatrix.getNormalMatrix(mesh.matrixWorld);
    for (let i = 0; i < counts[k]; i++) {
      v.fromBufferAttribute(position, i).applyMatrix4(mesh.matrixWorld).toArray(arrays.position, 3 * (vertex + i));
      if (normal) v.fromBufferAttribute(normal, i).applyNormalMatrix(normalMatrix).toArray(arrays.normal, 3 * (vertex + i));
      if (uv) { arrays.uv[2 * (vertex + i)] = uv.getX(i); arrays.uv[2 * (vertex + i) + 1] = uv.getY(i); }
    }
    const mirrored = mesh.matrixWorld.determinant() < 0;
    for (let i = 0; i < indexCounts[k]; i++) {
      const corner = mirrored ? i - (i % 3) + [0, 2, 1][i % 3] : i; // (a, b, c) -> (a, c, b)
      index[at + i] = vertex + (g.index ? g.index.getX(corner) : corner);
    }
    vertex += counts[k];
    at += indexCounts[k];
  });
  const geometry = new THREE.BufferGeometry();
  for (const [n, size] of Object.entries(ATTRIBUTES)) geometry.setAttribute(n, new THREE.BufferAttribute(arrays[n], size));
  geometry.setIndex(new THREE.BufferAttribute(index, 1));
  geometry.computeBoundingSphere();
  return geometry;
}

// [{geometry, source: the glTF material, matrix: the mesh's world matrix (identity when merged),
// merged: whether the geometry is this module's own}], in the scene's traversal order of first use.
export function mergedMeshes(scene) {
  scene.updateMatrixWorld(true);
  const groups = new Map(); // material -> its meshes
  const out = [];
  scene.traverse((o) => {
    if (!o.isMesh || !shown(o)) return;
    if (!mergeable(o)) {
      out.push({ geometry: o.geometry, source: o.material, matrix: o.matrixWorld.clone(), merged: false, mesh: o });
      return;
    }
    if (!groups.has(o.material)) {
      groups.set(o.material, []);
      out.push({ source: o.material, group: groups.get(o.material) });
    }
    groups.get(o.material).push(o);
  });
  return out.map((e) => (e.group ? { geometry: mergedGeometry(e.group), source: e.source, matrix: new THREE.Matrix4(), merged: true } : e));
}
