// A site's day played as a time-lapse (issue 18 item 4): `speed` steps per second of page time,
// looping or stopping at the day's last step. No timers of its own: the viewer calls tick() from
// its animation frame with the frame's timestamp, so a hidden tab does not run the day on.

export const kTimeLapseSpeeds = [1, 2, 4, 8, 16];

export class TimeLapse {
  /** `steps`: the day's step count; speed (steps per second) and loop as the toolbar starts them. */
  constructor({ steps, speed = 4, loop = true }) {
    if (!Number.isInteger(steps) || steps < 1) throw new Error(`time-lapse: steps ${steps} is not an integer >= 1`);
    this.steps = steps;
    this.loop = loop;
    this.setSpeed(speed);
    this.playing = false;
    this.last_ = null;
    this.carry_ = 0;
  }

  setSpeed(speed) {
    if (!Number.isFinite(speed) || speed <= 0) throw new Error(`time-lapse: speed ${speed} is not a number of steps per second > 0`);
    this.speed = speed;
  }

  /** Starts playing from `current`; returns the step to show first (0 when the day had ended). */
  play(current) {
    this.playing = true;
    this.last_ = null;
    this.carry_ = 0;
    return !this.loop && current >= this.steps - 1 ? 0 : current;
  }

  pause() {
    this.playing = false;
  }

  /** Play or pause; returns the step to show (play()'s, or `current`). */
  toggle(current) {
    if (this.playing) {
      this.pause();
      return current;
    }
    return this.play(current);
  }

  /**
   * Advances by speed x the time since the last tick (ms, a frame's timestamp): the next step, or
   * null when none is due. Past the last step it wraps to 0 (loop) or stops there and pauses.
   */
  tick(now, current) {
    if (!this.playing) return null;
    if (this.last_ === null) {
      this.last_ = now;
      return null;
    }
    this.carry_ += (Math.max(0, now - this.last_) / 1000) * this.speed;
    this.last_ = now;
    const advance = Math.floor(this.carry_);
    if (advance === 0) return null;
    this.carry_ -= advance;
    const next = current + advance;
    if (next < this.steps) return next;
    if (this.loop) return next % this.steps;
    this.pause();
    return this.steps - 1;
  }
}

/** "HH:MM" of a schedule time ("2004-08-01T06:21:40+03:00"), or '' when it has none. */
export function localClock(time) {
  return /T(\d\d:\d\d)/.exec(time ?? '')?.[1] ?? '';
}
