// Serves the built results view on 127.0.0.1 for the headless Chromium
// tests (and for a look by hand: `node test/serve.mjs [payload.json]`).
// Each page load gets a fresh nonce; the CSP is sent as a header and as the
// page's meta tag, exactly as page.mjs writes it for VS Code.
import { createServer } from "node:http";
import { readFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";
import { csp, makeNonce, renderPage } from "../page.mjs";

const root = join(dirname(fileURLToPath(import.meta.url)), "..");

export function startServer({ embed } = {}) {
  const files = {
    "/results.js": ["dist/results.js", "text/javascript"],
    "/results.css": ["dist/results.css", "text/css"],
  };
  const server = createServer((req, res) => {
    const url = new URL(req.url ?? "/", "http://127.0.0.1");
    if (url.pathname === "/" || url.pathname === "/index.html") {
      const nonce = makeNonce();
      const fixture = url.searchParams.get("embed") ?? embed;
      const payloadJson = fixture ? readFileSync(fixture.includes("/") ? fixture : join(root, "test/fixtures", fixture), "utf8") : undefined;
      const html = renderPage({ nonce, cspSource: "'self'", scriptUri: "/results.js", styleUri: "/results.css", payloadJson });
      res.writeHead(200, {
        "content-type": "text/html; charset=utf-8",
        "content-security-policy": csp({ nonce, cspSource: "'self'" }),
        "cache-control": "no-store",
      });
      res.end(html);
      return;
    }
    if (url.pathname === "/favicon.ico") {
      res.writeHead(204).end();
      return;
    }
    const f = files[url.pathname];
    if (!f) {
      res.writeHead(404).end();
      return;
    }
    res.writeHead(200, { "content-type": f[1], "cache-control": "no-store" });
    res.end(readFileSync(join(root, f[0])));
  });
  return new Promise((resolve) => {
    server.listen(0, "127.0.0.1", () => {
      const { port } = server.address();
      resolve({ url: `http://127.0.0.1:${port}/`, close: () => new Promise((r) => server.close(r)) });
    });
  });
}

if (process.argv[1] === fileURLToPath(import.meta.url)) {
  const s = await startServer({ embed: process.argv[2] });
  console.log(`serving the results view at ${s.url}`);
}
