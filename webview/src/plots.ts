// Plot panes: time plots and X/Y plots drawn by uPlot on a canvas, with
// drag-to-zoom, wheel zoom, shift-drag (or middle-drag) pan, double-click
// reset and a cursor read-out. Labels reach the DOM only as text.

import uPlot from "uplot";
import type { Payload, VariableInfo } from "./payload";
import { el } from "./dom";

export type Mode = "time" | "xy";

const PALETTE = ["#3b82f6", "#ef4444", "#22c55e", "#a855f7", "#f59e0b", "#06b6d4", "#ec4899", "#84cc16"];
const HEIGHT = 260;

function cssVar(name: string, fallback: string): string {
  const v = getComputedStyle(document.documentElement).getPropertyValue(name).trim();
  return v || fallback;
}

function label(v: VariableInfo | undefined, name: string): string {
  return v?.unit ? `${name} [${v.unit}]` : name;
}

function fmt(v: number | null | undefined): string {
  if (v === null || v === undefined || !Number.isFinite(v)) return "—";
  const a = Math.abs(v);
  return a !== 0 && (a < 1e-3 || a >= 1e6) ? v.toExponential(4) : String(+v.toPrecision(6));
}

/** A constant or empty range becomes a small one (uPlot cannot split a zero span). */
const widen: uPlot.Range.Function = (_u, min, max) => {
  if (min === null || max === null || !Number.isFinite(min) || !Number.isFinite(max)) return [0, 1];
  if (min === max) {
    const d = min === 0 ? 1 : Math.abs(min) * 0.1;
    return [min - d, max + d];
  }
  return [min, max];
};

/** X/Y lines in data order (uPlot's own path builders assume sorted x). */
const xyPaths: uPlot.Series.PathBuilder = (u, si) => {
  const d = u.data[si] as unknown as [(number | null)[], (number | null)[]];
  const stroke = new Path2D();
  const [xs, ys] = d;
  let pen = false;
  for (let i = 0; i < xs.length; i++) {
    const x = xs[i];
    const y = ys[i];
    if (x === null || y === null) {
      pen = false;
      continue;
    }
    const px = u.valToPos(x, "x", true);
    const py = u.valToPos(y, "y", true);
    if (pen) stroke.lineTo(px, py);
    else stroke.moveTo(px, py);
    pen = true;
  }
  return { stroke, fill: undefined, clip: undefined, band: undefined, gaps: undefined, flags: 0 } as unknown as uPlot.Series.Paths;
};

export class Pane {
  readonly root: HTMLElement;
  readonly readout: HTMLElement;
  readonly id: number;
  mode: Mode;
  ys: string[] = [];
  x: string | null = null;
  uplot: uPlot | null = null;
  private holder: HTMLElement;
  private title: HTMLElement;
  private xSelect: HTMLSelectElement;
  private resize: ResizeObserver;

  constructor(
    id: number,
    mode: Mode,
    private payload: Payload,
    private vars: Map<string, VariableInfo>,
    private events: { activate(p: Pane): void; remove(p: Pane): void; changed(): void },
  ) {
    this.id = id;
    this.mode = mode;
    this.title = el("span", { class: "pane-title" });
    this.xSelect = el("select", { class: "x-select", title: "X axis variable", "data-role": "x" });
    this.xSelect.append(el("option", { value: "" }, "— X variable —"));
    for (const v of payload.variables) this.xSelect.append(el("option", { value: v.name }, v.name));
    this.xSelect.addEventListener("change", () => {
      this.x = this.xSelect.value || null;
      this.draw();
      this.events.changed();
    });
    const reset = el("button", { type: "button", title: "Reset zoom (or double-click the plot)", "data-role": "reset" }, "Reset zoom");
    reset.addEventListener("click", () => this.draw());
    const close = el("button", { type: "button", title: "Remove this pane", "data-role": "remove" }, "✕");
    close.addEventListener("click", (e) => {
      e.stopPropagation();
      this.events.remove(this);
    });
    const header = el("div", { class: "pane-header" }, this.title, this.xSelect, reset, close);
    this.holder = el("div", { class: "pane-plot" });
    this.readout = el("div", { class: "readout", "aria-live": "polite" });
    this.root = el("section", { class: "pane", "data-pane": String(id), "data-mode": mode }, header, this.holder, this.readout);
    this.root.addEventListener("mousedown", () => this.events.activate(this), true);
    this.resize = new ResizeObserver(() => {
      if (this.uplot) this.uplot.setSize({ width: this.width(), height: HEIGHT });
    });
    this.resize.observe(this.holder);
    this.updateTitle();
  }

