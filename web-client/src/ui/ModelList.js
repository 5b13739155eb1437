// The model list page (/): GET /api/models, one row per model with its thumbnail (the current
// version's, rendered by the worker at publish), a link to its viewer (and, signed in (the session
// cookie), to its staff page: name, visibility, delete, versions, layout, hot spots).
import { ApiClient } from './ApiClient.js';

export class ModelList {
  constructor(root) {
    this.root = root;
    this.api = new ApiClient();
  }

  async load() {
    const body = this.root.querySelector('tbody');
    try {
      const json = await this.api.json('/api/models');
      const models = Array.isArray(json) ? json : json.models ?? [];
      body.replaceChildren(...models.map((m) => this.row_(m)));
      if (models.length === 0) {
        const tr = document.createElement('tr');
        tr.innerHTML = '<td colspan="5">No models yet.</td>';
        body.append(tr);
      }
    } catch (e) {
      const error = this.root.querySelector('.error');
      error.hidden = false;
      error.textContent = e.message;
    }
  }

  row_(m) {
    const tr = document.createElement('tr');
    tr.dataset.model = String(m.id);
    const picture = document.createElement('td');
    picture.className = 'thumbnail-cell';
    if (m.thumbnail) picture.append(this.thumbnail_(m));
    const name = document.createElement('td');
    const link = document.createElement('a');
    link.href = `/view/${encodeURIComponent(m.id)}`;
    link.textContent = m.name ?? `model ${m.id}`;
    name.append(link);
    if (m.visibility === 'private' || m.public === false) {
      const badge = document.createElement('span');
      badge.className = 'private-badge';
      badge.textContent = 'private';
      name.append(' ', badge);
    }
    if (this.api.signedIn) {
      const staff = document.createElement('a');
      staff.href = `/staff.html?model=${encodeURIComponent(m.id)}`;
      staff.className = 'staff-link';
      staff.textContent = 'staff';
      name.append(' · ', staff);
    }
    const cells = [m.state ?? '', m.version ?? '', (m.attributes ?? []).map((a) => a.name ?? a).join(', ')].map((t) => {
      const td = document.createElement('td');
      td.textContent = String(t);
      return td;
    });
    tr.append(picture, name, ...cells);
    return tr;
  }

  /** The thumbnail (an immutable URL): a plain image for a public model; a private one's is read
   * with the page's credentials and shown from a blob. */
  thumbnail_(m) {
    const img = document.createElement('img');
    img.className = 'thumbnail';
    img.width = 64;
    img.height = 64;
    img.alt = '';
    img.loading = 'lazy';
    if (m.public !== false) {
      img.src = m.thumbnail;
    } else {
      this.api.get(m.thumbnail).then(async (response) => {
        if (response.ok) img.src = URL.createObjectURL(await response.blob());
      }, () => {});
    }
    return img;
  }
}
