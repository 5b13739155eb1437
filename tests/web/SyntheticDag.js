// Synthetic patch DAGs shaped like a Nexus build, for the core tests: a square of n x n unit
// leaf cells on the plane z = 0; level l partitions it into cells of side 2^l whose split lines
// are shifted by 2^(l-1) on odd levels, so a cell usually has several parents. A node's patches
// are its intersections with the cells one level finer (their `leaves` list which unit cells
// they cover; the tests use it to check every cut covers each leaf exactly once).
export function makeSyntheticDag({ n = 16, trianglesPerLeaf = 64, leafError = 0, errorPerLevel = 0.01 } = {}) {
  const levels = [];
  let size = 1;
  let level = 0;
  for (;;) {
    const shift = level % 2 === 1 ? size / 2 : 0;
    const cells = [];
    for (let y0 = -shift; y0 < n; y0 += size) {
      for (let x0 = -shift; x0 < n; x0 += size) {
        const r = { x0: Math.max(0, x0), y0: Math.max(0, y0), x1: Math.min(n, x0 + size), y1: Math.min(n, y0 + size) };
        if (r.x1 > r.x0 && r.y1 > r.y0) cells.push(r);
      }
    }
    levels.push(cells);
    if (cells.length === 1) break;
    size *= 2;
    ++level;
  }
  // ids: coarsest level first, as an index would list them
  const nodes = [];
  const idOf = [];
  let next = 0;
  for (let l = levels.length - 1; l >= 0; --l) idOf[l] = levels[l].map(() => next++);
  const leavesOf = (r) => {
    const out = [];
    for (let y = r.y0; y < r.y1; ++y) for (let x = r.x0; x < r.x1; ++x) out.push(y * n + x);
    return out;
  };
  const sphereOf = (r) => {
    const cx = (r.x0 + r.x1) / 2;
    const cy = (r.y0 + r.y1) / 2;
    return [cx, cy, 0, Math.hypot(r.x1 - r.x0, r.y1 - r.y0) / 2];
  };
  for (let l = levels.length - 1; l >= 0; --l) {
    levels[l].forEach((r, i) => {
      const id = idOf[l][i];
      const patches = [];
      const children = [];
      if (l === 0) {
        patches.push({ child: null, leaves: leavesOf(r), triangles: trianglesPerLeaf });
      } else {
        levels[l - 1].forEach((c, j) => {
          const x = { x0: Math.max(r.x0, c.x0), y0: Math.max(r.y0, c.y0), x1: Math.min(r.x1, c.x1), y1: Math.min(r.y1, c.y1) };
          if (x.x1 <= x.x0 || x.y1 <= x.y0) return;
          const leaves = leavesOf(x);
          children.push(idOf[l - 1][j]);
          patches.push({ child: idOf[l - 1][j], leaves, triangles: Math.max(2, Math.round((leaves.length * trianglesPerLeaf) / 4 ** l)) });
        });
      }
      let offset = 0;
      for (const p of patches) {
        p.offset = offset;
        p.size = 64 + p.triangles * 2;
        offset += p.size;
      }
      const triangles = patches.reduce((s, p) => s + p.triangles, 0);
      nodes.push({
        id,
        level: l,
        error: l === 0 ? leafError : errorPerLevel * 2 ** l,
        sphere: sphereOf(r),
        triangles,
        vertices: Math.min(65535, triangles),
        bytes: offset,
        url: `nodes/${id}`,
        children,
        patches,
      });
    });
  }
  // saturate spheres bottom-up (a parent's sphere contains its children's)
  const byId = new Map(nodes.map((x) => [x.id, x]));
  for (let k = nodes.length - 1; k >= 0; --k) {
    const node = nodes[k];
    for (const c of node.children) {
      const s = byId.get(c).sphere;
      const d = Math.hypot(s[0] - node.sphere[0], s[1] - node.sphere[1], s[2] - node.sphere[2]) + s[3];
      node.sphere[3] = Math.max(node.sphere[3], d);
    }
  }
  nodes.sort((a, b) => a.id - b.id);
  return {
    version: 1,
    units: 'mm',
    bounds: [0, 0, 0, n, n, 0],
    attributes: [
      { name: 'position', dracoId: 0, type: 'int32', components: 3 },
      { name: 'normal', dracoId: 1, type: 'int8', components: 3 },
    ],
    nodes,
    leafCount: n * n,
  };
}
