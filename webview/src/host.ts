// The one channel between the view and whoever hosts it (webview/README.md,
// "Messages"). In VS Code that is `acquireVsCodeApi().postMessage`; in a
// plain page (the standalone app and the tests) outgoing messages are kept
// in `window.causaOutbox` and dispatched as a `causa-message` event.

export type Outgoing =
  | { type: "ready" }
  | { type: "rerun"; parameters: Record<string, number> }
  | { type: "exportCsv"; name: string; csv: string }
  | { type: "exportMat"; name: string; base64: string }
  | { type: "openScene" }
  | { type: "createScene"; source: string }
  | { type: "cancel" };

interface VsCodeApi {
  postMessage(msg: unknown): void;
}

declare global {
  interface Window {
    acquireVsCodeApi?: () => VsCodeApi;
    causaOutbox?: Outgoing[];
  }
}

let api: VsCodeApi | null | undefined;

function vscode(): VsCodeApi | null {
  if (api === undefined) api = typeof window.acquireVsCodeApi === "function" ? window.acquireVsCodeApi() : null;
  return api;
}

export function inVsCode(): boolean {
  return vscode() !== null;
}

export function post(msg: Outgoing): void {
  const v = vscode();
  if (v) {
    v.postMessage(msg);
    return;
  }
  (window.causaOutbox ??= []).push(msg);
  window.dispatchEvent(new CustomEvent("causa-message", { detail: msg }));
}

/** Offers `text` as a download (the standalone page; VS Code saves through the host). */
export function download(name: string, data: string | Uint8Array, mime: string): void {
  const url = URL.createObjectURL(new Blob([data as BlobPart], { type: mime }));
  const a = document.createElement("a");
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 1000);
}
