// The "Print…" dialog (issue 14 item 5; DESIGN.md "Inspection tools"): switches the viewer to
// the orthographic view to print, draws the print's window on it, submits POST
// /api/models/{id}/prints with the staff token, polls GET /api/prints/{pid} for progress, and
// ends with links to the TIFF, the PNG preview, the sidecar JSON and one SVG per section. The
// window is sent explicitly (centre and extent), so what the rectangle shows is what is printed.
import * as THREE from 'three';
import { kCanonicalViews } from './OrthoView.js';

/** Millimetres per model unit (protocol print_request.cpp millimetresPerUnit); null: unknown units. */
export function millimetresPerUnit(units) {
  return { mm: 1, cm: 10, m: 1000, km: 1e6, in: 25.4, ft: 304.8 }[units ?? 'mm'] ?? null;
}

/** The image size of a print window [w, h] (model units) at mmPerPixel: [px, px] (the server's ceil). */
export function printImageSize(extent, mmPerPixel, units) {
  const pixel = mmPerPixel / millimetresPerUnit(units);
  return extent.map((e) => Math.max(1, Math.ceil(e / pixel - 1e-9)));
}

export const kMaxPrintSide = 40000;
const kStyles = [['lambert', []], ['ao', ['ao']], ['color', ['color']], ['color+ao', ['color', 'ao']], ['depth', []], ['normal', []]];

export class PrintDialog {
  /** tools: the ViewerTools (viewer, ortho, section). */
  constructor(tools) {
    this.tools = tools;
    this.viewer = tools.viewer;
    this.api = this.viewer.api;
    this.window = null; // {center, extent, right, up}
    this.print = null; // the last GET /api/prints/{pid}
    const names = new Set(this.viewer.index.attributes.map((a) => a.name));
    const el = document.createElement('div');
    el.className = 'print-dialog';
    el.hidden = true;
    el.innerHTML = `<h3>Print</h3>
      <label>View <select class="print-view">${[...Object.keys(kCanonicalViews), 'current'].map((v) => `<option>${v}</option>`).join('')}</select></label>
      <label>Window <select class="print-window"><option value="model">the model (+2 %)</option><option value="screen">what is on screen</option></select></label>
      <label>mm per pixel <input class="print-mmpp" type="number" min="0.001" step="any" value="0.1"></label>
      <label>Style <select class="print-style">${kStyles.filter(([, need]) => need.every((n) => names.has(n))).map(([s]) => `<option>${s}</option>`).join('')}</select></label>
      <label>Samples <select class="print-samples"><option>1</option><option>4</option><option>16</option></select></label>
      <label><input class="print-scalebar" type="checkbox"> scale bar</label>
      <label class="print-section-row"><input class="print-section" type="checkbox" checked> with the section plane</label>
      <p class="print-size"></p>
      <p><button class="print-submit" type="button">Submit</button> <button class="print-close" type="button">Close</button></p>
      <div class="print-progress" hidden><progress max="1" value="0"></progress> <span class="print-state"></span></div>
      <p class="print-error error" hidden></p>
      <ul class="print-links"></ul>`;
    this.el = el;
    this.viewer.root.append(el);
    const $ = (sel) => el.querySelector(sel);
    this.$ = $;
    $('.print-view').onchange = () => this.setView_();
    for (const sel of ['.print-window', '.print-mmpp']) $(sel).oninput = () => this.update();
    $('.print-window').onchange = () => this.update();
    $('.print-submit').onclick = () => this.submit().catch((e) => this.fail_(e.message));
    $('.print-close').onclick = () => this.close();
  }

  get open() {
    return !this.el.hidden;
  }

  /** Shows the dialog and the orthographic view it prints (the current canonical one, else front). */
  show() {
    this.el.hidden = false;
    const name = this.tools.ortho.viewName ?? (this.tools.ortho.enabled ? 'current' : 'front');
    this.$('.print-view').value = name;
    this.setView_();
  }

  close() {
    this.el.hidden = true;
    this.viewer.invalidate();
  }

  setView_() {
    const name = this.$('.print-view').value;
    this.tools.ortho.setView(name, { animate: false });
    this.update();
  }

  /** The view of the request: a name, or {direction, up} for the current view. */
  requestView_() {
    const name = this.$('.print-view').value;
    return name === 'current' ? this.tools.ortho.currentView() : name;
  }

