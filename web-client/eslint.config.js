// ESLint flat config for the web client and its JavaScript tests. Run from the repository root
// by deploy/lint.sh (ctest test `lint`): `npx --prefix web-client eslint -c web-client/eslint.config.js`.
// Every pattern is relative to the repository root (an absolute base path, whatever the
// directory eslint runs in), so that one config covers web-client/, tests/web, tests/e2e and
// tests/contract.
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import js from '@eslint/js';
import globals from 'globals';

const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');

export default [
  {
    basePath: root,
    ignores: ['web-client/dist/**', '**/node_modules/**', 'build*/**'],
  },
  {
    basePath: root,
    files: ['web-client/src/**/*.js', 'web-client/*.js', 'tests/web/**/*.js', 'tests/e2e/**/*.js', 'tests/integration/*.js', 'tests/contract/*.js',
      'tests/export/*.js'],
    ...js.configs.recommended,
    languageOptions: {
      ecmaVersion: 2024,
      sourceType: 'module',
    },
    linterOptions: { reportUnusedDisableDirectives: 'error' },
    rules: {
      ...js.configs.recommended.rules,
      // What the code already does everywhere, kept so.
      'eqeqeq': ['error', 'always', { null: 'ignore' }],
      'no-var': 'error',
      'prefer-const': ['error', { destructuring: 'all' }],
      'no-unused-vars': ['error', { args: 'after-used', argsIgnorePattern: '^_', caughtErrors: 'none' }],
      'no-shadow': 'off',
      'no-throw-literal': 'error',
      'no-implicit-coercion': ['error', { boolean: false }],
      'no-self-compare': 'error',
      'no-unreachable-loop': 'error',
      'no-constructor-return': 'error',
      'no-duplicate-imports': 'error',
      'no-use-before-define': ['error', { functions: false, classes: true, variables: true }],
    },
  },
  {
    // The viewer, the upload page and their workers run in the browser; core/ also runs under
    // Node in tests/web, but uses only what both have.
    basePath: root,
    files: ['web-client/src/**/*.js'],
    languageOptions: { globals: { ...globals.browser } },
  },
  {
    basePath: root,
    files: ['web-client/src/workers/**/*.js'],
    languageOptions: { globals: { ...globals.worker } },
  },
  {
    basePath: root,
    files: ['web-client/vite.config.js', 'web-client/eslint.config.js', 'tests/web/**/*.js', 'tests/contract/*.js'],
    languageOptions: { globals: { ...globals.node } },
  },
  {
    // End-to-end tests run under Node and pass functions to page.evaluate(), which run in Chromium.
    basePath: root,
    files: ['tests/e2e/**/*.js', 'tests/integration/*.js', 'tests/export/*.js'],
    languageOptions: { globals: { ...globals.node, ...globals.browser } },
  },
];
