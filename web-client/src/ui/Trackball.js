// Camera trackball for inspecting an object: drag rotates about the target (virtual trackball),
// right/middle-drag or shift-drag pans, the wheel zooms towards the point under the cursor, two
// fingers pinch-zoom and pan; reset() and animateTo() move with an eased transition. Mouse and
// touch both go through pointer events; ctrl-drag is handed to onLightDrag (the light trackball). Calls onChange() whenever the camera moved.
import * as THREE from 'three';

/**
 * Turns `orientation` (a unit Quaternion, changed in place) by a drag of (dx, dy) pixels over an
 * element of `size` pixels: a rotation about the screen axis perpendicular to the drag, half a
 * turn per `size` pixels. Returns the quaternion.
 */
export function rotateOrientation(orientation, dx, dy, size) {
  const angle = (Math.hypot(dx, dy) / (size || 1)) * Math.PI;
  if (angle === 0) return orientation;
  const axis = new THREE.Vector3(dy, dx, 0).normalize().applyQuaternion(orientation);
  return orientation.premultiply(new THREE.Quaternion().setFromAxisAngle(axis, -angle)).normalize();
}

/**
 * The camera orientation that shows a model with unit `up` upright on screen, seen from its front:
 * the camera's y along `up` and its z (towards the eye) along +z made perpendicular to `up`, or,
 * for an up near ±z, along -y (a z-up scan is seen from -y, as CAD and Blender's front view do).
 * Identity for +y (the viewer's view before the index had an up).
 */
export function orientationForUp(up) {
  const u = new THREE.Vector3(...up).normalize();
  const towardsEye = Math.abs(u.z) < 0.9 ? new THREE.Vector3(0, 0, 1) : new THREE.Vector3(0, -1, 0);
  const z = towardsEye.addScaledVector(u, -towardsEye.dot(u)).normalize();
  const x = new THREE.Vector3().crossVectors(u, z);
  return new THREE.Quaternion().setFromRotationMatrix(new THREE.Matrix4().makeBasis(x, u, z));
}

export class Trackball {
  /**
   * `element` takes the pointer events; `rect()` is the client rectangle {left, top, width,
   * height} the camera's image fills (default the element's): drags and zooms are measured in it,
   * so an element that covers only part of the image (a compare view's swipe half) turns and pans
   * the camera as the whole image would.
   */
  constructor(camera, element, { onChange = () => {}, rect = null } = {}) {
    this.camera = camera;
    this.element = element;
    this.onChange = onChange;
    this.rect = rect ?? (() => element.getBoundingClientRect());
    this.target = new THREE.Vector3();
    this.distance = 1;
    this.orientation = new THREE.Quaternion();
    this.home = null;
    this.animation_ = null;
    this.pointers_ = new Map();
    this.enabled = true;
    this.pickPlanePoint = null; // optional (clientX, clientY) -> Vector3 on the surface
    this.onLightDrag = null; // optional (dx, dy): ctrl-drag moves the light instead of the camera
    this.ignorePointer = null; // optional (pointerdown event) -> true when another control (the mini-view) takes the press
    element.style.touchAction = 'none';
    element.addEventListener('pointerdown', (e) => this.onPointerDown_(e));
    element.addEventListener('pointermove', (e) => this.onPointerMove_(e));
    element.addEventListener('pointerup', (e) => this.onPointerUp_(e));
    element.addEventListener('pointercancel', (e) => this.onPointerUp_(e));
    element.addEventListener('wheel', (e) => this.onWheel_(e), { passive: false });
    element.addEventListener('contextmenu', (e) => e.preventDefault());
  }

  /** Frames a bounding sphere [x,y,z,r] and remembers it as the reset view. */
  frame(sphere, orientation = new THREE.Quaternion()) {
    const fov = THREE.MathUtils.degToRad(this.camera.fov);
    this.target.set(sphere[0], sphere[1], sphere[2]);
    this.distance = (sphere[3] / Math.sin(fov / 2)) * 1.05;
    this.orientation.copy(orientation);
    this.camera.near = sphere[3] * 0.001;
    this.camera.far = sphere[3] * 100;
    this.camera.updateProjectionMatrix();
    this.home = { target: this.target.clone(), distance: this.distance, orientation: this.orientation.clone() };
    this.apply_();
  }

  reset() {
    if (this.home) this.animateTo(this.home);
  }

  /** Eased transition to {target?, distance?, orientation?} over `ms`. */
  animateTo({ target = this.target, distance = this.distance, orientation = this.orientation }, ms = 450) {
    this.animation_ = {
      from: { target: this.target.clone(), distance: this.distance, orientation: this.orientation.clone() },
      to: { target: target.clone(), distance, orientation: orientation.clone() },
      start: performance.now(),
      ms,
    };
    this.onChange();
  }

  /** Jumps to {target, distance, orientation} (no transition; a running one stops). */
  setView({ target, distance, orientation }) {
    this.animation_ = null;
    this.target.copy(target);
    this.distance = distance;
    this.orientation.copy(orientation);
    this.apply_();
  }

  get animating() {
    return this.animation_ !== null;
  }

