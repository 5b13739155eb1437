// Lints an OpenAPI document with Redocly's recommended rules; fails on any error. Prints the
// counts, and each warning (the ones that remain are explained in tests/contract/README.md).
import { execFileSync } from 'node:child_process';
import path from 'node:path';

const here = path.dirname(new URL(import.meta.url).pathname);
const document = process.argv[2];
if (!document) throw new Error('usage: node redocly_lint.js OPENAPI.yaml');
let out;
try {
  out = execFileSync(process.execPath, [path.join(here, 'node_modules/@redocly/cli/bin/cli.js'), 'lint', '--format=json', document],
    { encoding: 'utf8', stdio: ['ignore', 'pipe', 'pipe'] });
} catch (e) {
  // lint exits 1 when it finds errors; the JSON report is still on stdout
  out = e.stdout;
  if (!out) {
    // no report: the document did not parse
    console.error(`redocly lint ${document} failed:\n${e.stderr}`);
    process.exit(1);
  }
}
const report = JSON.parse(out.slice(out.indexOf('{')));
const problems = report.problems ?? [];
const errors = problems.filter((p) => p.severity === 'error');
const warnings = problems.filter((p) => p.severity === 'warn');
for (const p of problems) {
  const where = (p.location ?? []).map((l) => l.pointer).join(', ');
  console.log(`${p.severity} ${p.ruleId} at ${where}: ${p.message}`);
}
console.log(`redocly lint ${path.basename(document)}: ${errors.length} errors, ${warnings.length} warnings`);
if (errors.length) process.exit(1);
