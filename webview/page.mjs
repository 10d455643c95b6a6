// The one HTML page of the results view, shared by the VS Code panel
// (extension/src/resultsPanel.ts) and the standalone test server, so both
// carry the same Content-Security-Policy: nothing is allowed by default,
// scripts only with this page's nonce, styles and the bundle only from
// `cspSource`, workers only from blob: URLs (the scene script sandbox).

/** A fresh nonce: 32 random base64 characters. */
export function makeNonce() {
  const bytes = new Uint8Array(24);
  globalThis.crypto.getRandomValues(bytes);
  let s = "";
  for (const b of bytes) s += String.fromCharCode(b);
  return btoa(s);
}

function attr(s) {
  return String(s).replace(/&/g, "&amp;").replace(/"/g, "&quot;").replace(/</g, "&lt;").replace(/>/g, "&gt;");
}

/** The Content-Security-Policy of the page. */
export function csp({ nonce, cspSource }) {
  return [
    "default-src 'none'",
    `script-src 'nonce-${nonce}'`,
    `style-src ${cspSource}`,
    `img-src ${cspSource} data: blob:`,
    `font-src ${cspSource}`,
    "worker-src blob:",
  ].join("; ");
}

/**
 * The page. `scriptUri` and `styleUri` point at dist/results.js and
 * dist/results.css; `payloadJson` (optional) embeds a result as a JSON
 * data block, with `<` escaped so no text in it can close the element.
 */
export function renderPage({ nonce, cspSource, scriptUri, styleUri, title = "Causa results", payloadJson }) {
  const data =
    payloadJson === undefined
      ? ""
      : `<script type="application/json" id="causa-payload">${payloadJson.replace(/</g, "\\u003c").replace(/\u2028/g, "\\u2028").replace(/\u2029/g, "\\u2029")}</script>\n`;
  return `<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta http-equiv="Content-Security-Policy" content="${attr(csp({ nonce, cspSource }))}">
<meta name="viewport" content="width=device-width, initial-scale=1">
<link rel="stylesheet" href="${attr(styleUri)}">
<title>${attr(title)}</title>
</head>
<body>
<div id="app"><p class="loading">Waiting for a result…</p></div>
${data}<script nonce="${attr(nonce)}" src="${attr(scriptUri)}"></script>
</body>
</html>
`;
}