  /** The print window in the view's frame: the loaded surface's silhouette + 2 %, or the screen's window. */
  computeWindow_() {
    const view = this.requestView_();
    const { direction, up } = typeof view === 'string' ? kCanonicalViews[view] : view;
    const d = new THREE.Vector3(...direction).normalize();
    const u = new THREE.Vector3(...up);
    u.addScaledVector(d, -u.dot(d)).normalize();
    const r = new THREE.Vector3().crossVectors(d, u); // image right
    const b = this.tools.bounds;
    const centre = new THREE.Vector3(b[0], b[1], b[2]);
    if (this.$('.print-window').value === 'screen') {
      const o = this.tools.ortho;
      const h = o.halfHeight;
      const w = h * (o.perspective.aspect || 1);
      const t = this.viewer.trackball.target.clone();
      // on the screen's axis, level with the model's centre along the view
      t.addScaledVector(d, centre.clone().sub(t).dot(d));
      return { center: t.toArray(), extent: [2 * w, 2 * h], right: r.toArray(), up: u.toArray() };
    }
    let lo = [Infinity, Infinity];
    let hi = [-Infinity, -Infinity];
    const p = new THREE.Vector3();
    for (const mesh of this.viewer.modelRenderer.visibleMeshes()) {
      const position = mesh.geometry.getAttribute('position');
      for (let i = 0; i < position.count; ++i) {
        p.fromBufferAttribute(position, i);
        const x = p.dot(r);
        const y = p.dot(u);
        lo = [Math.min(lo[0], x), Math.min(lo[1], y)];
        hi = [Math.max(hi[0], x), Math.max(hi[1], y)];
      }
    }
    if (!Number.isFinite(lo[0])) return null;
    const mid = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2];
    const along = centre.dot(d);
    const c = r.clone().multiplyScalar(mid[0]).addScaledVector(u, mid[1]).addScaledVector(d, along);
    return { center: c.toArray(), extent: [(hi[0] - lo[0]) * 1.02, (hi[1] - lo[1]) * 1.02], right: r.toArray(), up: u.toArray() };
  }

  /** Recomputes the window and the image size shown. */
  update() {
    this.window = this.computeWindow_();
    const mmpp = Number(this.$('.print-mmpp').value);
    const units = this.viewer.index.units ?? 'mm';
    const size = this.$('.print-size');
    const submit = this.$('.print-submit');
    this.$('.print-section-row').hidden = !this.tools.section.enabled;
    if (!this.window || !(mmpp > 0) || millimetresPerUnit(units) === null) {
      size.textContent = !this.window ? 'nothing loaded to print yet' : `mm per pixel must be > 0 (units ${units})`;
      submit.disabled = true;
    } else {
      const [w, h] = printImageSize(this.window.extent, mmpp, units);
      const e = this.window.extent.map((v) => Number(v.toPrecision(5)));
      size.textContent = `${e[0]} × ${e[1]} ${units} → ${w} × ${h} px`;
      size.dataset.width = String(w);
      size.dataset.height = String(h);
      submit.disabled = w > kMaxPrintSide || h > kMaxPrintSide;
      if (submit.disabled) size.textContent += ` (more than ${kMaxPrintSide} px a side: raise mm per pixel)`;
    }
    this.viewer.invalidate();
  }

  /** The request body (PrintRequest of protocol/openapi.yaml). */
  request() {
    const body = {
      view: this.requestView_(),
      center: this.window.center,
      extent: this.window.extent,
      mmPerPixel: Number(this.$('.print-mmpp').value),
      style: this.$('.print-style').value,
      samples: Number(this.$('.print-samples').value),
      scaleBar: this.$('.print-scalebar').checked,
    };
    if (this.viewer.version !== null && this.viewer.version !== undefined) body.version = this.viewer.version;
    if (this.tools.section.enabled && this.$('.print-section').checked) body.sections = [this.tools.section.toPrintSection()];
    return body;
  }

  fail_(message) {
    const e = this.$('.print-error');
    e.hidden = false;
    e.textContent = message;
  }

  /** Submits, polls until the print ends, then lists its files. */
  async submit() {
    this.update();
    this.$('.print-error').hidden = true;
    this.$('.print-links').replaceChildren();
    const response = await this.api.send('POST', `/api/models/${encodeURIComponent(this.viewer.modelId)}/prints`, this.request());
    if (response.status !== 202) throw new Error(`print: ${await this.api.errorText(response)}`);
    const { print } = await response.json();
    const progress = this.$('.print-progress');
    progress.hidden = false;
    for (;;) {
      this.print = await this.api.json(`/api/prints/${print.id}`);
      progress.querySelector('progress').value = this.print.progress ?? 0;
      progress.querySelector('.print-state').textContent = `${this.print.state} ${Math.round((this.print.progress ?? 0) * 100)}%`;
      if (['done', 'failed', 'cancelled'].includes(this.print.state)) break;
      await new Promise((r) => setTimeout(r, 400));
    }
    if (this.print.state !== 'done') throw new Error(`print ${print.id} ${this.print.state}${this.print.error ? `: ${this.print.error}` : ''}`);
    const f = this.print.files;
    const links = [['TIFF', f.tiff], ['preview (PNG)', f.preview], ['sidecar (JSON)', f.json], ...f.sections.map((s, i) => [`section ${i + 1} profile (SVG)`, s])];
    this.$('.print-links').replaceChildren(...links.filter(([, url]) => url).map(([label, url]) => {
      const li = document.createElement('li');
      const a = document.createElement('a');
      a.href = url;
      a.textContent = label;
      a.download = url.split('/').pop();
      // the files are staff-only: the browser's own navigation would not send the token
      a.onclick = (e) => {
        e.preventDefault();
        this.download_(url, a.download).catch((err) => this.fail_(err.message));
      };
      li.append(a);
      return li;
    }));
    return this.print;
  }

  async download_(url, name) {
    const response = await this.api.get(url);
    if (!response.ok) throw new Error(`${url}: ${await this.api.errorText(response)}`);
    const blobUrl = URL.createObjectURL(await response.blob());
    const a = document.createElement('a');
    a.href = blobUrl;
    a.download = name;
    a.click();
    setTimeout(() => URL.revokeObjectURL(blobUrl), 60000);
  }

  /** The window's corners (model frame) for the overlay, or null. */
  corners() {
    if (!this.open || !this.window) return null;
    const c = new THREE.Vector3(...this.window.center);
    const r = new THREE.Vector3(...this.window.right).multiplyScalar(this.window.extent[0] / 2);
    const u = new THREE.Vector3(...this.window.up).multiplyScalar(this.window.extent[1] / 2);
    return [[-1, -1], [1, -1], [1, 1], [-1, 1]].map(([a, b]) => c.clone().addScaledVector(r, a).addScaledVector(u, b).toArray());
  }
}