  private width(): number {
    return Math.max(240, this.holder.clientWidth || 600);
  }

  setActive(active: boolean): void {
    this.root.classList.toggle("active", active);
  }

  has(name: string): boolean {
    return this.ys.includes(name);
  }

  toggle(name: string, on: boolean): void {
    if (on && !this.ys.includes(name)) this.ys.push(name);
    if (!on) this.ys = this.ys.filter((n) => n !== name);
    this.draw();
  }

  setX(name: string | null): void {
    this.x = name;
    this.xSelect.value = name ?? "";
    this.draw();
  }

  private updateTitle(): void {
    this.title.textContent = this.mode === "time" ? `Time plot ${this.id}` : `X/Y plot ${this.id}`;
    this.xSelect.hidden = this.mode !== "xy";
  }

  destroy(): void {
    this.resize.disconnect();
    this.uplot?.destroy();
    this.uplot = null;
    this.root.remove();
  }

  /** (Re)creates the uPlot instance from the current selection. */
  draw(): void {
    this.uplot?.destroy();
    this.uplot = null;
    this.holder.replaceChildren();
    this.readout.textContent = "";
    this.updateTitle();
    if (this.ys.length === 0 || (this.mode === "xy" && !this.x)) {
      const hint =
        this.mode === "xy" && !this.x
          ? "Choose the X variable above, then tick Y variables in the tree."
          : "Tick variables in the tree to plot them here.";
      this.holder.append(el("p", { class: "empty" }, hint));
      return;
    }
    const fg = cssVar("--causa-fg", "#333");
    const grid = cssVar("--causa-grid", "rgba(128,128,128,0.2)");
    const axis = (lab: string): uPlot.Axis => ({
      stroke: fg,
      label: lab,
      grid: { stroke: grid, width: 1 },
      ticks: { stroke: grid, width: 1 },
      font: "12px sans-serif",
      labelFont: "12px sans-serif",
      size: 56,
    });
    const ysUnit = this.ys.length === 1 ? label(this.vars.get(this.ys[0]), "") : "";
    const yLabel = ysUnit.trim().replace(/^\[|\]$/g, "").length ? ysUnit.trim() : "";
    const p = this.payload;
    let opts: uPlot.Options;
    let data: uPlot.AlignedData;
    if (this.mode === "time") {
      opts = {
        width: this.width(),
        height: HEIGHT,
        scales: { x: { time: false, range: widen } },
        series: [
          { label: "time [s]", value: (_u, v) => fmt(v) },
          ...this.ys.map((name, i) => ({
            label: label(this.vars.get(name), name),
            stroke: PALETTE[i % PALETTE.length],
            width: 1.5,
            spanGaps: false,
            points: { show: false },
            value: (_u: uPlot, v: number | null) => fmt(v),
          })),
        ],
        axes: [axis("time [s]"), axis(yLabel)],
        cursor: { drag: { x: true, y: false, setScale: true } },
        legend: { live: true },
        hooks: { setCursor: [(u) => this.readTime(u)] },
      };
      data = [p.time, ...this.ys.map((n) => p.signals[n])] as unknown as uPlot.AlignedData;
    } else {
      const x = this.x as string;
      opts = {
        mode: 2,
        width: this.width(),
        height: HEIGHT,
        scales: { x: { time: false, auto: true, range: widen }, y: { auto: true, range: widen } },
        series: [
          {},
          ...this.ys.map((name, i) => ({
            label: label(this.vars.get(name), name),
            stroke: PALETTE[i % PALETTE.length],
            width: 1.5,
            paths: xyPaths,
            points: { show: false },
            facets: [
              { scale: "x", auto: true },
              { scale: "y", auto: true },
            ],
          })),
        ] as uPlot.Series[],
        axes: [axis(label(this.vars.get(x), x)), axis(yLabel)],
        cursor: { drag: { x: true, y: true, setScale: true }, points: { show: false } },
        legend: { show: true, live: false },
        hooks: { setCursor: [(u) => this.readXY(u)] },
      };
      data = [null, ...this.ys.map((n) => [p.signals[x], p.signals[n]])] as unknown as uPlot.AlignedData;
    }
    this.uplot = new uPlot(opts, data, this.holder);
    this.installPanAndWheel(this.uplot);
  }

