// The Causa results view. It renders one JSON result payload (schema
// "causa-result/1", webview/README.md) received as a `result` message or
// from a `<script type="application/json" id="causa-payload">` data block,
// and talks to its host only through messages (host.ts). It holds no
// compiler logic and never turns model text into markup.

import "uplot/dist/uPlot.min.css";
import "./style.css";
import { parsePayload, toBase64, toCsv, toMat, type Payload, type VariableInfo } from "./payload";
import { el } from "./dom";
import { Pane, type Mode } from "./plots";
import { VariableTree } from "./tree";
import { ParameterPanel } from "./params";
import { SceneView } from "./scene";
import { sceneTemplate } from "./sceneTemplate";
import { download, inVsCode, post } from "./host";

export interface App {
  payload: Payload;
  panes: Pane[];
  active: Pane | null;
  tree: VariableTree;
  params: ParameterPanel;
  scene: SceneView;
  addPane(mode: Mode): Pane;
  /** The CSV an export writes (no download). */
  csvText(): string;
  /** The MAT-file (v4) an export writes (no download). */
  matBytes(): Uint8Array;
  exportCsv(): string;
  exportMat(): Uint8Array;
}

declare global {
  interface Window {
    causa?: { app: App | null; error: string | null };
  }
}

const state: { app: App | null; error: string | null } = { app: null, error: null };
window.causa = state;

function mount(payload: Payload): App {
  const root = document.getElementById("app") ?? document.body.appendChild(el("div", { id: "app" }));
  root.replaceChildren();
  const vars = new Map<string, VariableInfo>(payload.variables.map((v) => [v.name, v]));
  const panesBox = el("div", { class: "panes" });
  let nextId = 1;
  const app: App = {
    payload,
    panes: [],
    active: null,
    tree: null as unknown as VariableTree,
    params: new ParameterPanel(payload.parameters),
    scene: null as unknown as SceneView,
    addPane(mode: Mode): Pane {
      const pane = new Pane(nextId++, mode, payload, vars, {
        activate: (p) => activate(p),
        remove: (p) => {
          p.destroy();
          app.panes = app.panes.filter((q) => q !== p);
          if (app.active === p) activate(app.panes[app.panes.length - 1] ?? null);
        },
        changed: () => app.tree.refresh(),
      });
      app.panes.push(pane);
      panesBox.append(pane.root);
      activate(pane);
      pane.draw();
      return pane;
    },
    csvText(): string {
      return toCsv(payload, exported());
    },
    matBytes(): Uint8Array {
      return toMat(payload, exported());
    },
    exportCsv(): string {
      const csv = app.csvText();
      const name = `${fileStem()}.csv`;
      if (inVsCode()) post({ type: "exportCsv", name, csv });
      else download(name, csv, "text/csv");
      return csv;
    },
    exportMat(): Uint8Array {
      const mat = app.matBytes();
      const name = `${fileStem()}.mat`;
      if (inVsCode()) post({ type: "exportMat", name, base64: toBase64(mat) });
      else download(name, mat, "application/octet-stream");
      return mat;
    },
  };
  // What an export holds: the plotted variables, or all of them.
  const exported = () => {
    const chosen = new Set<string>();
    for (const p of app.panes) {
      if (p.x) chosen.add(p.x);
      p.ys.forEach((n) => chosen.add(n));
    }
    return chosen.size > 0 ? [...chosen] : payload.variables.map((v) => v.name);
  };
  const fileStem = () => (payload.model || "result").replace(/[^A-Za-z0-9_.-]+/g, "_");
  const activate = (p: Pane | null) => {
    app.active = p;
    for (const q of app.panes) q.setActive(q === p);
    app.tree.refresh();
  };
  app.tree = new VariableTree(
    payload.variables,
    (name) => app.active?.has(name) ?? false,
    (name, on) => {
      const pane = app.active ?? app.addPane("time");
      pane.toggle(name, on);
    },
  );
  app.scene = new SceneView(payload, () => post({ type: "openScene" }));

  const button = (label: string, role: string, f: () => void) => {
    const b = el("button", { type: "button", "data-role": role }, label);
    b.addEventListener("click", f);
    return b;
  };
  const sceneBox = el("div", { class: "scene-box", hidden: "" }, app.scene.root);
  const toolbar = el(
    "div",
    { class: "toolbar" },
    button("+ Time plot", "add-time", () => app.addPane("time")),
    button("+ X/Y plot", "add-xy", () => app.addPane("xy")),
    button("Export CSV", "export-csv", () => app.exportCsv()),
    button("Export MAT", "export-mat", () => app.exportMat()),
    button("3D view", "toggle-scene", () => {
      sceneBox.hidden = !sceneBox.hidden;
      if (sceneBox.hidden || app.scene.state !== "empty") return;
      // VS Code answers with the model's scene script; a plain page runs the template.
      if (inVsCode()) post({ type: "openScene" });
      else void app.scene.load(sceneTemplate(payload), "template scene");
    }),
  );
  const e = payload.experiment;
  const summary = [
    `${payload.time.length} points`,
    `${payload.variables.length} variables`,
    e ? `t = ${e.start} … ${e.stop} s` : "",
    payload.events && payload.events.length ? `${payload.events.length} events` : "",
  ]
    .filter(Boolean)
    .join(" · ");
  root.append(
    el(
      "header",
      { class: "top" },
      el("h1", { class: "model", "data-role": "model" }, payload.model || "Result"),
      el("span", { class: "summary" }, summary),
      toolbar,
    ),
    el(
      "div",
      { class: "layout" },
      el("aside", { class: "sidebar" }, app.tree.root, app.params.root),
      el("main", { class: "content" }, panesBox, sceneBox),
    ),
  );
  // The first pane shows the first states (or signals).
  const first = app.addPane("time");
  const states = payload.variables.filter((v) => v.kind === "state").slice(0, 4);
  for (const v of states.length ? states : payload.variables.slice(0, 1)) first.toggle(v.name, true);
  app.tree.refresh();
  return app;
}

