// The viewer's inspection tools (issue 14 item 5, thesis ch. 6.1), wired into the Viewer through
// a few hooks (beforeFrame, clipPlanes, afterRender, onClick): the orthographic camera with the
// six canonical views and a scale bar (OrthoView), the section plane (core/SectionPlane: clipped
// in the shader, the cut capped, the LOD traversal neither fetching nor drawing what it removes
// whole), the measuring tool refined to full resolution (MeasureTool + core/SurfaceRefiner), and
// the Print… dialog (PrintDialog). Its toolbar controls carry the class `tools`, which the
// model's layout (controls.tools) shows or hides.
import { SectionPlane } from '../core/SectionPlane.js';
import { SurfaceRefiner } from '../core/SurfaceRefiner.js';
import { MeasureTool } from './MeasureTool.js';
import { OrthoView, kCanonicalViews } from './OrthoView.js';
import { PrintDialog } from './PrintDialog.js';

const kSvg = 'http://www.w3.org/2000/svg';

export class ViewerTools {
  /** viewer: the Viewer, once its index and renderer exist; bounds: its [x,y,z,r] sphere. */
  constructor(viewer, bounds) {
    this.viewer = viewer;
    this.bounds = bounds.slice();
    this.ortho = new OrthoView(viewer, bounds);
    this.section = new SectionPlane(bounds.slice(0, 3));
    // ?section=px,py,pz,nx,ny,nz: a section from the first frame (shared links, tests)
    const s = SectionPlane.parse(viewer.params.get('section'));
    if (s) this.section.set(s.point, s.normal);
    // ?ortho=front|…|bottom: an orthographic canonical view from the start
    const o = viewer.params.get('ortho');
    if (o && kCanonicalViews[o]) this.ortho.setView(o, { animate: false });
    this.refiner = new SurfaceRefiner(viewer.index, {
      loadNode: (node) => this.loadLeaf_(node),
      margin: (viewer.index.raw?.grid?.step ?? 0) * 2,
    });
    this.measure = null;
    this.print = null;
  }

  /** A node's decoded positions for the refiner: the resident mesh's when it is loaded, else fetched and decoded. */
  async loadLeaf_(node) {
    const v = this.viewer;
    const mesh = v.modelRenderer.mesh(node.id);
    if (mesh) {
      return { positions: mesh.geometry.getAttribute('position').array, indices: mesh.geometry.index.array, patchRanges: mesh.userData.patchRanges };
    }
    const buffer = await v.fetchChunk_(node, new AbortController().signal, 1e9);
    const r = await v.pool.decode(node, buffer, v.index.attributes);
    return { positions: r.arrays.position.data, indices: r.indices, patchRanges: r.patchRanges };
  }

  /** Whether a point survives the section plane. */
  keeps(point) {
    return !this.section.enabled || !this.section.removesSphere([...point, 0]);
  }

  /** The ViewFrustum's clip planes (the kept side of the section). */
  clipPlanes() {
    return this.section.enabled ? [this.section.keptPlane] : [];
  }

  /** Before the frame's cut: the camera to draw with and the shader's section plane. */
  beforeFrame() {
    this.ortho.sync();
    this.viewer.modelRenderer.setSection(this.section.enabled ? this.section.equation : null);
  }

  /** The toolbar controls and panels; call before the layout applies (it hides `.tools`). */
  setupUi() {
    const v = this.viewer;
    const toolbar = v.root.querySelector('.toolbar');
    const group = document.createElement('span');
    group.className = 'tools inspection-tools';
    group.innerHTML = `<label class="tools">Projection <select class="projection">
        <option value="perspective">perspective</option>${[...Object.keys(kCanonicalViews), 'current'].map((n) => `<option value="${n}">ortho ${n === 'current' ? 'current view' : n}</option>`).join('')}
      </select></label>
      <button class="tools section-toggle" type="button" title="Section plane">Section</button>
      <button class="tools measure-toggle" type="button" title="Measure on the full-resolution scan">Measure</button>
      <button class="tools print-open" type="button" title="Technical print (staff)">Print…</button>`;
    toolbar.append(group);
    const $ = (sel) => group.querySelector(sel);
    const projection = $('.projection');
    projection.onchange = () => {
      if (projection.value === 'perspective') this.ortho.setEnabled(false);
      else this.ortho.setView(projection.value);
      v.invalidate();
    };
    this.projectionSelect = projection;
    this.setupSectionPanel_();
    $('.section-toggle').onclick = () => this.setSectionEnabled(!this.section.enabled);
    this.measure = new MeasureTool({ viewer: v, refiner: this.refiner, keep: (p) => this.keeps(p), onChange: () => v.invalidate() });
    $('.measure-toggle').onclick = () => {
      this.measure.setActive(!this.measure.active);
      $('.measure-toggle').classList.toggle('active', this.measure.active);
    };
    const printButton = $('.print-open');
    printButton.hidden = !v.api.signedIn || !v.modelId || v.params.get('index') !== null;
    this.print = new PrintDialog(this);
    printButton.onclick = () => (this.print.open ? this.print.close() : this.print.show());
    this.overlay = document.createElementNS(kSvg, 'svg');
    this.overlay.setAttribute('class', 'tools-overlay');
    v.root.append(this.overlay);
    $('.section-toggle').classList.toggle('active', this.section.enabled);
    this.sectionPanel.hidden = !this.section.enabled;
  }

