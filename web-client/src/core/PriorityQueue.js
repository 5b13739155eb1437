// A binary max-heap keyed by a numeric priority. Used by the cut selection (largest projected
// error first) and by the request queue (most urgent chunk first).
export class PriorityQueue {
  constructor() {
    this.items_ = [];
  }

  get size() {
    return this.items_.length;
  }

  push(value, priority) {
    const items = this.items_;
    items.push({ value, priority });
    let i = items.length - 1;
    while (i > 0) {
      const parent = (i - 1) >> 1;
      if (items[parent].priority >= items[i].priority) break;
      [items[parent], items[i]] = [items[i], items[parent]];
      i = parent;
    }
  }

  /** The entry {value, priority} with the largest priority, without removing it; undefined when empty. */
  peek() {
    return this.items_[0];
  }

  /** Removes and returns the entry {value, priority} with the largest priority; undefined when empty. */
  pop() {
    const items = this.items_;
    if (items.length === 0) return undefined;
    const top = items[0];
    const last = items.pop();
    if (items.length > 0) {
      items[0] = last;
      let i = 0;
      for (;;) {
        const l = 2 * i + 1;
        const r = l + 1;
        let m = i;
        if (l < items.length && items[l].priority > items[m].priority) m = l;
        if (r < items.length && items[r].priority > items[m].priority) m = r;
        if (m === i) break;
        [items[m], items[i]] = [items[i], items[m]];
        i = m;
      }
    }
    return top;
  }
}
