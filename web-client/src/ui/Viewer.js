// The viewer page (/view/{id}, or /view.html?index=URL for a bare index): loads the model and its
// index, streams the cut with a StreamingModel, draws it with ModelRenderer, and wires the
// trackball, light disc, mini-view, stats overlay, hot spots and keyboard shortcuts.
// Renders on demand: a frame is drawn while the camera moves, chunks arrive or requests are out.
// A page may hold two (ComparePage.js): each then draws into an area of one shared canvas and
// renderer, takes pointer input from an element of its own, and publishes nothing on window.
import * as THREE from 'three';
import { StreamingModel } from '../core/StreamingModel.js';
import { ViewFrustum } from '../core/ViewFrustum.js';
import { WebSocketChunkTransport } from '../core/WebSocketChunkTransport.js';
import { ChunkSource } from '../core/ChunkSource.js';
import { FrameRateController } from '../core/FrameRateController.js';
import { ModelRenderer } from '../render/ModelRenderer.js';
import { kMeteringCurve } from '../render/ShaderVariant.js';
import { ApiClient } from './ApiClient.js';
import { DeviationLegend } from './DeviationLegend.js';
import { HotSpots } from './HotSpots.js';
import { LightControl } from './LightControl.js';
import { MiniView } from './MiniView.js';
import { StatsOverlay } from './StatsOverlay.js';
import { TimeLapse, localClock } from './TimeLapse.js';
import { Trackball, orientationForUp } from './Trackball.js';
import { ViewerHeadStart, markTime } from './ViewerHeadStart.js';
import { ViewerLayout } from './ViewerLayout.js';
import { ViewerTools } from './ViewerTools.js';

/** The log-average luminance auto exposure brings a frame to, and how fast it adapts (seconds). */
export const kMeteringKey = 0.18;
export const kAdaptationSeconds = 0.4;

export class Viewer {
  /**
   * `root`: the element holding the viewer's chrome (pageMarkup.js viewerChrome). Options, for a
   * page with more than one viewer (all optional): `params` (URLSearchParams; default the page's),
   * `canvas` and `renderer` (a shared canvas and THREE.WebGLRenderer), `input` (the element whose
   * pointer events drive this viewer; default the canvas), `area()` -> {view, visible} (rectangles
   * {x, y, w, h} in canvas CSS pixels, top-left origin: where the camera's image goes and the part
   * of it drawn, and `inset`, where the mini-view goes, or null: none), `miniViewSize` (CSS
   * pixels; default 160), `publish` (window.patinaViewer/patinaStats; default true),
   * `keyboard` (the shortcuts; default true), `beforeCut(streaming)` and
   * `afterFrame(viewer, cut, frameMs)` (called in every frame around the cut selection).
   */
  constructor(root, options = {}) {
    this.root = root;
    this.options = options;
    this.api = new ApiClient();
    this.params = options.params ?? new URLSearchParams(location.search);
    this.canvas = options.canvas ?? root.querySelector('canvas.main');
    this.input = options.input ?? this.canvas;
    this.area = options.area ?? null;
    this.statusLine = root.querySelector('.status');
    this.stats = new StatsOverlay(root.querySelector('.stats'));
    this.scene = new THREE.Scene();
    this.camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
    this.trackball = new Trackball(this.camera, this.input, { onChange: () => this.invalidate(), rect: () => this.viewRect() });
    this.pending_ = false;
    this.frameTimes_ = [];
    this.firstFrameMs = null;
    this.marks = {};
    this.firstFrame_ = new Promise((resolve) => (this.resolveFirstFrame_ = resolve));
    this.timing = this.params.get('timing') === '1';
    // ?adaptive=1: the requested error target is the floor, relaxed up to 6 px to hold 30 fps
    const requestedError = Number(this.params.get('error') ?? 1.5);
    this.adaptive = this.params.get('adaptive') === '1'
      ? new FrameRateController({ targetFps: 30, minError: requestedError, maxError: Math.max(6, requestedError), initialError: requestedError }) : null;
    // main-thread tasks over 50 ms (decoding runs in workers; this shows what is left)
    this.longestTaskMs = 0;
    try {
      new PerformanceObserver((list) => {
        for (const e of list.getEntries()) this.longestTaskMs = Math.max(this.longestTaskMs, e.duration);
      }).observe({ entryTypes: ['longtask'] });
    } catch {
      // no Long Tasks API
    }
    /** what the frame publishes (window.patinaStats on a page of one viewer) */
    this.pageStats = { ready: false };
    if (options.publish !== false) {
      window.patinaViewer = this;
      window.patinaStats = this.pageStats;
    }
    window.addEventListener('resize', () => this.resize_());
  }

