// Keeps the frame time near a budget by relaxing the error target (coarser cut) when frames are
// slow and tightening it when they are fast, always within [minError, maxError] pixels.
//
// - It decides on the median of the last `window` frame times, so one slow frame (a GC pause, a
//   chunk arriving) does not move the target.
// - Hysteresis: nothing changes while the median is within ±`band` of the budget.
// - Step: the drawn triangles of a surface grow as 1/error², and a CPU-bound frame with them, so
//   error × sqrt(median / budget) is the target that would meet the budget; the step is clamped
//   to [1/maxStep, maxStep] per decision.
// - After a change the window starts over: the frames measured with the old target say nothing
//   about the new one (this is what keeps it from overshooting and oscillating).
export class FrameRateController {
  constructor({ targetFps = 30, minError = 1, maxError = 8, initialError = minError, window = 9, band = 0.2, maxStep = 1.25 } = {}) {
    if (!(minError > 0 && maxError >= minError)) throw new RangeError(`FrameRateController: bounds [${minError}, ${maxError}] are not 0 < min <= max`);
    this.frameBudgetMs = 1000 / targetFps;
    this.minError = minError;
    this.maxError = maxError;
    this.error = Math.min(maxError, Math.max(minError, initialError));
    this.window = window;
    this.band = band;
    this.maxStep = maxStep;
    this.frames_ = [];
    this.changes = 0;
  }

  /** Median of the frame times in the current window (ms), null before the first. */
  get medianMs() {
    if (this.frames_.length === 0) return null;
    const sorted = [...this.frames_].sort((a, b) => a - b);
    const m = sorted.length >> 1;
    return sorted.length % 2 ? sorted[m] : (sorted[m - 1] + sorted[m]) / 2;
  }

  /**
   * Feeds one frame's duration (ms; a non-finite or negative value is ignored); returns the error
   * target (pixels) for the next frame.
   */
  update(frameMs) {
    if (!(Number.isFinite(frameMs) && frameMs >= 0)) return this.error;
    this.frames_.push(frameMs);
    if (this.frames_.length > this.window) this.frames_.shift();
    if (this.frames_.length < this.window) return this.error;
    const ratio = this.medianMs / this.frameBudgetMs;
    if (ratio <= 1 + this.band && ratio >= 1 - this.band) return this.error;
    const step = Math.min(this.maxStep, Math.max(1 / this.maxStep, Math.sqrt(ratio)));
    const next = Math.min(this.maxError, Math.max(this.minError, this.error * step));
    if (next !== this.error) {
      this.error = next;
      ++this.changes;
      this.frames_ = [];
    }
    return this.error;
  }
}
