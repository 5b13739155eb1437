// One model being streamed, with no WebGL: each frame it selects the cut for the view, keeps
// the chunk requests in step with it (start, cancel), hands fetched chunks to a decoder and
// keeps the decoded ones within the cache budget. The renderer supplies `decodeChunk` (Draco in
// workers + GPU upload) and `releaseChunk` (free GPU buffers); tests supply plain functions.
//
// Passes per frame, in order (the traversal as named passes):
//   selectCut -> touchCache -> scheduleRequests -> evictOverBudget
import { ChunkCache } from './ChunkCache.js';
import { CutSelector, estimateGpuBytes } from './CutSelector.js';
import { RequestQueue } from './RequestQueue.js';

export class StreamingModel {
  /**
   * index: PatchIndex.
   * fetchChunk(node, signal, priority) -> Promise<ArrayBuffer>
   * decodeChunk(node, buffer) -> Promise<{ value, gpuBytes }>
   * releaseChunk(node, value)
   * onResident(node): called when a chunk becomes drawable (schedule a redraw).
   * cacheBudget: bytes of decoded chunks kept (>= selector gpuBudget).
   */
  constructor({ index, fetchChunk, decodeChunk, releaseChunk = () => {}, onResident = () => {}, onError = () => {},
    maxInFlight = 4, cacheBudget = 512 * 1024 * 1024, selector = {} }) {
    this.index = index;
    this.decodeChunk = decodeChunk;
    this.onResident = onResident;
    this.onError = onError;
    this.frame = 0;
    this.decoding_ = new Set();
    this.decodedBytes = 0;
    // The cut's memory check uses a resident node's real size, an estimate for the others.
    this.selector = new CutSelector(index, {
      gpuBudget: cacheBudget,
      gpuBytes: (node) => this.cache.bytesOf(node.id) ?? estimateGpuBytes(node),
      ...selector,
    });
    this.cache = new ChunkCache({
      budget: cacheBudget,
      onEvict: (id, value) => releaseChunk(index.node(id), value),
    });
    this.queue = new RequestQueue({
      maxInFlight,
      fetchChunk: (id, signal, priority) => fetchChunk(index.node(id), signal, priority),
      onLoaded: (id, buffer) => this.onFetched_(id, buffer),
      onFailed: (id, error) => {
        if (error?.name !== 'AbortError') this.onError(index.node(id), error);
      },
    });
    this.lastCut = null;
  }

  /** Runs the frame's passes for `view` (ViewFrustum); returns the Cut to draw. */
  update(view) {
    ++this.frame;
    const cut = this.selector.select(view, (id) => this.cache.has(id));
    this.cache.touch(cut.selected, this.frame);
    this.queue.update(cut.requests.filter((r) => !this.decoding_.has(r.id)));
    this.cache.evict(cut.selected);
    this.lastCut = cut;
    return cut;
  }

  /** Nodes fetched and not yet decoded. */
  get decoding() {
    return this.decoding_.size;
  }

  /** Snapshot for the stats overlay. */
  stats() {
    const cut = this.lastCut;
    let finestError = Infinity;
    if (cut) for (const id of cut.selected) finestError = Math.min(finestError, this.index.node(id).error);
    return {
      finestError,
      nodes: cut ? cut.selected.size : 0,
      triangles: cut ? cut.triangles : 0,
      errorTarget: this.selector.targetError,
      errorReached: cut ? cut.errorReached : Infinity,
      bytesLoaded: this.queue.bytesReceived,
      residentBytes: this.cache.bytes,
      requestsInFlight: this.queue.inFlight,
      decoding: this.decoding_.size,
      requestsCancelled: this.queue.cancelled,
    };
  }

  onFetched_(id, buffer) {
    const node = this.index.node(id);
    this.decoding_.add(id);
    Promise.resolve()
      .then(() => this.decodeChunk(node, buffer))
      .then(
        ({ value, gpuBytes }) => {
          this.decoding_.delete(id);
          this.decodedBytes += gpuBytes;
          this.cache.put(id, value, gpuBytes, node.error, this.frame);
          this.onResident(node);
        },
        (error) => {
          this.decoding_.delete(id);
          this.onError(node, error);
        },
      );
  }
}
