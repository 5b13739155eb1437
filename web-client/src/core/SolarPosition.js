// Solar position and a site's day for the upload page's sun-path plot: a port of the bake's own
// bake-worker/src/sun/solar_position.cpp and sun_schedule.cpp (the same published formulas, so
// the plot shows the day the bake will sample):
//   Meeus, "Astronomical Algorithms", 2nd ed. (1998): ch. 7 (Julian day), ch. 12 (sidereal time),
//   ch. 13 (horizontal coordinates), ch. 16 (refraction, Saemundsson), ch. 22 (nutation, the
//   two-term approximation), ch. 25 (solar coordinates, "lower accuracy"); the NOAA Global
//   Monitoring Laboratory solar calculator uses the same series.
// Angles in degrees; azimuth from true north, eastward (0 N, 90 E, 180 S, 270 W). Doubles
// throughout, as in the C++ (tests/web/solar_position.test.js compares the two).

const kDeg = Math.PI / 180;

function wrap360(degrees) {
  const r = degrees % 360;
  return r < 0 ? r + 360 : r;
}

/** Julian day (UT) of a Gregorian date at `hoursUt` hours after 0h UT (Meeus 7.1, proleptic). */
export function julianDay(year, month, day, hoursUt) {
  let y = year;
  let m = month;
  if (m <= 2) {
    y -= 1;
    m += 12;
  }
  const a = Math.floor(y / 100);
  const b = 2 - a + Math.floor(a / 4);
  return Math.floor(365.25 * (y + 4716)) + Math.floor(30.6001 * (m + 1)) + day + b - 1524.5 + hoursUt / 24;
}

/** Refraction (degrees) to add to a geometric elevation (Meeus 16.4, Saemundsson); 0 below -1°. */
export function refractionDeg(elevationDeg, { pressureMbar = 1010, temperatureC = 10 } = {}) {
  if (elevationDeg < -1) return 0;
  const h = elevationDeg;
  const rArcmin = 1.02 / Math.tan((h + 10.3 / (h + 5.11)) * kDeg);
  return (rArcmin / 60) * (pressureMbar / 1010) * (283 / (273 + temperatureC));
}

/**
 * The sun seen from latitude/longitude (degrees, east positive) at Julian day `jdUt`:
 * {elevationDeg (topocentric, refracted unless refraction: false), azimuthDeg, zenithDeg,
 * declinationDeg, rightAscensionDeg, hourAngleDeg}. deltaTSeconds = TT - UT (69 s, as the bake).
 */
export function solarPosition(jdUt, latitudeDeg, longitudeDeg, { deltaTSeconds = 69, refraction = true, atmosphere } = {}) {
  const jde = jdUt + deltaTSeconds / 86400;
  const t = (jde - 2451545) / 36525;
  const l0 = wrap360(280.46646 + t * (36000.76983 + t * 0.0003032));
  const m = wrap360(357.52911 + t * (35999.05029 - t * 0.0001537));
  const c = (1.914602 - t * (0.004817 + t * 0.000014)) * Math.sin(m * kDeg) +
    (0.019993 - t * 0.000101) * Math.sin(2 * m * kDeg) + 0.000289 * Math.sin(3 * m * kDeg);
  const omega = wrap360(125.04 - 1934.136 * t);
  const lambda = l0 + c - 0.00569 - 0.00478 * Math.sin(omega * kDeg);
  const eps0 = 23 + (26 + (21.448 - t * (46.815 + t * (0.00059 - t * 0.001813))) / 60) / 60;
  const eps = eps0 + 0.00256 * Math.cos(omega * kDeg);
  const alpha = wrap360(Math.atan2(Math.cos(eps * kDeg) * Math.sin(lambda * kDeg), Math.cos(lambda * kDeg)) / kDeg);
  const delta = Math.asin(Math.sin(eps * kDeg) * Math.sin(lambda * kDeg)) / kDeg;

  // Apparent sidereal time at Greenwich on UT (Meeus 12.4 + nutation in right ascension, ch. 22).
  const tu = (jdUt - 2451545) / 36525;
  const theta0 = 280.46061837 + 360.98564736629 * (jdUt - 2451545) + tu * tu * (0.000387933 - tu / 38710000);
  const lSun = 280.4665 + 36000.7698 * t;
  const lMoon = 218.3165 + 481267.8813 * t;
  const deltaPsiArcsec = -17.2 * Math.sin(omega * kDeg) - 1.32 * Math.sin(2 * lSun * kDeg) -
    0.23 * Math.sin(2 * lMoon * kDeg) + 0.21 * Math.sin(2 * omega * kDeg);
  const theta = wrap360(theta0 + (deltaPsiArcsec / 3600) * Math.cos(eps * kDeg));
  const hourAngle = wrap360(theta + longitudeDeg - alpha);

  // Horizontal coordinates (Meeus 13.5, 13.6), azimuth turned from south-based to north-based.
  const phi = latitudeDeg * kDeg;
  const h = hourAngle * kDeg;
  const d = delta * kDeg;
  const sinAlt = Math.sin(phi) * Math.sin(d) + Math.cos(phi) * Math.cos(d) * Math.cos(h);
  let elevation = Math.asin(Math.min(1, Math.max(-1, sinAlt))) / kDeg;
  const azimuthSouth = Math.atan2(Math.sin(h), Math.cos(h) * Math.sin(phi) - Math.tan(d) * Math.cos(phi)) / kDeg;
  elevation -= (8.794 / 3600) * Math.cos(elevation * kDeg); // topocentric: horizontal parallax
  if (refraction) elevation += refractionDeg(elevation, atmosphere);
  return {
    elevationDeg: elevation,
    zenithDeg: 90 - elevation,
    azimuthDeg: wrap360(azimuthSouth + 180),
    declinationDeg: delta,
    rightAscensionDeg: alpha,
    hourAngleDeg: hourAngle,
  };
}

