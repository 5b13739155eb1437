// The model index of DESIGN.md "HTTP API v1": the patch DAG (nodes, their patches, errors and
// bounding spheres) plus the attribute list the chunks carry. The C++ definition is
// protocol/include/patina/protocol/model_index.h (the encoder writes it with that type); the
// golden vectors in tests/golden/ are read by both (tests/web/golden_vectors.test.js here).
// Parsing is safe for untrusted input: every problem is reported as an Error whose message reads
// `<source>: <element> <n>: <reason>` and nothing is asserted.

export class IndexError extends Error {}

// protocol/model_file_format.h kModelFileFormat, kModelPackFormat and model_index.h
// kModelIndexVersion. A patina-model/2 index names a chunk pack ("pack", relative to the index)
// and each node's "offset" in it, so a static server (nginx, a CDN) can answer node reads as
// Range requests of one file.
export const kModelFormat = 'patina-model/1';
export const kModelPackFormat = 'patina-model/2';
export const kIndexVersion = 1;

const kAttributeTypes = new Set(['int8', 'uint8', 'int16', 'uint16', 'int32', 'uint32', 'float32']);

function isFiniteNumber(x) {
  return typeof x === 'number' && Number.isFinite(x);
}

function isCount(x) {
  return Number.isInteger(x) && x >= 0;
}

const isVector3 = (v) => Array.isArray(v) && v.length === 3 && v.every(isFiniteNumber);

// 9 [r,g,b] SH coefficients (protocol/README.md "sky": order 2, j = l(l+1)+m)
function isShRgb(sh) {
  return Array.isArray(sh) && sh.length === 9 && sh.every(isVector3);
}

/**
 * The `sunmask` attribute (protocol/README.md "sunmask"): uint16 bit words, bit i = lit at step i,
 * and its schedule. Returns {steps, words, directions, times, elevationDeg} for the steps this
 * attribute holds (the first 256; `sunmask1..3` beyond them are not shaded by this client).
 */
function parseSunmask(a, fail) {
  if (a.type !== 'uint16' || a.encoding !== 'bitmask-uint16') fail(`sunmask is ${a.type} "${a.encoding}", expected uint16 "bitmask-uint16"`);
  if (!Number.isInteger(a.stepCount) || a.stepCount < 1 || a.stepCount > 16 * a.components) {
    fail(`sunmask "stepCount" is not an integer in [1, ${16 * a.components}]`);
  }
  if ((a.firstStep ?? 0) !== 0) fail('sunmask "firstStep" is not 0');
  const schedule = a.schedule;
  if (schedule === null || typeof schedule !== 'object') fail('sunmask has no "schedule"');
  const directions = schedule.directions;
  if (!Array.isArray(directions) || directions.length < a.stepCount) {
    fail(`sunmask "schedule.directions" has ${Array.isArray(directions) ? directions.length : 'no'} entries, expected ${a.stepCount}`);
  }
  directions.forEach((d, i) => {
    if (!isVector3(d)) fail(`sunmask "schedule.directions" entry ${i} is not [x,y,z] with finite numbers`);
  });
  const times = Array.isArray(schedule.times) ? schedule.times.map(String) : [];
  const elevationDeg = Array.isArray(schedule.elevationDeg) && schedule.elevationDeg.every(isFiniteNumber) ? schedule.elevationDeg.slice() : null;
  // local minutes of the day per step (what auto exposure smooths over); null when not given
  const minutes = Array.isArray(schedule.minutes) && schedule.minutes.length >= a.stepCount && schedule.minutes.every(isFiniteNumber)
    ? schedule.minutes.slice(0, a.stepCount) : null;
  const timeZone = typeof schedule.timeZone === 'string' ? schedule.timeZone : null;
  return { steps: a.stepCount, words: a.components, directions: directions.slice(0, a.stepCount), times, elevationDeg, minutes, timeZone };
}

