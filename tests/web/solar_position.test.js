// The upload page's solar position (web-client/src/core/SolarPosition.js), a port of the bake's
// bake-worker/src/sun/solar_position.cpp and sun_schedule.cpp: the published NREL SPA vector
// (2003-10-17, the C++ test's), the solar-noon elevation 90 - latitude + declination, and the
// C++ schedules themselves. The "C++" numbers below were printed by a one-off program that
// linked solar_position.cpp + sun_schedule.cpp (sunSchedule of each SunEffect, %.9f): the port
// must agree to 1e-6 deg / minute, far below what the plot can show.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import {
  formatLocalMinutes, julianDay, parseCalendarDate, parseLocalTimeMinutes, parseUtcOffsetMinutes, refractionDeg, solarPosition, sunDay,
} from '../../web-client/src/core/SolarPosition.js';

const near = (got, want, tol, what) => assert.ok(Math.abs(got - want) <= tol, `${what}: ${got} vs ${want} (tolerance ${tol})`);

test('julianDayMatchesMeeusAndSpa', () => {
  assert.equal(julianDay(2000, 1, 1, 12), 2451545);
  near(julianDay(1957, 10, 4, 0.81 * 24), 2436116.31, 1e-9, 'Meeus example 7.a');
  near(julianDay(2003, 10, 17, 19.5 + 30 / 3600), 2452930.312847, 1e-6, 'SPA');
  assert.equal(julianDay(1988, 1, 27, 0), 2447187.5);
});

test('spaVectorWithinNoaaError', () => {
  // NREL SPA's published example (Reda & Andreas 2004): Golden, Colorado, 820 mbar, 11 °C, ΔT 67 s.
  const p = solarPosition(julianDay(2003, 10, 17, 19.5 + 30 / 3600), 39.742476, -105.1786, { deltaTSeconds: 67, atmosphere: { pressureMbar: 820, temperatureC: 11 } });
  near(p.zenithDeg, 50.11162, 0.0175, 'zenith');
  near(p.azimuthDeg, 194.34024, 0.0175, 'azimuth');
  near(p.declinationDeg, -9.31434, 0.0175, 'declination');
  near(p.hourAngleDeg, 11.1059, 0.0175, 'hour angle');
  near(refractionDeg(0) * 60, 28.7, 0.5, 'horizon refraction (Meeus 16: 28.7 arc minutes)');
  assert.equal(refractionDeg(-2), 0);
});

test('athensSolarNoonElevationIsNinetyMinusLatitudePlusDeclination', () => {
  // Athens 2004-08-01 (the thesis' Parthenon day): the highest the sun climbs, found on a
  // 1-minute grid, is 90° - 37.97° + δ (geometric, no refraction), δ ≈ +17.9° at the start of August.
  const day = sunDay({ latitude: 37.97, longitude: 23.72, date: '2004-08-01', timeZone: '+03:00', steps: 8 });
  const jd0 = julianDay(2004, 8, 1, 0) - 180 / 1440;
  let best = { e: -90 };
  for (let m = 0; m < 1440; ++m) {
    const p = solarPosition(jd0 + m / 1440, 37.97, 23.72, { refraction: false });
    if (p.elevationDeg > best.e) best = { e: p.elevationDeg, m, p };
  }
  near(best.p.declinationDeg, 17.9, 0.1, 'declination on 1 August');
  near(best.e, 90 - 37.97 + best.p.declinationDeg, 0.01, 'noon elevation');
  // mean noon at 23.72° E is 12:00 UTC - 23.72 × 4 min = 13:25 on a +03:00 clock; the sun runs
  // 6.3 min slow on 1 August (equation of time), so apparent noon is 13:31 (NOAA's calculator: 13:31)
  near(best.m, 13 * 60 + 31, 1, 'solar noon, local minutes');
  near(0.5 * (day.daylight[0] + day.daylight[1]), best.m, 2, 'midpoint of sunrise and sunset');
});

