// Headless Chromium tests of the results view (playwright-core driving
// /usr/bin/chromium): the page loads offline under its CSP, plots draw the
// series (pixels on the canvas where the data says), variable search and
// X/Y plots work, zoom and read-out react, parameters emit `rerun`, CSV
// export, and the scene canvas renders and changes while playing.
import { after, before, describe, it } from "node:test";
import assert from "node:assert/strict";
import { readFileSync } from "node:fs";
import { haveChromium, launch, openPage, sendResult } from "./browser.mjs";
import { startServer } from "./serve.mjs";

const fixture = (name) => JSON.parse(readFileSync(new URL(`./fixtures/${name}`, import.meta.url), "utf8"));
const ball = fixture("bouncing-ball.json");
const rc = fixture("rc-circuit.json");

/** Share of sample points whose canvas pixel (±2 px) has the series colour. */
async function drawnShare(page, paneIndex, seriesIndex, xName, yName, rgb) {
  return page.evaluate(
    ({ paneIndex, seriesIndex, xName, yName, rgb }) => {
      const app = window.causa.app;
      const pane = app.panes[paneIndex];
      const u = pane.uplot;
      const p = app.payload;
      const xs = xName === "time" ? p.time : p.signals[xName];
      const ys = p.signals[yName];
      const ctx = u.ctx;
      const events = p.events ?? [];
      let hits = 0;
      let tried = 0;
      for (let k = 3; k < xs.length - 3; k += Math.max(1, Math.floor(xs.length / 40))) {
        if (xs[k] === null || ys[k] === null) continue;
        // Skip the vertical jumps at events, where neighbouring pixels are ambiguous.
        if (events.some((t) => Math.abs(t - p.time[k]) < 0.03)) continue;
        const x = Math.round(u.valToPos(xs[k], "x", true));
        const y = Math.round(u.valToPos(ys[k], "y", true));
        const d = ctx.getImageData(x - 2, y - 2, 5, 5).data;
        tried++;
        for (let i = 0; i < d.length; i += 4) {
          if (Math.abs(d[i] - rgb[0]) < 60 && Math.abs(d[i + 1] - rgb[1]) < 60 && Math.abs(d[i + 2] - rgb[2]) < 60 && d[i + 3] > 100) {
            hits++;
            break;
          }
        }
      }
      return { hits, tried, series: u.series.length - 1, points: u.data[seriesIndex]?.length };
    },
    { paneIndex, seriesIndex, xName, yName, rgb },
  );
}

const BLUE = [0x3b, 0x82, 0xf6];
const RED = [0xef, 0x44, 0x44];

