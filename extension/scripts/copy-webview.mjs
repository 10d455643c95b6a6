// Copies the bundled results view (webview/dist, built by `npm run build`
// in webview/) into media/, which the .vsix ships and the results panel
// loads. Without a built webview the extension still builds; the panel then
// says the view is missing.
import { copyFileSync, existsSync, mkdirSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const root = join(dirname(fileURLToPath(import.meta.url)), "..");
const dist = join(root, "..", "webview", "dist");
mkdirSync(join(root, "media"), { recursive: true });
let copied = 0;
for (const f of ["results.js", "results.css"]) {
  if (existsSync(join(dist, f))) {
    copyFileSync(join(dist, f), join(root, "media", f));
    copied++;
  }
}
if (copied < 2) console.warn("copy-webview: webview/dist is not built (cd webview && npm ci && npm run build); the results panel will be empty");
