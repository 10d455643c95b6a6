// Model text never executes in the results view: a corpus of markup and
// script in every text the payload carries (model name, variable names,
// units, descriptions, parameter names) is loaded both as a `result`
// message and as the embedded JSON data block, every view is exercised
// (tree, search, panes, X/Y, read-out, parameters, CSV, the scene template),
// and the page must show no dialog, set no marker, raise no CSP violation
// and contain no element or attribute the corpus tried to inject.
import { after, before, describe, it } from "node:test";
import assert from "node:assert/strict";
import { mkdtempSync, readFileSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";
import { haveChromium, launch, openPage, sendResult } from "./browser.mjs";
import { startServer } from "./serve.mjs";

const CORPUS = [
  `<img src=x onerror="window.__xss='img'">`,
  `"><svg onload="window.__xss='svg'">`,
  `</script><script>window.__xss='script'</script>`,
  `<iframe srcdoc="<script>parent.__xss='iframe'</script>">`,
  `javascript:window.__xss='js-url'`,
  `' onmouseover='window.__xss="attr"' x='`,
  `<a href="javascript:window.__xss='a'">link</a>`,
  `{{constructor.constructor('window.__xss="tpl"')()}}`,
  `\${window.__xss='template-literal'}`,
  `\u2028window.__xss='line-sep'\u2029`,
  `"); window.__xss='string-break'; ("`,
  `*/ window.__xss='comment-break'; /*`,
  `<style>@import url(http://127.0.0.1:1/x.css)</style>`,
  `<math><mtext><table><mglyph><style><img src=x onerror="window.__xss='mxss'">`,
];

/** A payload whose every text is from the corpus (on top of the xss.mo result). */
function corpusPayload() {
  const base = JSON.parse(readFileSync(new URL("./fixtures/xss.json", import.meta.url), "utf8"));
  const n = base.time.length;
  const signals = { ...base.signals };
  const variables = [...base.variables];
  CORPUS.forEach((text, i) => {
    const name = `comp${i}.${text}`;
    signals[name] = base.time.map((t) => Math.sin(t * (i + 1)));
    variables.push({ name, kind: i % 2 ? "state" : "algebraic", unit: text, description: text });
  });
  return {
    ...base,
    model: CORPUS.join(" "),
    signals,
    variables,
    parameters: [
      ...base.parameters,
      ...CORPUS.map((text, i) => ({ name: `p${i}.${text}`, value: i, unit: text, description: text })),
    ],
    time: base.time.slice(0, n),
  };
}

async function assertClean(page, problems, where) {
  const state = await page.evaluate(() => ({
    xss: window.__xss ?? null,
    violations: window.__violations,
    injected: [...document.querySelectorAll("img, iframe, object, embed, a, math, svg, style, link:not([rel=stylesheet])")].map((e) => e.outerHTML.slice(0, 80)),
    scripts: [...document.scripts].map((s) => (s.nonce ? "nonce" : s.type)),
    handlers: [...document.querySelectorAll("*")].flatMap((e) => [...e.attributes].filter((a) => /^on/i.test(a.name)).map((a) => `${e.tagName} ${a.name}`)),
  }));
  assert.equal(state.xss, null, `${where}: a corpus entry ran (${state.xss})`);
  assert.deepEqual(problems.dialogs, [], `${where}: dialogs`);
  assert.deepEqual(state.violations, [], `${where}: CSP violations`);
  assert.deepEqual(state.injected, [], `${where}: injected elements`);
  assert.deepEqual(state.handlers, [], `${where}: event handler attributes`);
  for (const s of state.scripts) assert.ok(s === "nonce" || s === "application/json", `${where}: script ${s}`);
  assert.deepEqual(problems.errors, [], `${where}: page errors`);
}

async function exercise(page) {
  // The texts are shown as text.
  const title = await page.textContent("[data-role=model]");
  assert.equal(title, CORPUS.join(" "));
  for (const text of CORPUS.slice(0, 4)) {
    await page.fill("[data-role=search]", text.slice(0, 12));
  }
  await page.fill("[data-role=search]", "comp");
  for (const box of await page.$$(".tree label.leaf input")) await box.check();
  await page.click("[data-role=add-xy]");
  const xy = page.locator('.pane[data-mode="xy"]');
  await xy.locator("select[data-role=x]").selectOption({ index: 3 });
  for (const box of (await page.$$(".tree label.leaf input")).slice(0, 3)) await box.check();
  for (const over of await page.$$(".u-over")) {
    const b = await over.boundingBox();
    await page.mouse.move(b.x + b.width / 3, b.y + b.height / 2);
  }
  await page.fill("[data-role=param-filter]", "onerror");
  await page.fill('input.param-value[data-name^="p0."]', "3");
  await page.click("[data-role=rerun]");
  await page.evaluate(() => window.causa.app.exportCsv());
  await page.evaluate(() => window.postMessage({ type: "scene", source: null }, "*"));
  await page.waitForSelector('.scene[data-state="ready"], .scene[data-state="error"]', { timeout: 20000 });
  assert.equal(await page.getAttribute(".scene", "data-state"), "ready", await page.textContent(".scene-status"));
  await page.click("[data-role=play]");
  await page.waitForTimeout(200);
}

describe("XSS corpus in the results view", { skip: !haveChromium && "no /usr/bin/chromium" }, () => {
  let browser;
  let server;
  before(async () => {
    server = await startServer();
    browser = await launch();
  });
  after(async () => {
    await browser?.close();
    await server?.close();
  });

  it("as a result message", async () => {
    const { page, problems } = await openPage(browser, server.url);
    await sendResult(page, corpusPayload());
    assert.equal(await page.evaluate(() => window.causa.error), null);
    await exercise(page);
    await assertClean(page, problems, "message");
    await page.close();
  });

  it("as the embedded JSON data block", async () => {
    const dir = mkdtempSync(join(tmpdir(), "causa-xss-"));
    const file = join(dir, "corpus.json");
    writeFileSync(file, JSON.stringify(corpusPayload()));
    const { page, problems } = await openPage(browser, `${server.url}?embed=${encodeURIComponent(file)}`);
    await page.waitForFunction(() => window.causa?.app || window.causa?.error);
    assert.equal(await page.evaluate(() => window.causa.error), null);
    await exercise(page);
    await assertClean(page, problems, "embedded");
    await page.close();
  });

  it("the recorded xss.mo result shows its names as text", async () => {
    const xss = JSON.parse(readFileSync(new URL("./fixtures/xss.json", import.meta.url), "utf8"));
    const { page, problems } = await openPage(browser, server.url);
    await sendResult(page, xss);
    assert.equal(await page.textContent("[data-role=model]"), "'<img src=x onerror=alert(1)>'");
    assert.ok((await page.textContent(".tree")).includes("'<svg onload=alert(3)>'"));
    assert.ok((await page.textContent(".params")).includes("<b onmouseover=alert(2)>"));
    await assertClean(page, problems, "xss.mo");
    await page.close();
  });
});
