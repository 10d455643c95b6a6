// Unit tests that run under plain node (no VS Code): the manifest is
// consistent, the TextMate grammar tokenizes Modelica as expected, and the
// server binary is found where the settings say.
import { test } from "node:test";
import assert from "node:assert/strict";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { createRequire } from "node:module";
import { fileURLToPath } from "node:url";

const require = createRequire(import.meta.url);
const root = path.resolve(path.dirname(fileURLToPath(import.meta.url)), "..");
const pkg = JSON.parse(fs.readFileSync(path.join(root, "package.json"), "utf8"));
const grammarPath = path.join(root, pkg.contributes.grammars[0].path);
const grammarJson = JSON.parse(fs.readFileSync(grammarPath, "utf8"));

test("package.json is consistent", () => {
  assert.equal(pkg.engines.vscode, "^1.91.0");
  assert.equal(pkg.devDependencies["@types/vscode"], "1.91.0");
  const language = pkg.contributes.languages[0];
  assert.equal(language.id, "modelica");
  assert.deepEqual(language.extensions, [".mo"]);
  assert.ok(fs.existsSync(path.join(root, language.configuration)));
  assert.equal(pkg.contributes.grammars[0].language, "modelica");
  assert.equal(pkg.contributes.grammars[0].scopeName, grammarJson.scopeName);
  const props = Object.keys(pkg.contributes.configuration.properties).sort();
  assert.deepEqual(props, ["causa.libraries", "causa.serverPath", "causa.trace.server"]);
  assert.ok(fs.existsSync(path.join(root, pkg.main)), "the bundle is built");
  const config = JSON.parse(fs.readFileSync(path.join(root, language.configuration), "utf8"));
  assert.equal(config.comments.lineComment, "//");
  assert.deepEqual(config.comments.blockComment, ["/*", "*/"]);
  // Every regular expression in the configuration compiles.
  new RegExp(config.indentationRules.increaseIndentPattern);
  new RegExp(config.indentationRules.decreaseIndentPattern);
  new RegExp(config.wordPattern);
});

async function loadGrammar() {
  const oniguruma = require("vscode-oniguruma");
  const textmate = require("vscode-textmate");
  const wasm = fs.readFileSync(require.resolve("vscode-oniguruma/release/onig.wasm")).buffer;
  await oniguruma.loadWASM(wasm);
  const registry = new textmate.Registry({
    onigLib: Promise.resolve({
      createOnigScanner: (patterns) => new oniguruma.OnigScanner(patterns),
      createOnigString: (s) => new oniguruma.OnigString(s),
    }),
    loadGrammar: async (scopeName) =>
      scopeName === grammarJson.scopeName
        ? textmate.parseRawGrammar(fs.readFileSync(grammarPath, "utf8"), grammarPath)
        : null,
  });
  return { grammar: await registry.loadGrammar(grammarJson.scopeName), textmate };
}

/** [text, innermost scope] pairs of each line, blank tokens dropped. */
function tokenize(grammar, textmate, lines) {
  let state = textmate.INITIAL;
  const out = [];
  for (const line of lines) {
    const result = grammar.tokenizeLine(line, state);
    for (const token of result.tokens) {
      const text = line.slice(token.startIndex, token.endIndex);
      if (text.trim() !== "") out.push([text, token.scopes[token.scopes.length - 1]]);
    }
    state = result.ruleStack;
  }
  return out;
}

test("the TextMate grammar tokenizes Modelica", async () => {
  const { grammar, textmate } = await loadGrammar();
  const tokens = tokenize(grammar, textmate, [
    'partial model Motor "A motor" // comment',
    "  parameter Real k(unit = \"N.m/A\") = 1.5e-2;",
    "  /* block",
    "     comment */ Real w;",
    "equation",
    "  der(w) = k * sin(time);",
    "end Motor;",
  ]);
  const scopeOf = (text) => tokens.find(([t]) => t === text)?.[1];
  assert.equal(scopeOf("partial"), "storage.modifier.modelica");
  assert.equal(scopeOf("model"), "storage.type.class.modelica");
  assert.equal(scopeOf("Motor"), "entity.name.type.class.modelica");
  assert.equal(scopeOf("A motor"), "string.quoted.double.modelica");
  assert.equal(scopeOf(" comment"), "comment.line.double-slash.modelica");
  assert.equal(scopeOf("parameter"), "storage.modifier.modelica");
  assert.equal(scopeOf("Real"), "support.type.primitive.modelica");
  assert.equal(scopeOf("1.5e-2"), "constant.numeric.modelica");
  assert.equal(scopeOf("     comment "), "comment.block.modelica");
  assert.equal(scopeOf("w"), "variable.other.modelica");
  assert.equal(scopeOf("equation"), "keyword.other.section.modelica");
  assert.equal(scopeOf("der"), "support.function.builtin.modelica");
  assert.equal(scopeOf("time"), "variable.language.time.modelica");
  assert.equal(scopeOf("end"), "keyword.control.end.modelica");
});

test("the server binary is found from the setting, bin/ or PATH", () => {
  const { findServer } = require(path.join(root, "out", "serverPath.cjs"));
  const dir = fs.mkdtempSync(path.join(os.tmpdir(), "causa-ext-"));
  assert.equal(findServer("/opt/causa", dir, ""), "/opt/causa");
  assert.equal(findServer("", dir, ""), undefined);
  const onPath = path.join(dir, "path");
  fs.mkdirSync(onPath);
  fs.writeFileSync(path.join(onPath, "causa"), "#!/bin/sh\n", { mode: 0o755 });
  assert.equal(findServer(undefined, dir, onPath), path.join(onPath, "causa"));
  fs.mkdirSync(path.join(dir, "bin"));
  fs.writeFileSync(path.join(dir, "bin", "causa"), "#!/bin/sh\n", { mode: 0o755 });
  assert.equal(findServer("", dir, onPath), path.join(dir, "bin", "causa"));
});
