// The upload page's site data (issue 18 item 5): the scene's effects.sun from the form's fields,
// checked with the scene parser's own ranges and message shape (protocol/README.md "Scene
// document": `latitude: must be a number in [-90, 90], got 95`), and the geometry of the small
// polar plot of the sun's path over the chosen day (SolarPosition.js, the bake's formulas).
// No DOM here, so tests/web/site_fields.test.js runs it under Node.
import { formatLocalMinutes, parseCalendarDate, parseLocalTimeMinutes, parseUtcOffsetMinutes, sunDay } from '../core/SolarPosition.js';

/** The fields, in form order: name (= the scene's effects.sun member), label, what it must be. */
export const kSiteFields = [
  { name: 'latitude', label: 'latitude', rule: 'a number in [-90, 90]' },
  { name: 'longitude', label: 'longitude', rule: 'a number in [-180, 180]' },
  { name: 'date', label: 'date', rule: 'a calendar date "YYYY-MM-DD"' },
  { name: 'timeZone', label: 'time zone', rule: 'a UTC offset "+HH:MM" in [-12:00, +14:00]' },
  { name: 'northAzimuthDeg', label: 'north azimuth', rule: 'a number in [0, 360)' },
  { name: 'steps', label: 'steps', rule: 'an integer in [1, 1024]' },
  { name: 'startTime', label: 'start time', rule: 'a local time "HH:MM" in [00:00, 24:00], or empty for sunrise' },
  { name: 'endTime', label: 'end time', rule: 'a local time "HH:MM" in [00:00, 24:00], or empty for sunset' },
];