  /**
   * Opens the model of this page. `headStart` (ViewerHeadStart, begun by appMain.js before this
   * module loaded) holds the model record, index, root chunks and decoder pool in flight.
   */
  async open(headStart = new ViewerHeadStart()) {
    markTime('viewerLoaded');
    this.headStart = headStart;
    this.pool = headStart.pool;
    this.modelId = headStart.modelId;
    // the socket opens in parallel; the roots come over HTTP from the head start
    this.socketReady_ = this.connectSocket_();
    // The WebGL context (slow to create on a CPU renderer) while the index and the roots load.
    this.renderer = this.options.renderer ?? new THREE.WebGLRenderer({ canvas: this.canvas, context: headStart.gl ?? undefined, antialias: false, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(1);
    this.renderer.autoClear = false;
    markTime('renderer');
    this.model = await headStart.model;
    if (this.model) this.root.querySelector('.title').textContent = this.model.name ?? `model ${this.modelId}`;
    // which published version this is: ?version=V, else the one the model serves
    this.version = headStart.version !== undefined ? Number(headStart.version) : this.model?.version ?? null;
    this.showVersion_();
    // the layout (GET …/layout, 404: none) loads while the index does
    this.layoutDocument_ = this.modelId && !this.params.get('index') ? ViewerLayout.fetch(this.api, this.modelId) : Promise.resolve(null);
    this.index = await headStart.index;
    this.modelRenderer = new ModelRenderer(this.index, this.pool);
    this.scene.add(this.modelRenderer.group);
    this.miniView = new MiniView({ size: this.options.miniViewSize ?? 160, onPick: (p) => this.recentre(p) });
    const bounds = this.boundingSphere();
    this.miniView.setBounds(bounds);
    this.resize_();
    this.trackball.frame(bounds, orientationForUp(this.index.up)); // upright: the index's up (scene or format)
    this.layout = new ViewerLayout(this, await this.layoutDocument_.catch((e) => {
      this.reportError_(e.message);
      return null;
    }));
    this.layout.applyCamera();
    // orthographic views, section plane, measuring, prints (their UI comes with the controls)
    this.tools = new ViewerTools(this, bounds);
    // compile the shader variant while the roots are fetched and decoded
    this.modelRenderer.precompile(this.renderer, this.camera);
    this.modelRenderer.setUploader(this.renderer, this.camera);
    markTime('shaderCompiled');
    this.streaming = new StreamingModel({
      index: this.index,
      maxInFlight: Number(this.params.get('inflight') ?? 6),
      cacheBudget: Number(this.params.get('gpuMB') ?? 512) * 1024 * 1024,
      selector: {
        targetError: Number(this.params.get('error') ?? 1.5),
        triangleBudget: Number(this.params.get('triangles') ?? 2e6),
      },
      fetchChunk: (node, signal, priority) => this.fetchChunk_(node, signal, priority),
      decodeChunk: async (node, buffer) => {
        const r = await this.modelRenderer.decodeChunk(node, buffer, this.headStart.takeDecoded(node.id));
        if (this.index.roots.includes(node.id)) this.miniView.addRoot(r.value.geometry, this.modelRenderer.material);
        return r;
      },
      releaseChunk: (node, mesh) => this.modelRenderer.releaseChunk(node, mesh),
      onResident: () => {
        // the first frame is drawn as soon as a root is in, not a vsync later
        if (this.firstFrameMs === null) this.frame_(performance.now());
        else this.invalidate();
      },
      onError: (node, error) => this.reportError_(`${node.url}: ${error.message}`),
    });
    // camera=tx,ty,tz,distance,qx,qy,qz,qw: a fixed view (benchmarks, shared links)
    const camera = this.params.get('camera')?.split(',').map(Number);
    if (camera && camera.length === 8 && camera.every(Number.isFinite)) {
      this.trackball.target.set(camera[0], camera[1], camera[2]);
      this.trackball.distance = camera[3];
      this.trackball.orientation.set(camera[4], camera[5], camera[6], camera[7]).normalize();
      this.trackball.apply_();
    }
    // a first (empty) frame hands the roots' requests to the queue (the head start has them in flight)
    this.frame_(performance.now());
    // Controls, hot spots and the status line wait for the first frame (at most 2 s): on a busy
    // 2-core machine their set-up (2D canvases, marker geometry, DOM) otherwise runs while the
    // decoded root waits in the message queue.
    await Promise.race([this.firstFrame_, new Promise((resolve) => setTimeout(resolve, 2000))]);
    this.trackball.pickPlanePoint = (x, y) => this.pickSurface(x, y)?.point ?? null;
    // a drag in the mini-view turns the dummy alone; the main view follows on release
    this.trackball.ignorePointer = this.miniView.attach(this.input, {
      inset: () => {
        const r = this.insetRect();
        if (!r) return null;
        const c = this.canvas.getBoundingClientRect();
        return { left: c.left + r.x, top: c.top + r.y, width: r.w, height: r.h };
      },
      orientation: () => this.camera.quaternion,
      onTurn: () => this.invalidate(),
      onRelease: (orientation) => this.trackball.animateTo({ orientation }),
    });
    this.setupControls_();
    this.tools.setupUi();
    this.layout.applyChrome();
    if (this.modelId && !this.params.get('index')) {
      this.hotSpots = new HotSpots({
        modelId: this.modelId, api: this.api, panel: this.root.querySelector('.hotspot-panel'), scene: this.scene,
        list: this.hotspotListShown !== false ? this.root.querySelector('.hotspot-list') : null,
        onSwitchModel: (target) => (location.href = HotSpots.modelViewUrl(target)),
        onGoTo: (h) => this.goToHotspot_(h),
        occlusion: (from, to, margin) => this.occluded_(from, to, margin),
      });
      this.hotSpots.setMarkerSize(bounds[3] * 0.015);
      this.hotSpots.load().then(() => this.invalidate(), (e) => this.reportError_(`hot spots: ${e.message}`));
    }
    this.layout.startKiosk();
    this.statusLine.textContent = `${this.index.nodes.length} nodes, ${(this.index.totalBytes / 1048576).toFixed(1)} MB, attributes: ${this.index.attributes.map((a) => a.name).join(', ')}`;
    this.pageStats.ready = true;
    this.invalidate();
  }

  showVersion_() {
    const label = this.root.querySelector('.version');
    if (!label || this.version === null) return;
    const current = this.model?.version ?? null;
    label.textContent = current !== null && current !== this.version ? `version ${this.version} (serving ${current})` : `version ${this.version}`;
    label.hidden = false;
  }

  boundingSphere() {
    // the index's bounding box when it has one (the roots' saturated spheres can be loose)
    const b = this.index.bounds;
    if (b && Array.isArray(b.min) && Array.isArray(b.max) && b.min.length === 3 && b.max.length === 3) {
      const c = [0, 1, 2].map((i) => (b.min[i] + b.max[i]) / 2);
      const r = Math.hypot(b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2]) / 2;
      if (r > 0 && [...c, r].every(Number.isFinite)) return [...c, r];
    }
    // otherwise the roots' spheres, which are saturated: their union bounds the model
    const roots = this.index.roots.map((r) => this.index.node(r).sphere);
    if (roots.length === 1) return roots[0].slice();
    const c = [0, 1, 2].map((i) => roots.reduce((s, r) => s + r[i], 0) / roots.length);
    const r = Math.max(...roots.map((s) => Math.hypot(s[0] - c[0], s[1] - c[1], s[2] - c[2]) + s[3]));
    return [...c, r];
  }

  // Chunks over the server's WebSocket (priorities and cancellation reach the server's queue);
  // HTTP when it cannot connect, is closed, or ?transport=http.
  async connectSocket_() {
    this.transport = 'http';
    if (this.params.get('transport') === 'http' || this.params.get('index')) return;
    const url = new URL('/api/ws', location.href);
    url.protocol = url.protocol === 'https:' ? 'wss:' : 'ws:';
    const socket = new WebSocketChunkTransport({ url: url.href });
    if (await socket.connect()) {
      this.socket = socket;
      this.transport = 'websocket';
    }
  }

  async fetchChunk_(node, signal, priority) {
    const early = this.headStart.takeChunk(node.id);
    if (early) return early;
    await this.socketReady_; // on loopback a few ms; at most the connect timeout, then HTTP
    if (this.socket?.open) return this.socket.fetchChunk(new URL(node.url).pathname, priority, signal);
    this.transport = 'http';
    // A patina-model/2 index: Range reads of its pack (what nginx or a CDN serves); ?chunks=node
    // reads each node's own URL instead.
    this.chunkSource ??= new ChunkSource(this.index, { mode: this.params.get('chunks') === 'node' ? 'node' : 'pack' });
    return this.chunkSource.fetch(node, { signal, headers: this.api.headers() });
  }

  reportError_(message) {
    console.warn(message);
    const line = this.root.querySelector('.errors');
    line.hidden = false;
    line.textContent = message;
  }

  resize_() {
    if (!this.renderer) return;
    let w = this.canvas.clientWidth || window.innerWidth;
    let h = this.canvas.clientHeight || window.innerHeight;
    if (this.area) ({ w, h } = this.area().view); // the page sizes the shared renderer
    else this.renderer.setSize(w, h, false);
    // the trackball's perspective camera (an orthographic one follows it, ViewerTools)
    this.trackball.camera.aspect = w / h;
    this.trackball.camera.updateProjectionMatrix();
    this.tools?.beforeFrame();
    this.invalidate();
  }

  invalidate() {
    if (this.pending_) return;
    this.pending_ = true;
    requestAnimationFrame((t) => this.frame_(t));
  }

  view_() {
    const m = new THREE.Matrix4().multiplyMatrices(this.camera.projectionMatrix, this.camera.matrixWorldInverse);
    return ViewFrustum.fromMatrix({
      eye: this.camera.position.toArray(),
      matrix: m.elements,
      fovY: THREE.MathUtils.degToRad(this.trackball.camera.fov),
      viewportHeight: this.area ? this.area().view.h : this.renderer.getSize(new THREE.Vector2()).y,
      near: this.camera.near,
      pixelsPerUnit: this.camera.isOrthographicCamera ? this.tools.ortho.pixelsPerUnit() : null,
      clipPlanes: this.tools?.clipPlanes() ?? [],
    });
  }

  frame_(now) {
    this.pending_ = false;
    if (!this.streaming) return;
    const frameStarted = performance.now();
    // the time-lapse steps the day on with the frames' clock
    const due = this.timeLapse?.tick(now, this.modelRenderer.sunStep) ?? null;
    if (due !== null) this.setSunStep(due);
    if (this.timeLapse && !this.timeLapse.playing) this.showPlaying_?.();
    const animating = this.trackball.update(now);
    this.tools?.beforeFrame();
    this.camera.updateMatrixWorld();
    const view = this.view_();
    const started = performance.now();
    this.options.beforeCut?.(this.streaming);
    const cut = this.streaming.update(view);
    this.modelRenderer.applyCut(cut, view);
    const first = this.firstFrameMs === null;
    // before a root is in there is nothing to draw (the frame only hands the requests over)
    if (!first || cut.selected.size > 0) {
      this.updateLight_();
      const area = this.area?.();
      if (area) this.useArea_(area);
      this.renderer.setClearColor(this.background ?? 0x2a2f36, 1);
      this.renderer.clear();
      this.renderer.render(this.scene, this.camera);
      if (area) this.renderer.setScissorTest(false);
      // the mini-view's marker has a shader of its own: compiled in the frame after the first
      const inset = first ? null : this.insetRect();
      if (inset) this.miniView.render(this.renderer, this.camera, this.trackball.target, inset);
      this.tools?.afterRender();
      if (!first) this.meterExposure_(now, cut.selected.size);
    }
    const frameMs = performance.now() - started;
    if (this.adaptive) this.streaming.selector.targetError = this.adaptive.update(frameMs);
    this.stats.frameRendered(now);
    const s = this.streaming.stats();
    // hot-spot occlusion is tested when the view settles (a ray per marker through the loaded surface)
    if (!animating && s.requestsInFlight === 0 && s.decoding === 0 && this.hotSpots?.updateOcclusion(this.camera.position, `${cut.selected.size}:${s.triangles}`)) {
      this.invalidate();
    }
    // the first frame that meets the target with nothing it needs missing (prefetch excluded)
    if (!this.targetReached && cut.selected.size > 0 && cut.stopReason !== 'missing' && cut.errorReached <= s.errorTarget) {
      this.targetReached = { ms: performance.now(), bytes: s.bytesLoaded };
    }
    this.stats.show(s);
    if (first && cut.selected.size > 0) {
      this.firstFrameMs = markTime('firstFrame');
      this.invalidate(); // the mini-view
      this.resolveFirstFrame_();
      this.marks = Object.fromEntries(performance.getEntriesByType('mark').filter((m) => m.name.startsWith('patina:')).map((m) => [m.name.slice(7), m.startTime]));
    }
    Object.assign(this.pageStats, s, {
      ready: true, transport: this.transport, version: this.version, indexUrl: this.headStart.indexUrl ?? null, fps: this.stats.fps, frameMs, firstFrameMs: this.firstFrameMs, targetReached: this.targetReached ?? null, marks: this.marks, longestTaskMs: this.longestTaskMs,
      target: this.trackball.target.toArray(), distance: this.trackball.distance,
      view: { eye: view.eye, matrix: [...new THREE.Matrix4().multiplyMatrices(this.camera.projectionMatrix, this.camera.matrixWorldInverse).elements],
        fovY: view.fovY, viewportHeight: view.viewportHeight, near: view.near },
      idle: s.requestsInFlight === 0 && s.decoding === 0 && !animating,
      hotspots: this.hotSpots?.states() ?? [],
      kiosk: this.layout?.kiosk ?? null,
    });
    // ?timing=1: every frame on the performance timeline too (tests tell draws from decoding)
    if (this.timing) performance.measure('patina:frame', { start: frameStarted });
    this.options.afterFrame?.(this, cut, frameMs);
    if (animating || s.requestsInFlight > 0 || s.decoding > 0 || this.continuous || this.timeLapse?.playing || this.exposureAdapting) this.invalidate();
  }

  /**
   * Auto exposure from the frame (issue 18 item 3): the frame is drawn again at 64 px wide into a
   * float target with the exposure at 1 and no curve (kMeteringCurve: linear radiance, sky and
   * sun disc included), its log-average luminance L̄ = exp(mean ln(10^-4 + Y)) gives the exposure
   * kMeteringKey / L̄ (Reinhard et al. 2002's key), and the exposure in use adapts to it in log2
   * with a time constant of kAdaptationSeconds — so a time-lapse eases from step to step instead
   * of jumping, and a still view settles. Metered while it adapts, and again when the step, the
   * view or the cut changes; a renderer without float colour buffers keeps the step's table (autoExposures).
   */
  meterExposure_(now, nodes) {
    const r = this.modelRenderer;
    if (!r.autoExposure || !r.autoExposures) {
      this.exposureAdapting = false;
      return;
    }
    if (this.meterTarget_ === undefined) {
      this.meterTarget_ = this.renderer.extensions.has('EXT_color_buffer_float')
        ? new THREE.WebGLRenderTarget(64, 64, { type: THREE.FloatType, depthBuffer: true }) : null;
    }
    if (!this.meterTarget_) return;
    const key = `${r.sunStep}:${nodes}:${r.showSky}:${this.camera.matrixWorld.elements.join(',')}:${this.camera.projectionMatrix.elements.join(',')}`;
    if (key === this.meterKey_ && !this.exposureAdapting) return;
    // the metering redraws the cut: at most 4 times a second while the view moves (a new step
    // is metered at once), then once more when it settles
    if (r.sunStep === this.meterStep_ && this.lastMeter_ !== undefined && now - this.lastMeter_ < 250) {
      this.exposureAdapting = true;
      return;
    }
    this.meterKey_ = key;
    this.meterStep_ = r.sunStep;
    const target = this.meterTarget_;
    const rect = this.area ? this.area().view : { w: this.canvas.clientWidth || 1, h: this.canvas.clientHeight || 1 };
    const height = Math.max(8, Math.round((64 * rect.h) / Math.max(1, rect.w)));
    if (target.height !== height) target.setSize(64, height);
    const u = r.uniforms;
    const saved = { exposure: u.uExposure.value, curve: u.uToneCurve.value, scissor: this.renderer.getScissorTest(), clear: this.renderer.getClearColor(new THREE.Color()), alpha: this.renderer.getClearAlpha() };
    u.uExposure.value = 1;
    u.uToneCurve.value = kMeteringCurve;
    this.renderer.setRenderTarget(target);
    this.renderer.setScissorTest(false);
    this.renderer.setClearColor(0x000000, 1);
    this.renderer.clear();
    this.renderer.render(this.scene, this.camera);
    this.renderer.setRenderTarget(null);
    this.renderer.setScissorTest(saved.scissor);
    this.renderer.setClearColor(saved.clear, saved.alpha);
    u.uExposure.value = saved.exposure;
    u.uToneCurve.value = saved.curve;
    const px = (this.meterPixels_?.length === 64 * height * 4 ? this.meterPixels_ : (this.meterPixels_ = new Float32Array(64 * height * 4)));
    this.renderer.readRenderTargetPixels(target, 0, 0, 64, height, px);
    let sum = 0;
    for (let i = 0; i < 64 * height; ++i) sum += Math.log(1e-4 + Math.max(0, 0.2126 * px[4 * i] + 0.7152 * px[4 * i + 1] + 0.0722 * px[4 * i + 2]));
    const logAverage = Math.exp(sum / (64 * height));
    const goal = Math.log2(Math.min(2 ** 8, Math.max(2 ** -4, kMeteringKey / logAverage)));
    const current = r.meteredExposure === null ? goal : Math.log2(r.meteredExposure);
    const dt = this.lastMeter_ === undefined ? 1 : Math.max(0, (now - this.lastMeter_) / 1000);
    this.lastMeter_ = now;
    // a jump (first metering, a step chosen while paused) settles at once; playing, it eases
    const next = this.timeLapse?.playing ? current + (goal - current) * (1 - Math.exp(-dt / kAdaptationSeconds)) : goal;
    this.exposureAdapting = Math.abs(goal - next) > 0.02;
    this.meteredGoal = 2 ** goal;
    if (r.meteredExposure === null || Math.abs(next - current) > 1e-4) {
      r.meteredExposure = 2 ** next;
      r.applyExposure_();
      this.invalidate();
    }
  }

  // Draws into the page's area of the shared canvas: the view's viewport, scissored to the visible part.
  useArea_({ view, visible }) {
    const height = this.renderer.getSize(new THREE.Vector2()).y;
    this.renderer.setViewport(view.x, height - view.y - view.h, view.w, view.h);
    this.renderer.setScissor(visible.x, height - visible.y - visible.h, visible.w, visible.h);
    this.renderer.setScissorTest(true);
  }

  /**
   * Where the mini-view shows, {x, y, w, h} in canvas CSS pixels, or null when it does not (the
   * layout's controls.miniView false, kiosk mode, or a page area without room for one): the
   * canvas's bottom-right corner, or the page's `area().inset`.
   */
  insetRect() {
    if (this.miniViewShown === false) return null;
    if (this.area) return this.area().inset ?? null;
    return this.miniView.rect(this.canvas.clientWidth || 1, this.canvas.clientHeight || 1);
  }

  /** The client rectangle the camera's image fills: the canvas's, or this viewer's area of it. */
  viewRect() {
    const r = this.canvas.getBoundingClientRect();
    if (!this.area) return r;
    const v = this.area().view;
    return { left: r.left + v.x, top: r.top + v.y, width: v.w, height: v.h };
  }

  updateLight_() {
    // the light disc gives a view-space direction; SH relighting wants it in model space
    const d = new THREE.Vector3(...(this.lightControl?.direction ?? [0.5, 0.5, 0.7])).normalize();
    this.modelRenderer.uniforms.uLightDirection.value.copy(d);
    this.modelRenderer.updateSun(this.camera);
    if (this.modelRenderer.features.sh) {
      const world = d.clone().applyQuaternion(this.camera.quaternion);
      this.modelRenderer.setShLighting(this.shPreset ?? 'overcast', world.toArray());
    }
  }

  /** The loaded surface under canvas client point (x, y): {point, normal, nodeId} or null. */
  pickSurface(clientX, clientY) {
    const rect = this.viewRect();
    const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const hit = ray.intersectObjects(this.modelRenderer.visibleMeshes(), false)[0];
    if (!hit) return null;
    const normal = hit.face ? hit.face.normal.clone() : new THREE.Vector3(0, 0, 1);
    return { point: hit.point.clone(), normal, nodeId: hit.object.userData.nodeId };
  }

  /** Turns the view to a hot spot: its point centred, seen along its normal, at the current distance. */
  goToHotspot_(h) {
    const normal = new THREE.Vector3(...(h.normal ?? [0, 0, 1])).normalize();
    const orientation = new THREE.Quaternion().setFromUnitVectors(new THREE.Vector3(0, 0, 1), normal);
    this.trackball.animateTo({ target: new THREE.Vector3(...h.position), distance: this.trackball.distance, orientation });
  }

  /** Whether the loaded surface lies between `eye` and `point`, more than `margin` in front of it. */
  occluded_(eye, point, margin) {
    const direction = point.clone().sub(eye);
    const distance = direction.length();
    if (distance <= margin) return false;
    const ray = new THREE.Raycaster(eye, direction.normalize(), 0, distance - margin);
    return ray.intersectObjects(this.modelRenderer.visibleMeshes(), false).length > 0;
  }

  /** Every loaded-surface hit on the ray through client point (x, y), nearest first: [{point, normal}] as arrays. */
  pickSurfaceAll(clientX, clientY) {
    const rect = this.viewRect();
    const ray = new THREE.Raycaster();
    ray.setFromCamera(new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1), this.camera);
    return ray.intersectObjects(this.modelRenderer.visibleMeshes(), false).map((hit) => ({
      point: hit.point.toArray(), normal: (hit.face ? hit.face.normal : new THREE.Vector3(0, 0, 1)).toArray(),
    }));
  }

