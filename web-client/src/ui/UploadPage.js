// The upload page (/upload) for archive staff, signed in (the session cookie; a signed-out visitor
// is sent to /signin.html and back): scene preset and its
// effects, files; creates the model (POST /api/models), uploads the mesh with a byte progress
// bar, then follows the bake job stage by stage (WebSocket push, polling GET /api/jobs/{job} as
// the fallback) until it is done — then links to the viewer — or failed, showing its error.
// A reload during the upload or the bake resumes following the same model/job (session storage).
// After a bake with colour from photos, the "Photos" table shows the quality report
// (GET /api/models/{id}/color, thesis §3.6); its buttons adjust one photo (x1/2, x1/4, exclude,
// apply the proposed correction: PUT /api/models/{id}/color/images/{name}) and follow the re-bake
// with the same progress bars. /upload?model=ID opens that table for an existing model.
// With the sun effect on, the "Site" fields give effects.sun (latitude, longitude, date, time
// zone, north azimuth, steps, start/end time; SiteFields.js), each checked as typed with a
// message beside it and the submit disabled until all are right, and a polar plot shows the
// sun's path over that day (the bake's formulas, SolarPosition.js). A refusal of the scene by
// the server is shown beside the field it names as well.
import { ApiClient } from './ApiClient.js';
import { kSiteFields, readSiteFields, siteFieldOfServerError, sunPathGeometry } from './SiteFields.js';

const kSvg = 'http://www.w3.org/2000/svg';

/** Today's date on this computer, "YYYY-MM-DD", and this computer's UTC offset on it ("+02:00"). */
function localToday() {
  const now = new Date();
  const two = (n) => String(n).padStart(2, '0');
  const offset = -now.getTimezoneOffset();
  const sign = offset < 0 ? '-' : '+';
  return {
    date: `${now.getFullYear()}-${two(now.getMonth() + 1)}-${two(now.getDate())}`,
    timeZone: `${sign}${two(Math.floor(Math.abs(offset) / 60))}:${two(Math.abs(offset) % 60)}`,
  };
}

const kPresets = {
  object: { color: true, ambientOcclusion: true },
  site: { sun: true, sky: true, shOcclusion: true },
  print: { ambientOcclusion: true },
};

/**
 * The request of PUT /api/models/{id}/cameras from the files staff chose, as {body, headers}: a
 * Patina cameras JSON as it is, or a COLMAP text model (cameras.txt + images.txt [+ points3D.txt])
 * or a Bundler pair (bundle.out + list.txt) as multipart/form-data, one part per file, which the
 * server reads as it streams (points3D.txt, often most of the bytes, is skipped there, never read
 * into the page; fetch sets the multipart Content-Type with its boundary). Other files chosen
 * with a COLMAP or Bundler registration are left out.
 */
export function registrationRequest(files) {
  const chosen = [...files];
  const has = (name) => chosen.some((file) => file.name === name);
  let names;
  if (has('cameras.txt') || has('images.txt')) {
    if (!has('cameras.txt') || !has('images.txt')) throw new Error('a COLMAP registration needs cameras.txt and images.txt');
    names = ['cameras.txt', 'images.txt', 'points3D.txt'];
  } else if (has('bundle.out') || has('list.txt')) {
    if (!has('bundle.out') || !has('list.txt')) throw new Error('a Bundler registration needs bundle.out and list.txt');
    names = ['bundle.out', 'list.txt'];
  } else {
    if (chosen.length !== 1) throw new Error('choose one cameras JSON, or the files of a COLMAP or Bundler registration');
    return { body: chosen[0], headers: { 'Content-Type': 'application/json' } };
  }
  const form = new FormData();
  for (const file of chosen) if (names.includes(file.name)) form.append('file', file, file.name);
  return { body: form, headers: {} };
}

/**
 * The entry names of a ZIP file, from its central directory (found through the end-of-central-
 * directory record in the last 64 KiB + 22 bytes); [] when there is none (ZIP64 included).
 */
