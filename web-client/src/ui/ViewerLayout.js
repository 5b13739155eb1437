// A model's layout (GET /api/models/{id}/layout; the document of
// protocol/include/patina/protocol/layout.h, validated by the server) applied to the viewer: which
// controls show (mini-view, light, stats, display menu, time slider, tools, hot-spot list), the
// initial camera and light, the background, the title and credit, a link to the compare view of
// its `compare` pairing (/compare?layout=ID, ComparePage.js), and kiosk mode (no chrome; after
// `idleResetSeconds` without input the view, light and panels return to where they started).
// Every member is optional: an absent one keeps the viewer's default.
import * as THREE from 'three';

const kDefaultIdleResetSeconds = 120;
// The input that counts as "someone is using it" in kiosk mode.
const kActivityEvents = ['pointerdown', 'pointermove', 'wheel', 'keydown', 'touchstart'];

export class ViewerLayout {
  /** The stored layout document, or the default one ({"version":1}) when the model has none. */
  static async fetch(api, modelId) {
    // ?default=1: a model without a layout answers the default document, not a 404
    const response = await api.get(`/api/models/${encodeURIComponent(modelId)}/layout?default=1`);
    if (!response.ok) throw new Error(`layout: ${await api.errorText(response)}`);
    return response.json();
  }

  constructor(viewer, document) {
    this.viewer = viewer;
    this.document = document ?? {};
    this.controls = this.document.controls ?? {};
    this.kiosk = this.document.kiosk?.enabled ? { idleResetSeconds: this.document.kiosk.idleResetSeconds ?? kDefaultIdleResetSeconds, resets: 0 } : null;
    this.timer_ = null;
  }

  /** Whether control `name` (a key of layout.controls) shows: absent means shown; kiosk hides all. */
  shows(name) {
    if (this.kiosk) return false;
    return this.controls[name] !== false;
  }

  /** The initial camera: sets the trackball's view and makes it the reset (home) view. */
  applyCamera() {
    const c = this.document.camera;
    if (!c) return;
    const { trackball, camera } = this.viewer;
    if (Number.isFinite(c.fov)) {
      camera.fov = c.fov;
      camera.updateProjectionMatrix();
    }
    trackball.target.set(...c.target);
    trackball.distance = c.distance;
    trackball.orientation.set(...c.orientation).normalize();
    trackball.home = { target: trackball.target.clone(), distance: trackball.distance, orientation: trackball.orientation.clone() };
    trackball.apply_();
  }

  /** Title, credit, background, controls and light; call once the viewer's controls exist. */
  applyChrome() {
    const v = this.viewer;
    const $ = (sel) => v.root.querySelector(sel);
    const d = this.document;
    if (d.title) $('.title').textContent = d.title;
    if (d.title || d.credit) {
      const caption = $('.caption');
      caption.querySelector('.caption-title').textContent = d.title ?? '';
      caption.querySelector('.caption-credit').textContent = d.credit ?? '';
      caption.hidden = false;
    }
    const compare = $('.compare-link');
    if (d.compare && compare && v.modelId) {
      compare.href = `/compare?layout=${encodeURIComponent(v.modelId)}`;
      compare.hidden = false;
    }
    if (typeof d.background === 'string' && /^#[0-9a-fA-F]{6}$/.test(d.background)) v.background = new THREE.Color(d.background).getHex();
    const hide = (sel, shown) => {
      for (const e of v.root.querySelectorAll(sel)) if (!shown) e.hidden = true;
    };
    hide('canvas.light', this.shows('light'));
    hide('.stats', this.shows('stats'));
    hide('.toolbar .display', this.shows('displayMenu'));
    hide('.toolbar .timeofday', this.shows('timeSlider'));
    hide('.toolbar .timelapse', this.shows('timeSlider'));
    hide('.toolbar .tools', this.shows('tools'));
    v.miniViewShown = this.shows('miniView');
    v.hotspotListShown = this.shows('hotspotList') || (this.kiosk !== null && this.controls.hotspotList === true);
    if (this.kiosk) v.root.classList.add('kiosk');
    this.applyLight();
    // staff: "Use current view" stores the trackball's view as the initial camera
    const save = $('.save-view');
    if (save) {
      save.hidden = !v.api.signedIn || !v.modelId || v.params.get('index') !== null || this.kiosk !== null;
      save.onclick = () => this.saveInitialView().then(() => (save.textContent = 'Use current view ✓'), (e) => v.reportError_(e.message));
    }
  }

  /**
   * Stores the current view as the layout's initial `camera` (read with its ETag, written with
   * If-Match: a layout someone saved in between is not overwritten) and makes it the reset view.
   * Resolves to the stored document.
   */
  async saveInitialView() {
    const v = this.viewer;
    const path = `/api/models/${encodeURIComponent(v.modelId)}/layout`;
    const response = await v.api.get(`${path}?default=1`);
    if (!response.ok) throw new Error(`layout: ${await v.api.errorText(response)}`);
    const etag = response.headers.get('ETag');
    const document = await response.json();
    const t = v.trackball;
    document.camera = { target: t.target.toArray(), distance: t.distance, orientation: t.orientation.toArray(), fov: t.camera.fov };
    const put = await v.api.send('PUT', path, document, etag ? { 'If-Match': etag } : {});
    if (!put.ok) throw new Error(`layout: ${await v.api.errorText(put)}`);
    this.document = document;
    t.home = { target: t.target.clone(), distance: t.distance, orientation: t.orientation.clone() };
    return document;
  }

  /** The initial light direction (view space) and exposure. */
  applyLight() {
    const v = this.viewer;
    const l = this.document.light;
    if (!l) return;
    if (Array.isArray(l.direction) && v.lightControl) {
      const d = new THREE.Vector3(...l.direction).normalize();
      v.lightControl.direction = d.toArray();
      v.lightControl.draw();
    }
    // the user's exposure (linear; a site's EV slider shows its log2, auto exposure stays on top)
    if (Number.isFinite(l.exposure) && l.exposure > 0) v.setDisplay({ exposure: l.exposure });
  }

  /** Kiosk mode: any input restarts the idle timer; when it runs out, everything goes back. */
  startKiosk() {
    if (!this.kiosk) return;
    const restart = () => {
      clearTimeout(this.timer_);
      this.timer_ = setTimeout(() => this.idleReset_(), this.kiosk.idleResetSeconds * 1000);
    };
    const v = this.viewer;
    this.initialLight_ = { direction: v.lightControl?.direction.slice(), display: v.display() };
    for (const type of kActivityEvents) window.addEventListener(type, restart, { passive: true, capture: true });
    restart();
  }

  idleReset_() {
    const v = this.viewer;
    v.trackball.reset();
    if (v.lightControl && this.initialLight_.direction) {
      v.lightControl.direction = this.initialLight_.direction.slice();
      v.lightControl.draw();
    }
    v.setDisplay(this.initialLight_.display);
    v.hotSpots?.close();
    this.kiosk.resets += 1;
    v.invalidate();
  }
}