  recentre(point) {
    this.trackball.animateTo({ target: point, distance: this.trackball.distance });
  }

  setupControls_() {
    const $ = (sel) => this.root.querySelector(sel);
    const u = this.modelRenderer.uniforms;
    const f = this.modelRenderer.features;
    this.lightControl = new LightControl($('canvas.light'), { onChange: () => this.invalidate() });
    this.trackball.onLightDrag = (dx, dy) => {
      const r = this.viewRect();
      this.lightControl.rotateBy(dx, dy, Math.min(r.width, r.height));
    };
    $('.reset').onclick = () => this.trackball.reset();
    const term = $('select.term');
    // offer only the terms this model has
    for (const option of [...term.options]) {
      if (option.value === '1' && !f.ao && !f.sh && !f.sky) option.remove();
      if (option.value === '3' && !f.color) option.remove();
    }
    term.onchange = () => {
      u.uTerm.value = Number(term.value);
      this.invalidate();
    };
    const noData = $('.nodata');
    noData.hidden = !f.coverage;
    noData.querySelector('input').onchange = (e) => {
      u.uShowNoData.value = e.target.checked;
      this.invalidate();
    };
    const sh = $('.shpreset');
    sh.hidden = !f.sh || f.sky; // a baked sky is the environment
    // a site with a sun: the time of day picks the sunmask step (and the clear sky of that step)
    if (f.sun) this.setupTimeOfDay_();
    else $('.timeofday').hidden = $('.timelapse').hidden = true;
    sh.querySelector('select').onchange = (e) => {
      this.shPreset = e.target.value;
      this.invalidate();
    };
    this.setupExposure_();
    $('input.gamma').oninput = (e) => {
      u.uGamma.value = Number(e.target.value);
      this.invalidate();
    };
    $('input.error').value = String(this.streaming.selector.targetError);
    $('input.error').oninput = (e) => {
      this.streaming.selector.targetError = Number(e.target.value);
      this.invalidate();
    };
    if (f.deviation) this.setupDeviation_();
    const place = $('.place');
    place.hidden = !this.api.signedIn || !this.modelId;
    place.onclick = () => {
      this.placing = !this.placing;
      place.classList.toggle('active', this.placing);
    };
    let down = null;
    this.input.addEventListener('pointerdown', (e) => (down = { x: e.clientX, y: e.clientY }));
    this.input.addEventListener('pointerup', (e) => {
      if (!down || Math.hypot(e.clientX - down.x, e.clientY - down.y) > 4) return;
      const inset = this.insetRect();
      const c = this.canvas.getBoundingClientRect();
      if (inset && this.miniView.click(e.clientX - c.left, e.clientY - c.top, inset)) return;
      this.onClick_(e);
    });
    if (this.options.keyboard === false) return;
    window.addEventListener('keydown', (e) => {
      if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
      const actions = {
        r: () => this.trackball.reset(),
        '+': () => this.trackball.zoom(0.8),
        '-': () => this.trackball.zoom(1.25),
        s: () => ($('.stats').hidden = !$('.stats').hidden),
        n: () => f.coverage && noData.querySelector('input').click(),
        1: () => term.querySelector('option[value="0"]') && ((term.value = '0'), term.onchange()),
        2: () => term.querySelector('option[value="1"]') && ((term.value = '1'), term.onchange()),
        3: () => term.querySelector('option[value="2"]') && ((term.value = '2'), term.onchange()),
        4: () => term.querySelector('option[value="3"]') && ((term.value = '3'), term.onchange()),
        '[': () => f.sun && this.setSunStep(this.modelRenderer.sunStep - 1),
        ']': () => f.sun && this.setSunStep(this.modelRenderer.sunStep + 1),
        ' ': () => f.sun && this.togglePlay(),
        '.': () => this.hotSpots?.step(1),
        ',': () => this.hotSpots?.step(-1),
        Escape: () => this.hotSpots?.close(),
        // a site's day: ← → step through it (the trackball keeps ↑ ↓ and the mouse)
        ArrowLeft: () => (f.sun ? this.setSunStep(this.modelRenderer.sunStep - 1) : this.trackball.rotate(-20, 0)),
        ArrowRight: () => (f.sun ? this.setSunStep(this.modelRenderer.sunStep + 1) : this.trackball.rotate(20, 0)),
        ArrowUp: () => this.trackball.rotate(0, -20),
        ArrowDown: () => this.trackball.rotate(0, 20),
      };
      const action = actions[e.key];
      if (action) {
        if (e.key === ' ') e.preventDefault(); // not a click of the focused button, not a scroll
        action();
        this.invalidate();
      }
    });
  }