export async function zipEntryNames(file) {
  const tailSize = Math.min(file.size, 65557);
  const tail = new DataView(await file.slice(file.size - tailSize).arrayBuffer());
  let eocd = -1;
  for (let i = tailSize - 22; i >= 0; i--) {
    if (tail.getUint32(i, true) === 0x06054b50) { eocd = i; break; }
  }
  if (eocd < 0) return [];
  const count = tail.getUint16(eocd + 10, true);
  const size = tail.getUint32(eocd + 12, true);
  const offset = tail.getUint32(eocd + 16, true);
  if (offset === 0xffffffff || offset + size > file.size) return [];
  const dir = new DataView(await file.slice(offset, offset + size).arrayBuffer());
  const names = [];
  const decoder = new TextDecoder();
  for (let at = 0, n = 0; n < count && at + 46 <= dir.byteLength; n++) {
    if (dir.getUint32(at, true) !== 0x02014b50) break;
    const nameLength = dir.getUint16(at + 28, true);
    const extra = dir.getUint16(at + 30, true);
    const comment = dir.getUint16(at + 32, true);
    names.push(decoder.decode(new Uint8Array(dir.buffer, dir.byteOffset + at + 46, Math.min(nameLength, dir.byteLength - at - 46))));
    at += 46 + nameLength + extra + comment;
  }
  return names;
}

export class UploadPage {
  constructor(root) {
    this.root = root;
    this.api = new ApiClient();
    this.form = root.querySelector('form');
    this.stageBars = new Map();
  }

  /** Staff only: a signed-out visitor is sent to the sign-in page and back (ApiClient.requireSignIn). */
  async start() {
    const me = await this.api.requireSignIn('staff');
    this.root.querySelector('.signed-in').textContent = `Signed in as ${me.label} (${me.role})`;
    const f = this.form.elements;
    this.scanHasColour = false;
    this.meshIsGltf = false;
    f.kind.onchange = () => this.applyPreset_();
    f.color.onchange = () => this.showPhotos_();
    f.sun.onchange = () => this.updateSite_();
    const today = localToday();
    if (!f.date.value) f.date.value = today.date;
    if (!f.timeZone.value) f.timeZone.value = today.timeZone;
    for (const { name } of kSiteFields) f[name].oninput = () => this.updateSite_();
    f.photos.onchange = () => this.updateColour_();
    f.mesh.onchange = () => this.sniffMesh_().catch(() => this.updateColour_()); // unreadable head: no scan colour
    this.applyPreset_();
    this.form.onsubmit = (e) => {
      e.preventDefault();
      this.submit_().catch((err) => this.fail_(err.message));
    };
    const reportModel = new URLSearchParams(window.location.search).get('model');
    if (reportModel) this.showColorReport_(reportModel).catch((err) => this.colorError_(err.message));
    const saved = sessionStorage.getItem('patina.upload');
    if (saved) {
      const state = JSON.parse(saved);
      if (state.job) {
        this.showProgress_();
        this.setUploadProgress_(1);
        this.follow_(state.model, state.job).catch((err) => this.fail_(err.message));
      } else if (state.location) {
        const note = this.root.querySelector('.resume');
        note.hidden = false;
        note.textContent = `An upload of ${state.key.split(':')[0]} was interrupted: choose the same file and submit to resume it.`;
      }
    }
  }

  applyPreset_() {
    const f = this.form.elements;
    const preset = kPresets[f.kind.value];
    for (const e of ['color', 'ambientOcclusion', 'shOcclusion', 'sun', 'sky']) f[e].checked = Boolean(preset[e]);
    this.updateColour_();
    this.updateSite_();
  }

  /**
   * Shows the site fields while the sun effect is on, checks them (a message beside each wrong
   * one; the submit disabled until none is) and redraws the sun-path plot. Returns the effect.
   */
  updateSite_() {
    const f = this.form.elements;
    const on = f.sun.checked;
    this.root.querySelector('fieldset.site').hidden = !on;
    const texts = Object.fromEntries(kSiteFields.map(({ name }) => [name, f[name].value]));
    const { sun, errors } = readSiteFields(texts);
    for (const { name } of kSiteFields) {
      const message = on ? errors[name] : undefined;
      const note = this.root.querySelector(`.field-error[data-field="${name}"]`);
      note.hidden = !message;
      note.textContent = message ?? '';
      note.classList.remove('server');
      f[name].setAttribute('aria-invalid', message ? 'true' : 'false');
      f[name].setCustomValidity(message ?? '');
    }
    this.form.querySelector('button[type=submit]').disabled = on && !sun;
    this.drawSunPath_(on ? sun : null, errors);
    return sun;
  }

