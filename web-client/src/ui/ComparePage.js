// The compare view (/compare?left=ID[@v]&right=ID[@v][&mode=swipe][&link=camera,light], or
// ?layout=ID: that model's layout `compare` pairing; thesis §6.2–6.3, before and after): two
// Viewers over one canvas and one WebGL renderer, each with its chrome, a label (model name and
// version) and its mini-view. Side by side, each draws half the canvas; in swipe mode both fill
// it and a split line shows the left model left of it, the right one right of it. Camera, light,
// section plane, time step and display mode are linked (each can be turned off); a link copies
// the state of the side that changed it to the other after its frame (camera and section plane in
// the sides' frames: CompareSync.js).
// One triangle and GPU budget is shared by the two cuts (core/SharedBudget.js).
import * as THREE from 'three';
import { compareFrames, compareSpec, kCompareLinks, sectionFromFrame, sectionToFrame, viewFromFrame, viewToFrame } from '../core/CompareSync.js';
import { FrameRateController } from '../core/FrameRateController.js';
import { SharedBudget } from '../core/SharedBudget.js';
import { DracoDecoderPool } from '../render/DracoDecoderPool.js';
import { ApiClient } from './ApiClient.js';
import { Viewer } from './Viewer.js';
import { ViewerHeadStart, versionIndexPath } from './ViewerHeadStart.js';
import { ViewerLayout } from './ViewerLayout.js';

// Each side's mini-view (the dummy): its size, its margin from the right edge of the side's
// visible part, and its bottom edge's height above the canvas's bottom (clear of the compare bar).
const kInset = { size: 120, margin: 10, bottom: 90 };

// The page's own query members; the rest (error, gpuMB, transport, …) go to both viewers.
const kPageParams = ['left', 'right', 'mode', 'link', 'layout', 'split', 'triangles', 'adaptive', 'camera'];

// How each link reads a side's state and applies one (states compare by their JSON).
const kLinkState = {
  camera: {
    read: (side) => {
      const { trackball, camera } = side.viewer;
      return viewToFrame({ target: trackball.target.toArray(), distance: trackball.distance, orientation: trackball.orientation.toArray(), fov: camera.fov }, side.frame);
    },
    apply: (side, state) => {
      const v = viewFromFrame(state, side.frame);
      const { trackball, camera } = side.viewer;
      if (camera.fov !== v.fov) {
        camera.fov = v.fov;
        camera.updateProjectionMatrix();
      }
      trackball.setView({ target: new THREE.Vector3(...v.target), distance: v.distance, orientation: new THREE.Quaternion(...v.orientation) });
    },
  },
  light: {
    read: (side) => side.viewer.lightControl?.direction.slice() ?? null,
    apply: (side, direction) => {
      const light = side.viewer.lightControl;
      if (!light) return;
      light.direction = direction.slice();
      light.draw();
    },
  },
  // the section plane (ViewerTools' SectionPlane: on/off, point and normal), in the sides' frames
  section: {
    read: (side) => {
      const section = side.viewer.tools?.section;
      return section ? sectionToFrame({ enabled: section.enabled, point: section.point, normal: section.normal }, side.frame) : null;
    },
    apply: (side, state) => {
      const { tools } = side.viewer;
      if (!tools) return;
      const s = sectionFromFrame(state, side.frame);
      tools.section.set(s.point, s.normal);
      tools.setSectionEnabled(s.enabled);
    },
  },
  time: {
    read: (side) => (side.viewer.modelRenderer.features.sun ? side.viewer.modelRenderer.sunStep : null),
    apply: (side, step) => side.viewer.setSunStep?.(step),
  },
  display: {
    read: (side) => {
      const u = side.viewer.modelRenderer.uniforms;
      return { term: side.root.querySelector('select.term').value, ...side.viewer.display(), gamma: u.uGamma.value, noData: u.uShowNoData?.value ?? null, sky: side.viewer.shPreset ?? 'overcast' };
    },
    apply: (side, state) => {
      const $ = (sel) => side.root.querySelector(sel);
      const u = side.viewer.modelRenderer.uniforms;
      // a term this model does not have (colour on an uncoloured scan) leaves its own
      if ($(`select.term option[value="${state.term}"]`)) {
        $('select.term').value = state.term;
        u.uTerm.value = Number(state.term);
      }
      // the user's exposure, auto exposure (where the side has it) and the tone curve
      side.viewer.setDisplay({ exposure: state.exposure, autoExposure: state.autoExposure, toneCurve: state.toneCurve });
      u.uGamma.value = state.gamma;
      $('input.gamma').value = String(state.gamma);
      if (state.noData !== null && u.uShowNoData) {
        u.uShowNoData.value = state.noData;
        $('.nodata input').checked = state.noData;
      }
      side.viewer.shPreset = state.sky;
      $('.shpreset select').value = state.sky;
    },
  },
};

