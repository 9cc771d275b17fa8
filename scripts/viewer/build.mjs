// Build knitcad/io/viewer_assets/three.bundle.js from the pinned packages in
// package.json: `npm ci && npm run build` in this folder. The bundle is
// committed, so neither users nor CI need npm.
import { build } from "esbuild";
import { copyFileSync, readFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const assets = join(here, "..", "..", "knitcad", "io", "viewer_assets");
const three = JSON.parse(readFileSync(join(here, "node_modules", "three", "package.json"), "utf8"));

await build({
  entryPoints: [join(here, "entry.js")],
  outfile: join(assets, "three.bundle.js"),
  bundle: true,
  format: "iife",
  globalName: "KNITCAD_THREE",
  minify: true,
  target: ["es2020"],
  legalComments: "none",
  banner: { js: `/* three.js ${three.version} (MIT licence: three.LICENSE), bundled by scripts/viewer/build.mjs */` },
});
copyFileSync(join(here, "node_modules", "three", "LICENSE"), join(assets, "three.LICENSE"));
console.log(`three.js ${three.version} -> ${join(assets, "three.bundle.js")}`);
