// Chunk requests by priority with at most `maxInFlight` outstanding. Each frame the cut hands
// over the list of chunks it wants; requests that fell out of it are cancelled (their
// AbortSignal fires), the most urgent missing ones are started. A failed request is retried no
// sooner than `retryDelayMs` later.
export class RequestQueue {
  /**
   * fetchChunk(id, signal, priority) -> Promise<ArrayBuffer>; onLoaded(id, buffer); onFailed(id, error).
   * now() -> milliseconds (injectable for tests).
   */
  constructor({ fetchChunk, onLoaded, onFailed = () => {}, maxInFlight = 4, retryDelayMs = 2000, now = () => Date.now() }) {
    this.fetchChunk = fetchChunk;
    this.onLoaded = onLoaded;
    this.onFailed = onFailed;
    this.maxInFlight = maxInFlight;
    this.retryDelayMs = retryDelayMs;
    this.now = now;
    this.inFlight_ = new Map(); // id -> AbortController
    this.failedAt_ = new Map();
    this.started = 0;
    this.completed = 0;
    this.cancelled = 0;
    this.failed = 0;
    this.bytesReceived = 0;
  }

  get inFlight() {
    return this.inFlight_.size;
  }

  isInFlight(id) {
    return this.inFlight_.has(id);
  }

  /**
   * requests: [{id, priority}] most urgent first (as Cut.requests). Cancels in-flight requests
   * whose id is absent, then starts new ones while fewer than maxInFlight are outstanding.
   * Returns the ids started now.
   */
  update(requests) {
    const wanted = new Set(requests.map((r) => r.id));
    for (const [id, controller] of [...this.inFlight_]) {
      if (!wanted.has(id)) {
        this.inFlight_.delete(id);
        controller.abort();
        ++this.cancelled;
      }
    }
    const started = [];
    const t = this.now();
    for (const { id, priority } of requests) {
      if (this.inFlight_.size >= this.maxInFlight) break;
      if (this.inFlight_.has(id)) continue;
      const failedAt = this.failedAt_.get(id);
      if (failedAt !== undefined && t - failedAt < this.retryDelayMs) continue;
      this.start_(id, priority);
      started.push(id);
    }
    return started;
  }

  /** Cancels everything outstanding. */
  cancelAll() {
    this.update([]);
  }

  start_(id, priority) {
    const controller = new AbortController();
    this.inFlight_.set(id, controller);
    ++this.started;
    let promise;
    try {
      promise = Promise.resolve(this.fetchChunk(id, controller.signal, priority));
    } catch (e) {
      promise = Promise.reject(e);
    }
    promise.then(
      (buffer) => {
        if (this.inFlight_.get(id) !== controller) return; // cancelled meanwhile
        this.inFlight_.delete(id);
        this.failedAt_.delete(id);
        ++this.completed;
        this.bytesReceived += buffer.byteLength;
        this.onLoaded(id, buffer);
      },
      (error) => {
        if (this.inFlight_.get(id) !== controller) return;
        this.inFlight_.delete(id);
        this.failedAt_.set(id, this.now());
        ++this.failed;
        this.onFailed(id, error);
      },
    );
  }
}
