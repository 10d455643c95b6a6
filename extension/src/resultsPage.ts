// The results webview's page, as webview/page.mjs writes it for the test
// server (test/results.test.mjs checks that both give the same policy):
// nothing by default, scripts only with this page's nonce, the bundle and
// styles only from the extension, workers only from blob: URLs (the scene
// script sandbox).
import { randomBytes } from "node:crypto";

export function makeNonce(): string {
  return randomBytes(24).toString("base64");
}

export function csp(nonce: string, cspSource: string): string {
  return [
    "default-src 'none'",
    `script-src 'nonce-${nonce}'`,
    `style-src ${cspSource}`,
    `img-src ${cspSource} data: blob:`,
    `font-src ${cspSource}`,
    "worker-src blob:",
  ].join("; ");
}

function attr(s: string): string {
  return s.replace(/&/g, "&amp;").replace(/"/g, "&quot;").replace(/</g, "&lt;").replace(/>/g, "&gt;");
}

export function renderPage(opts: { nonce: string; cspSource: string; scriptUri: string; styleUri: string; title: string }): string {
  return `<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="${attr(csp(opts.nonce, opts.cspSource))}">
<meta name="viewport" content="width=device-width, initial-scale=1">
<link rel="stylesheet" href="${attr(opts.styleUri)}">
<title>${attr(opts.title)}</title>
</head>
<body>
<div id="app"><p class="loading">Simulating…</p></div>
<script nonce="${attr(opts.nonce)}" src="${attr(opts.scriptUri)}"></script>
</body>
</html>
`;
}
