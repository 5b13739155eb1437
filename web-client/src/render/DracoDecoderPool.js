// A pool of Draco decode workers (src/workers/dracoWorker.js). The wasm is fetched once and
// instantiated in every worker at start-up (warm), chunks are transferred to a worker and the
// decoded arrays transferred back, so no copy and no decode work happens on the main thread.
import wasmUrl from 'draco3d/draco_decoder.wasm?url';

export class DracoDecoderPool {
  constructor(size = Math.max(1, Math.min(4, (navigator.hardwareConcurrency || 2) - 1))) {
    this.size = size;
    this.workers_ = [];
    this.idle_ = [];
    this.waiting_ = [];
    this.jobs_ = new Map();
    this.nextJob_ = 1;
    this.ready = this.start_();
  }

  async start_() {
    const wasm = await (await fetch(wasmUrl)).arrayBuffer();
    await Promise.all(
      Array.from({ length: this.size }, () => new Promise((resolve, reject) => {
        const worker = new Worker(new URL('../workers/dracoWorker.js', import.meta.url), { type: 'module' });
        worker.onmessage = (event) => {
          if (event.data.type === 'ready') {
            worker.onmessage = (e) => this.onWorkerMessage_(worker, e.data);
            this.workers_.push(worker);
            this.idle_.push(worker);
            resolve();
          }
        };
        worker.onerror = (e) => reject(new Error(`draco worker: ${e.message}`));
        worker.postMessage({ type: 'init', wasmBinary: wasm.slice(0) });
      })),
    );
    this.pump_();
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
