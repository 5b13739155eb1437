// The numbers a viewer shows in its corner: nodes, triangles, MB loaded, requests in flight,
// fps, the current error target and what the cut reached. Also mirrored on window.patinaStats
// for the end-to-end tests.
// 1,234,567 — not toLocaleString, which builds an ICU number format per call (tens of ms on the
// first frame of a loaded 2-core machine, measured)
const thousands = (n) => String(n).replace(/\B(?=(\d{3})+(?!\d))/g, ',');

export class StatsOverlay {
  constructor(element) {
    this.element = element;
    this.frames_ = [];
  }

  frameRendered(now = performance.now()) {
    this.frames_.push(now);
    while (this.frames_.length > 0 && now - this.frames_[0] > 1000) this.frames_.shift();
  }

  get fps() {
    return this.frames_.length;
  }

  show(stats) {
    const mb = (b) => (b / (1024 * 1024)).toFixed(2);
    this.element.textContent = [
      `nodes ${stats.nodes}`,
      `triangles ${thousands(stats.triangles)}`,
      `loaded ${mb(stats.bytesLoaded)} MB`,
      `in flight ${stats.requestsInFlight} (+${stats.decoding} decoding)`,
      `fps ${this.fps}`,
      `error target ${stats.errorTarget.toFixed(2)} px, reached ${Number.isFinite(stats.errorReached) ? stats.errorReached.toFixed(2) : '–'} px`,
    ].join('\n');
  }
}
