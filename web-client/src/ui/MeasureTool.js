// The measuring tool (issue 14 item 5): with it on, a click picks a point on the surface drawn
// (whatever LOD is on screen), then refines it to full resolution — the same pick ray cast
// against the scan's own triangles, the leaf patches under the point, fetched for it
// (core/SurfaceRefiner.js) — so the number shown is that of the scan. Modes: point coordinates,
// point-to-point distance, polyline length, angle (core/Measurement.js); model units.
import * as THREE from 'three';
import { Measurement, formatLength, kMeasureModes } from '../core/Measurement.js';

export class MeasureTool {
  /**
   * viewer: the Viewer (camera, canvas, modelRenderer, index); refiner: a SurfaceRefiner;
   * keep(point): false where a section removes the surface; onChange(): redraw.
   */
  constructor({ viewer, refiner, keep = () => true, onChange = () => {} }) {
    this.viewer = viewer;
    this.refiner = refiner;
    this.keep = keep;
    this.onChange = onChange;
    this.units = viewer.index.units ?? '';
    this.origin = Array.isArray(viewer.index.raw?.origin) ? viewer.index.raw.origin.slice() : [0, 0, 0];
    this.measurement = new Measurement('distance');
    this.active = false;
    /** [{ray: {origin, direction}, coarse: [x,y,z], refined: [x,y,z] | null, nodesFetched, error}] */
    this.entries = [];
    this.chain_ = Promise.resolve();
    this.panel = document.createElement('div');
    this.panel.className = 'measure-panel tools';
    this.panel.hidden = true;
    this.panel.innerHTML = `<label>Measure <select class="measure-mode">${kMeasureModes.map((m) => `<option value="${m}"${m === 'distance' ? ' selected' : ''}>${m}</option>`).join('')}</select></label>
      <button class="measure-clear" type="button">Clear</button>
      <div class="measure-value"></div>
      <div class="measure-points"></div>
      <p class="measure-note">Points are refined to full resolution: each is picked again on the scan's own triangles (the finest patches under it, fetched for the purpose), so the numbers are those of the scan, not of the coarser level of detail on screen. Units: ${this.units || 'model units'}.</p>`;
    this.panel.querySelector('.measure-mode').onchange = (e) => this.setMode(e.target.value);
    this.panel.querySelector('.measure-clear').onclick = () => this.clear();
    viewer.root.append(this.panel);
  }

  setActive(active) {
    this.active = Boolean(active);
    this.panel.hidden = !this.active;
    this.onChange();
  }

  setMode(mode) {
    this.measurement.setMode(mode);
    this.panel.querySelector('.measure-mode').value = mode;
    this.entries = [];
    this.show_();
  }

  clear() {
    this.measurement.clear();
    this.entries = [];
    this.show_();
  }

  /** The pick ray through client point (x, y) with the viewer's camera: {origin, direction} (model frame). */
  rayAt(clientX, clientY) {
    const rect = this.viewer.canvas.getBoundingClientRect();
    const ray = new THREE.Raycaster();
    ray.setFromCamera(new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1), this.viewer.camera);
    return { raycaster: ray, origin: ray.ray.origin.toArray(), direction: ray.ray.direction.toArray() };
  }

  /**
   * Picks the point under client (x, y): the drawn surface first (a miss adds nothing), then the
   * full-resolution refinement. Resolves to the entry once refined (entries keep click order).
   */
  pickAt(clientX, clientY) {
    const { raycaster, origin, direction } = this.rayAt(clientX, clientY);
    const hit = raycaster.intersectObjects(this.viewer.modelRenderer.visibleMeshes(), false).find((h) => this.keep(h.point.toArray()));
    if (!hit) return Promise.resolve(null);
    if (this.entries.length >= this.measurement.capacity) {
      this.entries = [];
      this.measurement.clear();
    }
    const entry = { ray: { origin, direction }, coarse: hit.point.toArray(), refined: null, nodesFetched: 0, error: null };
    this.entries.push(entry);
    this.show_();
    const done = this.chain_.then(async () => {
      try {
        const r = await this.refiner.refine(origin, direction, { keep: this.keep });
        // the drawn surface was hit, so the scan is too, unless the leaf patches failed to load
        if (!r) throw new Error('the full-resolution surface was not hit');
        entry.refined = r.point;
        entry.nodesFetched = r.nodesFetched;
      } catch (e) {
        entry.error = e.message;
      }
      // the measurement takes the refined points in click order (a failed one: none, it says so)
      if (this.entries.includes(entry) && entry.refined) this.measurement.add(entry.refined);
      this.show_();
      return entry;
    });
    this.chain_ = done;
    return done;
  }

  /** Whether every picked point has been refined (or failed). */
  get settled() {
    return this.entries.every((e) => e.refined || e.error);
  }

  coordinates_(p) {
    // the scan's own coordinates: the index frame plus its origin
    return p.map((v, i) => formatLength(v + this.origin[i])).join(', ');
  }

  show_() {
    const value = this.measurement.value();
    const out = this.panel.querySelector('.measure-value');
    const u = this.units;
    if (!value) out.textContent = this.entries.some((e) => !e.refined && !e.error) ? 'refining to full resolution…' : `click the surface (${this.measurement.mode})`;
    else if (value.kind === 'point') out.textContent = `point: ${this.coordinates_(value.point)} ${u}`;
    else if (value.kind === 'angle') out.textContent = `angle: ${Number.isFinite(value.degrees) ? value.degrees.toFixed(3) : '—'}°`;
    else out.textContent = `${value.kind === 'distance' ? 'distance' : `length (${value.segments.length} segments)`}: ${formatLength(value.length, u)}`;
    out.dataset.value = value ? String(value.length ?? value.degrees ?? '') : '';
    const list = this.panel.querySelector('.measure-points');
    list.replaceChildren(...this.entries.map((e, i) => {
      const row = document.createElement('div');
      row.textContent = e.refined
        ? `${i + 1}: ${this.coordinates_(e.refined)} (full resolution, ${e.nodesFetched} leaf node${e.nodesFetched === 1 ? '' : 's'} fetched)`
        : e.error ? `${i + 1}: not refined: ${e.error}` : `${i + 1}: refining…`;
      return row;
    }));
    this.onChange();
  }

  /** The points to mark on screen (refined when they are, else where the click landed). */
  markers() {
    return this.entries.map((e) => e.refined ?? e.coarse);
  }
}
