// The results panel and the simulation commands under plain node with a
// stand-in `vscode` module: in Restricted Mode nothing is spawned, requested
// or run (0 process spawns, 0 requests, no scene script sent); trusted, the
// panel's page has the webview's CSP (default-src 'none', the nonce on the
// one script), results wait for the view's `ready`, `rerun` re-simulates
// with the parameters, the scene template is saved beside the model, and the
// HTML export runs `causa simulate FILE --html OUT` once.
import { beforeEach, test } from "node:test";
import assert from "node:assert/strict";
import os from "node:os";
import path from "node:path";
import { createRequire } from "node:module";
import { fileURLToPath } from "node:url";

const require = createRequire(import.meta.url);
const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..");

// --- process spawns are counted, never made ---------------------------------
const cp = require("node:child_process");
const spawns = [];
for (const fn of ["spawn", "spawnSync", "exec", "execSync", "execFile", "execFileSync", "fork"]) {
  cp[fn] = (...args) => {
    spawns.push([fn, args[0], args[1]]);
    const callback = args.find((a) => typeof a === "function");
    if (callback) setImmediate(() => callback(null, "", ""));
    return { on() {}, stdout: null, stderr: null };
  };
}

// --- a stand-in for the vscode API -------------------------------------------
const Uri = {
  file: (p) => ({ fsPath: p, scheme: "file", toString: () => `file://${p}` }),
  parse: (s) => Uri.file(s.replace(/^file:\/\//, "")),
  joinPath: (u, ...parts) => Uri.file(path.join(u.fsPath, ...parts)),
};
const model = path.join(os.tmpdir(), "causa-ext-test", "BouncingBall.mo");
const doc = { uri: Uri.file(model), languageId: "modelica", isDirty: false, getText: () => "" };
const world = {};
function reset(trusted) {
  Object.assign(world, {
    trusted,
    commands: {},
    warnings: [],
    errors: [],
    panels: [],
    files: new Map(),
    writes: [],
    bytes: new Map(),
    requests: [],
  });
}
class CancellationTokenSource {
  constructor() {
    const listeners = [];
    this.listeners = listeners;
    this.token = { isCancellationRequested: false, onCancellationRequested: (f) => (listeners.push(f), { dispose() {} }) };
  }
  cancel() {
    if (this.token.isCancellationRequested) return;
    this.token.isCancellationRequested = true;
    for (const f of this.listeners) f();
  }
  dispose() {}
}
const vscode = {
  Uri,
  CancellationTokenSource,
  ViewColumn: { Beside: -2 },
  ProgressLocation: { Notification: 15 },
  env: { openExternal: async () => true },
  commands: { registerCommand: (id, f) => ((world.commands[id] = f), { dispose() {} }) },
  workspace: {
    get isTrusted() {
      return world.trusted;
    },
    textDocuments: [doc],
    getConfiguration: () => ({ get: (k) => (k === "serverPath" ? process.execPath : k === "libraries" ? ["/lib/msl"] : undefined) }),
    openTextDocument: async () => doc,
    onDidSaveTextDocument: () => ({ dispose() {} }),
    fs: {
      readFile: async (u) => {
        if (!world.files.has(u.fsPath)) throw new Error("ENOENT");
        return new TextEncoder().encode(world.files.get(u.fsPath));
      },
      writeFile: async (u, bytes) => {
        world.writes.push(u.fsPath);
        world.bytes.set(u.fsPath, Buffer.from(bytes));
        world.files.set(u.fsPath, new TextDecoder().decode(bytes));
      },
      stat: async (u) => {
        if (!world.files.has(u.fsPath)) throw new Error("ENOENT");
        return {};
      },
    },
  },
  window: {
    activeTextEditor: { document: doc },
    showWarningMessage: async (m) => void world.warnings.push(m),
    showErrorMessage: async (m) => void world.errors.push(m),
    showInformationMessage: async () => undefined,
    showSaveDialog: async () => Uri.file("/tmp/out/report.html"),
    showTextDocument: async () => undefined,
    withProgress: async (_o, f) => f({ report() {} }, { isCancellationRequested: false, onCancellationRequested() {} }),
    createWebviewPanel: (viewType, title, column, options) => {
      const listeners = [];
      const panel = {
        viewType,
        title,
        options,
        posted: [],
        webview: {
          cspSource: "https://file+.vscode-resource.vscode-cdn.net",
          html: "",
          asWebviewUri: (u) => ({ toString: () => `https://file+.vscode-resource.vscode-cdn.net${u.fsPath}` }),
          onDidReceiveMessage: (cb) => (listeners.push(cb), { dispose() {} }),
          postMessage: async (m) => (panel.posted.push(m), true),
        },
        send: async (m) => {
          for (const cb of listeners) await cb(m);
        },
        reveal() {},
        onDidDispose: () => ({ dispose() {} }),
      };
      world.panels.push(panel);
      return panel;
    },
  },
};
const Module = require("node:module");
const load = Module._load;
Module._load = function (request, ...rest) {
  return request === "vscode" ? vscode : load.call(this, request, ...rest);
};
const results = require(path.join(root, "out", "resultsPanel.cjs"));

const payload = { schema: "causa-result/1", model: "BouncingBall", time: [0], signals: {}, variables: [], parameters: [] };
const client = {
  sendRequest: async (method, params, token) => {
    world.requests.push([method, params]);
    world.tokens = [...(world.tokens ?? []), token];
    return { model: "BouncingBall", ok: true, rerun: Object.keys(params.parameters).length > 0, payload, report: {} };
  },
};
const context = () => ({ subscriptions: [], extensionUri: Uri.file(root), extensionPath: root });

beforeEach(() => {
  spawns.length = 0;
  results.ResultsPanel.panels.clear();
});

test("Restricted Mode: no process, no request, no panel, no scene script", async () => {
  reset(false);
  results.registerResults(context(), () => client);
  await world.commands["modelica.simulate"]();
  await world.commands["modelica.exportHtmlReport"]();
  assert.equal(spawns.length, 0, `spawned: ${JSON.stringify(spawns)}`);
  assert.equal(world.requests.length, 0);
  assert.equal(world.panels.length, 0);
  assert.deepEqual(world.warnings, [results.RESTRICTED, results.RESTRICTED]);

  // A panel opened while trusted gets no scene script once trust is gone.
  world.trusted = true;
  await world.commands["modelica.simulate"]();
  const panel = world.panels[0];
  await panel.send({ type: "ready" });
  world.trusted = false;
  world.files.set(path.join(path.dirname(model), "BouncingBall.scene.js"), "scene.box('x');");
  await panel.send({ type: "openScene" });
  await panel.send({ type: "createScene", source: "scene.box('y');" });
  await panel.send({ type: "rerun", parameters: { e: 0.5 } });
  const scenes = panel.posted.filter((m) => m.type === "scene");
  assert.equal(scenes.length, 2);
  for (const m of scenes) assert.equal(m.blocked, true);
  assert.ok(scenes.every((m) => m.source === undefined), "no script text reaches the view");
  assert.deepEqual(world.writes, []);
  assert.equal(world.requests.length, 1, "only the trusted simulation was requested");
  assert.equal(spawns.length, 0);
});

test("the panel's page: strict CSP with a nonce, the bundle from media/", async () => {
  reset(true);
  results.registerResults(context(), () => client);
  await world.commands["modelica.simulate"]();
  const panel = world.panels[0];
  assert.equal(panel.viewType, "causa.results");
  assert.equal(panel.options.enableScripts, true);
  assert.deepEqual(panel.options.localResourceRoots.map((u) => u.fsPath), [path.join(root, "media")]);
  const html = panel.webview.html;
  const policy = /http-equiv="Content-Security-Policy" content="([^"]+)"/.exec(html)[1];
  const nonce = /'nonce-([A-Za-z0-9+/=]{32})'/.exec(policy)[1];
  // The same policy as the webview's own page (webview/page.mjs).
  const { csp } = await import(path.join(root, "..", "webview", "page.mjs"));
  assert.equal(policy, csp({ nonce, cspSource: panel.webview.cspSource }));
  assert.ok(policy.startsWith("default-src 'none'; "));
  const scripts = [...html.matchAll(/<script([^>]*)>/g)].map((m) => m[1]);
  assert.deepEqual(scripts, [
    ` nonce="${nonce}" src="https://file+.vscode-resource.vscode-cdn.net${path.join(root, "media", "results.js")}"`,
  ]);
  // A second panel gets another nonce.
  results.ResultsPanel.panels.clear();
  await world.commands["modelica.simulate"]();
  assert.notEqual(world.panels[1].webview.html.match(/nonce-([^']+)/)[1], nonce);
});

test("trusted: results after ready, rerun with parameters, the scene template beside the model, the HTML export", async () => {
  reset(true);
  results.registerResults(context(), () => client);
  await world.commands["modelica.simulate"]();
  const panel = world.panels[0];
  assert.deepEqual(world.requests[0], ["modelica/simulate", { textDocument: { uri: `file://${model}` }, model: undefined, parameters: {} }]);
  assert.deepEqual(panel.posted, [], "nothing is posted before the view is ready");
  await panel.send({ type: "ready" });
  assert.deepEqual(panel.posted, [
    { type: "running", running: true },
    { type: "running", running: false },
    { type: "result", payload },
  ]);

  await panel.send({ type: "rerun", parameters: { e: 0.5, bad: "x" } });
  assert.deepEqual(world.requests[1][1].parameters, { e: 0.5 });
  assert.equal(world.requests[1][1].model, "BouncingBall");

  // The view's "Cancel run" cancels the request in flight (its token).
  let release;
  const slow = new Promise((resolve) => (release = resolve));
  const sendRequest = client.sendRequest;
  let seen;
  client.sendRequest = async (method, params, token) => {
    world.requests.push([method, params]);
    seen = token;
    await slow;
    throw new Error("cancelled");
  };
  const running = panel.send({ type: "rerun", parameters: { e: 0.7 } });
  await new Promise((r) => setImmediate(r));
  assert.deepEqual(panel.posted.at(-1), { type: "running", running: true });
  assert.equal(seen.isCancellationRequested, false);
  await panel.send({ type: "cancel" });
  assert.equal(seen.isCancellationRequested, true, "the request's token is cancelled");
  release();
  await running;
  client.sendRequest = sendRequest;
  assert.deepEqual(panel.posted.at(-1), { type: "running", running: false });
  assert.deepEqual(world.errors, [], "a cancelled run is not reported as an error");

  // MAT export: the view's bytes are written as they are.
  const mat = Buffer.from([0, 1, 2, 250, 255]);
  await panel.send({ type: "exportMat", name: "BouncingBall.mat", base64: mat.toString("base64") });
  assert.deepEqual(world.bytes.get("/tmp/out/report.html"), mat);

  await panel.send({ type: "openScene" });
  assert.deepEqual(panel.posted.at(-1), { type: "scene", source: null });
  await panel.send({ type: "createScene", source: "scene.box('h');" });
  const scene = path.join(path.dirname(model), "BouncingBall.scene.js");
  assert.deepEqual(world.writes, ["/tmp/out/report.html", scene]);
  assert.deepEqual(panel.posted.at(-1), { type: "scene", source: "scene.box('h');", name: "BouncingBall.scene.js" });
  // An existing script is never overwritten by the template.
  await panel.send({ type: "createScene", source: "other" });
  assert.deepEqual(world.writes, ["/tmp/out/report.html", scene]);
  assert.equal(spawns.length, 0, "simulation goes through the server, not a process");

  // The server's "Simulate" code lens passes the document URI and the model.
  await world.commands["modelica.simulate"](`file://${model}`, "BouncingBall");
  assert.deepEqual(world.requests.at(-1)[1], { textDocument: { uri: `file://${model}` }, model: "BouncingBall", parameters: {} });
  assert.equal(world.panels.length, 2, "one panel per document and model");

  await world.commands["modelica.exportHtmlReport"]();
  assert.equal(spawns.length, 1);
  assert.deepEqual(spawns[0], [
    "execFile",
    process.execPath,
    ["simulate", model, "--html", "/tmp/out/report.html", "-o", os.devNull, "--lib", "/lib/msl"],
  ]);
});
