// A pool of Draco decode workers (src/workers/dracoWorker.js). The workers start at once (their
// script loads while the wasm downloads); the wasm is fetched and compiled once on the main
// thread and the compiled module is posted to every worker, which only instantiates it (warm).
// A worker takes chunks as soon as it is ready — the first one does not wait for the others.
// Chunks are transferred to a worker and the decoded arrays transferred back, so no copy and no
// decode work happens on the main thread.
import wasmUrl from 'draco3d/draco_decoder.wasm?url';

async function compileWasm(url) {
  // streaming compilation needs application/wasm (patina-server sends it); otherwise the bytes
  if (WebAssembly.compileStreaming) {
    try {
      return await WebAssembly.compileStreaming(fetch(url));
    } catch {
      // wrong MIME type or no streaming: fall through
    }
  }
  return WebAssembly.compile(await (await fetch(url)).arrayBuffer());
}

export class DracoDecoderPool {
  /**
   * `size` workers; `adopt`: {worker, messages} — a worker the page's inline script already
   * started on dracoWorker.js and sent head start job 0 (vite.config.js; window.patinaEarly),
   * with the replies it buffered; it becomes the first worker and `headStart(…, {job: 0})`
   * picks its replies up.
   */
  constructor(size = Math.max(1, Math.min(4, (navigator.hardwareConcurrency || 2) - 1)), { adopt = null } = {}) {
    this.size = size;
    this.early_ = adopt ? adopt.messages : [];
    this.workers_ = [];
    this.idle_ = [];
    this.waiting_ = [];
    this.jobs_ = new Map();
    this.nextJob_ = 1;
    const workers = Array.from({ length: size }, (_, i) => (i === 0 && adopt?.worker) || new Worker(new URL('../workers/dracoWorker.js', import.meta.url), { type: 'module' }));
    this.first_ = workers[0];
    this.headStarts_ = new Map();
    const wasm = compileWasm(wasmUrl);
    const started = workers.map((worker) => this.start_(worker, wasm));
    /** Resolves when the first worker can decode. */
    this.firstReady = Promise.any(started).catch((e) => Promise.reject(e.errors?.[0] ?? e));
    /** Resolves when every worker is warm. */
    this.ready = Promise.all(started);
  }

  start_(worker, wasm) {
    return new Promise((resolve, reject) => {
      worker.onmessage = (event) => {
        if (event.data.type === 'headStart') {
          this.onHeadStart_(event.data);
        } else if (event.data.type === 'ready') {
          worker.onmessage = (e) => (e.data.type === 'headStart' ? this.onHeadStart_(e.data) : this.onWorkerMessage_(worker, e.data));
          this.workers_.push(worker);
          this.idle_.push(worker);
          this.pump_();
          resolve();
        } else if (event.data.type === 'failed') {
          reject(new Error(`draco worker: ${event.data.message}`));
        }
      };
      worker.onerror = (e) => reject(new Error(`draco worker: ${e.message}`));
      wasm.then((module) => worker.postMessage({ type: 'init', wasmModule: module }), reject);
    });
  }

  /**
   * Runs the first frame's data chain in the first worker (dracoWorker.js "headStart"): the model
   * record at `modelUrl` (or none), the index, each root's chunk and its decode. `handlers` get
   * the parts as they come: model(model), index(json, url), chunk(id, ArrayBuffer),
   * decoded(id, result), failed(stage, id, message).
   */
  headStart({ modelUrl = null, indexUrl = null, headers = {} }, handlers, { adopted = false } = {}) {
    if (adopted) {
      // job 0, sent by the page's inline script: its replies so far, then the live ones
      this.headStarts_.set(0, handlers);
      for (const message of this.early_.splice(0)) this.onHeadStart_(message);
      return;
    }
    const job = this.nextJob_++;
    this.headStarts_.set(job, handlers);
    this.first_.postMessage({ type: 'headStart', job, modelUrl, indexUrl, headers });
  }

  onHeadStart_(message) {
    const handlers = this.headStarts_.get(message.job);
    if (!handlers) return;
    // when the worker sent it, on this page's timeline (`worker ` + part), beside the receipt marks
    if (message.at && message.part !== 'failed') performance.mark(`patina:worker ${message.part}`, { startTime: message.at - performance.timeOrigin });
    if (message.bootedAt && !this.bootMarked_) {
      this.bootMarked_ = true;
      performance.mark('patina:worker booted', { startTime: message.bootedAt - performance.timeOrigin });
    }
    if (message.part === 'model') handlers.model(message.model);
    else if (message.part === 'index') handlers.index(message.json, message.url);
    else if (message.part === 'chunk') handlers.chunk(message.id, message.buffer);
    else if (message.part === 'decoded') handlers.decoded(message.id, message.result);
    else if (message.part === 'failed') handlers.failed(message.stage, message.id, message.message);
  }

  /** Decodes a node chunk; resolves to DracoPatchDecoder's result. The buffer is transferred (detached). */
  decode(node, buffer, attributes) {
    return new Promise((resolve, reject) => {
      const job = this.nextJob_++;
      this.jobs_.set(job, { resolve, reject });
      this.waiting_.push({
        type: 'decode', job, buffer, label: node.url, attributes,
        patches: node.patches.map((p) => ({ offset: p.offset, size: p.size })),
      });
      this.pump_();
    });
  }

  pump_() {
    while (this.idle_.length > 0 && this.waiting_.length > 0) {
      const worker = this.idle_.pop();
      const message = this.waiting_.shift();
      worker.postMessage(message, [message.buffer]);
    }
  }

  onWorkerMessage_(worker, message) {
    const job = this.jobs_.get(message.job);
    this.jobs_.delete(message.job);
    this.idle_.push(worker);
    this.pump_();
    if (!job) return;
    if (message.type === 'decoded') job.resolve(message.result);
    else job.reject(new Error(message.message));
  }

  dispose() {
    for (const w of this.workers_) w.terminate();
  }
}