const numberIn = (text, lo, hi, upperOpen = false) => {
  const t = String(text).trim();
  if (!/^[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?$/.test(t)) return null;
  const v = Number(t);
  return Number.isFinite(v) && v >= lo && (upperOpen ? v < hi : v <= hi) ? v : null;
};

/**
 * Reads the field texts ({latitude: "37.97", ...}) as the scene's effects.sun. Returns {sun,
 * errors}: `sun` is the effect to send (null while any field is wrong; an empty start/end time
 * is left out: sunrise to sunset), `errors` maps a field name to its message, naming the field
 * and the allowed range as the server does ("latitude: must be a number in [-90, 90], got 95").
 */
export function readSiteFields(texts) {
  const errors = {};
  const got = (name) => JSON.stringify(String(texts[name] ?? '').trim());
  const fail = (name) => {
    const field = kSiteFields.find((f) => f.name === name);
    const text = String(texts[name] ?? '').trim();
    errors[name] = text === '' ? `${field.label}: required, ${field.rule}` : `${field.label}: must be ${field.rule}, got ${got(name)}`;
  };
  const sun = {};
  const latitude = numberIn(texts.latitude ?? '', -90, 90);
  if (latitude === null) fail('latitude');
  else sun.latitude = latitude;
  const longitude = numberIn(texts.longitude ?? '', -180, 180);
  if (longitude === null) fail('longitude');
  else sun.longitude = longitude;
  const date = String(texts.date ?? '').trim();
  if (!parseCalendarDate(date)) fail('date');
  else sun.date = date;
  const timeZone = String(texts.timeZone ?? '').trim();
  if (parseUtcOffsetMinutes(timeZone) === null) fail('timeZone');
  else sun.timeZone = timeZone;
  const north = numberIn(texts.northAzimuthDeg ?? '', 0, 360, true);
  if (north === null) fail('northAzimuthDeg');
  else sun.northAzimuthDeg = north;
  const stepsText = String(texts.steps ?? '').trim();
  const steps = /^\d+$/.test(stepsText) ? Number(stepsText) : NaN;
  if (!(steps >= 1 && steps <= 1024)) fail('steps');
  else sun.steps = steps;
  const start = String(texts.startTime ?? '').trim();
  const end = String(texts.endTime ?? '').trim();
  if (start !== '' && parseLocalTimeMinutes(start) === null) fail('startTime');
  if (end !== '' && parseLocalTimeMinutes(end) === null) fail('endTime');
  if (!errors.startTime && !errors.endTime) {
    if ((start === '') !== (end === '')) {
      const missing = start === '' ? 'startTime' : 'endTime';
      errors[missing] = `${missing === 'startTime' ? 'start time' : 'end time'}: required with the ${missing === 'startTime' ? 'end' : 'start'} time (leave both empty for sunrise to sunset)`;
    } else if (start !== '' && parseLocalTimeMinutes(start) >= parseLocalTimeMinutes(end)) {
      errors.endTime = `end time: must be after the start time "${start}", got "${end}"`;
    } else if (start !== '') {
      sun.startTime = start;
      sun.endTime = end;
    }
  }
  return { sun: Object.keys(errors).length ? null : sun, errors };
}

/**
 * A server refusal of the scene ("scene.effects.sun.latitude: must be ...") -> {field, message}
 * for the field it names, or null when it names no site field.
 */
export function siteFieldOfServerError(message) {
  const m = /scene\.effects\.sun\.(\w+): (.*)$/s.exec(String(message));
  if (!m || !kSiteFields.some((f) => f.name === m[1])) return null;
  return { field: m[1], message: `${m[1]}: ${m[2]}` };
}

/** Plot coordinates of a sky direction: north up, east right, zenith at the centre, horizon at `radius`. */
export function polarPoint(azimuthDeg, elevationDeg, radius) {
  const r = (radius * (90 - Math.max(0, elevationDeg))) / 90;
  const a = (azimuthDeg * Math.PI) / 180;
  return { x: r * Math.sin(a), y: -r * Math.cos(a) };
}

const round = (v) => Math.round(v * 100) / 100 + 0; // + 0: no "-0" in the SVG

/**
 * The sun's path over the day of `sun` (a valid effects.sun) for an SVG of the horizon circle
 * of `radius` centred on the origin: `path` (SVG path data of the sun above the horizon, sampled
 * every 5 minutes, one sub-path per stretch of daylight), `hours` ({x, y, hour} at each full
 * local hour with the sun up), `steps` ({x, y, up} of the instants the bake samples, below-horizon
 * ones on the horizon), `north` ({x, y}: where the model's +y points, northAzimuthDeg
 * anticlockwise of north), and `summary` (sunrise, sunset, highest elevation and the sampled interval, in words).
 */
export function sunPathGeometry(sun, radius) {
  const day = sunDay(sun);
  const parts = [];
  let open = false;
  let highest = { elevationDeg: -90, minutes: 0 };
  for (let minutes = 0; minutes <= 1440; minutes += 5) {
    const p = day.position(minutes);
    if (p.elevationDeg > highest.elevationDeg) highest = { elevationDeg: p.elevationDeg, minutes };
    if (p.elevationDeg <= 0) {
      open = false;
      continue;
    }
    const { x, y } = polarPoint(p.azimuthDeg, p.elevationDeg, radius);
    parts.push(`${open ? 'L' : 'M'}${round(x)} ${round(y)}`);
    open = true;
  }
  const hours = [];
  for (let hour = 0; hour <= 24; ++hour) {
    const p = day.position(hour * 60);
    if (p.elevationDeg > 0) hours.push({ hour, ...polarPoint(p.azimuthDeg, p.elevationDeg, radius) });
  }
  const steps = day.steps.map((s) => ({ up: s.up, ...polarPoint(s.azimuthDeg, s.elevationDeg, radius) }));
  const plusY = polarPoint(360 - (sun.northAzimuthDeg ?? 0), 0, radius);
  const interval = `${sun.steps} step${sun.steps === 1 ? '' : 's'} from ${formatLocalMinutes(day.interval[0])} to ${formatLocalMinutes(day.interval[1])}`;
  let summary;
  if (day.polarNight) summary = `polar night: the sun stays below the horizon (highest ${highest.elevationDeg.toFixed(1)}°); ${interval}`;
  else if (day.polarDay) summary = `polar day: the sun never sets (highest ${highest.elevationDeg.toFixed(1)}°); ${interval}`;
  else {
    summary = `sunrise ${formatLocalMinutes(day.daylight[0])}, sunset ${formatLocalMinutes(day.daylight[1])} (${sun.timeZone}), ` +
      `highest ${highest.elevationDeg.toFixed(1)}° at ${formatLocalMinutes(highest.minutes)}; ${interval}`;
  }
  return { path: parts.join(' '), hours, steps, north: { x: round(plusY.x), y: round(plusY.y) }, summary, day };
}
