// HTTP API v1 calls from the pages. Staff and viewers sign in once (signin.html: POST /api/session
// exchanges a token for the HttpOnly session cookie); the browser then sends that cookie with
// every same-origin request and WebSocket, and no page ever holds a token. Writes carry
// X-CSRF-Token, the value of the readable `patina_csrf` cookie (the server checks it against the
// session: DESIGN.md "Staff and admin"). Errors are the API's {"error":{"code","message"}} bodies.
export class ApiClient {
  /** The CSRF token of this browser's sign-in session ('' when signed out). */
  static csrfToken() {
    for (const part of document.cookie.split(';')) {
      const [name, ...value] = part.trim().split('=');
      if (name === 'patina_csrf') return decodeURIComponent(value.join('='));
    }
    return '';
  }

  /** Whether this browser holds a sign-in session (a hint for what to show; the server decides). */
  get signedIn() {
    return ApiClient.csrfToken() !== '';
  }

  /** Request headers: `extra`, and X-CSRF-Token on writes (every method but GET and HEAD). */
  headers(extra = {}, method = 'GET') {
    const csrf = ApiClient.csrfToken();
    const write = !['GET', 'HEAD'].includes(String(method).toUpperCase());
    return write && csrf ? { ...extra, 'X-CSRF-Token': csrf } : extra;
  }

  get(path, init = {}) {
    return fetch(path, { credentials: 'same-origin', ...init, headers: this.headers(init.headers, init.method) });
  }

  /** A request with an optional JSON body and extra headers (If-Match). */
  send(method, path, json, extra = {}) {
    return fetch(path, {
      method,
      credentials: 'same-origin',
      headers: this.headers({ ...(json === undefined ? {} : { 'Content-Type': 'application/json' }), ...extra }, method),
      body: json === undefined ? undefined : JSON.stringify(json),
    });
  }

  async json(path) {
    const response = await this.get(path);
    if (!response.ok) throw new Error(`${path}: ${await this.errorText(response)}`);
    return response.json();
  }

  async errorText(response) {
    return apiErrorText(response);
  }

  /** Who is signed in ({id, label, role, expires, tokenExpires, via}), or null when nobody. */
  async whoAmI() {
    const response = await this.get('/api/session', { cache: 'no-store' });
    if (response.status === 401) return null;
    if (!response.ok) throw new Error(`/api/session: ${await this.errorText(response)}`);
    return response.json();
  }

  /** Exchanges `token` for the session cookie; throws with the server's reason when refused. */
  async signIn(token) {
    const response = await this.send('POST', '/api/session', { token });
    if (response.status !== 204) throw new Error(`sign-in: ${await this.errorText(response)}`);
  }

  /** Ends the sign-in session (the server clears both cookies). */
  async signOut() {
    const response = await this.send('DELETE', '/api/session');
    if (response.status !== 204) throw new Error(`sign-out: ${await this.errorText(response)}`);
  }

  /**
   * For a staff page: who is signed in, when they hold `role` or more. A signed-out visitor is
   * sent to the sign-in page, which sends them back here; the returned promise then never settles.
   */
  async requireSignIn(role = 'staff') {
    const me = await this.whoAmI();
    if (me && roleRank(me.role) >= roleRank(role)) return me;
    location.assign(signInUrl(me ? `needs a ${role} token; signed in as ${me.label} (${me.role})` : ''));
    return new Promise(() => {});
  }
}

const kRoles = ['viewer', 'staff', 'admin'];
/** 1 viewer, 2 staff, 3 admin (0 for anything else). */
export function roleRank(role) {
  return kRoles.indexOf(role) + 1;
}

/** The sign-in page, sending the visitor back to this page afterwards (`why`: shown there). */
export function signInUrl(why = '') {
  const url = new URL('/signin.html', location.href);
  url.searchParams.set('next', location.pathname + location.search + location.hash);
  if (why) url.searchParams.set('why', why);
  return url.pathname + url.search;
}

/** "<status> <code>: <message>" of an API error body, or the status and the start of the text. */
export async function apiErrorText(response) {
  const text = await response.text();
  try {
    const body = JSON.parse(text);
    if (body.error) return `${response.status} ${body.error.code}: ${body.error.message}`;
  } catch {
    // not JSON
  }
  return `${response.status} ${text.slice(0, 200)}`;
}
