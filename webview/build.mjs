// Bundles the results view offline: dist/results.js (an IIFE with uPlot and
// Three.js inside, no CDN) and dist/results.css. The scene worker prelude is
// bundled first and embedded as a string.
import * as esbuild from "esbuild";
import { mkdirSync } from "node:fs";

const minify = !process.argv.includes("--dev");
mkdirSync("dist", { recursive: true });
const worker = await esbuild.build({
  entryPoints: ["src/sceneWorker.ts"],
  bundle: true,
  write: false,
  format: "iife",
  target: "es2022",
  minify,
});
const workerText = worker.outputFiles[0].text;
const result = await esbuild.build({
  entryPoints: { results: "src/main.ts" },
  bundle: true,
  outdir: "dist",
  format: "iife",
  target: "es2022",
  minify,
  sourcemap: false,
  legalComments: "linked",
  define: { __SCENE_WORKER__: JSON.stringify(workerText) },
  metafile: true,
  logLevel: "warning",
});
const sizes = Object.entries(result.metafile.outputs)
  .map(([f, o]) => `${f} ${(o.bytes / 1024).toFixed(0)} KiB`)
  .join(", ");
console.log(`built ${sizes}`);
