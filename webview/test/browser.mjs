// Debian's chromium driven by playwright-core (never a downloaded browser),
// with the flags of ECOSYSTEM.md. Tests skip when it is missing.
import { existsSync } from "node:fs";
import { chromium } from "playwright-core";

export const executablePath = process.env.CHROMIUM ?? "/usr/bin/chromium";
export const haveChromium = existsSync(executablePath);

export async function launch() {
  return chromium.launch({
    executablePath,
    headless: true,
    args: [
      "--no-sandbox",
      "--disable-gpu",
      "--disable-quic",
      "--no-first-run",
      "--disable-background-networking",
      "--disable-component-update",
      "--disable-sync",
      "--disable-dev-shm-usage",
      // WebGL (three.js) in software: newer Chromium wants the opt-in.
      "--enable-unsafe-swiftshader",
    ],
  });
}

/** A page that records console errors, CSP violations and dialogs. */
export async function openPage(browser, url) {
  const page = await browser.newPage({ viewport: { width: 1200, height: 900 } });
  const problems = { errors: [], dialogs: [], violations: [] };
  page.on("pageerror", (e) => problems.errors.push(String(e)));
  page.on("console", (m) => m.type() === "error" && problems.errors.push(m.text()));
  page.on("dialog", async (d) => {
    problems.dialogs.push(d.message());
    await d.dismiss();
  });
  await page.addInitScript(() => {
    window.__violations = [];
    document.addEventListener("securitypolicyviolation", (e) =>
      window.__violations.push(`${e.violatedDirective} ${e.blockedURI}`),
    );
  });
  await page.goto(url);
  return { page, problems };
}

/** Sends a result payload the way the VS Code host does: a `result` message. */
export async function sendResult(page, payload) {
  await page.evaluate((p) => window.postMessage({ type: "result", payload: p }, "*"), payload);
  await page.waitForFunction(() => window.causa?.app || window.causa?.error);
}
