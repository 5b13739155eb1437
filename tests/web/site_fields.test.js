// The upload page's site data (web-client/src/ui/SiteFields.js): the form's texts read as the
// scene's effects.sun with messages that name the field and its range as the scene parser's do,
// a server refusal mapped back to its field, and the sun-path plot's geometry.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { polarPoint, readSiteFields, siteFieldOfServerError, sunPathGeometry } from '../../web-client/src/ui/SiteFields.js';

const athens = { latitude: '37.97', longitude: '23.72', date: '2004-08-01', timeZone: '+03:00', northAzimuthDeg: '0', steps: '8', startTime: '', endTime: '' };

test('validFieldsGiveTheSunEffect', () => {
  assert.deepEqual(readSiteFields(athens), {
    sun: { latitude: 37.97, longitude: 23.72, date: '2004-08-01', timeZone: '+03:00', northAzimuthDeg: 0, steps: 8 },
    errors: {},
  });
  const bounded = readSiteFields({ ...athens, latitude: '-90', longitude: '180', northAzimuthDeg: '359.5', steps: '1024', startTime: '05:00', endTime: '24:00' });
  assert.deepEqual(bounded.errors, {});
  assert.equal(bounded.sun.startTime, '05:00');
  assert.equal(bounded.sun.endTime, '24:00');
});

test('eachWrongFieldIsNamedWithItsRange', () => {
  const cases = [
    ['latitude', '95', 'latitude: must be a number in [-90, 90], got "95"'],
    ['latitude', '', 'latitude: required, a number in [-90, 90]'],
    ['latitude', '37,97', 'latitude: must be a number in [-90, 90], got "37,97"'],
    ['longitude', '-180.5', 'longitude: must be a number in [-180, 180], got "-180.5"'],
    ['date', '2004-02-30', 'date: must be a calendar date "YYYY-MM-DD", got "2004-02-30"'],
    ['timeZone', '+25:00', 'time zone: must be a UTC offset "+HH:MM" in [-12:00, +14:00], got "+25:00"'],
    ['northAzimuthDeg', '360', 'north azimuth: must be a number in [0, 360), got "360"'],
    ['steps', '0', 'steps: must be an integer in [1, 1024], got "0"'],
    ['steps', '12.5', 'steps: must be an integer in [1, 1024], got "12.5"'],
    ['startTime', '25:00', 'start time: must be a local time "HH:MM" in [00:00, 24:00], or empty for sunrise, got "25:00"'],
  ];
  for (const [field, text, message] of cases) {
    const { sun, errors } = readSiteFields({ ...athens, [field]: text, ...(field === 'startTime' ? { endTime: '20:00' } : {}) });
    assert.equal(sun, null, `${field} ${text}`);
    assert.deepEqual(errors, { [field]: message });
  }
  assert.deepEqual(readSiteFields({ ...athens, startTime: '06:00' }).errors,
    { endTime: 'end time: required with the start time (leave both empty for sunrise to sunset)' });
  assert.deepEqual(readSiteFields({ ...athens, startTime: '18:00', endTime: '07:00' }).errors,
    { endTime: 'end time: must be after the start time "18:00", got "07:00"' });
});

test('serverRefusalsMapToTheirField', () => {
  assert.deepEqual(siteFieldOfServerError('400 invalid_argument: scene.effects.sun.latitude: must be a number in [-90, 90], got 95'),
    { field: 'latitude', message: 'latitude: must be a number in [-90, 90], got 95' });
  assert.equal(siteFieldOfServerError('400 invalid_argument: scene.effects.ambientOcclusion.rays: must be ...'), null);
  assert.equal(siteFieldOfServerError('404 not_found: model 3'), null);
});

test('polarPlotPutsNorthUpEastRightAndTheZenithAtTheCentre', () => {
  const near = (p, x, y) => assert.ok(Math.abs(p.x - x) < 1e-9 && Math.abs(p.y - y) < 1e-9, JSON.stringify(p));
  near(polarPoint(0, 0, 100), 0, -100);
  near(polarPoint(90, 0, 100), 100, 0);
  near(polarPoint(180, 45, 100), 0, 50);
  near(polarPoint(123, 90, 100), 0, 0);
});

test('sunPathIsInsideTheHorizonRisesEastAndCrossesSouthInTheNorth', () => {
  const { sun } = readSiteFields(athens);
  const g = sunPathGeometry(sun, 100);
  const points = [...g.path.matchAll(/[ML](-?[\d.]+) (-?[\d.]+)/g)].map((m) => [Number(m[1]), Number(m[2])]);
  assert.ok(points.length > 150, `${points.length} points over a 14 h day at 5 min`);
  assert.equal((g.path.match(/M/g) ?? []).length, 1, 'one stretch of daylight');
  for (const [x, y] of points) assert.ok(Math.hypot(x, y) <= 100.01);
  assert.ok(points[0][0] > 80, `sunrise in the east (north-east in August): ${points[0]}`);
  const lowest = points.reduce((a, b) => (b[1] > a[1] ? b : a));
  assert.ok(lowest[1] > 0 && lowest[1] < 30, `noon in the south, about 70° up (r = 22): ${lowest}`);
  assert.deepEqual(g.hours.map((h) => h.hour), [7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20]);
  assert.equal(g.steps.length, 8);
  assert.ok(g.steps.every((s) => s.up));
  assert.match(g.summary, /^sunrise 06:30, sunset 20:33 \(\+03:00\), highest 69\.9° at 13:3\d; 8 steps from 06:30 to 20:33$/);
  assert.deepEqual(g.north, { x: 0, y: -100 });
  assert.deepEqual(sunPathGeometry({ ...sun, northAzimuthDeg: 90 }, 100).north, { x: -100, y: 0 }, "north at the model's +x: +y points west");
});

test('polarDayAndNightSayWhatTheyAre', () => {
  const tromso = readSiteFields({ ...athens, latitude: '69.65', longitude: '18.96', date: '2024-06-21', timeZone: '+02:00' }).sun;
  const day = sunPathGeometry(tromso, 100);
  assert.match(day.summary, /^polar day: the sun never sets/);
  assert.equal(day.hours.length, 25);
  const night = sunPathGeometry({ ...tromso, date: '2024-12-21' }, 100);
  assert.match(night.summary, /^polar night/);
  assert.equal(night.path, '');
  assert.ok(night.steps.every((s) => !s.up));
});
