// The sign-in page (/signin.html): a token pasted once is exchanged for the HttpOnly session
// cookie (POST /api/session) — the page keeps no token — and the visitor goes back to the page
// that sent them here (?next=/path, same origin only). Shows who is signed in (GET /api/session),
// and signs out (DELETE /api/session).
import { ApiClient } from './ApiClient.js';

/** `next` when it is a path on this site ("/upload"), else null (no open redirect). */
export function safeNext(next) {
  return typeof next === 'string' && next.startsWith('/') && !next.startsWith('//') && !next.includes('\\') ? next : null;
}

export class SignInPage {
  constructor(root) {
    this.root = root;
    this.api = new ApiClient();
    const params = new URLSearchParams(location.search);
    this.next = safeNext(params.get('next'));
    this.why = params.get('why');
  }

  $(sel) {
    return this.root.querySelector(sel);
  }

  async start() {
    if (this.why) {
      this.$('.why').hidden = false;
      this.$('.why').textContent = this.why;
    }
    const form = this.$('.signin-form');
    form.onsubmit = (e) => {
      e.preventDefault();
      this.signIn_(form.elements.token.value.trim()).catch((err) => this.showError_(err.message));
    };
    this.$('.sign-out').onclick = () => this.signOut_().catch((err) => this.showError_(err.message));
    await this.showWho_();
  }

  async signIn_(token) {
    this.$('.error').hidden = true;
    await this.api.signIn(token);
    this.$('.signin-form').elements.token.value = '';
    if (this.next) {
      location.assign(this.next);
      return;
    }
    await this.showWho_();
  }

  async signOut_() {
    await this.api.signOut();
    await this.showWho_();
  }

  async showWho_() {
    const me = await this.api.whoAmI();
    this.$('.who').hidden = !me;
    this.$('.signin-form').hidden = false;
    document.querySelector('header .tokens-link').hidden = !me || me.role !== 'admin';
    if (me) {
      const until = me.expires ? `, until ${new Date(me.expires).toLocaleString()}` : '';
      this.$('.who-line').textContent = `Signed in as ${me.label} (${me.role})${until}.`;
      const back = this.$('.next-link');
      back.hidden = !this.next;
      if (this.next) back.href = this.next;
    }
  }

  showError_(message) {
    this.$('.error').hidden = false;
    this.$('.error').textContent = message;
  }
}
