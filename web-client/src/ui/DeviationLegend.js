// The deviation map's legend (protocol/README.md "deviation"): the diverging ramp the shader draws
// (ShaderVariant.js kDeviationRamp) with ticks in model units over ±maxDistance, the "no match"
// swatch, a toggle for the map and the value under the cursor. Created by the viewer only when the
// index has a `deviation` attribute.
import { kDeviationRamp, kNoMatchColor } from '../render/ShaderVariant.js';

const css = (rgb) => `rgb(${rgb.map((c) => Math.round(c * 255)).join(', ')})`;

/** Decimals that show `range` (model units) to about 1 % of it. */
function decimalsFor(range) {
  return Math.min(6, Math.max(0, 2 - Math.floor(Math.log10(range))));
}

/** A deviation as the legend prints it: signed, in `units`, to ~1 % of `range`; 'noMatch' and null as words. */
export function formatDeviation(value, range, units) {
  if (value === 'noMatch') return 'no match';
  if (value === null || value === undefined || !Number.isFinite(value)) return '—';
  const text = Math.abs(value).toFixed(decimalsFor(range));
  const zero = Number(text) === 0;
  return `${zero ? '' : value < 0 ? '−' : '+'}${text} ${units}`;
}

/** The legend's ticks: -range, -range/2, 0, range/2, range, each {t in [0, 1] along the bar, label}. */
export function legendTicks(range, units) {
  return [-1, -0.5, 0, 0.5, 1].map((f) => ({ t: (f + 1) / 2, label: formatDeviation(f * range, range, units) }));
}

/** The CSS gradient of the ramp, left (-range) to right (+range). */
export function rampGradient() {
  return `linear-gradient(to right, ${kDeviationRamp.map((s) => `${css(s.rgb)} ${((s.t + 1) / 2) * 100}%`).join(', ')})`;
}

export class DeviationLegend {
  /**
   * `container`: the element to fill; `encoding`: the index's deviation entry
   * ({maxDistance, units, range, align}); `onToggle(show)`: the map switched on or off.
   */
  constructor(container, encoding, { onToggle = () => {} } = {}) {
    this.container = container;
    this.range = encoding.maxDistance;
    this.units = encoding.units ?? '';
    container.classList.add('deviation-legend');
    container.style.cssText = 'position:absolute;left:10px;bottom:110px;padding:6px 8px;background:rgba(20,24,30,0.8);color:#eee;font:12px sans-serif;border-radius:4px;min-width:240px';
    const title = document.createElement('label');
    const toggle = document.createElement('input');
    toggle.type = 'checkbox';
    toggle.checked = true;
    toggle.onchange = () => onToggle(toggle.checked);
    title.append(toggle, ` deviation from the reference (${this.units})`);
    const bar = document.createElement('div');
    bar.className = 'deviation-ramp';
    bar.style.cssText = `height:12px;margin:4px 0 2px;background:${rampGradient()}`;
    const ticks = document.createElement('div');
    ticks.style.cssText = 'position:relative;height:14px';
    for (const tick of legendTicks(this.range, this.units)) {
      const label = document.createElement('span');
      label.textContent = tick.label;
      label.style.cssText = `position:absolute;left:${tick.t * 100}%;transform:translateX(-${tick.t * 100}%);white-space:nowrap`;
      ticks.append(label);
    }
    const noMatch = document.createElement('div');
    const swatch = document.createElement('span');
    swatch.style.cssText = `display:inline-block;width:10px;height:10px;margin-right:4px;background:${css(kNoMatchColor)}`;
    noMatch.append(swatch, `no match (farther than ${formatDeviation(this.range, this.range, this.units).slice(1)})`);
    this.readout = document.createElement('div');
    this.readout.className = 'deviation-value';
    const measured = Array.isArray(encoding.range) ? ` · measured ${encoding.range.map((v) => formatDeviation(v, this.range, this.units)).join(' … ')}` : '';
    this.aligned = encoding.align === 'icp' ? ' · ICP-aligned' : '';
    this.measured = measured;
    container.append(title, bar, ticks, noMatch, this.readout);
    this.show(null);
  }

  /** The value under the cursor: a number (model units), 'noMatch', or null (not over the model). */
  show(value) {
    this.value = value;
    this.readout.textContent = `under the cursor: ${formatDeviation(value, this.range, this.units)}${this.measured}${this.aligned}`;
  }
}
