// The staff page of one model (/staff.html?model=ID), for signed-in staff (the session cookie; a
// signed-out visitor is sent to /signin.html and back):
// - the model (PATCH /api/models/{id}): rename it, make it public or private; delete it (DELETE,
//   after a confirm(): its versions, prints and the uploads no other model uses go);
// - versions (GET /api/models/{id}/versions): date, scene, bake stats, a link that opens each in
//   the viewer (/view/ID?version=V) and "Make current" (POST …/versions/{v}/current: roll back or
//   forward);
// - the layout editor (GET/PUT …/layout): the JSON document, saved with If-Match (the ETag it was
//   read with), so a layout someone else saved in between is not overwritten (412, shown);
// - hot spots (GET/PUT …/hotspots/{hid}): kind and target of each, and an image uploaded to the
//   server (POST …/images: PNG, JPEG or WebP) that an image hot spot then shows.
import { ApiClient } from './ApiClient.js';

const kExampleLayout = {
  version: 1,
  title: 'Title of the object',
  credit: 'Scan: …',
  controls: { miniView: true, light: true, stats: false, displayMenu: true, timeSlider: true, tools: false, hotspotList: true },
  kiosk: { enabled: false, idleResetSeconds: 120 },
};

export class StaffPage {
  constructor(root) {
    this.root = root;
    this.api = new ApiClient();
    this.modelId = new URLSearchParams(location.search).get('model');
    this.layoutEtag = null;
  }

  $(sel) {
    return this.root.querySelector(sel);
  }

  async start() {
    const me = await this.api.requireSignIn('staff');
    this.$('.signed-in').textContent = `Signed in as ${me.label} (${me.role})`;
    this.$('.manage-rename').onclick = () => this.patchModel({ name: this.$('.manage-name').value });
    this.$('.manage-visibility-save').onclick = () => this.patchModel({ visibility: this.$('.manage-visibility').value });
    this.$('.manage-delete').onclick = () => this.deleteModel();
    this.$('.layout-save').onclick = () => this.saveLayout();
    this.$('.layout-reload').onclick = () => this.loadLayout();
    if (!this.modelId) {
      this.showError('.error', 'no model: open /staff.html?model=ID');
      return;
    }
    document.querySelector('header .viewer-link').href = `/view/${encodeURIComponent(this.modelId)}`;
    await this.load();
  }

  async load() {
    this.$('.error').hidden = true;
    try {
      const model = await this.api.json(`/api/models/${encodeURIComponent(this.modelId)}`);
      this.showModel_(model);
    } catch (e) {
      this.showError('.error', e.message);
      return;
    }
    await Promise.all([this.loadVersions(), this.loadLayout(), this.loadHotspots()]);
  }

  // --- the model: name, visibility, delete ---

  showModel_(model) {
    this.$('.model-name').textContent = model.name ?? `model ${this.modelId}`;
    this.$('.manage-name').value = model.name ?? '';
    this.$('.manage-visibility').value = model.visibility ?? (model.public === false ? 'private' : 'public');
    this.$('.manage-state').textContent = `${model.visibility === 'private' ? 'Private' : 'Public'} · ${model.state ?? ''}${model.version ? ` · version ${model.version}` : ''}`;
  }

  async patchModel(change) {
    this.showError('.manage-error', null);
    const response = await this.api.send('PATCH', `/api/models/${encodeURIComponent(this.modelId)}`, change);
    if (!response.ok) {
      this.showError('.manage-error', await this.api.errorText(response));
      return;
    }
    this.showModel_(await response.json());
  }

  async deleteModel() {
    this.showError('.manage-error', null);
    const name = this.$('.manage-name').value || `model ${this.modelId}`;
    if (!confirm(`Delete "${name}" with all its versions, prints and the uploads no other model uses? This cannot be undone.`)) return;
    const response = await this.api.send('DELETE', `/api/models/${encodeURIComponent(this.modelId)}`);
    if (!response.ok) {
      this.showError('.manage-error', await this.api.errorText(response));
      return;
    }
    location.assign('/');
  }

  showError(sel, message) {
    const line = this.$(sel);
    line.hidden = !message;
    line.textContent = message ?? '';
  }

  // --- versions ---

  async loadVersions() {
    const body = this.$('table.versions tbody');
    try {
      const versions = await this.api.json(`/api/models/${encodeURIComponent(this.modelId)}/versions`);
      body.replaceChildren(...versions.map((v) => this.versionRow_(v)));
      if (versions.length === 0) body.innerHTML = '<tr><td colspan="5">No published version yet.</td></tr>';
    } catch (e) {
      this.showError('.error', e.message);
    }
  }

  versionRow_(v) {
    const tr = document.createElement('tr');
    tr.dataset.version = String(v.version);
    tr.classList.toggle('current', v.current);
    const scene = v.scene ? `${v.scene.kind ?? 'object'}: ${Object.keys(v.scene.effects ?? {}).join(', ') || 'geometry only'}` : '—';
    const s = v.stats ?? {};
    const stats = [
      s.triangles !== undefined ? `${Number(s.triangles).toLocaleString('en')} triangles` : null,
      s.nodes !== undefined ? `${s.nodes} nodes` : null,
      s.bytes !== undefined ? `${(s.bytes / 1048576).toFixed(1)} MB` : null,
      s.bakeSeconds !== undefined && s.bakeSeconds !== null ? `baked in ${s.bakeSeconds.toFixed(1)} s` : null,
    ].filter(Boolean).join(', ');
    const cells = [`${v.version}${v.current ? ' (current)' : ''}`, new Date(v.created).toISOString().replace('T', ' ').slice(0, 19) + ' UTC', scene, stats];
    for (const text of cells) {
      const td = document.createElement('td');
      td.textContent = text;
      tr.append(td);
    }
    const actions = document.createElement('td');
    const open = document.createElement('a');
    open.href = `/view/${encodeURIComponent(this.modelId)}?version=${v.version}`;
    open.textContent = 'Open';
    open.className = 'open-version';
    actions.append(open, ' ');
    const make = document.createElement('button');
    make.type = 'button';
    make.className = 'make-current';
    make.textContent = 'Make current';
    make.disabled = v.current;
    make.onclick = async () => {
      const response = await this.api.send('POST', `/api/models/${encodeURIComponent(this.modelId)}/versions/${v.version}/current`);
      if (!response.ok) this.showError('.error', `version ${v.version}: ${await this.api.errorText(response)}`);
      await this.loadVersions();
    };
    actions.append(make);
    tr.append(actions);
    return tr;
  }

