// Refines a picked point to full resolution (issue 14 item 5): the scan's own triangles are the
// DAG's sink patches (patches with no child: drawn only when nothing finer exists), so the first
// hit of the pick ray on the full-resolution surface is the nearest hit among the sink patches of
// the nodes whose bounding spheres the ray crosses. Nodes are visited in the order the ray enters
// their spheres and the search stops once the nearest hit is closer than the next sphere, so only
// the leaf patches under the picked point are fetched. No WebGL: `loadNode(node)` supplies a
// decoded chunk ({positions: Float32Array xyz, indices, patchRanges: [{start, count}]}).

const kCacheNodes = 64;

/** Möller–Trumbore, both faces: the ray parameter t > 0 of the hit, or null. */
export function rayTriangle(o, d, a, b, c) {
  const e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
  const e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
  const p = [d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2], d[0] * e2[1] - d[1] * e2[0]];
  const det = e1[0] * p[0] + e1[1] * p[1] + e1[2] * p[2];
  if (det === 0) return null;
  const inv = 1 / det;
  const s = [o[0] - a[0], o[1] - a[1], o[2] - a[2]];
  const u = (s[0] * p[0] + s[1] * p[1] + s[2] * p[2]) * inv;
  if (u < 0 || u > 1) return null;
  const q = [s[1] * e1[2] - s[2] * e1[1], s[2] * e1[0] - s[0] * e1[2], s[0] * e1[1] - s[1] * e1[0]];
  const v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) * inv;
  if (v < 0 || u + v > 1) return null;
  const t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) * inv;
  return t > 0 ? t : null;
}

/** Where a ray (unit direction) enters the sphere [x,y,z,r]: t >= 0, or null when it misses. */
export function raySphereEntry(o, d, s) {
  const oc = [s[0] - o[0], s[1] - o[1], s[2] - o[2]];
  const tca = oc[0] * d[0] + oc[1] * d[1] + oc[2] * d[2];
  const d2 = oc[0] * oc[0] + oc[1] * oc[1] + oc[2] * oc[2] - tca * tca;
  if (d2 > s[3] * s[3]) return null;
  const thc = Math.sqrt(s[3] * s[3] - d2);
  if (tca + thc < 0) return null;
  return Math.max(0, tca - thc);
}

export class SurfaceRefiner {
  /** index: PatchIndex; loadNode(node) -> Promise<decoded chunk>; margin: added to sphere radii (model units). */
  constructor(index, { loadNode, margin = 0 }) {
    this.index = index;
    this.loadNode = loadNode;
    this.margin = margin;
    this.sinkNodes = index.nodes.filter((n) => n.patches.some((p) => p.child === null));
    this.cache_ = new Map();
    this.fetched = 0; // nodes loaded (not from the cache) over the refiner's life
  }

  async node_(node) {
    let entry = this.cache_.get(node.id);
    if (entry) {
      this.cache_.delete(node.id); // most recent last
    } else {
      entry = this.loadNode(node);
      ++this.fetched;
      entry.catch(() => this.cache_.delete(node.id));
    }
    this.cache_.set(node.id, entry);
    while (this.cache_.size > kCacheNodes) this.cache_.delete(this.cache_.keys().next().value);
    return entry;
  }

  /**
   * The first full-resolution hit of the ray (origin, unit direction; model frame) for which
   * `keep(point)` holds (a section removes the rest): {point, t, nodeId, nodesVisited, nodesFetched}
   * or null when the ray misses the scan.
   */
  async refine(origin, direction, { keep = () => true } = {}) {
    const len = Math.hypot(direction[0], direction[1], direction[2]);
    const d = direction.map((v) => v / len);
    const candidates = [];
    for (const node of this.sinkNodes) {
      const s = node.sphere;
      const t = raySphereEntry(origin, d, [s[0], s[1], s[2], s[3] + this.margin]);
      if (t !== null) candidates.push({ node, t });
    }
    candidates.sort((a, b) => a.t - b.t);
    const fetchedBefore = this.fetched;
    let best = null;
    let visited = 0;
    for (const { node, t: entry } of candidates) {
      if (best && entry > best.t) break;
      ++visited;
      const chunk = await this.node_(node);
      const pos = chunk.positions;
      const idx = chunk.indices;
      const corner = (i) => [pos[3 * i], pos[3 * i + 1], pos[3 * i + 2]];
      node.patches.forEach((patch, k) => {
        if (patch.child !== null) return;
        const { start, count } = chunk.patchRanges[k];
        for (let i = start; i < start + count; i += 3) {
          const t = rayTriangle(origin, d, corner(idx[i]), corner(idx[i + 1]), corner(idx[i + 2]));
          if (t === null || (best && t >= best.t)) continue;
          const point = [origin[0] + d[0] * t, origin[1] + d[1] * t, origin[2] + d[2] * t];
          if (keep(point)) best = { t, point, nodeId: node.id };
        }
      });
    }
    if (!best) return null;
    return { ...best, nodesVisited: visited, nodesFetched: this.fetched - fetchedBefore };
  }
}
