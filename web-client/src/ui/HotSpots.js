// Hot spots of a model (GET /api/models/{id}/hotspots): markers on the surface, clickable — a
// text/image panel, a link opened in a new tab, or `model` switching to another model (which
// opens with its own layout's view) — a list panel, keyboard navigation (`.` next, `,` previous:
// the view turns to the hot spot and its panel opens), and, with a staff token, placed by
// clicking the surface (POST) and deleted from the panel.
//
// Markers are depth-tested (never drawn through the object). Whether each one is occluded — the
// loaded surface lies between the eye and it — is tested with a ray when the view settles
// (`updateOcclusion`); an occluded marker, and its list entry, are dimmed.
import * as THREE from 'three';

const kColor = 0x00d0ff;
const kVisibleOpacity = 0.95;
const kOccludedOpacity = 0.3;

export class HotSpots {
  constructor({ modelId, api, panel, scene, list = null, onSwitchModel, onGoTo = () => {}, occlusion = null }) {
    this.modelId = modelId;
    this.api = api;
    this.panel = panel;
    this.listPanel = list;
    this.onSwitchModel = onSwitchModel;
    this.onGoTo = onGoTo;
    this.occlusion = occlusion;
    this.group = new THREE.Group();
    this.group.renderOrder = 5;
    scene.add(this.group);
    this.list = [];
    this.occluded = new Map(); // hot spot id -> bool
    this.current = -1; // index in `list` of the one shown (keyboard navigation)
    this.markerSize = 1;
    this.geometry = new THREE.SphereGeometry(1, 16, 12);
  }

  /** The viewer page of a `model` hot spot's target (a model id). */
  static modelViewUrl(target) {
    return `/view/${encodeURIComponent(String(target))}`;
  }

  async load() {
    const response = await this.api.get(`/api/models/${this.modelId}/hotspots`);
    if (!response.ok) throw new Error(await this.api.errorText(response));
    const body = await response.json();
    const list = Array.isArray(body) ? body : body.hotspots ?? [];
    this.list = list.slice().sort((a, b) => (a.ordinal ?? 0) - (b.ordinal ?? 0) || a.id - b.id);
    this.rebuild_();
    this.renderList_();
  }

  setMarkerSize(size) {
    this.markerSize = size;
    for (const m of this.group.children) m.scale.setScalar(size);
  }

  rebuild_() {
    for (const m of this.group.children) m.material.dispose();
    this.group.clear();
    for (const h of this.list) {
      const material = new THREE.MeshBasicMaterial({ color: kColor, depthTest: true, transparent: true, opacity: kVisibleOpacity });
      const m = new THREE.Mesh(this.geometry, material);
      m.position.set(...h.position);
      m.scale.setScalar(this.markerSize);
      m.userData.hotspot = h;
      this.group.add(m);
    }
    this.occluded.clear();
    this.lastOcclusionKey_ = null;
  }

  renderList_() {
    if (!this.listPanel) return;
    this.listPanel.replaceChildren();
    this.listPanel.hidden = this.list.length === 0;
    if (this.list.length === 0) return;
    const heading = document.createElement('h3');
    heading.textContent = 'Hot spots';
    const items = document.createElement('ol');
    this.list.forEach((h, i) => {
      const li = document.createElement('li');
      const button = document.createElement('button');
      button.type = 'button';
      button.textContent = h.title ?? `hot spot ${h.id}`;
      button.dataset.hotspot = String(h.id);
      button.title = `${h.kind} (. next, , previous)`;
      button.onclick = () => this.goTo(i);
      li.append(button);
      items.append(li);
    });
    this.listPanel.append(heading, items);
    this.markList_();
  }

  markList_() {
    if (!this.listPanel) return;
    for (const button of this.listPanel.querySelectorAll('button[data-hotspot]')) {
      const id = Number(button.dataset.hotspot);
      button.classList.toggle('occluded', this.occluded.get(id) === true);
      button.classList.toggle('active', this.list[this.current]?.id === id);
    }
  }

