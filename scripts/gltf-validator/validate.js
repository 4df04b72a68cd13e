// Validates glTF and GLB files with the Khronos glTF validator; prints each file's
// errors and warnings, and exits 1 if any file has an error.
//
//   (cd scripts/gltf-validator && npm install) && node scripts/gltf-validator/validate.js FILE...
"use strict";
const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");

async function validate(file) {
  const asset = fs.readFileSync(file);
  const report = await validator.validateBytes(new Uint8Array(asset), {
    uri: path.basename(file),
    maxIssues: 100,
    externalResourceFunction: (uri) =>
      fs.promises.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))),
  });
  const issues = report.issues;
  for (const m of issues.messages) {
    const kind = ["error", "warning", "info", "hint"][m.severity];
    if (m.severity <= 1) console.log(`${file}: ${kind} ${m.code} at ${m.pointer || "-"}: ${m.message}`);
  }
  console.log(`${file}: ${issues.numErrors} errors, ${issues.numWarnings} warnings`);
  return issues.numErrors;
}

(async () => {
  let errors = 0;
  for (const file of process.argv.slice(2)) errors += await validate(file);
  process.exit(errors > 0 ? 1 : 0);
})().catch((e) => {
  console.error(String(e));
  process.exit(2);
});
