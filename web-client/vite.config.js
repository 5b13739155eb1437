// Three pages (DESIGN.md "HTTP API v1": GET /, /view/{id}, /upload), one bundle each, sharing
// chunks. Absolute asset URLs (base '/') so /view/{id} resolves them. The Draco worker is an
// ES-module worker; its wasm is emitted as an asset and fetched once by the pool.
import { defineConfig } from 'vite';
import { resolve } from 'node:path';

export default defineConfig({
  base: '/',
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    target: 'es2022',
    chunkSizeWarningLimit: 1200,
    rollupOptions: {
      input: {
        index: resolve(import.meta.dirname, 'index.html'),
        view: resolve(import.meta.dirname, 'view.html'),
        upload: resolve(import.meta.dirname, 'upload.html'),
      },
    },
  },
  worker: { format: 'es' },
  server: { proxy: { '/api': { target: 'http://127.0.0.1:8080', ws: true } } },
});
