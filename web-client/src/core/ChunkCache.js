// Resident (decoded, uploaded) node chunks within a byte budget. Entries used by the current
// cut are never evicted; the others go least-recently-used first, and among those last used in
// the same frame, the finest (smallest error) first — a coarse node is what lets the
// traversal reach its descendants again.
export class ChunkCache {
  /** budget: bytes; onEvict(id, value) is called for each entry dropped (free GPU buffers there). */
  constructor({ budget, onEvict = () => {} }) {
    this.budget = budget;
    this.onEvict = onEvict;
    this.entries_ = new Map();
    this.bytes = 0;
    this.evictions = 0;
  }

  has(id) {
    return this.entries_.has(id);
  }

  get(id) {
    return this.entries_.get(id)?.value;
  }

  /** Bytes of a resident entry, undefined when absent. */
  bytesOf(id) {
    return this.entries_.get(id)?.bytes;
  }

  get size() {
    return this.entries_.size;
  }

  ids() {
    return [...this.entries_.keys()];
  }

  /** Adds a resident chunk of `bytes` bytes; `error` orders eviction among equally recent entries. */
  put(id, value, bytes, error, frame = 0) {
    if (this.entries_.has(id)) this.remove(id);
    this.entries_.set(id, { value, bytes, error, lastUsed: frame });
    this.bytes += bytes;
  }

  /** Marks the entries of `ids` as used in `frame`. */
  touch(ids, frame) {
    for (const id of ids) {
      const e = this.entries_.get(id);
      if (e) e.lastUsed = frame;
    }
  }

  remove(id) {
    const e = this.entries_.get(id);
    if (!e) return;
    this.entries_.delete(id);
    this.bytes -= e.bytes;
    this.onEvict(id, e.value);
  }

  /**
   * Evicts until the cache fits its budget, never touching ids in `keep` (the current cut).
   * Returns the evicted ids in eviction order. The cache may stay over budget only when the
   * kept entries alone exceed it.
   */
  evict(keep = new Set()) {
    if (this.bytes <= this.budget) return [];
    const candidates = [...this.entries_.entries()]
      .filter(([id]) => !keep.has(id))
      .sort((a, b) => a[1].lastUsed - b[1].lastUsed || a[1].error - b[1].error);
    const evicted = [];
    for (const [id] of candidates) {
      if (this.bytes <= this.budget) break;
      this.remove(id);
      evicted.push(id);
      ++this.evictions;
    }
    return evicted;
  }
}