// A clear-sky step's sun (protocol/README.md "sky"): irradiance [r,g,b] klx facing the sun (linear
// sRGB), illuminance klx, airMass (null with the sun down); absent in indexes baked before it.
function parseStepSun(sun, fail) {
  if (sun === null || typeof sun !== 'object') fail('is not an object');
  const nonNegative = (x) => isFiniteNumber(x) && x >= 0;
  if (!Array.isArray(sun.irradiance) || sun.irradiance.length !== 3 || !sun.irradiance.every(nonNegative)) fail('"irradiance" is not [r,g,b] of finite numbers >= 0');
  if (!nonNegative(sun.illuminance)) fail('"illuminance" is not a finite number >= 0');
  if (sun.airMass !== undefined && sun.airMass !== null && !(isFiniteNumber(sun.airMass) && sun.airMass > 0)) fail('"airMass" is neither null nor a number > 0');
  return { irradiance: sun.irradiance.slice(), illuminance: sun.illuminance, airMass: sun.airMass ?? null };
}

/**
 * Per sun step the uploaded probes' sky (protocol/README.md "sky" `probe`): the step's probe SH and
 * its separated sun (none: a black sun), in the shape of a `clear` step, so the shading, the dome
 * and auto exposure read either alike.
 */
function parseProbeSteps(probe, sun, fail) {
  const steps = probe?.steps;
  if (!Array.isArray(steps)) fail('"probe.steps" is not an array');
  if (sun && steps.length < sun.steps) fail(`"probe.steps" has ${steps.length} entries, the sunmask ${sun.steps} steps`);
  return steps.map((s, i) => {
    if (!s || !isShRgb(s.sh)) fail(`"probe.steps" entry ${i}: "sh" is not 9 [r,g,b] triples of finite numbers`);
    const stepSun = s.sun === null || s.sun === undefined
      ? { irradiance: [0, 0, 0], illuminance: 0, airMass: null }
      : parseStepSun({ irradiance: s.sun.irradiance, illuminance: s.sun.illuminance }, (reason) => fail(`"probe.steps" entry ${i}: "sun" ${reason}`));
    return { time: String(s.time ?? ''), sunUp: stepSun.illuminance > 0, sh: s.sh.map((c) => c.slice()), sun: stepSun, probe: String(s.probe ?? '') };
  });
}

/**
 * The index's `sky` (protocol/README.md "sky"): overcast SH, and per sun step the clear sky's, or
 * the uploaded probes' when the index has them (`source` says which: 'probe', 'clear' or null).
 */
function parseSky(sky, sun, fail) {
  if (sky === null || typeof sky !== 'object') fail('not an object');
  if (sky.basis !== 'sh-real-orthonormal' || sky.coefficients !== 9) fail(`basis "${sky.basis}" with ${sky.coefficients} coefficients, expected "sh-real-orthonormal" with 9`);
  if (!sky.overcast || !isShRgb(sky.overcast.sh)) fail('"overcast.sh" is not 9 [r,g,b] triples of finite numbers');
  let clear = null;
  if (sky.clear !== undefined) {
    const steps = sky.clear?.steps;
    if (!Array.isArray(steps)) fail('"clear.steps" is not an array');
    steps.forEach((s, i) => {
      if (!s || !isShRgb(s.sh)) fail(`"clear.steps" entry ${i}: "sh" is not 9 [r,g,b] triples of finite numbers`);
      if (s.sun !== undefined) parseStepSun(s.sun, (reason) => fail(`"clear.steps" entry ${i}: "sun" ${reason}`));
    });
    if (sun && steps.length < sun.steps) fail(`"clear.steps" has ${steps.length} entries, the sunmask ${sun.steps} steps`);
    clear = steps.map((s) => ({
      time: String(s.time ?? ''), sunUp: Boolean(s.sunUp), sh: s.sh.map((c) => c.slice()),
      ...(s.sun !== undefined ? { sun: parseStepSun(s.sun, fail) } : {}),
    }));
  }
  let source = clear ? 'clear' : null;
  if (sky.probe !== undefined) {
    clear = parseProbeSteps(sky.probe, sun, fail);
    source = 'probe';
  }
  return { overcast: sky.overcast.sh.map((c) => c.slice()), clear, source };
}

export class PatchIndex {
  /**
   * Parses and validates an index document (already JSON-decoded, or a JSON string).
   * `source` names the document in error messages (usually its URL); `baseUrl`, when given,
   * is the absolute URL node `url`s are resolved against.
   * Throws IndexError on any malformed field.
   */
  static parse(document, source = 'index', baseUrl = null) {
    let json = document;
    if (typeof document === 'string') {
      try {
        json = JSON.parse(document);
      } catch (e) {
        throw new IndexError(`${source}: document 0: not JSON (${e.message})`);
      }
    }
    return new PatchIndex(json, source, baseUrl);
  }