  // A site's day: the scrub slider (labelled in the site's local time: the schedule's times are in
  // its time zone), the time-lapse's play/pause, speed and loop; ?step=N, ?play=1, ?speed=S.
  setupTimeOfDay_() {
    const $ = (sel) => this.root.querySelector(sel);
    const sun = this.index.sun;
    const timeOfDay = $('.timeofday');
    const slider = timeOfDay.querySelector('input');
    const label = timeOfDay.querySelector('.suntime');
    timeOfDay.hidden = false;
    $('.timelapse').hidden = sun.steps < 2;
    const zone = sun.timeZone ? ` (UTC${sun.timeZone})` : '';
    $('.sunstart').textContent = localClock(sun.times[0]);
    $('.sunend').textContent = localClock(sun.times[sun.steps - 1]);
    timeOfDay.title = `${timeOfDay.title}${zone}`;
    const show = (step) => {
      const time = this.modelRenderer.setSunStep(step);
      slider.value = String(this.modelRenderer.sunStep);
      label.textContent = localClock(time) || `step ${this.modelRenderer.sunStep}`;
      label.title = time;
      this.showExposure_?.();
      this.invalidate();
    };
    slider.max = String(sun.steps - 1);
    slider.oninput = () => show(Number(slider.value));
    this.setSunStep = show;
    const speed = $('.timelapse select.speed');
    const loop = $('.timelapse input.loop');
    const play = $('.timelapse button.play');
    const requestedSpeed = Number(this.params.get('speed'));
    if (requestedSpeed > 0 && Number.isFinite(requestedSpeed)) {
      if (![...speed.options].some((o) => Number(o.value) === requestedSpeed)) speed.add(new Option(`${requestedSpeed}/s`, String(requestedSpeed)));
      speed.value = String(requestedSpeed);
    }
    if (this.params.get('loop') === '0') loop.checked = false;
    this.timeLapse = new TimeLapse({ steps: sun.steps, speed: Number(speed.value), loop: loop.checked });
    speed.onchange = () => this.timeLapse.setSpeed(Number(speed.value));
    loop.onchange = () => (this.timeLapse.loop = loop.checked);
    this.showPlaying_ = () => {
      const text = this.timeLapse.playing ? '⏸' : '▶';
      if (play.textContent !== text) play.textContent = text;
      play.classList.toggle('active', this.timeLapse.playing);
    };
    play.onclick = () => {
      this.togglePlay();
      play.blur(); // Space then reaches the viewer's shortcut, not the button
    };
    const requested = this.params.get('step');
    show(requested !== null && Number.isFinite(Number(requested)) ? Number(requested) : this.modelRenderer.sunStep);
    if (this.params.get('play') === '1' && sun.steps > 1) this.togglePlay();
  }

