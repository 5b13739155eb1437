// Validates an OpenAPI document with @apidevtools/swagger-parser (the OpenAPI 3.0 JSON schema,
// then every $ref resolved); fails on the first problem it reports.
import { createRequire } from 'node:module';
import path from 'node:path';

const here = path.dirname(new URL(import.meta.url).pathname);
const require = createRequire(path.join(here, 'package.json'));
const SwaggerParser = require('@apidevtools/swagger-parser');

const document = process.argv[2];
if (!document) throw new Error('usage: node swagger_parser_validate.js OPENAPI.yaml');
try {
  const api = await SwaggerParser.validate(document);
  const operations = Object.values(api.paths).reduce((n, item) => n + Object.keys(item).filter((k) => k !== 'parameters').length, 0);
  console.log(`swagger-parser ${path.basename(document)}: valid OpenAPI ${api.openapi}, ${Object.keys(api.paths).length} paths, ${operations} operations`);
} catch (e) {
  console.error(`swagger-parser ${document}: ${e.message}`);
  process.exit(1);
}
