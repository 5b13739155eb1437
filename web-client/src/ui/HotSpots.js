// Hot spots of a model (GET /api/models/{id}/hotspots): markers on the surface, clickable — a
// text/image panel, a link opened in a new tab, or `model` switching to another model — and,
// with a staff token, placed by clicking the surface (POST) and deleted from the panel.
import * as THREE from 'three';

export class HotSpots {
  constructor({ modelId, api, panel, scene, onSwitchModel }) {
    this.modelId = modelId;
    this.api = api;
    this.panel = panel;
    this.onSwitchModel = onSwitchModel;
    this.group = new THREE.Group();
    this.group.renderOrder = 5;
    scene.add(this.group);
    this.list = [];
    this.markerSize = 1;
    this.material = new THREE.MeshBasicMaterial({ color: 0x00d0ff, depthTest: false, transparent: true, opacity: 0.9 });
    this.geometry = new THREE.SphereGeometry(1, 16, 12);
  }

  async load() {
    const response = await this.api.get(`/api/models/${this.modelId}/hotspots`);
    const body = await response.json();
    this.list = Array.isArray(body) ? body : body.hotspots ?? [];
    this.rebuild_();
  }

  setMarkerSize(size) {
    this.markerSize = size;
    for (const m of this.group.children) m.scale.setScalar(size);
  }

  rebuild_() {
    this.group.clear();
    for (const h of this.list) {
      const m = new THREE.Mesh(this.geometry, this.material);
      m.position.set(...h.position);
      m.scale.setScalar(this.markerSize);
      m.userData.hotspot = h;
      this.group.add(m);
    }
  }

  /** The hot spot whose marker the ray hits, if any. */
  pick(raycaster) {
    const hit = raycaster.intersectObjects(this.group.children, false)[0];
    return hit ? hit.object.userData.hotspot : null;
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
    if (this.api.token) {
      const del = document.createElement('button');
      del.textContent = 'Delete';
      del.onclick = async () => {
        await this.api.send('DELETE', `/api/models/${this.modelId}/hotspots/${h.id}`);
        this.panel.hidden = true;
        await this.load();
      };
      this.panel.append(del);
    }
    const close = document.createElement('button');
    close.textContent = 'Close';
    close.onclick = () => (this.panel.hidden = true);
    this.panel.append(close);
    this.panel.hidden = false;
  }

  /** Staff: creates a text hot spot at a picked surface point. */
  async place(point, normal, title, body) {
    const response = await this.api.send('POST', `/api/models/${this.modelId}/hotspots`, {
      position: point.toArray(), normal: normal.toArray(), title, body, kind: 'text', target: null,
    });
    if (!response.ok) throw new Error(`hot spot not saved: ${await this.api.errorText(response)}`);
    await this.load();
  }
}
