// The parameter panel: every parameter with its value and unit, editable;
// "Re-run" sends the changed values to the host as a `rerun` message (the
// view itself never simulates).

import type { ParameterInfo } from "./payload";
import { el } from "./dom";
import { post } from "./host";

export class ParameterPanel {
  readonly root: HTMLElement;
  private inputs = new Map<string, HTMLInputElement>();
  private status: HTMLElement;
  private cancel: HTMLButtonElement;

  constructor(private parameters: ParameterInfo[]) {
    const filter = el("input", { type: "search", class: "search", placeholder: "Filter parameters…", "data-role": "param-filter" });
    const body = el("tbody");
    for (const p of parameters) {
      const input = el("input", {
        type: "text",
        inputmode: "decimal",
        class: "param-value",
        "data-name": p.name,
        value: p.value === null ? "" : String(p.value),
        "aria-label": `value of ${p.name}`,
      });
      input.addEventListener("input", () => {
        const ok = input.value.trim() === "" || Number.isFinite(Number(input.value));
        input.classList.toggle("invalid", !ok);
        input.classList.toggle("changed", this.changed(p, input));
      });
      this.inputs.set(p.name, input);
      const row = el(
        "tr",
        { "data-param": p.name },
        el("td", { class: "pname", title: p.description ?? "" }, p.name),
        el("td", {}, input),
        el("td", { class: "unit" }, p.unit ?? ""),
        el("td", { class: "desc" }, p.description ?? ""),
      );
      body.append(row);
    }
    filter.addEventListener("input", () => {
      const q = filter.value.trim().toLowerCase();
      for (const row of body.querySelectorAll<HTMLElement>("tr")) {
        const name = (row.dataset.param ?? "").toLowerCase();
        row.hidden = q !== "" && !name.includes(q) && !(row.textContent ?? "").toLowerCase().includes(q);
      }
    });
    const rerun = el("button", { type: "button", "data-role": "rerun" }, "Re-run with these parameters");
    rerun.addEventListener("click", () => this.rerun());
    const reset = el("button", { type: "button", "data-role": "reset-params" }, "Reset");
    reset.addEventListener("click", () => {
      for (const p of parameters) {
        const i = this.inputs.get(p.name);
        if (i) {
          i.value = p.value === null ? "" : String(p.value);
          i.classList.remove("changed", "invalid");
        }
      }
    });
    // Shown while a re-run is in flight: asks the host to stop it.
    this.cancel = el("button", { type: "button", "data-role": "cancel-run", hidden: "" }, "Cancel run");
    this.cancel.addEventListener("click", () => {
      post({ type: "cancel" });
      this.running(false, "Cancel requested.");
    });
    this.status = el("span", { class: "param-status", "aria-live": "polite" });
    const table = el(
      "table",
      { class: "params" },
      el("thead", {}, el("tr", {}, el("th", {}, "name"), el("th", {}, "value"), el("th", {}, "unit"), el("th", {}, "description"))),
      body,
    );
    this.root = el(
      "details",
      { class: "parameters", open: "" },
      el("summary", {}, `Parameters (${parameters.length})`),
      filter,
      el("div", { class: "params-scroll" }, table),
      el("div", { class: "param-actions" }, rerun, reset, this.cancel, this.status),
    );
  }

  private changed(p: ParameterInfo, input: HTMLInputElement): boolean {
    const v = Number(input.value);
    return input.value.trim() !== "" && Number.isFinite(v) && v !== p.value;
  }

  /** The changed values; posts `rerun` when there are no invalid entries. */
  rerun(): Record<string, number> | null {
    const out: Record<string, number> = {};
    for (const p of this.parameters) {
      const input = this.inputs.get(p.name);
      if (!input) continue;
      if (input.classList.contains("invalid")) {
        this.status.textContent = `Invalid value for ${p.name}.`;
        return null;
      }
      if (this.changed(p, input)) out[p.name] = Number(input.value);
    }
    post({ type: "rerun", parameters: out });
    const n = Object.keys(out).length;
    this.running(true, n === 0 ? "Re-run requested." : `Re-run requested with ${n} changed parameter${n > 1 ? "s" : ""}.`);
    return out;
  }

  /** Shows or hides "Cancel run" (the host's `running` message, or a click). */
  running(on: boolean, status?: string): void {
    this.cancel.hidden = !on;
    if (status !== undefined) this.status.textContent = status;
  }
}