export class ComparePage {
  constructor(root) {
    this.root = root;
    this.api = new ApiClient();
    this.params = new URLSearchParams(location.search);
    this.canvas = root.querySelector('canvas.main');
    this.sides = [];
    this.ready = false;
    this.error = null;
    this.mode = 'sideBySide';
    this.split = 0.5;
    window.patinaCompare = this;
  }

  async start() {
    try {
      await this.open_();
    } catch (e) {
      this.showError_(e.message);
    }
  }

  async open_() {
    const layoutId = this.params.get('layout');
    let layoutCompare = null;
    if (layoutId !== null) {
      const layout = await ViewerLayout.fetch(this.api, layoutId).catch((e) => {
        throw new Error(`layout of model ${layoutId}: ${e.message}`);
      });
      if (!layout.compare) throw new Error(`layout of model ${layoutId} has no compare pairing`);
      layoutCompare = layout.compare;
    }
    const spec = compareSpec(this.params, layoutCompare);
    const records = await Promise.all([this.checkSide_('left', spec.left), this.checkSide_('right', spec.right)]);

    // one renderer on one canvas; its size is set before the viewers' resize handlers run
    this.renderer = new THREE.WebGLRenderer({ canvas: this.canvas, antialias: false, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    this.renderer.autoClear = false;
    const resize = () => this.renderer.setSize(this.canvas.clientWidth || window.innerWidth, this.canvas.clientHeight || window.innerHeight, false);
    resize();
    window.addEventListener('resize', resize);

    const total = Number(this.params.get('triangles') ?? 2e6);
    const error = Number(this.params.get('error') ?? 1.5);
    this.budget = new SharedBudget({
      triangles: total,
      gpuBytes: Number(this.params.get('gpuMB') ?? 512) * 1024 * 1024,
      adaptive: this.params.get('adaptive') === '1' ? new FrameRateController({ targetFps: 30, minError: error, maxError: Math.max(6, error), initialError: error }) : null,
    });
    const viewerParams = new URLSearchParams(this.params);
    for (const p of kPageParams) viewerParams.delete(p);
    const pool = new DracoDecoderPool();
    const specs = [spec.left, spec.right];
    this.sides = ['left', 'right'].map((name, i) => {
      const root = this.root.querySelector(`.viewer.side[data-side="${name}"]`);
      const input = this.root.querySelector(`.compare-input[data-side="${name}"]`);
      const hooks = this.budget.side(i);
      const viewer = new Viewer(root, {
        params: viewerParams, canvas: this.canvas, renderer: this.renderer, input, publish: false, keyboard: i === 0, miniViewSize: kInset.size,
        area: () => this.area(i),
        beforeCut: hooks.beforeCut,
        afterFrame: (v, cut, frameMs) => {
          hooks.afterFrame(v, cut, frameMs);
          this.onFrame_(i);
        },
      });
      const s = specs[i];
      const url = new URL(`/view/${s.model}${s.version === null ? '' : `?version=${s.version}`}`, location.href);
      const version = s.version ?? records[i].version;
      root.querySelector('.side-label').textContent = `${records[i].name ?? `model ${s.model}`} — version ${version}`;
      return { name, root, viewer, headStart: new ViewerHeadStart(url, this.api, { pool }), seen: {}, frame: null, spec: s, version };
    });
    this.links = { ...spec.link };
    this.setupControls_();
    this.setMode(spec.mode);
    const split = Number(this.params.get('split'));
    if (this.params.get('split') !== null && Number.isFinite(split)) this.setSplit(split);
    await Promise.all(this.sides.map((side) => side.viewer.open(side.headStart)));
    this.frameBoth_();
    this.ready = true;
  }

  /** The record of one side's model, after checking that it (and the version asked for) exists. */
  async checkSide_(name, { model, version }) {
    const response = await this.api.get(`/api/models/${model}`);
    if (response.status === 404) throw new Error(`${name}: model ${model} does not exist`);
    if (!response.ok) throw new Error(`${name}: model ${model}: ${await this.api.errorText(response)}`);
    const record = await response.json();
    if (version === null) {
      if (!record.index) throw new Error(`${name}: model ${model} has no published version yet (state: ${record.state})`);
      return record;
    }
    const index = await this.api.get(versionIndexPath(model, version));
    if (index.status === 404) throw new Error(`${name}: model ${model} has no version ${version}`);
    if (!index.ok) throw new Error(`${name}: model ${model} version ${version}: ${await this.api.errorText(index)}`);
    return record;
  }

  // Both sides framed: one frame when they are one object (two versions), each its own otherwise;
  // the left side's view (its layout's initial camera) is the start and the reset view of both.
  frameBoth_() {
    const [left, right] = this.sides;
    const { same, frames } = compareFrames(left.viewer.boundingSphere(), right.viewer.boundingSphere());
    this.sameFrame = same;
    this.sides.forEach((side, i) => {
      side.frame = frames[i];
      if (same) side.viewer.trackball.frame(frames[i]);
    });
    if (same) left.viewer.layout.applyCamera();
    const home = left.viewer.trackball.home;
    const state = viewToFrame({ target: home.target.toArray(), distance: home.distance, orientation: home.orientation.toArray(), fov: left.viewer.camera.fov }, left.frame);
    const mapped = viewFromFrame(state, right.frame);
    right.viewer.trackball.home = { target: new THREE.Vector3(...mapped.target), distance: mapped.distance, orientation: new THREE.Quaternion(...mapped.orientation) };
    for (const name of kCompareLinks) this.push_(name, 0);
    for (const side of this.sides) for (const name of kCompareLinks) side.seen[name] = JSON.stringify(kLinkState[name].read(side));
  }

  /**
   * Where side `i` draws: {view, visible, inset} rectangles in canvas CSS pixels (Viewer `area`):
   * the camera's image, the part of it drawn, and the mini-view (at the bottom right of the
   * visible part, inside it so that the side's own input takes its drags; null where that part
   * is too small, as swipe's narrow side).
   */
  area(i) {
    const w = this.canvas.clientWidth || window.innerWidth;
    const h = this.canvas.clientHeight || window.innerHeight;
    let view;
    let visible;
    if (this.mode === 'swipe') {
      const split = Math.round(w * this.split);
      view = { x: 0, y: 0, w, h };
      visible = i === 0 ? { x: 0, y: 0, w: split, h } : { x: split, y: 0, w: w - split, h };
    } else {
      // equal halves (so equal projections); an odd pixel column stays background
      const half = Math.floor(w / 2);
      view = { x: i === 0 ? 0 : w - half, y: 0, w: half, h };
      visible = view;
    }
    const { size, margin, bottom } = kInset;
    const fits = visible.w >= size + 2 * margin && h >= size + bottom + margin;
    const inset = fits ? { x: visible.x + visible.w - margin - size, y: h - bottom - size, w: size, h: size } : null;
    return { view, visible, inset };
  }

  /**
   * 'sideBySide' or 'swipe' (one canvas, the split line between the models). In swipe mode each
   * side's input element covers its part of the canvas, so the half under the pointer drives its
   * own viewer: the linked camera from either half, or that side's alone when unlinked.
   */
  setMode(mode) {
    this.mode = mode === 'swipe' ? 'swipe' : 'sideBySide';
    this.root.classList.toggle('swipe', this.mode === 'swipe');
    this.root.classList.toggle('side-by-side', this.mode !== 'swipe');
    this.root.querySelector('select.compare-mode').value = this.mode;
    this.root.querySelector('.swipe-control').hidden = this.mode !== 'swipe';
    this.root.querySelector('.swipe-line').hidden = this.mode !== 'swipe';
    this.placeSplitLine_();
    // the whole canvas once (the gap column of side by side), then each side's aspect
    if (this.renderer) {
      this.renderer.setScissorTest(false);
      this.renderer.setClearColor(0x2a2f36, 1);
      this.renderer.clear();
    }
    window.dispatchEvent(new Event('resize'));
    for (const side of this.sides) side.viewer.invalidate();
  }

  /** The swipe split as a fraction of the width, [0, 1]. */
  setSplit(fraction) {
    this.split = Math.min(1, Math.max(0, fraction));
    this.root.querySelector('input.swipe').value = String(this.split);
    this.placeSplitLine_();
    for (const side of this.sides) side.viewer.invalidate();
  }

  /** Turns link `name` (camera, light, section, time, display) on or off; on, the left side's state goes to the right. */
  setLink(name, on) {
    this.links[name] = on;
    this.root.querySelector(`input.link[data-link="${name}"]`).checked = on;
    if (on && this.ready) this.push_(name, 0);
  }

  // The split line and, in swipe mode, the input elements: the left one left of the split, the
  // right one right of it (side by side: the stylesheet's halves).
  placeSplitLine_() {
    this.root.querySelector('.swipe-line').style.left = `${this.split * 100}%`;
    const swipe = this.mode === 'swipe';
    const left = this.root.querySelector('.compare-input[data-side="left"]').style;
    const right = this.root.querySelector('.compare-input[data-side="right"]').style;
    left.width = swipe ? `${this.split * 100}%` : '';
    right.width = swipe ? `${(1 - this.split) * 100}%` : '';
  }

  setupControls_() {
    const $ = (sel) => this.root.querySelector(sel);
    $('select.compare-mode').onchange = (e) => this.setMode(e.target.value);
    $('input.swipe').oninput = (e) => this.setSplit(Number(e.target.value));
    for (const box of this.root.querySelectorAll('input.link')) {
      box.checked = this.links[box.dataset.link];
      box.onchange = () => this.setLink(box.dataset.link, box.checked);
    }
    // the split line drags
    const line = $('.swipe-line');
    line.addEventListener('pointerdown', (e) => {
      line.setPointerCapture(e.pointerId);
      line.dragging = true;
    });
    line.addEventListener('pointermove', (e) => {
      if (!line.dragging) return;
      const r = this.canvas.getBoundingClientRect();
      this.setSplit((e.clientX - r.left) / r.width);
    });
    line.addEventListener('pointerup', () => (line.dragging = false));
  }

  // After side i's frame: what it changed of a linked state goes to the other side.
  onFrame_(i) {
    if (!this.ready) return;
    const from = this.sides[i];
    for (const name of kCompareLinks) {
      if (!this.links[name]) continue;
      const state = kLinkState[name].read(from);
      const key = JSON.stringify(state);
      if (state === null || key === from.seen[name]) continue;
      from.seen[name] = key;
      this.push_(name, i);
    }
  }

  // Applies side `from`'s state of link `name` to the other side (which then redraws).
  push_(name, from) {
    const state = kLinkState[name].read(this.sides[from]);
    if (state === null) return;
    for (const [i, side] of this.sides.entries()) {
      if (i === from) continue;
      kLinkState[name].apply(side, state);
      side.seen[name] = JSON.stringify(kLinkState[name].read(side));
      side.viewer.invalidate();
    }
  }

  showError_(message) {
    this.error = message;
    console.warn(message);
    const line = this.root.querySelector('.compare-errors');
    line.textContent = message;
    line.hidden = false;
  }
}