describe("results view in headless Chromium", { skip: !haveChromium && "no /usr/bin/chromium" }, () => {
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

  it("serves a page with a strict, nonce'd CSP and loads nothing from elsewhere", async () => {
    const res = await fetch(server.url);
    const header = res.headers.get("content-security-policy");
    const html = await res.text();
    assert.match(header, /^default-src 'none'; script-src 'nonce-[A-Za-z0-9+/=]{32}'; /);
    const nonce = /'nonce-([^']+)'/.exec(header)[1];
    assert.ok(html.includes(`<script nonce="${nonce}" src="/results.js">`));
    assert.ok(html.includes(`content="default-src &#39;none&#39;`) || html.includes(`content="default-src 'none'`));
    const again = await (await fetch(server.url)).headers.get("content-security-policy");
    assert.notEqual(again, header, "a fresh nonce per page");

    const { page, problems } = await openPage(browser, server.url);
    const requests = [];
    page.on("request", (r) => requests.push(r.url()));
    await page.reload();
    await sendResult(page, ball);
    assert.equal(await page.evaluate(() => window.causa.error), null);
    for (const r of requests) assert.ok(r.startsWith(server.url) || r.startsWith("blob:") || r.startsWith("data:"), r);
    assert.deepEqual(problems.errors, []);
    assert.deepEqual(await page.evaluate(() => window.__violations), []);
    await page.close();
  });

  it("plots the states of the bouncing ball: the canvas has the series where the data says", async () => {
    const { page, problems } = await openPage(browser, server.url);
    const t0 = Date.now();
    await sendResult(page, ball);
    const ms = Date.now() - t0;
    assert.equal(await page.textContent("[data-role=model]"), "BouncingBall");
    const ys = await page.evaluate(() => window.causa.app.panes[0].ys);
    assert.deepEqual(ys, ["h", "v"]);
    const h = await drawnShare(page, 0, 1, "time", "h", BLUE);
    const v = await drawnShare(page, 0, 2, "time", "v", RED);
    assert.equal(h.series, 2);
    assert.equal(h.points, ball.time.length);
    assert.ok(h.tried >= 20 && h.hits / h.tried >= 0.9, `h drawn at ${h.hits}/${h.tried} points`);
    assert.ok(v.hits / v.tried >= 0.9, `v drawn at ${v.hits}/${v.tried} points`);
    // A curve that is not there: h's points shifted by 40 px find no blue.
    const off = await page.evaluate(() => {
      const u = window.causa.app.panes[0].uplot;
      const p = window.causa.app.payload;
      let blue = 0;
      for (let k = 10; k < p.time.length; k += 25) {
        const x = Math.round(u.valToPos(p.time[k], "x", true));
        const y = Math.round(u.valToPos(p.signals.h[k], "y", true)) - 40;
        const d = u.ctx.getImageData(x, y, 1, 1).data;
        if (d[2] > 200 && d[0] < 100) blue++;
      }
      return blue;
    });
    assert.ok(off <= 1, `blue away from the curve at ${off} points`);
    assert.deepEqual(problems.errors, []);
    console.log(`# first plot drawn ${ms} ms after the result message`);
    await page.close();
  });

  it("searches the component hierarchy and adds a ticked variable to the active pane", async () => {
    const { page } = await openPage(browser, server.url);
    await sendResult(page, rc);
    await page.fill("[data-role=search]", "source");
    const shown = await page.$$eval(".tree label.leaf", (ls) => ls.map((l) => l.dataset.variable).sort());
    const expected = rc.variables
      .filter((v) => v.kind !== "parameter" && v.kind !== "constant" && v.name.includes("source"))
      .map((v) => v.name)
      .sort();
    assert.deepEqual(shown, expected);
    assert.ok(shown.includes("source.p.v") && !shown.includes("c.v"));
    // Matches sit under their component: source ▸ p ▸ v.
    assert.equal(await page.locator('details[data-path="source.p"] label[data-variable="source.p.v"]').count(), 1);
    await page.fill("[data-role=search]", "nothing-like-this");
    assert.equal(await page.textContent(".tree-status"), "No variable matches.");
    await page.fill("[data-role=search]", "r.v");
    await page.check('label[data-variable="r.v"] input');
    const ys = await page.evaluate(() => window.causa.app.panes[0].ys);
    assert.deepEqual(ys, ["c.v", "r.v"]);
    assert.equal(await page.evaluate(() => window.causa.app.panes[0].uplot.series.length), 3);
    // Without a query the tree is the hierarchy, lazily expanded.
    await page.fill("[data-role=search]", "");
    await page.click('details[data-path="r"] > summary');
    assert.ok(await page.locator('details[data-path="r"] label[data-variable="r.v"] input').isChecked());
    await page.close();
  });

  it("draws X/Y plots (v over h) and several panes", async () => {
    const { page, problems } = await openPage(browser, server.url);
    await sendResult(page, ball);
    await page.click("[data-role=add-xy]");
    const pane = page.locator('.pane[data-mode="xy"]');
    await pane.locator("select[data-role=x]").selectOption("h");
    await page.check('label[data-variable="v"] input');
    const info = await page.evaluate(() => {
      const app = window.causa.app;
      return { panes: app.panes.length, active: app.active.id, mode: app.active.mode, x: app.active.x, ys: app.active.ys };
    });
    assert.deepEqual(info, { panes: 2, active: 2, mode: "xy", x: "h", ys: ["v"] });
    const drawn = await drawnShare(page, 1, 1, "h", "v", BLUE);
    assert.ok(drawn.tried >= 15 && drawn.hits / drawn.tried >= 0.9, `v(h) drawn at ${drawn.hits}/${drawn.tried}`);
    // The first pane kept its series.
    assert.deepEqual(await page.evaluate(() => window.causa.app.panes[0].ys), ["h", "v"]);
    // Cursor read-out on the X/Y plot.
    const box = await pane.locator(".u-over").boundingBox();
    await page.mouse.move(box.x + box.width * 0.5, box.y + box.height * 0.5);
    assert.match(await pane.locator(".readout").textContent(), /^h = .*nearest: time = /);
    assert.deepEqual(problems.errors, []);
    await page.close();
  });

  it("zooms by dragging, by the wheel, pans with shift-drag, resets, and reads out at the cursor", async () => {
    const { page } = await openPage(browser, server.url);
    await sendResult(page, ball);
    const over = page.locator(".pane").first().locator(".u-over");
    const box = await over.boundingBox();
    const scale = () => page.evaluate(() => { const s = window.causa.app.panes[0].uplot.scales.x; return [s.min, s.max]; });
    const full = await scale();
    await page.mouse.move(box.x + box.width * 0.2, box.y + box.height / 2);
    assert.match(await page.locator(".pane").first().locator(".readout").textContent(), /^time = [0-9.]+ s {3}h = .* {3}v = /);
    await page.mouse.down();
    await page.mouse.move(box.x + box.width * 0.4, box.y + box.height / 2, { steps: 5 });
    await page.mouse.up();
    const zoomed = await scale();
    assert.ok(zoomed[0] > full[0] + 0.2 && zoomed[1] < full[1] - 1, `zoomed to ${zoomed}`);
    await page.mouse.move(box.x + box.width * 0.5, box.y + box.height / 2);
    await page.mouse.wheel(0, -200);
    const wheeled = await scale();
    assert.ok(wheeled[1] - wheeled[0] < zoomed[1] - zoomed[0], "the wheel zooms in");
    await page.keyboard.down("Shift");
    await page.mouse.down();
    await page.mouse.move(box.x + box.width * 0.3, box.y + box.height / 2, { steps: 4 });
    await page.mouse.up();
    await page.keyboard.up("Shift");
    const panned = await scale();
    assert.ok(panned[0] > wheeled[0], "dragging left with shift pans right");
    assert.ok(Math.abs(panned[1] - panned[0] - (wheeled[1] - wheeled[0])) < 1e-9, "panning keeps the span");
    await page.click(".pane >> nth=0 >> [data-role=reset]");
    assert.deepEqual(await scale(), full);
    await page.close();
  });

  it("follows the VS Code theme: a theme change redraws the axes in the new colours", async () => {
    const { page } = await openPage(browser, server.url);
    await sendResult(page, ball);
    const before = await page.evaluate(() => window.causa.app.panes[0].uplot.axes[0].stroke);
    await page.evaluate(() => {
      document.documentElement.style.setProperty("--vscode-foreground", "#ff00ff");
      document.body.className = "vscode-dark";
    });
    await page.waitForFunction(() => window.causa.app.panes[0].uplot.axes[0].stroke !== undefined);
    const after = await page.evaluate(() => {
      const a = window.causa.app.panes[0].uplot.axes[0].stroke;
      return typeof a === "function" ? a() : a;
    });
    assert.notEqual(after, typeof before === "function" ? before() : before);
    assert.equal(after, "#ff00ff");
    await page.close();
  });

  it("rebuilds the series of aliases left out of the payload, in column order", async () => {
    const { page } = await openPage(browser, server.url);
    const aliases = rc.variables.filter((v) => v.alias_of !== undefined && rc.signals[v.alias_of] !== undefined);
    assert.ok(aliases.some((v) => v.negated) && aliases.some((v) => !v.negated), "the fixture has both kinds");
    const signals = { ...rc.signals };
    for (const v of aliases) delete signals[v.name];
    await sendResult(page, { ...rc, signals });
    const got = await page.evaluate(() => {
      const p = window.causa.app.payload;
      return { names: Object.keys(p.signals), signals: p.signals };
    });
    assert.deepEqual(got.names, Object.keys(rc.signals));
    for (const v of aliases) {
      const want = rc.signals[v.alias_of].map((x) => (v.negated ? -x : x));
      assert.deepEqual(got.signals[v.name].map((x) => x + 0), want.map((x) => x + 0), v.name);
    }
    await page.close();
  });

  it("edits parameters and emits a rerun message; exports CSV", async () => {
    const { page } = await openPage(browser, server.url);
    await sendResult(page, ball);
    const rows = await page.$$eval(".params tbody tr", (trs) => trs.map((tr) => [...tr.children].map((td) => td.querySelector("input")?.value ?? td.textContent)));
    assert.deepEqual(rows, [
      ["e", "0.8", "", "coefficient of restitution"],
      ["g", "9.81", "", "gravity"],
    ]);
    await page.fill('input.param-value[data-name="e"]', "0.5");
    await page.click("[data-role=rerun]");
    const out = await page.evaluate(() => window.causaOutbox.filter((m) => m.type === "rerun"));
    assert.deepEqual(out, [{ type: "rerun", parameters: { e: 0.5 } }]);
    // While the re-run is in flight the view offers to cancel it.
    assert.equal(await page.isVisible("[data-role=cancel-run]"), true);
    await page.click("[data-role=cancel-run]");
    assert.equal(await page.evaluate(() => window.causaOutbox.filter((m) => m.type === "cancel").length), 1);
    assert.equal(await page.isVisible("[data-role=cancel-run]"), false);
    await page.evaluate(() => window.postMessage({ type: "running", running: true }, "*"));
    await page.waitForSelector("[data-role=cancel-run]", { state: "visible" });
    await page.evaluate(() => window.postMessage({ type: "running", running: false }, "*"));
    await page.waitForSelector("[data-role=cancel-run]", { state: "hidden" });
    await page.fill('input.param-value[data-name="g"]', "abc");
    await page.click("[data-role=rerun]");
    assert.match(await page.textContent(".param-status"), /Invalid value for g/);

    const [download] = await Promise.all([page.waitForEvent("download"), page.click("[data-role=export-csv]")]);
    assert.equal(download.suggestedFilename(), "BouncingBall.csv");
    // The text itself, without a second download racing the MAT one below.
    const csv = await page.evaluate(() => window.causa.app.csvText());
    const lines = csv.trim().split("\n");
    assert.equal(lines[0], "time,h,v");
    assert.equal(lines.length, ball.time.length + 1);
    assert.equal(lines[1], `${ball.time[0]},${ball.signals.h[0]},${ball.signals.v[0]}`);

    const [matDownload] = await Promise.all([page.waitForEvent("download"), page.click("[data-role=export-mat]")]);
    assert.equal(matDownload.suggestedFilename(), "BouncingBall.mat");
    const bytes = await page.evaluate(() => Array.from(window.causa.app.matBytes()));
    const mat = readMat4(Buffer.from(bytes));
    assert.deepEqual(Object.keys(mat), ["Aclass", "name", "description", "dataInfo", "data_1", "data_2"]);
    assert.deepEqual(mat.Aclass.text, ["Atrajectory", "1.1", "", "binTrans"]);
    const names = mat.name.text;
    assert.deepEqual(names, ["time", ...ball.parameters.map((q) => q.name), "h", "v"]);
    // dataInfo columns: time, then parameters in data_1, signals in data_2.
    assert.deepEqual(mat.dataInfo.columns[0], [0, 1, 0, -1]);
    assert.deepEqual(mat.dataInfo.columns[1], [1, 2, 0, 0]);
    assert.deepEqual(mat.dataInfo.columns[names.length - 1], [2, 3, 0, -1]);
    assert.equal(mat.data_1.columns[0][1], ball.parameters[0].value);
    assert.equal(mat.data_2.columns.length, ball.time.length);
    const last = ball.time.length - 1;
    assert.deepEqual(mat.data_2.columns[last], [ball.time[last], ball.signals.h[last], ball.signals.v[last]]);
    await page.close();
  });

  it("animates the 3D scene from the template scene script", async () => {
    const { page, problems } = await openPage(browser, server.url);
    await sendResult(page, ball);
    // The host has no scene script yet: the view asks it to save the template.
    await page.evaluate(() => window.postMessage({ type: "scene", source: null }, "*"));
    await page.waitForSelector('.scene[data-state="ready"]', { timeout: 20000 });
    const created = await page.evaluate(() => window.causaOutbox.find((m) => m.type === "createScene"));
    assert.match(created.source, /scene\.box\("h"/);
    assert.match(created.source, /v\["h"\]/);
    const snapshot = () =>
      page.evaluate(() => {
        const c = document.querySelector("[data-role=scene-canvas]");
        const copy = document.createElement("canvas");
        copy.width = c.width;
        copy.height = c.height;
        const ctx = copy.getContext("2d");
        ctx.drawImage(c, 0, 0);
        const d = ctx.getImageData(0, 0, c.width, c.height).data;
        const colours = new Set();
        let hash = 0;
        for (let i = 0; i < d.length; i += 16) {
          colours.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
          hash = (hash * 31 + d[i] + d[i + 1] * 7 + d[i + 2] * 13) | 0;
        }
        return { colours: colours.size, hash, t: window.causa.app.scene.t, renders: window.causa.app.scene.renders };
      });
    const first = await snapshot();
    assert.ok(first.colours > 20, `the scene canvas is not empty (${first.colours} colours)`);
    await page.selectOption("[data-role=speed]", "2");
    await page.click("[data-role=play]");
    await page.waitForTimeout(400);
    const second = await snapshot();
    await page.waitForTimeout(400);
    const third = await snapshot();
    assert.ok(second.t > first.t && third.t > second.t, `time advances: ${first.t} ${second.t} ${third.t}`);
    assert.ok(third.renders > second.renders + 3, "frames are rendered while playing");
    assert.notEqual(second.hash, first.hash, "the picture changes between frames");
    assert.notEqual(third.hash, second.hash, "the picture changes between frames");
    await page.click("[data-role=play]"); // pause
    // Scrubbing moves the ball: the box height follows h at that time.
    await page.fill("[data-role=scrub]", "0");
    await page.dispatchEvent("[data-role=scrub]", "input");
    const y0 = await page.evaluate(() => window.causa.app.scene.meshes[0].position.y);
    assert.ok(Math.abs(y0 - (0.15 + 1)) < 1e-3, `h(0) = 1 puts the box at 1.15, got ${y0}`);
    assert.deepEqual(problems.errors, []);
    await page.close();
  });

  it("runs scene scripts in a worker without DOM, network or script loading", async () => {
    const { page } = await openPage(browser, server.url);
    await sendResult(page, ball);
    const source = `
      let probe = typeof document + "," + typeof window;
      try { importScripts("/results.js"); probe += ",imported"; } catch (e) { probe += ",no-import"; }
      try { eval("1"); probe += ",eval"; } catch (e) { probe += ",no-eval"; }
      scene.box(probe);
      scene.update((v, t) => {});
    `;
    await page.evaluate((s) => window.postMessage({ type: "scene", source: s, name: "probe" }, "*"), source);
    await page.waitForSelector('.scene[data-state="ready"]', { timeout: 20000 });
    const name = await page.evaluate(() => window.causa.app.scene.meshes[0].name);
    assert.equal(name, "undefined,undefined,no-import,no-eval");
    // A failing script is reported, not run on the page.
    await page.evaluate(() => window.postMessage({ type: "scene", source: "throw new Error('bad scene')" }, "*"));
    await page.waitForSelector('.scene[data-state="error"]');
    assert.match(await page.textContent(".scene-status"), /bad scene/);
    await page.close();
  });
});

/** A MAT v4 reader (little-endian doubles, int32 and text matrices), columns major. */
function readMat4(buf) {
  const out = {};
  let at = 0;
  while (at < buf.length) {
    const [type, rows, cols, , nameLen] = [0, 1, 2, 3, 4].map((i) => buf.readInt32LE(at + i * 4));
    at += 20;
    const name = buf.subarray(at, at + nameLen - 1).toString("utf8");
    at += nameLen;
    const size = type === 0 ? 8 : type === 20 ? 4 : 1;
    const read = (i) => (type === 0 ? buf.readDoubleLE(at + i * 8) : type === 20 ? buf.readInt32LE(at + i * 4) : buf[at + i]);
    const columns = [];
    for (let c = 0; c < cols; c++) columns.push(Array.from({ length: rows }, (_, r) => read(c * rows + r)));
    const m = { type, rows, cols, columns };
    if (type === 51) {
      // name/description are transposed (one string per column); Aclass one per row.
      const strings = name === "Aclass" ? Array.from({ length: rows }, (_, r) => columns.map((col) => col[r])) : columns;
      m.text = strings.map((s) => String.fromCharCode(...s).trimEnd());
    }
    out[name] = m;
    at += rows * cols * size;
  }
  return out;
}