const cxx = [
  {
    sun: { latitude: 37.97, longitude: 23.72, date: '2004-08-01', timeZone: '+03:00', steps: 8 },
    daylight: [389.713756554, 1232.596312054],
    steps: [[442.393916273, 9.295965337, 74.373351717], [547.75423571, 29.720114406, 89.755079459], [653.114555147, 50.125133062, 109.013585353],
      [758.474874585, 66.821047878, 146.390634038], [863.835194022, 66.862682746, 213.299453804], [969.19551346, 50.190093363, 250.794420583],
      [1074.555832897, 29.773430624, 270.073959631], [1179.916152335, 9.318835046, 285.443573629]],
  },
  {
    sun: { latitude: 43.723, longitude: 10.3966, date: '2024-06-20', timeZone: '+02:00', steps: 5, startTime: '04:00', endTime: '12:00' },
    daylight: [338.271866329, 1261.977197416],
    steps: [[288, -7.66962334, 46.837467879], [384, 6.693024188, 63.645589587], [480, 22.982147009, 78.885188389],
      [576, 40.220303704, 95.029812746], [672, 56.841754536, 117.212928312]],
  },
  {
    sun: { latitude: -33.8568, longitude: 151.2153, date: '2025-03-20', timeZone: '+11:00', steps: 3 },
    daylight: [419.405023791, 1145.36153879],
    steps: [[540.397776291, 24.221097451, 72.710417989], [782.383281291, 56.264918879, 0.120389499], [1024.36878629, 24.246003633, 287.494439058]],
  },
  {
    sun: { latitude: 69.65, longitude: 18.96, date: '2024-06-21', timeZone: '+02:00', steps: 4 }, // Tromsø, midnight sun
    daylight: [0, 1440],
    polarDay: true,
    steps: [[180, 6.270894751, 30.620202401], [540, 33.320666426, 113.727470985], [900, 39.739823208, 221.143741815], [1260, 11.437489488, 308.672539386]],
  },
];

test('daySchedulesMatchTheBakesSunSchedule', () => {
  for (const want of cxx) {
    const day = sunDay(want.sun);
    const what = `${want.sun.date} at ${want.sun.latitude}`;
    near(day.daylight[0], want.daylight[0], 1e-6, `${what} sunrise`);
    near(day.daylight[1], want.daylight[1], 1e-6, `${what} sunset`);
    assert.equal(day.polarDay, Boolean(want.polarDay), `${what} polar day`);
    assert.equal(day.steps.length, want.steps.length);
    day.steps.forEach((s, i) => {
      near(s.minutes, want.steps[i][0], 1e-6, `${what} step ${i} minutes`);
      near(s.elevationDeg, want.steps[i][1], 1e-6, `${what} step ${i} elevation`);
      near(s.azimuthDeg, want.steps[i][2], 1e-6, `${what} step ${i} azimuth`);
      assert.equal(s.up, want.steps[i][1] > 0);
    });
  }
});

test('startAndEndTimeSetTheSampledInterval', () => {
  const day = sunDay(cxx[1].sun);
  assert.deepEqual(day.interval, [240, 720]);
  const free = sunDay({ ...cxx[1].sun, startTime: undefined, endTime: undefined });
  assert.deepEqual(free.interval, free.daylight);
  assert.throws(() => sunDay({ ...cxx[0].sun, timeZone: '+25:00' }), /timeZone "\+25:00"/);
});

test('textFieldsParseAsTheSceneParserReadsThem', () => {
  assert.deepEqual(parseCalendarDate('2004-08-01'), { year: 2004, month: 8, day: 1 });
  assert.ok(parseCalendarDate('2000-02-29'));
  for (const bad of ['2004-02-30', '2003-02-29', '1900-02-29', '2004-13-01', '2004-8-1', '0000-01-01', '']) assert.equal(parseCalendarDate(bad), null, bad);
  assert.equal(parseUtcOffsetMinutes('+03:00'), 180);
  assert.equal(parseUtcOffsetMinutes('-09:30'), -570);
  assert.equal(parseUtcOffsetMinutes('+00:00'), 0);
  for (const bad of ['+25:00', '+14:30', '-12:01', '+03:60', '03:00', '+3:00', 'UTC']) assert.equal(parseUtcOffsetMinutes(bad), null, bad);
  assert.equal(parseLocalTimeMinutes('06:30'), 390);
  assert.equal(parseLocalTimeMinutes('24:00'), 1440);
  for (const bad of ['24:01', '6:30', '06:60', '0630']) assert.equal(parseLocalTimeMinutes(bad), null, bad);
  assert.equal(formatLocalMinutes(389.7), '06:30');
});
