// Where a node's chunk is read from (DESIGN.md "Beyond one machine"): its own URL (`nodes/<id>`,
// answered by patina-server for either format), or, for a patina-model/2 index, bytes
// offset..offset+bytes-1 of the version's chunk pack as one Range request — the only way a static
// server (nginx, a CDN) can answer, since there the pack is a plain file next to index.json.
// Responses are checked, not trusted: a 206 must carry exactly the asked range, a 200 (a server
// that ignores Range) must hold the whole pack, and the bytes must be the node's size.

export class ChunkSource {
  /**
   * `index`: a PatchIndex. `mode`: 'pack' reads a patina-model/2 index's nodes from its pack (node
   * URLs for a /1 index), 'node' always reads node URLs. `fetchImpl`: fetch, or a test's stand-in.
   */
  constructor(index, { mode = 'pack', fetchImpl = (...args) => globalThis.fetch(...args) } = {}) {
    if (mode !== 'pack' && mode !== 'node') throw new Error(`chunk source mode "${mode}" is neither "pack" nor "node"`);
    this.index = index;
    this.mode = mode;
    this.fetchImpl = fetchImpl;
  }

  /** Whether chunks come from the pack (a /2 index in 'pack' mode). */
  get usesPack() {
    return this.mode === 'pack' && this.index.packUrl !== null;
  }

  /** The request that reads `node`: {url, range: [first, last] | null} (last inclusive). */
  request(node) {
    if (!this.usesPack || node.bytes === 0) return { url: node.url, range: null };
    return { url: this.index.packUrl, range: [node.offset, node.offset + node.bytes - 1] };
  }

  /** Reads `node`'s chunk: an ArrayBuffer of exactly node.bytes bytes; throws Error naming the URL. */
  async fetch(node, { signal, headers = {} } = {}) {
    const { url, range } = this.request(node);
    const init = { signal, headers: range ? { ...headers, Range: `bytes=${range[0]}-${range[1]}` } : headers };
    const response = await this.fetchImpl(url, init);
    const label = range ? `${url} (node ${node.id}, bytes ${range[0]}-${range[1]})` : url;
    if (!response.ok) throw new Error(`${label}: HTTP ${response.status}`);
    let buffer = await response.arrayBuffer();
    if (range && response.status === 206) {
      const contentRange = response.headers.get('Content-Range') ?? '';
      const m = /^bytes (\d+)-(\d+)\/(\d+|\*)$/.exec(contentRange);
      if (!m || Number(m[1]) !== range[0] || Number(m[2]) !== range[1]) {
        throw new Error(`${label}: answered Content-Range "${contentRange}"`);
      }
    } else if (range) {
      // The server ignored Range and sent the whole pack: take the node's bytes from it.
      if (buffer.byteLength <= range[1]) throw new Error(`${label}: the pack has only ${buffer.byteLength} bytes`);
      buffer = buffer.slice(range[0], range[1] + 1);
    }
    if (buffer.byteLength !== node.bytes) throw new Error(`${label}: ${buffer.byteLength} bytes, the index says ${node.bytes}`);
    return buffer;
  }
}
