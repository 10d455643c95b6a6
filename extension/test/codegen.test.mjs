// "Modelica: Generate code…" under plain node with a stand-in `vscode`:
// the target list comes from the server, Restricted Mode offers no target
// that compiles native code, the files are written under
// generated/<Model>/<target>/ of the workspace folder, an archive is
// written as bytes, and unsafe file names are skipped.
import { test } from "node:test";
import assert from "node:assert/strict";
import path from "node:path";
import { createRequire } from "node:module";
import { fileURLToPath } from "node:url";

const require = createRequire(import.meta.url);
const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..");

const Uri = {
  file: (p) => ({ fsPath: p, scheme: "file", toString: () => `file://${p}` }),
  parse: (s) => Uri.file(s.replace(/^file:\/\//, "")),
};
const world = { trusted: true, picks: [], writes: new Map(), dirs: [], requests: [], warnings: [], infos: [] };
const vscode = {
  Uri,
  ProgressLocation: { Notification: 15 },
  commands: { registerCommand: (id, f) => ((world[id] = f), { dispose() {} }) },
  workspace: {
    get isTrusted() {
      return world.trusted;
    },
    getWorkspaceFolder: () => ({ uri: Uri.file("/ws") }),
    fs: {
      createDirectory: async (u) => void world.dirs.push(u.fsPath),
      writeFile: async (u, bytes) => void world.writes.set(u.fsPath, Buffer.from(bytes)),
    },
  },
  window: {
    activeTextEditor: { document: { uri: Uri.file("/ws/models/Ball.mo") } },
    showQuickPick: async (items) => {
      world.picks.push(items.map((i) => i.label));
      return items.find((i) => i.label === world.choose);
    },
    withProgress: async (_o, f) => f({ report() {} }, { isCancellationRequested: false, onCancellationRequested() {} }),
    showInformationMessage: async (m) => (world.infos.push(m), undefined),
    showWarningMessage: async (m) => void world.warnings.push(m),
    showErrorMessage: async (m) => void world.warnings.push(m),
    showTextDocument: async () => undefined,
  },
};
const Module = require("node:module");
const load = Module._load;
Module._load = function (request, ...rest) {
  return request === "vscode" ? vscode : load.call(this, request, ...rest);
};
const codegen = require(path.join(root, "out", "codegen.cjs"));

const targets = [
  { name: "sympy", description: "SymPy", binary: false },
  { name: "fmi2", description: "FMU 2.0", binary: true },
];
const client = {
  sendRequest: async (method, params) => {
    world.requests.push([method, params]);
    if (method === "modelica/codegenTargets") return targets;
    if (params.target === "sympy") {
      return {
        model: "Pkg.Ball",
        target: "sympy",
        ok: true,
        files: [
          { name: "ball.py", text: "x = 1\n" },
          { name: "sub/util.py", text: "y = 2\n" },
          { name: "../escape.py", text: "no" },
        ],
        archive: null,
        diagnostics: [],
      };
    }
    return { model: "Pkg.Ball", target: "fmi2", ok: true, files: [], archive: { name: "Ball.fmu", base64: Buffer.from([80, 75, 3, 4]).toString("base64") }, diagnostics: [] };
  },
};

test("file names are kept inside the output folder", () => {
  assert.equal(codegen.safeRelative("a/b.c"), "a/b.c");
  assert.equal(codegen.safeRelative("./a"), "a");
  for (const bad of ["../x", "/etc/passwd", "a/../../x", "..", "C:\\x", "."]) assert.equal(codegen.safeRelative(bad), undefined, bad);
  assert.deepEqual(codegen.offeredTargets(targets, false).map((t) => t.name), ["sympy"]);
  assert.deepEqual(codegen.offeredTargets(targets, true).map((t) => t.name), ["sympy", "fmi2"]);
});

test("trusted: a text target is written under generated/<Model>/<target>/, an FMU as bytes", async () => {
  codegen.registerCodegen({ subscriptions: [] }, () => client);
  world.choose = "sympy";
  await world["modelica.codegen"]();
  assert.deepEqual(world.picks.at(-1), ["sympy", "fmi2"]);
  assert.deepEqual(world.requests.at(-1), [
    "modelica/codegen",
    { textDocument: { uri: "file:///ws/models/Ball.mo" }, model: undefined, target: "sympy" },
  ]);
  assert.equal(world.writes.get("/ws/generated/Ball/sympy/ball.py").toString(), "x = 1\n");
  assert.equal(world.writes.get("/ws/generated/Ball/sympy/sub/util.py").toString(), "y = 2\n");
  assert.ok(![...world.writes.keys()].some((p) => p.includes("escape")), "../ names are skipped");
  assert.equal(world.warnings.length, 1);

  world.choose = "fmi2";
  await world["modelica.codegen"]("file:///ws/models/Ball.mo", "Pkg.Ball");
  assert.deepEqual(world.writes.get("/ws/generated/Ball/fmi2/Ball.fmu"), Buffer.from([80, 75, 3, 4]));
  assert.equal(world.requests.at(-1)[1].model, "Pkg.Ball");
});

test("Restricted Mode: native-code targets are not offered", async () => {
  world.trusted = false;
  world.choose = "fmi2";
  const before = world.requests.length;
  await world["modelica.codegen"]();
  assert.deepEqual(world.picks.at(-1), ["sympy"]);
  // Nothing was picked that is offered: no codegen request.
  assert.deepEqual(world.requests.slice(before).map((r) => r[0]), ["modelica/codegenTargets"]);
  assert.equal(world.infos.at(-1), codegen.RESTRICTED_CODEGEN);
});
