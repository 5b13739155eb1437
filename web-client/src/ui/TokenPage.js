// The admins' token page (/tokens.html; DESIGN.md "Staff and admin"): create a token with a label,
// role and optional expiry (POST /api/tokens) and show its secret this once, with a copy button;
// list every token (GET /api/tokens: created, last used, expiry, revoked); revoke one after a
// confirmation (DELETE /api/tokens/{tid}: its sessions and WebSockets end). A signed-out visitor
// is sent to /signin.html and back; a signed-in non-admin is told that the page needs an admin.
import { ApiClient } from './ApiClient.js';

function when(ms) {
  return ms === null || ms === undefined ? '—' : new Date(ms).toLocaleString();
}

export class TokenPage {
  constructor(root) {
    this.root = root;
    this.api = new ApiClient();
  }

  $(sel) {
    return this.root.querySelector(sel);
  }

  async start() {
    const me = await this.api.requireSignIn('admin');
    this.$('.signed-in').textContent = `Signed in as ${me.label} (${me.role})`;
    const form = this.$('.create-token');
    form.onsubmit = (e) => {
      e.preventDefault();
      this.create_(form.elements).catch((err) => this.showError_(err.message));
    };
    this.$('.copy-secret').onclick = () => this.copySecret_();
    await this.list_();
  }

  async create_(f) {
    this.$('.error').hidden = true;
    const body = { label: f.label.value.trim(), role: f.role.value };
    if (f.expires.value) {
      const expires = new Date(f.expires.value).getTime();
      if (!Number.isFinite(expires)) throw new Error(`expires: '${f.expires.value}' is not a date and time`);
      body.expires = expires;
    }
    const r = await this.api.send('POST', '/api/tokens', body);
    if (r.status !== 201) throw new Error(`creating the token: ${await this.api.errorText(r)}`);
    const created = await r.json();
    this.$('.new-secret').hidden = false;
    this.$('.copied').hidden = true;
    this.$('.secret').value = created.token;
    f.label.value = '';
    f.expires.value = '';
    await this.list_();
  }

  async copySecret_() {
    const input = this.$('.secret');
    try {
      await navigator.clipboard.writeText(input.value);
    } catch {
      input.select(); // no clipboard permission: leave it selected for Ctrl+C
      return;
    }
    this.$('.copied').hidden = false;
  }

  async list_() {
    const tokens = await this.api.json('/api/tokens');
    const now = Date.now();
    const rows = tokens.map((t) => {
      const tr = document.createElement('tr');
      tr.dataset.id = String(t.id);
      const state = t.revoked ? `revoked ${when(t.revoked)}` : t.expires && t.expires <= now ? 'expired' : 'active';
      for (const text of [t.id, t.label, t.role, when(t.created), when(t.lastUsed), when(t.expires), state]) {
        const td = document.createElement('td');
        td.textContent = String(text);
        tr.append(td);
      }
      tr.children[6].className = 'state';
      const actions = document.createElement('td');
      if (!t.revoked) {
        const revoke = document.createElement('button');
        revoke.type = 'button';
        revoke.className = 'revoke';
        revoke.textContent = 'Revoke';
        revoke.onclick = () => this.revoke_(t).catch((err) => this.showError_(err.message));
        actions.append(revoke);
      }
      tr.append(actions);
      return tr;
    });
    this.$('.token-list tbody').replaceChildren(...rows);
  }

  async revoke_(token) {
    if (!window.confirm(`Revoke token ${token.id} (${token.label}, ${token.role})? Its sessions end at once.`)) return;
    const r = await this.api.send('DELETE', `/api/tokens/${encodeURIComponent(token.id)}`);
    if (r.status !== 204) throw new Error(`revoking token ${token.id}: ${await this.api.errorText(r)}`);
    await this.list_();
  }

  showError_(message) {
    this.$('.error').hidden = false;
    this.$('.error').textContent = message;
  }
}
