// How the viewer moves the camera: 'orbit' (three.js OrbitControls: drag to turn about a target,
// wheel to zoom, right-drag to pan) or 'walk' (walk/fly through a building: W/S forward and back,
// A/D sideways, E/Space up, Q/C down, Shift faster; drag to look around, or double-click to capture
// the mouse, three.js PointerLockControls, until Esc). F frames the scene in either mode
// (frame(): app's viewFromBounds). It is an EventDispatcher that says 'change' on every move and
// 'end' when a move ends, as OrbitControls does; the app sends each move to the live session.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { PointerLockControls } from 'three/addons/controls/PointerLockControls.js';

export const NAVIGATION_MODES = ['orbit', 'walk'];
const LOOK_RADIANS_PER_PX = 0.004;
const FAST = 3; // Shift
const MOVES = { KeyW: [0, 0, -1], ArrowUp: [0, 0, -1], KeyS: [0, 0, 1], ArrowDown: [0, 0, 1], KeyA: [-1, 0, 0], ArrowLeft: [-1, 0, 0],
  KeyD: [1, 0, 0], ArrowRight: [1, 0, 0], KeyE: [0, 1, 0], Space: [0, 1, 0], KeyQ: [0, -1, 0], KeyC: [0, -1, 0] };
const typing = (event) => /^(INPUT|SELECT|TEXTAREA)$/.test(event.target?.tagName || '');

export class Navigation extends THREE.EventDispatcher {
  // camera, canvas: what is moved and what takes the pointer; frame(): the scene framed (F);
  // speed: walking speed in scene units per second.
  constructor(camera, canvas, { frame, speed = 1.5 } = {}) {
    super();
    Object.assign(this, { camera, canvas, frame, speed, mode: 'orbit' });
    this.orbit = new OrbitControls(camera, canvas);
    this.orbit.addEventListener('change', () => this.dispatchEvent({ type: 'change' }));
    this.orbit.addEventListener('end', () => this.dispatchEvent({ type: 'end' }));
    this.look = new PointerLockControls(camera, canvas);
    this.look.enabled = false;
    this.look.addEventListener('change', () => this.dispatchEvent({ type: 'change' }));
    this.look.addEventListener('unlock', () => this.dispatchEvent({ type: 'end' }));
    this.keys = new Map(); // code -> held
    this.fast = false;
    this.dragging = null;
    this.last = null;
    this.listen();
  }

  get target() {
    return this.orbit.target;
  }

  setMode(mode) {
    if (!NAVIGATION_MODES.includes(mode) || mode === this.mode) return;
    this.mode = mode;
    const walking = mode === 'walk';
    this.orbit.enabled = !walking;
    this.look.enabled = walking;
    if (walking) this.camera.up.set(0, 1, 0); // walking keeps the horizon level
    else {
      this.look.unlock?.();
      // orbit about a point ahead, at the distance the orbit had (the camera's view unchanged)
      const distance = Math.max(this.camera.position.distanceTo(this.orbit.target), 0.5);
      this.orbit.target.copy(this.camera.position).addScaledVector(this.camera.getWorldDirection(new THREE.Vector3()), distance);
    }
    this.dispatchEvent({ type: 'mode', mode });
  }

  // Called before each frame is drawn: the orbit's damping and its turn to the target.
  update() {
    if (this.mode === 'orbit') this.orbit.update();
  }

  listen() {
    addEventListener('keydown', (e) => {
      if (typing(e) || e.ctrlKey || e.metaKey || e.altKey) return;
      if (e.code === 'KeyF') { this.frame?.(); return; }
      this.fast = e.shiftKey;
      if (this.mode !== 'walk' || !(e.code in MOVES)) return;
      e.preventDefault();
      if (!this.keys.size) this.start();
      this.keys.set(e.code, true);
    });
    addEventListener('keyup', (e) => {
      this.fast = e.shiftKey;
      if (this.keys.delete(e.code) && !this.keys.size) this.dispatchEvent({ type: 'end' });
    });
    addEventListener('blur', () => { this.keys.clear(); });
    this.canvas.addEventListener('dblclick', () => this.mode === 'walk' && !this.look.isLocked && this.lock());
    this.canvas.addEventListener('pointerdown', (e) => {
      if (this.mode === 'walk' && !this.look.isLocked) this.dragging = { x: e.clientX, y: e.clientY };
    });
    addEventListener('pointermove', (e) => {
      if (!this.dragging) return;
      this.turn(e.clientX - this.dragging.x, e.clientY - this.dragging.y);
      this.dragging = { x: e.clientX, y: e.clientY };
    });
    addEventListener('pointerup', () => {
      if (this.dragging) this.dispatchEvent({ type: 'end' });
      this.dragging = null;
    });
  }

  lock() {
    try {
      this.canvas.requestPointerLock?.()?.catch?.(() => {}); // refused (no user gesture, headless): dragging still looks
    } catch { /* as above */ }
  }

  // Look around by a drag of dx, dy pixels (yaw about the world's up, pitch within ±89°).
  turn(dx, dy) {
    const euler = new THREE.Euler().setFromQuaternion(this.camera.quaternion, 'YXZ');
    euler.y -= dx * LOOK_RADIANS_PER_PX;
    euler.x = THREE.MathUtils.clamp(euler.x - dy * LOOK_RADIANS_PER_PX, -1.55, 1.55);
    euler.z = 0;
    this.camera.quaternion.setFromEuler(euler);
    this.dispatchEvent({ type: 'change' });
  }

  // Moves the camera while movement keys are held: one step per display frame, by the time since the last.
  start() {
    this.last = performance.now();
    const step = () => {
      if (!this.keys.size || this.mode !== 'walk') return;
      const now = performance.now();
      this.move(Math.min(now - this.last, 100) / 1000);
      this.last = now;
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }

  // dt seconds of the held keys' movement: forward and sideways in the horizontal plane, up and down along the world's.
  move(dt) {
    const wish = new THREE.Vector3();
    for (const code of this.keys.keys()) wish.add(new THREE.Vector3(...MOVES[code]));
    if (!wish.lengthSq()) return;
    const forward = this.camera.getWorldDirection(new THREE.Vector3()).setY(0);
    if (forward.lengthSq() < 1e-8) forward.set(0, 0, -1).applyQuaternion(this.camera.quaternion).setY(0);
    forward.normalize();
    const right = new THREE.Vector3().crossVectors(forward, new THREE.Vector3(0, 1, 0)).normalize();
    const distance = this.speed * (this.fast ? FAST : 1) * dt;
    const delta = forward.multiplyScalar(-wish.z).add(right.multiplyScalar(wish.x)).add(new THREE.Vector3(0, wish.y, 0));
    this.camera.position.addScaledVector(delta.normalize(), distance);
    this.dispatchEvent({ type: 'change' });
  }
}
