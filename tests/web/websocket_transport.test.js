// The WebSocket chunk transport against a scripted socket that speaks the server's framing
// (server/src/websocket_session.h).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { WebSocketChunkTransport } from '../../web-client/src/core/WebSocketChunkTransport.js';

class ScriptedSocket {
  static last = null;
  constructor(url) {
    this.url = url;
    this.sent = [];
    ScriptedSocket.last = this;
    setImmediate(() => this.onopen?.());
  }
  send(text) {
    this.sent.push(JSON.parse(text));
  }
  close() {
    this.onclose?.();
  }
  // server side
  chunk(id, bytes, extra = {}) {
    const header = new TextEncoder().encode(JSON.stringify({ type: 'chunk', id, url: `/n/${id}`, bytes: bytes.length, ...extra }));
    const frame = new Uint8Array(4 + header.length + bytes.length);
    new DataView(frame.buffer).setUint32(0, header.length, true);
    frame.set(header, 4);
    frame.set(bytes, 4 + header.length);
    this.onmessage({ data: frame.buffer });
  }
}

async function connected() {
  const t = new WebSocketChunkTransport({ url: 'ws://127.0.0.1:1/api/ws', WebSocketImpl: ScriptedSocket });
  assert.equal(await t.connect(), true);
  return { t, socket: ScriptedSocket.last };
}

test('transportSendsPrioritisedRequestsAndReturnsTheChunkBytes', async () => {
  const { t, socket } = await connected();
  const a = t.fetchChunk('/api/models/1/versions/1/nodes/3', 12.5);
  const b = t.fetchChunk('/api/models/1/versions/1/nodes/0', Infinity);
  assert.deepEqual(socket.sent, [
    { type: 'request', id: 1, url: '/api/models/1/versions/1/nodes/3', priority: 12.5 },
    { type: 'request', id: 2, url: '/api/models/1/versions/1/nodes/0', priority: 1e30 },
  ]);
  socket.chunk(2, new Uint8Array([7, 8, 9]));
  socket.chunk(1, new Uint8Array([1]));
  assert.deepEqual([...new Uint8Array(await b)], [7, 8, 9]);
  assert.deepEqual([...new Uint8Array(await a)], [1]);
});

test('transportCancelsOnAbortAndIgnoresALateChunk', async () => {
  const { t, socket } = await connected();
  const controller = new AbortController();
  const p = t.fetchChunk('/n/5', 1, controller.signal);
  controller.abort();
  await assert.rejects(p, { name: 'AbortError' });
  assert.deepEqual(socket.sent.at(-1), { type: 'cancel', id: 1 });
  socket.chunk(1, new Uint8Array([1, 2])); // already on the wire: dropped
  assert.equal(t.received, 0);
});

test('transportRejectsServerErrorsShortChunksAndEverythingOnClose', async () => {
  const { t, socket } = await connected();
  const a = t.fetchChunk('/n/1', 1);
  const b = t.fetchChunk('/n/2', 1);
  const c = t.fetchChunk('/n/3', 1);
  socket.onmessage({ data: JSON.stringify({ type: 'error', id: 1, status: 404, message: 'node 1 not found' }) });
  await assert.rejects(a, { message: 'HTTP 404: node 1 not found' });
  socket.chunk(2, new Uint8Array([1, 2]), { bytes: 3 });
  await assert.rejects(b, { message: 'chunk /n/2: 2 bytes, header says 3' });
  socket.close();
  await assert.rejects(c, { message: 'chunk socket closed' });
  await assert.rejects(t.fetchChunk('/n/4', 1), { message: 'chunk socket closed' });
});

test('transportReportsAFailedConnection', async () => {
  class Refused {
    constructor() {
      setImmediate(() => this.onerror?.());
    }
  }
  const t = new WebSocketChunkTransport({ url: 'ws://127.0.0.1:1/api/ws', WebSocketImpl: Refused });
  assert.equal(await t.connect(), false);
});
