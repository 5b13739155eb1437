// One triangle budget and one GPU-memory budget shared by the models of a page that draws
// several at once (the compare view: two StreamingModels, one canvas). No WebGL.
//
// Before each side selects its cut it gets an allocation of each budget, computed from every
// side's last cut:
// - A side is *limited* when its last cut stopped on that budget ('triangles' / 'memory'); a side
//   that stopped for anything else (target met, chunks missing, complete) is *satisfied* and
//   needs about what it used.
// - Satisfied sides that used less than an equal share keep what they used times `headroom`
//   (room to grow by a frame's worth before they count as limited); the limited sides share
//   the rest equally. Otherwise (all limited, or all satisfied) the shares are equal.
// - A side never gets more than the total less what the others drew last frame, so the cuts on
//   screen together stay within the total while the shares move (the roots, always drawn,
//   excepted: CutSelector).
// With `adaptive` (a FrameRateController) the sides also share one error target, driven by the
// sum of their latest frame times: the page's frame is both draws.

const kResources = [
  { key: 'triangles', stop: 'triangles', used: (cut) => cut.triangles },
  { key: 'gpuBytes', stop: 'memory', used: (cut) => cut.gpuBytes },
];

/**
 * Splits `total` between sides given each side's last use: [{used, limited}] (null for a side
 * with no cut yet: counted as limited and as using nothing). Returns one allocation per side;
 * their sum never exceeds `total`.
 */
export function splitBudget(total, last, headroom = 1.25) {
  const n = last.length;
  const equal = total / n;
  const satisfied = last.map((s) => s !== null && !s.limited && s.used * headroom < equal);
  const count = satisfied.filter(Boolean).length;
  let shares;
  if (count === 0 || count === n) {
    shares = last.map(() => equal);
  } else {
    const kept = last.reduce((sum, s, i) => sum + (satisfied[i] ? s.used * headroom : 0), 0);
    const rest = (total - kept) / (n - count);
    shares = last.map((s, i) => (satisfied[i] ? s.used * headroom : rest));
  }
  const drawn = last.reduce((sum, s) => sum + (s?.used ?? 0), 0);
  return shares.map((share, i) => Math.max(0, Math.min(share, total - (drawn - (last[i]?.used ?? 0)))));
}

export class SharedBudget {
  /**
   * triangles: drawn triangles of all sides together; gpuBytes: GPU bytes of their cuts (and of
   * their chunk caches); sides: how many models; adaptive: an optional FrameRateController.
   */
  constructor({ triangles = 2e6, gpuBytes = 512 * 1024 * 1024, sides = 2, headroom = 1.25, adaptive = null } = {}) {
    this.totals = { triangles, gpuBytes };
    this.headroom = headroom;
    this.adaptive = adaptive;
    this.last_ = Array.from({ length: sides }, () => null);
    this.frameMs_ = Array.from({ length: sides }, () => null);
    this.allocations = Array.from({ length: sides }, () => ({ triangles: triangles / sides, gpuBytes: gpuBytes / sides }));
  }

  /** The hooks of side `i` (Viewer options beforeCut / afterFrame). */
  side(i) {
    return {
      beforeCut: (streaming) => this.beforeCut(i, streaming),
      afterFrame: (_viewer, cut, frameMs) => this.afterCut(i, cut, frameMs),
    };
  }

  /** Sets side `i`'s selector budgets (and cache budget, and shared error target) for its next cut. */
  beforeCut(i, streaming) {
    const allocation = {};
    for (const r of kResources) {
      const last = this.last_.map((s) => (s ? { used: s[r.key], limited: s.stopReason === r.stop } : null));
      allocation[r.key] = splitBudget(this.totals[r.key], last, this.headroom)[i];
    }
    this.allocations[i] = allocation;
    streaming.selector.triangleBudget = allocation.triangles;
    streaming.selector.gpuBudget = allocation.gpuBytes;
    streaming.cache.budget = allocation.gpuBytes;
    if (this.adaptive) streaming.selector.targetError = this.adaptive.error;
  }

  /** Records side `i`'s cut and frame time; once every side has drawn, the sum feeds the controller. */
  afterCut(i, cut, frameMs) {
    this.last_[i] = { triangles: cut.triangles, gpuBytes: cut.gpuBytes, stopReason: cut.stopReason };
    if (!this.adaptive || !Number.isFinite(frameMs)) return;
    this.frameMs_[i] = frameMs;
    if (this.frameMs_.every((ms) => ms !== null)) {
      this.adaptive.update(this.frameMs_.reduce((a, b) => a + b, 0));
      this.frameMs_.fill(null);
    }
  }
}
