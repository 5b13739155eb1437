// HTTP API v1 calls from the pages, with the staff/viewer token from session storage
// (`patina.token`) as a Bearer header. Errors are the API's {"error":{"code","message"}} bodies.
export class ApiClient {
  constructor() {
    this.token = sessionStorage.getItem('patina.token') || '';
  }

  setToken(token) {
    this.token = token;
    if (token) sessionStorage.setItem('patina.token', token);
    else sessionStorage.removeItem('patina.token');
  }

  headers(extra = {}) {
    return this.token ? { Authorization: `Bearer ${this.token}`, ...extra } : extra;
  }

  get(path, init = {}) {
    return fetch(path, { ...init, headers: this.headers(init.headers) });
  }

  /** A request with an optional JSON body and extra headers (If-Match). */
  send(method, path, json, extra = {}) {
    return fetch(path, {
      method,
      headers: this.headers({ ...(json === undefined ? {} : { 'Content-Type': 'application/json' }), ...extra }),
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