  /** The polar plot: azimuth around (north up, east right), elevation as radius (zenith at the centre). */
  drawSunPath_(sun, errors) {
    const svg = this.root.querySelector('svg.sun-path');
    const caption = this.root.querySelector('.sun-summary');
    const path = svg.querySelector('path.path');
    const hours = svg.querySelector('g.hours');
    const steps = svg.querySelector('g.steps');
    if (!sun) {
      path.setAttribute('d', '');
      hours.replaceChildren();
      steps.replaceChildren();
      const wrong = Object.keys(errors ?? {});
      caption.textContent = wrong.length ? `fix ${wrong.map((n) => kSiteFields.find((x) => x.name === n).label).join(', ')} to see the sun's path` : '';
      return;
    }
    const g = sunPathGeometry(sun, 100);
    path.setAttribute('d', g.path);
    const element = (tag, attributes, text) => {
      const e = document.createElementNS(kSvg, tag);
      for (const [k, v] of Object.entries(attributes)) e.setAttribute(k, String(v));
      if (text !== undefined) e.textContent = text;
      return e;
    };
    hours.replaceChildren(...g.hours.flatMap((h) => [
      element('circle', { cx: h.x, cy: h.y, r: 2, class: 'hour', 'data-hour': h.hour }),
      element('text', { x: h.x + 3, y: h.y - 3, class: 'hour-label' }, String(h.hour)),
    ]));
    steps.replaceChildren(...g.steps.map((st) => element('circle', { cx: st.x, cy: st.y, r: 1.3, class: st.up ? 'step' : 'step down' })));
    const line = svg.querySelector('line.model-y');
    line.setAttribute('x2', g.north.x);
    line.setAttribute('y2', g.north.y);
    const label = svg.querySelector('text.model-y-label');
    label.setAttribute('x', g.north.x * 0.6 + 6);
    label.setAttribute('y', g.north.y * 0.6);
    caption.textContent = g.summary;
    // for the e2e tests: what the plot shows, and the instants it marks (elevation, azimuth)
    window.patinaSunPath = { sun, path: g.path, hours: g.hours.length, steps: g.day.steps.map((x) => [x.elevationDeg, x.azimuthDeg]) };
  }

  /** A refusal naming a site field (scene.effects.sun.X) is also shown beside that field. */
  showServerFieldError_(message) {
    const hit = siteFieldOfServerError(message);
    if (!hit) return;
    const note = this.root.querySelector(`.field-error[data-field="${hit.field}"]`);
    note.hidden = false;
    note.textContent = `the server refused it: ${hit.message}`;
    note.classList.add('server');
    this.form.elements[hit.field].setAttribute('aria-invalid', 'true');
  }

  /**
   * Colour is offered only when there is something to map (issue 16): photos are chosen, or the
   * chosen mesh carries vertex colours (or is a ZIP holding its texture). Otherwise the box is off and disabled with a hint, so the
   * default "object" preset never bakes a model whose every vertex is "no data".
   */
  updateColour_() {
    const f = this.form.elements;
    const available = f.photos.files.length > 0 || this.scanHasColour;
    const wanted = Boolean(kPresets[f.kind.value].color);
    if (!available) f.color.checked = false;
    else if (f.color.disabled && wanted) f.color.checked = true;
    f.color.disabled = !available;
    this.root.querySelector('.color-hint').hidden = available;
    this.showPhotos_();
  }

