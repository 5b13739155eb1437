// The cut of the patch DAG to draw this frame, chosen as Nexus does: an error-ordered traversal
// from the roots that refines where the projected error (pixels) exceeds the target, within a
// triangle budget and a GPU-memory budget.
//
// Definitions (see web-client/README.md "Cut selection"):
// - A node's `error` is the geometric error of its own triangles. Drawing a node means drawing
//   its patches whose child is not selected; so the region of an unselected child C is drawn by
//   C's selected parents P at error max(P.error).
// - A node may be selected only when all its parents are (the selection is closed upwards),
//   and only when its chunk is resident. This is what makes every cut crack-free: no selected
//   node ever has a drawn ancestor patch over it, and every region is drawn exactly once.
// - A candidate is an unselected node whose parents are all selected. Its priority is the
//   error it would remove: max over parents P of P.error projected at C's bounding sphere;
//   0 outside the frustum. Priorities never increase downwards (errors and spheres are
//   saturated), so the traversal visits regions in decreasing error.
// - The roots are always selected when resident (something must be drawn), even over budget.

import { PriorityQueue } from './PriorityQueue.js';

/** Default GPU bytes of a decoded node: 12 B position + 4 B normal + 4 B per other attribute, 2 B per index. */
export function estimateGpuBytes(node, bytesPerVertex = 16) {
  return node.vertices * bytesPerVertex + node.triangles * 3 * (node.vertices > 65535 ? 4 : 2);
}

export class Cut {
  constructor() {
    /** ids of the selected nodes */
    this.selected = new Set();
    /** node id -> indices into node.patches that are drawn */
    this.drawnPatches = new Map();
    /** triangles drawn (patches of selected nodes whose child is not selected) */
    this.triangles = 0;
    /** GPU bytes of the selected nodes */
    this.gpuBytes = 0;
    /** largest projected error (pixels) left on screen: what the cut achieves */
    this.errorReached = 0;
    /** chunks wanted, most urgent first: [{id, priority}] */
    this.requests = [];
    /** why refinement stopped: 'target' | 'triangles' | 'memory' | 'missing' | 'complete' */
    this.stopReason = 'complete';
  }
}

export class CutSelector {
  /**
   * index: a PatchIndex. options:
   *   targetError   pixels (default 1)
   *   triangleBudget  max drawn triangles (default 2e6)
   *   gpuBudget       max GPU bytes of the selected nodes (default 512 MiB)
   *   gpuBytes(node)  GPU bytes of a node once decoded (default estimateGpuBytes)
   *   prefetchRatio   candidates with priority in (target*ratio, target] are prefetched (default 0.5)
   *   maxPrefetch     at most this many prefetch requests per frame (default 4)
   */
  constructor(index, options = {}) {
    this.index = index;
    this.targetError = options.targetError ?? 1;
    this.triangleBudget = options.triangleBudget ?? 2e6;
    this.gpuBudget = options.gpuBudget ?? 512 * 1024 * 1024;
    this.gpuBytes = options.gpuBytes ?? ((node) => estimateGpuBytes(node));
    this.prefetchRatio = options.prefetchRatio ?? 0.5;
    this.maxPrefetch = options.maxPrefetch ?? 4;
  }

  /** Priority of candidate `node` given the view: the largest parent error projected at its sphere. */
  candidatePriority(node, view) {
    if (!view.intersectsSphere(node.sphere)) return 0;
    let worst = 0;
    for (const p of node.parents) {
      worst = Math.max(worst, view.projectedError(this.index.node(p).error, node.sphere));
    }
    return worst;
  }

  /**
   * Selects the cut for `view` (a ViewFrustum); `isResident(id)` tells whether a node's chunk is
   * decoded and usable. Returns a Cut. Pure: does not modify the index.
   */
  select(view, isResident) {
    const index = this.index;
    const cut = new Cut();
    const selectedParents = new Map();
    const heap = new PriorityQueue();
    let prefetched = 0;

    // Selecting a node draws all its patches and stops drawing its parents' patches onto it.
    const refinementCost = (node) => {
      let triangles = node.triangles;
      for (const p of node.parents) {
        for (const patch of index.node(p).patches) if (patch.child === node.id) triangles -= patch.triangles;
      }
      return triangles;
    };
    const selectNode = (node) => {
      cut.selected.add(node.id);
      cut.gpuBytes += this.gpuBytes(node);
      cut.triangles += refinementCost(node);
      for (const c of node.children) {
        const count = (selectedParents.get(c) ?? 0) + 1;
        selectedParents.set(c, count);
        const child = index.node(c);
        if (count === child.parents.length) heap.push(c, this.candidatePriority(child, view));
      }
    };

    for (const r of index.roots) {
      const root = index.node(r);
      if (isResident(r)) selectNode(root);
      else {
        cut.requests.push({ id: r, priority: Infinity });
        cut.stopReason = 'missing';
      }
    }

    let stopped = false;
    while (heap.size > 0) {
      const { value: id, priority } = heap.pop();
      const node = index.node(id);
      if (!stopped) {
        if (priority <= this.targetError) {
          stopped = true;
          if (cut.stopReason === 'complete') cut.stopReason = 'target';
        } else if (!isResident(id)) {
          cut.requests.push({ id, priority });
          if (cut.stopReason === 'complete') cut.stopReason = 'missing';
          continue;
        } else if (cut.triangles + refinementCost(node) > this.triangleBudget) {
          cut.stopReason = 'triangles';
          break;
        } else if (cut.gpuBytes + this.gpuBytes(node) > this.gpuBudget) {
          cut.stopReason = 'memory';
          break;
        } else {
          selectNode(node);
          continue;
        }
      }
      // Past the target: prefetch what a closer view will need first.
      if (priority <= this.targetError * this.prefetchRatio || prefetched >= this.maxPrefetch) break;
      if (!isResident(id)) {
        cut.requests.push({ id, priority });
        ++prefetched;
      }
    }

    // What is left on screen: every drawn patch shows its node's error over the region of its
    // child (or, for a sink patch, over the node itself).
    let reached = 0;
    for (const id of cut.selected) {
      const node = index.node(id);
      const drawn = [];
      node.patches.forEach((patch, k) => {
        if (patch.child !== null && cut.selected.has(patch.child)) return;
        drawn.push(k);
        const where = patch.child === null ? node.sphere : index.node(patch.child).sphere;
        if (view.intersectsSphere(where)) reached = Math.max(reached, view.projectedError(node.error, where));
      });
      cut.drawnPatches.set(id, drawn);
    }
    cut.errorReached = reached;
    cut.requests.sort((a, b) => b.priority - a.priority);
    return cut;
  }
}