  setupSectionPanel_() {
    const v = this.viewer;
    const r = this.bounds[3];
    const panel = document.createElement('div');
    panel.className = 'section-panel tools';
    panel.hidden = true;
    panel.innerHTML = `<label>Offset <input class="section-offset" type="range" min="${-r}" max="${r}" step="${r / 500}"></label>
      <label>Azimuth <input class="section-azimuth" type="range" min="-180" max="180" step="0.5"></label>
      <label>Elevation <input class="section-elevation" type="range" min="-90" max="90" step="0.5"></label>
      <span>Normal: <button type="button" data-axis="x">x</button><button type="button" data-axis="y">y</button><button type="button" data-axis="z">z</button><button type="button" data-axis="view">facing me</button></span>`;
    v.root.append(panel);
    this.sectionPanel = panel;
    const $ = (sel) => panel.querySelector(sel);
    const show = () => {
      $('.section-offset').value = String(this.section.offset);
      $('.section-azimuth').value = String(this.section.azimuthDeg);
      $('.section-elevation').value = String(this.section.elevationDeg);
      v.invalidate();
    };
    this.showSection_ = show;
    $('.section-offset').oninput = (e) => {
      this.section.offset = Number(e.target.value);
      v.invalidate();
    };
    $('.section-azimuth').oninput = (e) => {
      this.section.rotate(Number(e.target.value) - this.section.azimuthDeg, 0);
      v.invalidate();
    };
    $('.section-elevation').oninput = (e) => {
      this.section.rotate(0, Number(e.target.value) - this.section.elevationDeg);
      v.invalidate();
    };
    for (const b of panel.querySelectorAll('button[data-axis]')) {
      b.onclick = () => {
        const axis = b.dataset.axis;
        // "facing me": the removed side is the one towards the viewer
        const normal = axis === 'view' ? this.ortho.currentView().direction.map((c) => -c) : [axis === 'x' ? 1 : 0, axis === 'y' ? 1 : 0, axis === 'z' ? 1 : 0];
        this.section.set(this.section.point, normal);
        show();
      };
    }
    show();
  }

  setSectionEnabled(enabled) {
    this.section.enabled = Boolean(enabled);
    this.sectionPanel.hidden = !this.section.enabled;
    this.viewer.root.querySelector('.section-toggle')?.classList.toggle('active', this.section.enabled);
    this.showSection_?.();
    this.print?.update();
    this.viewer.invalidate();
  }

  /** A click on the canvas: the measuring tool takes it when on. Returns true when handled. */
  onClick(e) {
    if (!this.measure?.active) return false;
    this.measure.pickAt(e.clientX, e.clientY);
    return true;
  }

  /** After the frame: the scale bar, the measured points and the print window over the canvas. */
  afterRender() {
    this.ortho.updateScaleBar(this.viewer.index.units ?? '');
    // the projection menu follows views chosen elsewhere (the print dialog, ?ortho=)
    const projection = this.ortho.enabled ? (this.ortho.viewName ?? 'current') : 'perspective';
    if (this.projectionSelect && this.projectionSelect.value !== projection && document.activeElement !== this.projectionSelect) this.projectionSelect.value = projection;
    if (!this.overlay) return;
    const v = this.viewer;
    const w = v.canvas.clientWidth;
    const h = v.canvas.clientHeight;
    const toScreen = (p) => {
      const q = v.camera.position.clone().set(...p).project(v.camera);
      return [((q.x + 1) / 2) * w, ((1 - q.y) / 2) * h];
    };
    const shapes = [];
    const points = this.measure?.active ? this.measure.markers().map(toScreen) : [];
    if (points.length > 1) shapes.push(`<polyline class="measure-line" points="${points.map((p) => p.join(',')).join(' ')}"/>`);
    for (const [x, y] of points) shapes.push(`<circle class="measure-point" cx="${x}" cy="${y}" r="4"/>`);
    const corners = this.print?.corners();
    if (corners) shapes.push(`<polygon class="print-window-outline" points="${corners.map(toScreen).map((p) => p.join(',')).join(' ')}"/>`);
    this.overlay.setAttribute('viewBox', `0 0 ${w} ${h}`);
    this.overlay.innerHTML = shapes.join('');
  }
}