  private readTime(u: uPlot): void {
    const idx = u.cursor.idx;
    if (idx === null || idx === undefined) return;
    const parts = [`time = ${fmt(this.payload.time[idx])} s`];
    for (const name of this.ys) {
      const unit = this.vars.get(name)?.unit;
      parts.push(`${name} = ${fmt(this.payload.signals[name][idx])}${unit ? " " + unit : ""}`);
    }
    this.readout.textContent = parts.join("   ");
  }

  private readXY(u: uPlot): void {
    const left = u.cursor.left ?? -1;
    const top = u.cursor.top ?? -1;
    if (left < 0 || top < 0 || !this.x) return;
    const xv = u.posToVal(left, "x");
    const yv = u.posToVal(top, "y");
    // The nearest sample (in pixels) of the first Y series.
    const xs = this.payload.signals[this.x];
    const ys = this.payload.signals[this.ys[0]];
    let best = -1;
    let bestD = Infinity;
    for (let i = 0; i < xs.length; i++) {
      const a = xs[i];
      const b = ys[i];
      if (a === null || b === null) continue;
      const dx = u.valToPos(a, "x") - left;
      const dy = u.valToPos(b, "y") - top;
      const d = dx * dx + dy * dy;
      if (d < bestD) {
        bestD = d;
        best = i;
      }
    }
    const near = best >= 0 ? `   nearest: time = ${fmt(this.payload.time[best])} s, ${this.x} = ${fmt(xs[best])}, ${this.ys[0]} = ${fmt(ys[best])}` : "";
    this.readout.textContent = `${this.x} = ${fmt(xv)}, y = ${fmt(yv)}${near}`;
  }

  private installPanAndWheel(u: uPlot): void {
    const over = u.over;
    const zoomY = this.mode === "xy";
    over.addEventListener(
      "wheel",
      (e) => {
        e.preventDefault();
        const f = e.deltaY < 0 ? 0.8 : 1.25;
        const rect = over.getBoundingClientRect();
        const zoom = (key: "x" | "y", pos: number) => {
          const s = u.scales[key];
          if (s.min === undefined || s.max === undefined || s.min === null || s.max === null) return;
          const at = u.posToVal(pos, key);
          u.setScale(key, { min: at - (at - s.min) * f, max: at + (s.max - at) * f });
        };
        zoom("x", e.clientX - rect.left);
        if (zoomY) zoom("y", e.clientY - rect.top);
      },
      { passive: false },
    );
    over.addEventListener(
      "mousedown",
      (e) => {
        if (!(e.shiftKey || e.button === 1)) return;
        e.preventDefault();
        e.stopPropagation();
        const sx = u.scales.x;
        const sy = u.scales.y;
        if (sx.min == null || sx.max == null || sy.min == null || sy.max == null) return;
        const start = { x: e.clientX, y: e.clientY, x0: sx.min, x1: sx.max, y0: sy.min, y1: sy.max };
        const w = over.clientWidth || 1;
        const h = over.clientHeight || 1;
        const move = (m: MouseEvent) => {
          const dx = ((m.clientX - start.x) / w) * (start.x1 - start.x0);
          u.setScale("x", { min: start.x0 - dx, max: start.x1 - dx });
          const dy = ((m.clientY - start.y) / h) * (start.y1 - start.y0);
          u.setScale("y", { min: start.y0 + dy, max: start.y1 + dy });
        };
        const up = () => {
          window.removeEventListener("mousemove", move);
          window.removeEventListener("mouseup", up);
        };
        window.addEventListener("mousemove", move);
        window.addEventListener("mouseup", up);
      },
      true,
    );
  }
}
