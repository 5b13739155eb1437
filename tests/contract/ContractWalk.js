// One walk through the two Prism proxies of prism_walk.js: sends each request, records the
// (operation, status) pairs it touched, and collects every failure (a Prism violation, a 5xx,
// Prism refusing a request, an unexpected status) instead of stopping at the first.
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

export class ContractWalk {
  constructor(server, strictUrl, lenientUrl, tokens) {
    this.server = server;
    this.strictUrl = strictUrl;
    this.lenientUrl = lenientUrl;
    this.tokens = tokens;
    this.failures = [];
    this.requests = 0;
    this.touched = new Map(); // "METHOD /template" -> Set of statuses
  }

  /**
   * Sends one request through a proxy and checks the status. op: "METHOD /template" as in the
   * document; opts: {via: 'strict'|'lenient', token: 'staff'|'viewer'|'bad'|null, body, type, headers}.
   */
  async call(op, url, expect, opts = {}) {
    const [method] = op.split(' ');
    const via = opts.via ?? 'strict';
    const headers = { 'Accept-Encoding': 'identity', ...(opts.headers ?? {}) };
    const token = opts.token === undefined ? 'staff' : opts.token;
    if (token) headers.Authorization = `Bearer ${this.tokens[token]}`;
    let body = opts.body;
    if (body !== undefined && typeof body !== 'string') body = JSON.stringify(body);
    if (body !== undefined) headers['Content-Type'] = opts.type ?? 'application/json';
    const base = via === 'strict' ? this.strictUrl : this.lenientUrl;
    const res = await fetch(base + url, { method, headers, body });
    const text = method === 'HEAD' ? '' : await res.text();
    ++this.requests;
    const where = `${via} ${method} ${url} (${op})`;
    const violations = res.headers.get('sl-violations');
    if (violations) this.failures.push(`${where}: Prism violations ${violations}`);
    if (res.status >= 500) this.failures.push(`${where}: ${res.status} ${text.slice(0, 600)}`);
    if (res.status === 422 && (res.headers.get('content-type') ?? '').includes('problem+json')) {
      this.failures.push(`${where}: Prism refused the request: ${text.slice(0, 600)}`);
    }
    if (res.status !== expect) this.failures.push(`${where}: expected ${expect}, got ${res.status} ${text.slice(0, 300)}`);
    if (!this.touched.has(op)) this.touched.set(op, new Set());
    this.touched.get(op).add(res.status);
    let json = null;
    if ((res.headers.get('content-type') ?? '').startsWith('application/json') && text) {
      try {
        json = JSON.parse(text);
      } catch {
        this.failures.push(`${where}: the body is not JSON: ${text.slice(0, 200)}`);
      }
    }
    return { status: res.status, headers: res.headers, json, text };
  }

  async waitJob(job, states = ['done']) {
    const deadline = Date.now() + 90000;
    for (;;) {
      const r = await this.call('GET /api/jobs/{job}', `/api/jobs/${job}`, 200);
      if (r.json && states.includes(r.json.state)) return r.json;
      if (r.json && ['failed', 'cancelled'].includes(r.json.state)) throw new Error(`job ${job} ${r.json.state}: ${r.json.error}`);
      if (Date.now() > deadline) throw new Error(`job ${job} still ${r.json?.state} after 90 s:\n${this.server.log}`);
      await sleep(300);
    }
  }
}