/** "YYYY-MM-DD" -> {year, month, day}, a real Gregorian date with year >= 1; else null. */
export function parseCalendarDate(text) {
  const m = /^(\d{4})-(\d{2})-(\d{2})$/.exec(String(text));
  if (!m) return null;
  const [year, month, day] = [Number(m[1]), Number(m[2]), Number(m[3])];
  if (year < 1 || month < 1 || month > 12 || day < 1) return null;
  const leap = (year % 4 === 0 && year % 100 !== 0) || year % 400 === 0;
  const days = [31, leap ? 29 : 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31][month - 1];
  return day <= days ? { year, month, day } : null;
}

/** "+03:00" -> 180 (minutes east of UTC), within [-12:00, +14:00]; else null. */
export function parseUtcOffsetMinutes(text) {
  const m = /^([+-])(\d{2}):(\d{2})$/.exec(String(text));
  if (!m || Number(m[3]) >= 60) return null;
  const total = (Number(m[2]) * 60 + Number(m[3])) * (m[1] === '-' ? -1 : 1);
  return total < -12 * 60 || total > 14 * 60 ? null : total;
}

/** Local "HH:MM" -> minutes after midnight, in [0, 1440] ("24:00" is the day's end); else null. */
export function parseLocalTimeMinutes(text) {
  const m = /^(\d{2}):(\d{2})$/.exec(String(text));
  if (!m || Number(m[2]) >= 60) return null;
  const total = Number(m[1]) * 60 + Number(m[2]);
  return total > 1440 ? null : total;
}

/** Minutes after local midnight -> "HH:MM" (rounded to the minute). */
export function formatLocalMinutes(minutes) {
  const m = Math.round(minutes);
  return `${String(Math.floor(m / 60)).padStart(2, '0')}:${String(m % 60).padStart(2, '0')}`;
}

const kGridMinutes = 5;

/**
 * The scene's day as the bake samples it (sun_schedule.cpp; protocol/README.md "sunmask"):
 * `sun` is the scene's effects.sun ({latitude, longitude, date, timeZone, steps, startTime?,
 * endTime?}, already valid). Returns {daylight: [sunrise, sunset] (local minutes; [0, 1440] for
 * polar day/night), polarDay, polarNight, interval: [begin, end] (what the steps sample),
 * position(minutes) -> solarPosition, steps: [{minutes, elevationDeg, azimuthDeg, up}]}.
 */
export function sunDay(sun) {
  const date = parseCalendarDate(sun.date);
  const offset = parseUtcOffsetMinutes(sun.timeZone);
  if (!date || offset === null) throw new Error(`sun: date "${sun.date}" / timeZone "${sun.timeZone}" do not parse`);
  const jdMidnight = julianDay(date.year, date.month, date.day, 0) - offset / 1440;
  const position = (minutes) => solarPosition(jdMidnight + minutes / 1440, sun.latitude, sun.longitude);
  const elevation = (minutes) => position(minutes).elevationDeg;
  const crossing = (a0, b0) => {
    let a = a0;
    let b = b0;
    const aUp = elevation(a) > 0;
    for (let i = 0; i < 40; ++i) {
      const mid = 0.5 * (a + b);
      if ((elevation(mid) > 0) === aUp) a = mid;
      else b = mid;
    }
    return 0.5 * (a + b);
  };
  let firstUp = -1;
  let lastUp = -1;
  for (let i = 0; i <= 1440 / kGridMinutes; ++i) {
    const t = Math.min(i * kGridMinutes, 1440);
    if (elevation(t) > 0) {
      if (firstUp < 0) firstUp = t;
      lastUp = t;
    }
  }
  let daylight = [0, 1440];
  const polarNight = firstUp < 0;
  const polarDay = firstUp === 0 && lastUp >= 1440;
  if (!polarNight && !polarDay) {
    daylight = [firstUp === 0 ? 0 : crossing(firstUp - kGridMinutes, firstUp), lastUp >= 1440 ? 1440 : crossing(lastUp, lastUp + kGridMinutes)];
  }
  const start = sun.startTime == null ? null : parseLocalTimeMinutes(sun.startTime);
  const end = sun.endTime == null ? null : parseLocalTimeMinutes(sun.endTime);
  const interval = start !== null && end !== null ? [start, end] : daylight;
  const steps = [];
  for (let i = 0; i < sun.steps; ++i) {
    const minutes = interval[0] + ((i + 0.5) * (interval[1] - interval[0])) / sun.steps;
    const p = position(minutes);
    steps.push({ minutes, elevationDeg: p.elevationDeg, azimuthDeg: p.azimuthDeg, up: p.elevationDeg > 0 });
  }
  return { daylight, polarDay, polarNight, interval, position, steps };
}
