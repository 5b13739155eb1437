// The model list page (/): GET /api/models, one row per model with a link to its viewer (and,
// signed in (the session cookie), to its staff page: versions, layout, hot spots).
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
        tr.innerHTML = '<td colspan="4">No models yet.</td>';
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
    const name = document.createElement('td');
    const link = document.createElement('a');
    link.href = `/view/${encodeURIComponent(m.id)}`;
    link.textContent = m.name ?? `model ${m.id}`;
    name.append(link);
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
    tr.append(name, ...cells);
    return tr;
  }
}