  /**
   * Reads the head of the chosen mesh: PLY colour properties, OBJ `v x y z r g b` lines, or a
   * glTF/GLB's COLOR_0 or base colour texture; for a ZIP of the scan (issue 16), its directory: an
   * image beside the mesh is the scan's texture.
   */
  async sniffMesh_() {
    const file = this.form.elements.mesh.files[0];
    this.scanHasColour = false;
    this.meshIsGltf = false;
    if (file) {
      const magic = new Uint8Array(await file.slice(0, 4).arrayBuffer());
      if (magic[0] === 0x50 && magic[1] === 0x4b && magic[2] === 3 && magic[3] === 4) {
        const names = await zipEntryNames(file);
        this.scanHasColour = names.some((n) => /\.(png|jpe?g|tiff?|exr)$/i.test(n));
        this.meshIsGltf = names.some((n) => /\.(gltf|glb)$/i.test(n));
        this.updateColour_();
        return;
      }
      // glTF / GLB: its JSON says whether a primitive has COLOR_0 or a material a base colour
      // texture; glTF is in metres, so the scene says so (scene_()).
      if (magic[0] === 0x67 && magic[1] === 0x6c && magic[2] === 0x54 && magic[3] === 0x46) {
        const header = new DataView(await file.slice(12, 16).arrayBuffer());
        const length = header.byteLength === 4 ? header.getUint32(0, true) : 0;
        const text = await file.slice(20, 20 + Math.min(length, 64 * 1024 * 1024)).text();
        this.meshIsGltf = true;
        this.scanHasColour = /"(COLOR_0|baseColorTexture)"/.test(text);
        this.updateColour_();
        return;
      }
      const head = await file.slice(0, 256 * 1024).text();
      if (/^\s*\{/.test(head) && /\.gltf$/i.test(file.name)) {
        this.meshIsGltf = true;
        this.scanHasColour = /"(COLOR_0|baseColorTexture)"/.test(head);
      } else if (head.startsWith('ply')) {
        const end = head.indexOf('end_header');
        this.scanHasColour = /\nproperty\s+\w+\s+(red|diffuse_red|r)\s*\r?\n/.test(head.slice(0, end < 0 ? undefined : end));
      } else if (/\.obj$/i.test(file.name)) {
        const v = /^v\s+([^\n]*)$/m.exec(head);
        this.scanHasColour = Boolean(v && v[1].trim().split(/\s+/).length >= 6);
      }
    }
    this.updateColour_();
  }

  showPhotos_() {
    for (const el of this.root.querySelectorAll('.photos')) el.hidden = !this.form.elements.color.checked;
  }

  scene_() {
    const f = this.form.elements;
    const effects = {};
    if (f.color.checked) {
      const masks = ['angle', 'depth', 'border', 'stencil', 'focus'];
      effects.color = { masks: masks.filter((m) => f[`mask${m[0].toUpperCase()}${m.slice(1)}`].checked) };
    }
    if (f.ambientOcclusion.checked) effects.ambientOcclusion = { rays: Number(f.aoRays.value) };
    if (f.shOcclusion.checked) effects.shOcclusion = { order: Number(f.shOrder.value) };
    if (f.sun.checked) {
      const sun = this.updateSite_();
      if (!sun) throw new Error('site data: fix the fields marked in the Site section');
      effects.sun = sun;
    }
    if (f.sky.checked) effects.sky = {};
    const scene = { version: 1, kind: f.kind.value, effects };
    if (this.meshIsGltf) scene.units = 'm'; // glTF's unit (bake-worker/src/ingest/gltf_reader.h)
    return scene;
  }

  async submit_() {
    const f = this.form.elements;
    const file = f.mesh.files[0];
    if (!file) throw new Error('choose a mesh file');
    if (f.color.checked && f.photos.files.length > 0 && !f.cameras.files[0]) {
      throw new Error('colour from photos: choose the cameras file that registers them');
    }
    this.showProgress_();
    const saved = JSON.parse(sessionStorage.getItem('patina.upload') || '{}');
    let model;
    if (saved.location && saved.key === `${file.name}:${file.size}:${file.lastModified}`) {
      model = { id: saved.model }; // a reload: resume the interrupted upload of the same file
    } else {
      const created = await this.api.send('POST', '/api/models', { name: f.name.value, scene: this.scene_() });
      if (!created.ok) {
        const text = await this.api.errorText(created);
        this.showServerFieldError_(text);
        throw new Error(`creating the model: ${text}`);
      }
      model = await created.json();
    }
    for (const photo of f.color.checked ? f.photos.files : []) {
      const r = await this.api.get(`/api/models/${model.id}/photos/${encodeURIComponent(photo.name)}`, { method: 'PUT', body: photo });
      if (!r.ok) throw new Error(`photo ${photo.name}: ${await this.api.errorText(r)}`);
    }
    if (f.color.checked && f.cameras.files[0]) {
      const { body, headers } = registrationRequest(f.cameras.files);
      const r = await this.api.get(`/api/models/${model.id}/cameras`, { method: 'PUT', body, headers });
      if (!r.ok) throw new Error(`cameras: ${await this.api.errorText(r)}`);
    }
    const job = await this.uploadMesh_(model.id, file);
    sessionStorage.setItem('patina.upload', JSON.stringify({ model: model.id, job }));
    await this.follow_(model.id, job);
  }

  /**
   * Resumable mesh upload (tus 1.0 at /api/uploads): create the upload, PATCH it in pieces with
   * XHR upload progress, remember it in session storage so a reload continues from the server's
   * offset (HEAD), then attach it to the model (POST /api/models/{id}/attach) -> the bake job.
   */
  async uploadMesh_(modelId, file) {
    const key = `${file.name}:${file.size}:${file.lastModified}`;
    const saved = JSON.parse(sessionStorage.getItem('patina.upload') || '{}');
    let location = saved.key === key && saved.model === modelId ? saved.location : null;
    let offset = 0;
    if (location) {
      const head = await this.api.get(location, { method: 'HEAD', headers: { 'Tus-Resumable': '1.0.0' } });
      if (head.ok) offset = Number(head.headers.get('Upload-Offset') ?? 0);
      else location = null;
    }
    if (!location) {
      const created = await this.api.get('/api/uploads', {
        method: 'POST',
        headers: { 'Tus-Resumable': '1.0.0', 'Upload-Length': String(file.size), 'Upload-Metadata': `filename ${btoa(unescape(encodeURIComponent(file.name)))}` },
      });
      if (created.status !== 201) throw new Error(`mesh upload: ${await this.api.errorText(created)}`);
      location = new URL(created.headers.get('Location'), window.location.href).pathname;
      sessionStorage.setItem('patina.upload', JSON.stringify({ model: modelId, key, location }));
    }
    const piece = 1024 * 1024; // short requests: a dropped connection loses at most 1 MiB
    while (offset < file.size) {
      offset = await this.patch_(location, file, offset, Math.min(file.size, offset + piece));
    }
    this.setUploadProgress_(1);
    const uploadId = location.split('/').pop();
    const attached = await this.api.send('POST', `/api/models/${modelId}/attach`, { upload: uploadId, as: 'mesh', filename: file.name });
    if (!attached.ok) throw new Error(`attaching the mesh: ${await this.api.errorText(attached)}`);
    return (await attached.json()).job;
  }

  patch_(location, file, from, to) {
    return new Promise((resolve, reject) => {
      const xhr = new XMLHttpRequest();
      xhr.open('PATCH', location);
      for (const [k, v] of Object.entries(this.api.headers({}, 'PATCH'))) xhr.setRequestHeader(k, v);
      xhr.setRequestHeader('Tus-Resumable', '1.0.0');
      xhr.setRequestHeader('Upload-Offset', String(from));
      xhr.setRequestHeader('Content-Type', 'application/offset+octet-stream');
      xhr.upload.onprogress = (e) => this.setUploadProgress_((from + e.loaded) / file.size);
      xhr.onload = () => {
        if (xhr.status === 204) resolve(Number(xhr.getResponseHeader('Upload-Offset')));
        else {
          let message = xhr.responseText;
          try {
            const e = JSON.parse(xhr.responseText).error;
            message = `${e.code}: ${e.message}`;
          } catch {
            // not JSON
          }
          reject(new Error(`mesh upload: ${xhr.status} ${message}`));
        }
      };
      xhr.onerror = () => reject(new Error('mesh upload: connection failed (reload the page and choose the same file to resume)'));
      xhr.send(file.slice(from, to));
    });
  }

  async follow_(modelId, jobId) {
    this.root.querySelector('.state').textContent = `job ${jobId}: queued`;
    const update = (job) => this.showJob_(modelId, jobId, job);
    const socket = this.openSocket_(jobId, update);
    for (;;) {
      const r = await this.api.get(`/api/jobs/${jobId}`);
      if (!r.ok) throw new Error(`job ${jobId}: ${await this.api.errorText(r)}`);
      const job = await r.json();
      if (update(job)) break;
      await new Promise((res) => setTimeout(res, socket.live ? 2000 : 400));
    }
    socket.close();
  }

  // Job updates pushed over /api/ws ({"subscribe": {"job": id}}; messages carry the job JSON).
  openSocket_(jobId, update) {
    const state = { live: false, close: () => {} };
    try {
      const url = new URL('/api/ws', location.href);
      url.protocol = url.protocol === 'https:' ? 'wss:' : 'ws:';
      const ws = new WebSocket(url); // the session cookie authenticates it
      ws.onopen = () => {
        state.live = true;
        ws.send(JSON.stringify({ type: 'subscribe', job: jobId }));
      };
      ws.onmessage = (e) => {
        try {
          const m = JSON.parse(e.data);
          const job = m.job && typeof m.job === 'object' ? m.job : m.type === 'job' ? m : null;
          if (job && job.state) {
            window.patinaUploadPushes = (window.patinaUploadPushes ?? 0) + 1; // for the e2e tests
            update(job);
          }
        } catch {
          // ignore non-JSON frames
        }
      };
      ws.onerror = () => (state.live = false);
      ws.onclose = () => (state.live = false);
      state.close = () => ws.close();
    } catch {
      // no WebSocket: polling only
    }
    return state;
  }

  /** Shows a job's state; returns true when it is final. */
  showJob_(modelId, jobId, job) {
    const stages = this.root.querySelector('.stages');
    const done = new Map((job.stages ?? []).map((s) => [s.name, s]));
    for (const s of job.stages ?? []) this.stageBar_(stages, s.name).set(1, `${s.seconds.toFixed(1)} s`);
    if (job.stage && !done.has(job.stage)) this.stageBar_(stages, job.stage).set(job.progress ?? 0);
    this.root.querySelector('.state').textContent = `job ${jobId}: ${job.state}${job.stage ? ` (${job.stage})` : ''}`;
    if (job.state === 'done') {
      sessionStorage.removeItem('patina.upload');
      const link = this.root.querySelector('.view-link');
      link.href = `/view/${encodeURIComponent(modelId)}`;
      this.root.querySelector('.done').hidden = false;
      this.showColorReport_(modelId).catch((err) => this.colorError_(err.message));
      return true;
    }
    if (job.state === 'failed' || job.state === 'cancelled') {
      sessionStorage.removeItem('patina.upload');
      this.fail_(job.error ? `bake ${job.state}: ${job.error}` : `bake ${job.state}`);
      return true;
    }
    return false;
  }

  /** Fills the "Photos" table from the model's colour report; hidden when there is none. */
  async showColorReport_(modelId) {
    const section = this.root.querySelector('.color-report');
    const report = await this.api.json(`/api/models/${encodeURIComponent(modelId)}/color`);
    if (!report.report || !report.images.length) {
      section.hidden = true;
      return;
    }
    const summary = report.report;
    section.querySelector('.color-summary').textContent =
      `version ${report.version}: ${summary.coveredPoints} of ${summary.points} vertices covered by ${summary.photos} photos` +
      (summary.excludedPhotos ? ` (${summary.excludedPhotos} excluded)` : '');
    const tbody = section.querySelector('tbody');
    tbody.replaceChildren(...report.images.map((image) => this.photoRow_(modelId, image)));
    section.hidden = false;
    section.querySelector('.color-error').hidden = true;
    window.patinaColorReport = report; // for the e2e tests
  }

  photoRow_(modelId, image) {
    const row = document.createElement('tr');
    row.dataset.photo = image.photo;
    row.classList.toggle('flagged', Boolean(image.flagged));
    row.classList.toggle('excluded', Boolean(image.excluded));
    const fmt = (v, digits = 3) => (typeof v !== 'number' ? '–' : v > 0 && v < 10 ** -digits ? v.toExponential(1) : v.toFixed(digits));
    const proposal = image.correction;
    let proposed = '–';
    if (proposal) {
      const cond = proposal.conditionNumber == null ? '∞' : proposal.conditionNumber.toFixed(1);
      proposed = proposal.status === 'refused' ? `refused: ${proposal.reason ?? ''}` : `${proposal.status} (condition ${cond})`;
    }
    const cells = [
      image.photo,
      image.excluded ? 'excluded' : `×${image.weight}`,
      image.excluded ? '–' : `${fmt(image.meanWeight)} / ${fmt(image.minWeight)} / ${fmt(image.maxWeight)}`,
      String(image.points),
      image.excluded ? '–' : fmt(image.coherenceDeltaE, 2),
      image.flagged ? 'yes' : 'no',
      image.appliedCorrection ? `applied; ${proposed}` : proposed,
    ];
    const classes = ['photo', 'weight', 'weights', 'points', 'coherence', 'flag', 'correction'];
    cells.forEach((text, i) => {
      const td = document.createElement('td');
      td.className = classes[i];
      td.textContent = text;
      row.append(td);
    });
    const actions = document.createElement('td');
    actions.className = 'actions';
    const button = (cls, label, body) => {
      const b = document.createElement('button');
      b.type = 'button';
      b.className = cls;
      b.textContent = label;
      b.onclick = () => this.adjustPhoto_(modelId, image.photo, body).catch((err) => this.colorError_(err.message));
      actions.append(b);
    };
    if (image.weight !== 0.5) button('half', '×½', { weight: 0.5 });
    if (image.weight !== 0.25) button('quarter', '×¼', { weight: 0.25 });
    if (image.weight !== 1) button('full', '×1', { weight: 1 });
    button(image.excluded ? 'include' : 'exclude', image.excluded ? 'include' : 'exclude', { excluded: !image.excluded });
    if (image.appliedCorrection) button('remove-correction', 'remove correction', { correction: null });
    else if (proposal && proposal.status !== 'refused') button('apply-correction', 'apply correction', { correction: 'proposed' });
    row.append(actions);
    return row;
  }

  /** One staff adjustment: PUT it, then follow the re-bake (only bakeColor re-runs). */
  async adjustPhoto_(modelId, photo, body) {
    for (const b of this.root.querySelectorAll('.photos-table button')) b.disabled = true;
    const r = await this.api.send('PUT', `/api/models/${encodeURIComponent(modelId)}/color/images/${encodeURIComponent(photo)}`, body);
    if (!r.ok) {
      for (const b of this.root.querySelectorAll('.photos-table button')) b.disabled = false;
      throw new Error(`${photo}: ${await this.api.errorText(r)}`);
    }
    const { job } = await r.json();
    this.root.querySelector('.stages').replaceChildren();
    this.stageBars.clear();
    this.root.querySelector('.done').hidden = true;
    this.root.querySelector('.error').hidden = true;
    this.showProgress_();
    this.setUploadProgress_(1);
    await this.follow_(modelId, job);
  }

  colorError_(message) {
    const e = this.root.querySelector('.color-error');
    e.hidden = false;
    e.textContent = message;
    this.root.querySelector('.color-report').hidden = false;
  }

  stageBar_(container, name) {
    let bar = this.stageBars.get(name);
    if (!bar) {
      const row = document.createElement('div');
      row.className = 'progress stage';
      row.dataset.stage = name;
      const label = document.createElement('span');
      label.textContent = name;
      const progress = document.createElement('progress');
      progress.max = 1;
      const pct = document.createElement('span');
      row.append(label, progress, pct);
      container.append(row);
      bar = {
        set: (fraction, text) => {
          progress.value = fraction;
          pct.textContent = text ?? `${Math.round(fraction * 100)}%`;
        },
      };
      this.stageBars.set(name, bar);
    }
    return bar;
  }

  showProgress_() {
    this.root.querySelector('.progress-area').hidden = false;
  }

  setUploadProgress_(fraction) {
    const bar = this.root.querySelector('.upload-bar');
    bar.querySelector('progress').value = fraction;
    bar.querySelector('.pct').textContent = `${Math.round(fraction * 100)}%`;
  }

  fail_(message) {
    this.root.querySelector('.progress-area').hidden = false; // also for a refusal before any upload
    const e = this.root.querySelector('.error');
    e.hidden = false;
    e.textContent = message;
  }
}