  constructor(json, source, baseUrl) {
    const fail = (element, n, reason) => {
      throw new IndexError(`${source}: ${element} ${n}: ${reason}`);
    };
    if (json === null || typeof json !== 'object' || Array.isArray(json)) fail('document', 0, 'not an object');
    // A reader accepts exactly the version it knows (protocol/README.md "Versioning promise").
    if (json.version !== undefined && json.version !== kIndexVersion) {
      fail('document', 0, `version ${JSON.stringify(json.version)} is not supported (this client reads version ${kIndexVersion})`);
    }
    if (json.format !== undefined && json.format !== kModelFormat && json.format !== kModelPackFormat) {
      fail('document', 0, `format ${JSON.stringify(json.format)} is not ${kModelFormat} or ${kModelPackFormat}`);
    }
    const packed = json.format === kModelPackFormat;
    if (packed && (typeof json.pack !== 'string' || json.pack.length === 0 || /^[a-z][a-z0-9+.-]*:|^\/|(^|\/)\.\.(\/|$)|[?#]/i.test(json.pack))) {
      fail('document', 0, `"pack" ${JSON.stringify(json.pack)} is not a relative path below the index`);
    }
    if (!Array.isArray(json.nodes)) fail('document', 0, 'missing "nodes" array');
    if (!Array.isArray(json.attributes)) fail('document', 0, 'missing "attributes" array');
    this.source = source;
    this.version = json.version;
    this.units = json.units;
    this.bounds = json.bounds;
    this.raw = json;
    this.format = json.format ?? kModelFormat;
    // patina-model/2: the chunk pack's URL (resolved against baseUrl when given), else null.
    this.packUrl = packed ? (baseUrl ? new URL(json.pack, baseUrl).href : json.pack) : null;

    this.attributes = json.attributes.map((a, i) => {
      if (a === null || typeof a !== 'object') fail('attribute', i, 'not an object');
      if (typeof a.name !== 'string' || a.name.length === 0) fail('attribute', i, 'missing "name"');
      if (!isCount(a.dracoId)) fail('attribute', i, '"dracoId" is not a non-negative integer');
      if (!kAttributeTypes.has(a.type)) fail('attribute', i, `unknown type "${a.type}"`);
      if (!Number.isInteger(a.components) || a.components < 1 || a.components > 16) {
        fail('attribute', i, '"components" is not an integer in [1,16]');
      }
      return { ...a };
    });
    const names = new Set();
    this.attributes.forEach((a, i) => {
      if (names.has(a.name)) fail('attribute', i, `duplicate name "${a.name}"`);
      names.add(a.name);
    });
    if (!names.has('position')) fail('document', 0, 'attributes lack "position"');
    this.sun = null;
    const sunmask = this.attributes.findIndex((a) => a.name === 'sunmask');
    if (sunmask >= 0) this.sun = parseSunmask(this.attributes[sunmask], (reason) => fail('attribute', sunmask, reason));
    this.sky = json.sky === undefined ? null : parseSky(json.sky, this.sun, (reason) => fail('sky', 0, reason));
    // the model's up direction, unit (protocol/README.md "up"); an index from before it: +y, the
    // viewer's convention then
    this.up = [0, 1, 0];
    this.upSource = null;
    if (json.up !== undefined) {
      const v = json.up?.vector;
      const length = Array.isArray(v) && v.length === 3 && v.every(Number.isFinite) ? Math.hypot(...v) : 0;
      if (!(length > 0)) fail('up', 0, '"vector" is not a non-zero [x,y,z] of finite numbers');
      this.up = v.map((c) => c / length);
      this.upSource = json.up.source ?? null;
    }

    this.nodes = [];
    this.byId_ = new Map();
    json.nodes.forEach((n, i) => {
      if (n === null || typeof n !== 'object') fail('node', i, 'not an object');
      if (!isCount(n.id)) fail('node', i, '"id" is not a non-negative integer');
      if (this.byId_.has(n.id)) fail('node', n.id, 'duplicate id');
      if (!isFiniteNumber(n.error) || n.error < 0) fail('node', n.id, '"error" is not a finite number >= 0');
      if (!Array.isArray(n.sphere) || n.sphere.length !== 4 || !n.sphere.every(isFiniteNumber) || n.sphere[3] < 0) {
        fail('node', n.id, '"sphere" is not [x,y,z,r] with finite numbers and r >= 0');
      }
      for (const key of ['triangles', 'vertices', 'bytes']) {
        if (!isCount(n[key])) fail('node', n.id, `"${key}" is not a non-negative integer`);
      }
      if (n.vertices > 65535) fail('node', n.id, `${n.vertices} vertices exceed 65535`);
      if (packed && !isCount(n.offset)) fail('node', n.id, '"offset" (in the pack) is not a non-negative integer');
      if (typeof n.url !== 'string') fail('node', n.id, 'missing "url"');
      if (!Array.isArray(n.children) || !n.children.every(isCount)) fail('node', n.id, '"children" is not an array of ids');
      if (!Array.isArray(n.patches) || n.patches.length === 0) fail('node', n.id, '"patches" is not a non-empty array');
      let end = 0;
      let triangles = 0;
      const patches = n.patches.map((p, k) => {
        if (p === null || typeof p !== 'object') fail('node', n.id, `patch ${k} is not an object`);
        if (!(p.child === null || isCount(p.child))) fail('node', n.id, `patch ${k} "child" is neither null nor an id`);
        if (p.child !== null && !n.children.includes(p.child)) fail('node', n.id, `patch ${k} child ${p.child} is not among the node's children`);
        for (const key of ['triangles', 'offset', 'size']) {
          if (!isCount(p[key])) fail('node', n.id, `patch ${k} "${key}" is not a non-negative integer`);
        }
        if (p.offset < end) fail('node', n.id, `patch ${k} overlaps the previous patch`);
        end = p.offset + p.size;
        if (end > n.bytes) fail('node', n.id, `patch ${k} ends at byte ${end}, past the chunk's ${n.bytes} bytes`);
        triangles += p.triangles;
        return { child: p.child, triangles: p.triangles, offset: p.offset, size: p.size };
      });
      if (triangles !== n.triangles) fail('node', n.id, `patch triangles sum to ${triangles}, not ${n.triangles}`);
      const node = {
        id: n.id,
        error: n.error,
        sphere: n.sphere.slice(),
        triangles: n.triangles,
        vertices: n.vertices,
        bytes: n.bytes,
        offset: packed ? n.offset : null,
        url: baseUrl ? new URL(n.url, baseUrl).href : n.url,
        children: n.children.slice(),
        patches,
        parents: [],
      };
      this.nodes.push(node);
      this.byId_.set(n.id, node);
    });
    if (this.nodes.length === 0) fail('document', 0, 'no nodes');
    if (packed) {
      const byOffset = [...this.nodes].sort((a, b) => a.offset - b.offset);
      for (let k = 1; k < byOffset.length; ++k) {
        const before = byOffset[k - 1];
        if (byOffset[k].offset < before.offset + before.bytes) fail('node', byOffset[k].id, `overlaps node ${before.id} in the pack`);
      }
    }

    for (const node of this.nodes) {
      for (const c of node.children) {
        const child = this.byId_.get(c);
        if (!child) fail('node', node.id, `child ${c} does not exist`);
        if (child === node) fail('node', node.id, 'is its own child');
        if (!child.parents.includes(node.id)) child.parents.push(node.id);
      }
    }
    this.roots = this.nodes.filter((n) => n.parents.length === 0).map((n) => n.id);
    if (this.roots.length === 0) fail('document', 0, 'no root node (every node has a parent)');
    // Kahn's algorithm: a DAG sorts completely, a cycle leaves nodes behind.
    const pending = new Map(this.nodes.map((n) => [n.id, n.parents.length]));
    const order = [...this.roots];
    for (let i = 0; i < order.length; ++i) {
      for (const c of this.byId_.get(order[i]).children) {
        const left = pending.get(c) - 1;
        pending.set(c, left);
        if (left === 0) order.push(c);
      }
    }
    if (order.length !== this.nodes.length) {
      const stuck = this.nodes.find((n) => pending.get(n.id) > 0);
      fail('node', stuck.id, 'is part of a cycle');
    }
    this.topologicalOrder = order;
  }

  node(id) {
    return this.byId_.get(id);
  }

  attribute(name) {
    return this.attributes.find((a) => a.name === name);
  }

  /** Sum of the chunk bytes of all nodes: what a client would download to hold everything. */
  get totalBytes() {
    return this.nodes.reduce((s, n) => s + n.bytes, 0);
  }
}
