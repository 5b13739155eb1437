// The dummy mini-view: a small inset that always shows the whole object (the roots, drawn in
// full) from the main view's direction, with a marker at the main view's target. Clicking the
// object there recentres the main view on the clicked surface point. Dragging in it turns the
// dummy alone (thesis §6.1, Virtual Inspector: the dummy is turned to pick a view while the main
// view stays); on release the main view turns to the dummy's orientation. The inset's rectangle
// is the caller's (canvas CSS pixels, top-left origin): rect() is the viewer page's bottom-right
// corner; a compare view places one per side (ComparePage's area(i).inset).
import * as THREE from 'three';
import { rotateOrientation } from './Trackball.js';

// a press that moves less than this (CSS pixels) is a click
const kClickTolerance = 4;

export class MiniView {
  constructor({ size = 160, onPick }) {
    this.size = size;
    this.onPick = onPick;
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.01, 100);
    this.meshes_ = [];
    this.sphere = [0, 0, 0, 1];
    const markerGeometry = new THREE.SphereGeometry(1, 12, 8);
    this.marker = new THREE.Mesh(markerGeometry, new THREE.MeshBasicMaterial({ color: 0xff3030, depthTest: false }));
    this.marker.renderOrder = 10;
    this.scene.add(this.marker);
    this.turn_ = null;
  }

  /**
   * Takes drags that start in the inset over `element` (the main view's input): `inset()` is the
   * inset's client rectangle {left, top, width, height}, or null while it does not show;
   * `orientation()` the main camera's quaternion at the press; `onTurn()` asks for a redraw while
   * the dummy turns and `onRelease(orientation)` gets the dummy's orientation (a Quaternion) when
   * the drag ends. Returns the test the main trackball uses to leave those presses alone
   * (Trackball.ignorePointer).
   */
  attach(element, { inset, orientation, onTurn, onRelease }) {
    const inside = (e) => {
      const r = inset();
      return r !== null && e.clientX >= r.left && e.clientY >= r.top && e.clientX <= r.left + r.width && e.clientY <= r.top + r.height;
    };
    element.addEventListener('pointerdown', (e) => {
      if (this.turn_ || !inside(e)) return;
      element.setPointerCapture?.(e.pointerId);
      this.turn_ = { pointer: e.pointerId, start: [e.clientX, e.clientY], last: [e.clientX, e.clientY], moved: false, orientation: orientation().clone() };
    });
    element.addEventListener('pointermove', (e) => {
      const t = this.turn_;
      if (!t || e.pointerId !== t.pointer) return;
      if (!t.moved && Math.hypot(e.clientX - t.start[0], e.clientY - t.start[1]) <= kClickTolerance) return;
      t.moved = true;
      rotateOrientation(t.orientation, e.clientX - t.last[0], e.clientY - t.last[1], this.size);
      t.last = [e.clientX, e.clientY];
      onTurn();
    });
    const end = (e, released) => {
      const t = this.turn_;
      if (!t || e.pointerId !== t.pointer) return;
      this.turn_ = null;
      if (t.moved && released) onRelease(t.orientation.clone());
      else onTurn();
    };
    element.addEventListener('pointerup', (e) => end(e, true));
    element.addEventListener('pointercancel', (e) => end(e, false));
    return inside;
  }

  /** The dummy's orientation while it is being turned on its own, else null. */
  get dummyOrientation() {
    return this.turn_?.moved ? this.turn_.orientation : null;
  }

  /** Adds a root node's geometry (drawn whole, ignoring patch groups). */
  addRoot(geometry, material) {
    const mesh = new THREE.Mesh(geometry, material);
    mesh.frustumCulled = false;
    this.scene.add(mesh);
    this.meshes_.push(mesh);
  }

  setBounds(sphere) {
    this.sphere = sphere;
    this.marker.scale.setScalar(sphere[3] * 0.04);
  }

  /** Rectangle of the inset in canvas CSS pixels (bottom-right corner). */
  rect(canvasWidth, canvasHeight) {
    return { x: canvasWidth - this.size - 10, y: canvasHeight - this.size - 10, w: this.size, h: this.size };
  }

  /** Draws the inset into `r` ({x, y, w, h}, canvas CSS pixels) of the renderer's canvas. */
  render(renderer, mainCamera, target, r) {
    const s = this.sphere;
    const orientation = this.dummyOrientation ?? mainCamera.quaternion;
    const dir = new THREE.Vector3(0, 0, 1).applyQuaternion(orientation);
    const d = (s[3] / Math.sin(THREE.MathUtils.degToRad(this.camera.fov) / 2)) * 1.02;
    this.camera.position.set(s[0], s[1], s[2]).addScaledVector(dir, d);
    this.camera.quaternion.copy(orientation);
    this.camera.near = d - s[3] * 1.5 > 0 ? d - s[3] * 1.5 : s[3] * 0.01;
    this.camera.far = d + s[3] * 1.5;
    this.camera.updateProjectionMatrix();
    this.camera.updateMatrixWorld();
    this.marker.position.copy(target);
    const size = renderer.getSize(new THREE.Vector2());
    const y = size.y - r.y - r.h; // WebGL's origin is bottom-left
    renderer.setScissorTest(true);
    renderer.setScissor(r.x, y, r.w, r.h);
    renderer.setViewport(r.x, y, r.w, r.h);
    renderer.setClearColor(0x1b1f24, 1);
    renderer.clear();
    renderer.render(this.scene, this.camera);
    renderer.setScissorTest(false);
    renderer.setViewport(0, 0, size.x, size.y);
  }

  /** Whether canvas CSS pixel (x, y) lies in the inset drawn at `r` (canvas CSS pixels). */
  contains(x, y, r) {
    return x >= r.x && y >= r.y && x <= r.x + r.w && y <= r.y + r.h;
  }

  /** Handles a click at canvas CSS pixel (x, y) on the inset drawn at `r`; true when it was inside. */
  click(x, y, r) {
    if (!this.contains(x, y, r)) return false;
    const ndc = new THREE.Vector2(((x - r.x) / r.w) * 2 - 1, -((y - r.y) / r.h) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const hit = ray.intersectObjects(this.meshes_, false)[0];
    if (hit) this.onPick(hit.point.clone());
    return true;
  }
}