  /** Plays or pauses a site's time-lapse (no-op without one). */
  togglePlay() {
    if (!this.timeLapse) return;
    const step = this.timeLapse.toggle(this.modelRenderer.sunStep);
    if (step !== this.modelRenderer.sunStep) this.setSunStep(step);
    this.showPlaying_();
    this.invalidate();
  }

  // Exposure, its automatic part and the tone curve. A site with a sky: the slider is EV in stops
  // (exposure = 2^EV, on top of the step's auto exposure when that is on); an object keeps its
  // linear exposure slider (its default look, docs/look.md).
  setupExposure_() {
    const $ = (sel) => this.root.querySelector(sel);
    const r = this.modelRenderer;
    const slider = $('input.exposure');
    const inStops = Boolean(r.features.sky);
    if (inStops) {
      Object.assign(slider, { min: '-6', max: '6', step: '0.1' });
      $('.exposure-label').textContent = 'EV';
      slider.title = 'Exposure in stops (exposure = 2^EV)';
    }
    const auto = $('.autoexposure');
    auto.hidden = r.autoExposures === null;
    const tone = $('select.tonecurve');
    const ground = $('.ground');
    ground.hidden = !r.skyDome;
    this.showExposure_ = () => {
      const look = r.look();
      slider.value = inStops ? String(Math.round(r.exposureEv() * 100) / 100) : String(look.exposure);
      auto.querySelector('input').checked = r.autoExposure;
      if (look.toneCurve && !tone.querySelector(`option[value="${look.toneCurve}"]`)) tone.add(new Option(look.toneCurve, look.toneCurve));
      tone.value = look.toneCurve;
      ground.querySelector('input').checked = r.skyDome?.uniforms.uShowGround.value ?? true;
    };
    slider.oninput = () => {
      if (inStops) r.setExposureEv(Number(slider.value));
      else r.setLook({ exposure: Number(slider.value) });
      this.invalidate();
    };
    auto.querySelector('input').onchange = (e) => {
      r.setAutoExposure(e.target.checked);
      this.invalidate();
    };
    tone.onchange = () => {
      r.setLook({ toneCurve: tone.value });
      this.invalidate();
    };
    ground.querySelector('input').onchange = (e) => {
      if (r.skyDome) r.skyDome.uniforms.uShowGround.value = e.target.checked;
      this.invalidate();
    };
    this.showExposure_();
  }