function showError(message: string): void {
  state.error = message;
  const root = document.getElementById("app") ?? document.body;
  root.replaceChildren(el("p", { class: "error", "data-role": "error" }, message));
}

function load(raw: unknown): void {
  try {
    const payload = parsePayload(raw);
    state.app?.panes.forEach((p) => p.destroy());
    state.app = mount(payload);
    state.error = null;
    document.documentElement.dataset.loaded = "true";
  } catch (err) {
    showError(`Cannot show this result: ${(err as Error).message}`);
  }
}

interface Incoming {
  type?: string;
  payload?: unknown;
  source?: string | null;
  name?: string;
  blocked?: boolean;
  reason?: string;
  running?: boolean;
}

window.addEventListener("message", (event: MessageEvent) => {
  const msg = event.data as Incoming;
  if (typeof msg !== "object" || msg === null) return;
  if (msg.type === "result") load(msg.payload);
  else if (msg.type === "running" && state.app) state.app.params.running(msg.running === true, msg.running === true ? "Running…" : "");
  else if (msg.type === "scene" && state.app) {
    const scene = state.app.scene;
    const box = scene.root.parentElement;
    if (box) box.hidden = false;
    if (msg.blocked) {
      scene.root.dataset.state = "blocked";
      scene.root.querySelector(".scene-status")!.textContent = msg.reason ?? "Scene scripts are disabled here.";
    } else if (typeof msg.source === "string") {
      void scene.load(msg.source, msg.name ?? "scene script");
    } else {
      // No script yet: offer the template, which the host saves beside the model.
      const source = sceneTemplate(state.app.payload);
      post({ type: "createScene", source });
      if (!inVsCode()) void scene.load(source, "template scene");
    }
  }
});

// VS Code switches themes by changing the body's class and the CSS
// variables on <html>: redraw the plots (their axes take colours at draw time).
const retheme = new MutationObserver(() => state.app?.panes.forEach((p) => p.draw()));
retheme.observe(document.body, { attributes: true, attributeFilter: ["class"] });
retheme.observe(document.documentElement, { attributes: true, attributeFilter: ["style"] });

const block = document.getElementById("causa-payload");
if (block && block.getAttribute("type") === "application/json" && block.textContent) {
  try {
    load(JSON.parse(block.textContent));
  } catch (err) {
    showError(`Cannot read the embedded result: ${(err as Error).message}`);
  }
}
post({ type: "ready" });
