// Validate glTF files with the Khronos glTF-Validator (npm gltf-validator).
// Usage: node tools/gltf_validate.mjs FILE...   Prints one JSON object per file
// per line: {"file", "numErrors", "numWarnings", "numInfos", "numHints", "messages"}.
// External resources (.bin, images) are read relative to each file.
import { readFile } from "node:fs/promises";
import path from "node:path";
import validator from "gltf-validator";

let failed = false;
for (const file of process.argv.slice(2)) {
  const data = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(data, {
    uri: path.basename(file),
    maxIssues: 200,
    externalResourceFunction: async (uri) =>
      new Uint8Array(await readFile(path.join(path.dirname(file), decodeURIComponent(uri)))),
  });
  const { numErrors, numWarnings, numInfos, numHints, messages } = report.issues;
  if (numErrors || numWarnings) failed = true;
  console.log(JSON.stringify({ file, numErrors, numWarnings, numInfos, numHints, messages }));
}
process.exit(failed ? 1 : 0);