  // --- layout ---

  async loadLayout() {
    this.showError('.layout-error', null);
    // ?default=1: without a stored layout the answer is the default document with the ETag of
    // revision 0, which a save then sends (412 if someone stored one meanwhile)
    const response = await this.api.get(`/api/models/${encodeURIComponent(this.modelId)}/layout?default=1`);
    const text = this.$('textarea.layout-json');
    if (response.ok && /-r0"$/.test(response.headers.get('ETag') ?? '')) {
      this.layoutEtag = response.headers.get('ETag');
      text.value = JSON.stringify(kExampleLayout, null, 2);
      this.$('.layout-state').textContent = 'No layout stored yet: the viewer uses its defaults. An example to start from:';
      return;
    }
    if (!response.ok) {
      this.showError('.layout-error', `layout: ${await this.api.errorText(response)}`);
      return;
    }
    this.layoutEtag = response.headers.get('ETag');
    text.value = JSON.stringify(await response.json(), null, 2);
    this.$('.layout-state').textContent = `Stored layout (${this.layoutEtag}).`;
  }

  async saveLayout() {
    this.showError('.layout-error', null);
    if (!this.layoutEtag) {
      this.showError('.layout-error', 'the layout was not loaded: reload it first');
      return;
    }
    let document;
    try {
      document = JSON.parse(this.$('textarea.layout-json').value);
    } catch (e) {
      this.showError('.layout-error', `not JSON: ${e.message}`);
      return;
    }
    const response = await this.api.send('PUT', `/api/models/${encodeURIComponent(this.modelId)}/layout`, document, { 'If-Match': this.layoutEtag });
    if (!response.ok) {
      const stale = response.status === 412 ? ' (someone saved another layout since this one was loaded: reload it)' : '';
      this.showError('.layout-error', `${await this.api.errorText(response)}${stale}`);
      return;
    }
    this.layoutEtag = response.headers.get('ETag');
    this.$('.layout-state').textContent = `Saved (${this.layoutEtag}).`;
  }

  // --- hot spots ---

  async loadHotspots() {
    const body = this.$('table.hotspots tbody');
    try {
      const json = await this.api.json(`/api/models/${encodeURIComponent(this.modelId)}/hotspots`);
      const list = Array.isArray(json) ? json : json.hotspots ?? [];
      body.replaceChildren(...list.map((h) => this.hotspotRow_(h)));
      if (list.length === 0) body.innerHTML = '<tr><td colspan="5">No hot spots: place them in the viewer.</td></tr>';
    } catch (e) {
      this.showError('.hotspot-error', e.message);
    }
  }

  hotspotRow_(h) {
    const tr = document.createElement('tr');
    tr.dataset.hotspot = String(h.id);
    const title = document.createElement('td');
    title.textContent = h.title;
    const kind = document.createElement('select');
    for (const k of ['text', 'image', 'link', 'model']) kind.append(new Option(k, k, false, k === h.kind));
    const target = document.createElement('input');
    target.size = 40;
    target.value = h.target ?? '';
    target.placeholder = 'URL, or a model id';
    const file = document.createElement('input');
    file.type = 'file';
    file.accept = 'image/png,image/jpeg,image/webp';
    const save = document.createElement('button');
    save.type = 'button';
    save.textContent = 'Save';
    save.onclick = async () => {
      this.showError('.hotspot-error', null);
      try {
        if (file.files[0]) {
          target.value = await this.uploadImage(file.files[0]);
          kind.value = 'image';
        }
        const edit = { position: h.position, normal: h.normal, title: h.title, body: h.body, ordinal: h.ordinal, kind: kind.value, target: target.value || null };
        const response = await this.api.send('PUT', `/api/models/${encodeURIComponent(this.modelId)}/hotspots/${h.id}`, edit, { 'If-Match': `"h${h.id}-r${h.revision}"` });
        if (!response.ok) throw new Error(`hot spot ${h.id}: ${await this.api.errorText(response)}`);
        await this.loadHotspots();
      } catch (e) {
        this.showError('.hotspot-error', e.message);
      }
    };
    const cell = (...children) => {
      const td = document.createElement('td');
      td.append(...children);
      return td;
    };
    tr.append(title, cell(kind), cell(target), cell(file), cell(save));
    return tr;
  }

  /** Uploads an image for a hot spot; returns the URL the server serves it at. */
  async uploadImage(file) {
    const response = await this.api.get(`/api/models/${encodeURIComponent(this.modelId)}/images`, {
      method: 'POST',
      headers: { 'Content-Type': file.type || 'application/octet-stream' },
      body: file,
    });
    if (!response.ok) throw new Error(`image ${file.name}: ${await this.api.errorText(response)}`);
    return (await response.json()).image.url;
  }
}