  /** Advances an animation; returns true while one runs. Call once per frame. */
  update(now = performance.now()) {
    const a = this.animation_;
    if (!a) return false;
    const t = Math.min(1, (now - a.start) / a.ms);
    const s = t * t * (3 - 2 * t);
    this.target.lerpVectors(a.from.target, a.to.target, s);
    this.distance = a.from.distance + (a.to.distance - a.from.distance) * s;
    this.orientation.slerpQuaternions(a.from.orientation, a.to.orientation, s);
    this.apply_();
    if (t >= 1) this.animation_ = null;
    return true;
  }

  rotate(dx, dy) {
    // drag of (dx, dy) pixels rotates about the screen axis perpendicular to it
    if (dx === 0 && dy === 0) return;
    const r = this.rect();
    rotateOrientation(this.orientation, dx, dy, Math.min(r.width, r.height));
    this.apply_();
  }

  pan(dx, dy) {
    const h = this.rect().height || 1;
    const scale = (2 * this.distance * Math.tan(THREE.MathUtils.degToRad(this.camera.fov) / 2)) / h;
    const offset = new THREE.Vector3(-dx * scale, dy * scale, 0).applyQuaternion(this.orientation);
    this.target.add(offset);
    this.apply_();
  }

  /** Zooms by `factor` (< 1 closer) keeping the point under (clientX, clientY) fixed on screen. */
  zoom(factor, clientX, clientY) {
    const point = clientX === undefined ? null : this.pointUnder_(clientX, clientY);
    const newDistance = Math.max(this.camera.near * 2, this.distance * factor);
    if (point) {
      // move the target towards the point by the same fraction the eye moves
      this.target.lerp(point, 1 - newDistance / this.distance);
    }
    this.distance = newDistance;
    this.apply_();
  }

  pointUnder_(clientX, clientY) {
    if (this.pickPlanePoint) {
      const hit = this.pickPlanePoint(clientX, clientY);
      if (hit) return hit;
    }
    // the cursor ray against the plane through the target facing the camera
    const rect = this.rect();
    const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const normal = new THREE.Vector3(0, 0, 1).applyQuaternion(this.orientation);
    const plane = new THREE.Plane().setFromNormalAndCoplanarPoint(normal, this.target);
    return ray.ray.intersectPlane(plane, new THREE.Vector3());
  }

  apply_() {
    const offset = new THREE.Vector3(0, 0, this.distance).applyQuaternion(this.orientation);
    this.camera.position.copy(this.target).add(offset);
    this.camera.quaternion.copy(this.orientation);
    this.camera.updateMatrixWorld();
    this.onChange();
  }

  onPointerDown_(e) {
    if (!this.enabled || this.ignorePointer?.(e)) return;
    this.element.setPointerCapture(e.pointerId);
    this.pointers_.set(e.pointerId, { x: e.clientX, y: e.clientY, button: e.button, shift: e.shiftKey, light: e.ctrlKey || e.metaKey });
    this.animation_ = null;
    this.gesture_ = this.pointers_.size === 2 ? this.twoFingers_() : null;
  }

  // centroid and spread of the two touching fingers
  twoFingers_() {
    const [a, b] = [...this.pointers_.values()];
    return { x: (a.x + b.x) / 2, y: (a.y + b.y) / 2, spread: Math.hypot(a.x - b.x, a.y - b.y) };
  }

  // Two fingers: once per frame (both fingers' moves of that frame together), zoom by the change
  // of their spread about their centroid and pan by the centroid's move. Taken one finger at a
  // time, a pure pan would zoom in and out about two different points.
  applyTwoFingers_() {
    this.gestureQueued_ = false;
    if (this.pointers_.size !== 2 || !this.gesture_) return;
    const now = this.twoFingers_();
    const last = this.gesture_;
    this.gesture_ = now;
    if (last.spread > 0 && now.spread > 0 && now.spread !== last.spread) this.zoom(last.spread / now.spread, now.x, now.y);
    if (now.x !== last.x || now.y !== last.y) this.pan(now.x - last.x, now.y - last.y);
  }

  onPointerMove_(e) {
    const p = this.pointers_.get(e.pointerId);
    if (!p) return;
    const dx = e.clientX - p.x;
    const dy = e.clientY - p.y;
    if (this.pointers_.size === 2) {
      p.x = e.clientX;
      p.y = e.clientY;
      if (!this.gestureQueued_) {
        this.gestureQueued_ = true;
        requestAnimationFrame(() => this.applyTwoFingers_());
      }
      return;
    }
    p.x = e.clientX;
    p.y = e.clientY;
    if (p.light && this.onLightDrag) this.onLightDrag(dx, dy);
    else if (p.button === 1 || p.button === 2 || p.shift) this.pan(dx, dy);
    else this.rotate(dx, dy);
  }

  onPointerUp_(e) {
    if (this.pointers_.size === 2 && this.pointers_.has(e.pointerId)) this.applyTwoFingers_();
    this.pointers_.delete(e.pointerId);
    this.gesture_ = null;
  }

  onWheel_(e) {
    e.preventDefault();
    this.zoom(Math.pow(1.0015, e.deltaY), e.clientX, e.clientY);
  }
}
