// Drives a generated standalone HTML simulator in Debian's chromium
// (playwright-core from webview/node_modules, never a downloaded browser):
// loads the page from file:// with the network cut off, waits for the first
// run, reads the result and the plot canvas, moves one slider and waits for
// the re-run. Prints one JSON object on stdout.
//
// Usage: node html_check.mjs PAGE.html [SLIDER_NAME]
// (HTML_RUN_TIMEOUT_MS: how long a run may take, default 600000.)
// (HTML_SCREENSHOT=FILE.png also saves a screenshot of the first run.)
import { createRequire } from "node:module";
import { pathToFileURL, fileURLToPath } from "node:url";
import path from "node:path";

const here = path.dirname(fileURLToPath(import.meta.url));
const require = createRequire(path.join(here, "../../webview/package.json"));
const { chromium } = require("playwright-core");

const [page_file, slider] = process.argv.slice(2);
// Milliseconds a run of the page may take (HTML_RUN_TIMEOUT_MS, default 10 minutes).
const RUN_TIMEOUT = Number(process.env.HTML_RUN_TIMEOUT_MS ?? 600000);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
  headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--disable-dev-shm-usage"],
});
const out = { errors: [], requests: [] };
try {
  const context = await browser.newContext({ viewport: { width: 1200, height: 800 }, offline: true });
  const page = await context.newPage();
  page.on("pageerror", (e) => out.errors.push(String(e)));
  page.on("console", (m) => m.type() === "error" && out.errors.push(m.text()));
  page.on("request", (r) => !r.url().startsWith("file:") && !r.url().startsWith("data:") && out.requests.push(r.url()));
  const started = Date.now();
  // The page's first run is part of its script, so the load event comes
  // after it: goto waits for the navigation only (its 30 s load time-out
  // failed every page whose first run took longer, with a Node error),
  // and the runs get RUN_TIMEOUT (the caller's own time-out is shorter:
  // the breadth check's 240 s).
  await page.goto(pathToFileURL(path.resolve(page_file)).href, { waitUntil: "commit" });
  await page.waitForFunction(() => Number(document.body.dataset.runs) >= 1, null, { timeout: RUN_TIMEOUT });
  out.first_run_ms = Date.now() - started;
  const read = () => page.evaluate(() => {
    const r = window.causaSimulator.result;
    const canvas = document.querySelector("#plot canvas");
    let drawn = {};
    if (canvas) {
      // Pixels of each series' colour on the plot canvas.
      const ctx = canvas.getContext("2d");
      const { data } = ctx.getImageData(0, 0, canvas.width, canvas.height);
      const plot = window.causaSimulator.plot;
      for (const s of plot.series.slice(1)) {
        if (!s.show) continue;
        const hex = String(s._stroke ?? s.stroke());
        const c = [1, 3, 5].map((k) => parseInt(hex.slice(k, k + 2), 16));
        let n = 0;
        for (let i = 0; i < data.length; i += 4) {
          if (Math.abs(data[i] - c[0]) < 40 && Math.abs(data[i + 1] - c[1]) < 40 && Math.abs(data[i + 2] - c[2]) < 40 && data[i + 3] > 100) n++;
        }
        drawn[s.label] = n;
      }
    }
    return { result: r, drawn, canvas: canvas ? [canvas.width, canvas.height] : null,
      parameters: window.causaSimulator.parameters, title: document.title,
      sliders: [...document.querySelectorAll("input[type=range]")].map((s) => s.dataset.name) };
  });
  Object.assign(out, { first: await read() });
  if (process.env.HTML_SCREENSHOT) await page.screenshot({ path: process.env.HTML_SCREENSHOT, fullPage: true });
  if (slider) {
    const t = Date.now();
    const moved = await page.evaluate((name) => {
      const s = [...document.querySelectorAll("input[type=range]")].find((e) => e.dataset.name === name);
      s.value = String(Number(s.min) + 0.8 * (Number(s.max) - Number(s.min)));
      s.dispatchEvent(new Event("input", { bubbles: true }));
      return Number(s.value);
    }, slider);
    await page.waitForFunction(() => Number(document.body.dataset.runs) >= 2, null, { timeout: RUN_TIMEOUT });
    out.rerun_ms = Date.now() - t;
    out.moved = moved;
    out.second = await read();
  }
} finally {
  await browser.close();
}
console.log(JSON.stringify(out));