  /**
   * The display state the compare page links and a layout sets: {exposure (the user's, linear:
   * 2^EV), autoExposure, toneCurve}; setDisplay takes any of them and shows them in the toolbar.
   */
  display() {
    const r = this.modelRenderer;
    return { exposure: r.look().exposure, autoExposure: r.autoExposure, toneCurve: r.look().toneCurve };
  }

  setDisplay({ exposure, autoExposure, toneCurve } = {}) {
    const r = this.modelRenderer;
    r.setLook({ exposure, toneCurve });
    if (autoExposure !== undefined) r.setAutoExposure(autoExposure);
    this.showExposure_?.();
    this.invalidate();
  }

  // The deviation map's legend and the value under the cursor (one pick per animation frame).
  setupDeviation_() {
    const holder = document.createElement('div');
    this.root.append(holder);
    this.deviationLegend = new DeviationLegend(holder, this.index.attribute('deviation'), {
      onToggle: (show) => {
        this.modelRenderer.uniforms.uShowDeviation.value = show;
        this.invalidate();
      },
    });
    let pointer = null;
    this.input.addEventListener('pointermove', (e) => {
      const pending = pointer !== null;
      pointer = { x: e.clientX, y: e.clientY };
      if (pending) return;
      requestAnimationFrame(() => {
        const rect = this.viewRect();
        const ray = new THREE.Raycaster();
        ray.setFromCamera(new THREE.Vector2(((pointer.x - rect.left) / rect.width) * 2 - 1, -((pointer.y - rect.top) / rect.height) * 2 + 1), this.camera);
        const hit = ray.intersectObjects(this.modelRenderer.visibleMeshes(), false)[0];
        this.deviationLegend.show(hit ? this.modelRenderer.deviationAt(hit) : null);
        pointer = null;
      });
    });
  }

  async onClick_(e) {
    if (this.tools?.onClick(e)) return;
    const rect = this.viewRect();
    const ray = new THREE.Raycaster();
    ray.setFromCamera(new THREE.Vector2(((e.clientX - rect.left) / rect.width) * 2 - 1, -((e.clientY - rect.top) / rect.height) * 2 + 1), this.camera);
    if (this.hotSpots && !this.placing) {
      const h = this.hotSpots.pick(ray);
      if (h) {
        this.hotSpots.open(h);
        return;
      }
    }
    if (this.placing) {
      const hit = this.pickSurface(e.clientX, e.clientY);
      if (!hit) return;
      const title = prompt('Hot spot title');
      if (title === null) return;
      try {
        await this.hotSpots.place(hit.point, hit.normal, title, prompt('Text') ?? '');
      } catch (err) {
        this.reportError_(err.message);
      }
      this.invalidate();
    } else if (e.detail === 2 || e.altKey) {
      // double-click: recentre on the surface point
      const hit = this.pickSurface(e.clientX, e.clientY);
      if (hit) this.recentre(hit.point);
    }
  }
}