  /**
   * Tests each marker against the loaded surface from `eye` (a THREE.Vector3) and dims the
   * occluded ones; skipped while neither the eye nor `surface` (a key of the drawn cut: finer
   * nodes change what is in front) changed. Returns true when a marker changed.
   */
  updateOcclusion(eye, surface = '') {
    if (!this.occlusion || this.group.children.length === 0) return false;
    const key = `${eye.toArray().join(',')}|${surface}|${this.markerSize}`;
    if (key === this.lastOcclusionKey_) return false;
    this.lastOcclusionKey_ = key;
    let changed = false;
    for (const m of this.group.children) {
      const h = m.userData.hotspot;
      // the marker sits on the surface: only what lies clearly in front of it occludes it
      const occluded = this.occlusion(eye, m.position, this.markerSize * 1.5);
      if (this.occluded.get(h.id) !== occluded) changed = true;
      this.occluded.set(h.id, occluded);
      m.material.opacity = occluded ? kOccludedOpacity : kVisibleOpacity;
    }
    if (changed) this.markList_();
    return changed;
  }

  /** What the tests read: each marker's id, title, occlusion and opacity. */
  states() {
    return this.group.children.map((m) => ({
      id: m.userData.hotspot.id, title: m.userData.hotspot.title, occluded: this.occluded.get(m.userData.hotspot.id) ?? null,
      opacity: m.material.opacity, depthTest: m.material.depthTest,
    }));
  }

  /** The hot spot whose marker the ray hits, if any. */
  pick(raycaster) {
    const hit = raycaster.intersectObjects(this.group.children, false)[0];
    return hit ? hit.object.userData.hotspot : null;
  }

  /** Keyboard navigation: the next (+1) or previous (-1) hot spot in list order. */
  step(delta) {
    if (this.list.length === 0) return;
    const n = this.list.length;
    this.goTo(this.current < 0 ? (delta > 0 ? 0 : n - 1) : (this.current + delta + n) % n);
  }

  /** Turns the view to hot spot `i` of the list and shows its panel (links are not followed). */
  goTo(i) {
    const h = this.list[i];
    if (!h) return;
    this.current = i;
    this.onGoTo(h);
    this.showPanel_(h);
    this.markList_();
  }

  open(h) {
    if (h.kind === 'link') {
      window.open(h.target, '_blank', 'noopener');
      return;
    }
    if (h.kind === 'model') {
      this.onSwitchModel(h.target);
      return;
    }
    this.current = this.list.indexOf(h);
    this.showPanel_(h);
    this.markList_();
  }

  close() {
    this.panel.hidden = true;
    this.current = -1;
    this.markList_();
  }

  showPanel_(h) {
    this.panel.replaceChildren();
    const title = document.createElement('h3');
    title.textContent = h.title ?? '';
    this.panel.append(title);
    if (h.kind === 'image' && h.target) {
      const img = document.createElement('img');
      img.src = h.target;
      img.alt = h.title ?? '';
      this.panel.append(img);
    }
    const body = document.createElement('p');
    body.textContent = h.body ?? '';
    this.panel.append(body);
    if (h.kind === 'link' && h.target) {
      const a = document.createElement('a');
      a.href = h.target;
      a.target = '_blank';
      a.rel = 'noopener';
      a.textContent = 'Open the link';
      this.panel.append(a);
    }
    if (h.kind === 'model' && h.target) {
      const go = document.createElement('button');
      go.textContent = 'Open that model';
      go.onclick = () => this.onSwitchModel(h.target);
      this.panel.append(go);
    }
    if (this.api.signedIn) {
      const del = document.createElement('button');
      del.textContent = 'Delete';
      del.onclick = async () => {
        await this.api.send('DELETE', `/api/models/${this.modelId}/hotspots/${h.id}`, undefined, { 'If-Match': `"h${h.id}-r${h.revision}"` });
        this.close();
        await this.load();
      };
      this.panel.append(del);
    }
    const close = document.createElement('button');
    close.textContent = 'Close';
    close.onclick = () => this.close();
    this.panel.append(close);
    this.panel.hidden = false;
  }

  /** Staff: creates a hot spot at a picked surface point (a text one unless `kind` says). */
  async place(point, normal, title, body, { kind = 'text', target = null } = {}) {
    const response = await this.api.send('POST', `/api/models/${this.modelId}/hotspots`, {
      position: point.toArray(), normal: normal.toArray(), title, body, kind, target,
    });
    if (!response.ok) throw new Error(`hot spot not saved: ${await this.api.errorText(response)}`);
    await this.load();
  }
}
