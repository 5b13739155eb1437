// Keeps the frame time near a budget by relaxing the error target (coarser cut) when frames are
// slow and tightening it when they are fast, always within [minError, maxError] pixels.
export class FrameRateController {
  constructor({ targetFps = 30, minError = 1, maxError = 8, initialError = minError, smoothing = 0.2 }) {
    this.frameBudgetMs = 1000 / targetFps;
    this.minError = minError;
    this.maxError = maxError;
    this.error = Math.min(maxError, Math.max(minError, initialError));
    this.smoothing = smoothing;
    this.averageMs = null;
  }

  /** Feeds one frame's duration; returns the error target (pixels) for the next frame. */
  update(frameMs) {
    this.averageMs = this.averageMs === null ? frameMs : this.averageMs + this.smoothing * (frameMs - this.averageMs);
    if (this.averageMs > 1.2 * this.frameBudgetMs) this.error *= 1.1;
    else if (this.averageMs < 0.8 * this.frameBudgetMs) this.error /= 1.05;
    this.error = Math.min(this.maxError, Math.max(this.minError, this.error));
    return this.error;
  }
}
