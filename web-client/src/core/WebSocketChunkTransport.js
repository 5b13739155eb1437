// Chunks over the server's WebSocket (GET /api/ws; the messages are protocol/ws_messages.h,
// documented in protocol/README.md "WebSocket messages"):
//   -> {"type":"request","id":R,"url":PATH,"priority":P}   -> {"type":"cancel","id":R}
//   <- binary: uint32 LE header length L, L bytes JSON {"type":"chunk","id":R,...,"bytes":N}, N bytes
//   <- text {"type":"error","id":R,"status":S,"message":M}
// The server sends the most urgent waiting request first, so priorities and cancellation act
// on the server's queue, not only on ours. When the socket closes, every outstanding request
// fails (the request queue retries them; the viewer then falls back to HTTP).
// No browser dependency beyond a WebSocket constructor, injectable for the Node tests.

export class WebSocketChunkTransport {
  constructor({ url, WebSocketImpl = globalThis.WebSocket, connectTimeoutMs = 3000 }) {
    this.url = url;
    this.WebSocketImpl = WebSocketImpl;
    this.connectTimeoutMs = connectTimeoutMs;
    this.socket = null;
    this.open = false;
    this.nextId_ = 1;
    this.pending_ = new Map(); // id -> {resolve, reject}
    this.received = 0;
    this.cancelled = 0;
  }

  /** Opens the socket; resolves true once open, false when it fails or times out. */
  connect() {
    return new Promise((resolve) => {
      let settled = false;
      const settle = (ok) => {
        if (!settled) {
          settled = true;
          resolve(ok);
        }
      };
      let socket;
      try {
        socket = new this.WebSocketImpl(this.url);
      } catch {
        settle(false);
        return;
      }
      socket.binaryType = 'arraybuffer';
      this.socket = socket;
      const timer = setTimeout(() => settle(false), this.connectTimeoutMs);
      socket.onopen = () => {
        clearTimeout(timer);
        this.open = true;
        settle(true);
      };
      socket.onerror = () => {
        clearTimeout(timer);
        settle(false);
      };
      socket.onclose = () => {
        clearTimeout(timer);
        this.open = false;
        settle(false);
        for (const { reject } of this.pending_.values()) reject(new Error('chunk socket closed'));
        this.pending_.clear();
      };
      socket.onmessage = (event) => this.onMessage_(event.data);
    });
  }

  /** Requests the chunk at `url` (a path) with `priority` (higher first); abort via `signal`. */
  fetchChunk(url, priority, signal) {
    if (!this.open) return Promise.reject(new Error('chunk socket closed'));
    const id = this.nextId_++;
    return new Promise((resolve, reject) => {
      this.pending_.set(id, { resolve, reject });
      const p = Number.isFinite(priority) ? priority : 1e30;
      this.socket.send(JSON.stringify({ type: 'request', id, url, priority: p }));
      signal?.addEventListener('abort', () => {
        if (!this.pending_.delete(id)) return;
        ++this.cancelled;
        if (this.open) this.socket.send(JSON.stringify({ type: 'cancel', id }));
        reject(Object.assign(new Error('cancelled'), { name: 'AbortError' }));
      });
    });
  }

  close() {
    this.socket?.close();
  }

  onMessage_(data) {
    if (typeof data === 'string') {
      let m;
      try {
        m = JSON.parse(data);
      } catch {
        return;
      }
      if (m.type === 'error' && this.pending_.has(m.id)) {
        const { reject } = this.pending_.get(m.id);
        this.pending_.delete(m.id);
        reject(new Error(`HTTP ${m.status}: ${m.message}`));
      }
      return;
    }
    // binary: [u32 header length][header JSON][chunk bytes]
    if (!(data instanceof ArrayBuffer) || data.byteLength < 4) return;
    const length = new DataView(data).getUint32(0, true);
    if (4 + length > data.byteLength) return;
    let header;
    try {
      header = JSON.parse(new TextDecoder().decode(new Uint8Array(data, 4, length)));
    } catch {
      return;
    }
    const waiting = this.pending_.get(header.id);
    if (!waiting) return; // cancelled after the server had sent it
    this.pending_.delete(header.id);
    const body = data.slice(4 + length);
    if (Number.isInteger(header.bytes) && header.bytes !== body.byteLength) {
      waiting.reject(new Error(`chunk ${header.url}: ${body.byteLength} bytes, header says ${header.bytes}`));
      return;
    }
    ++this.received;
    waiting.resolve(body);
  }
}
