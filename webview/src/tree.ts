// The variable tree: the component hierarchy of the result's names
// (`a.b[2].c`, `der(a.x)` under `a`), lazily rendered, with a search that
// shows the matching variables and their ancestors. Ticking a variable adds
// it to the active plot pane.

import type { VariableInfo } from "./payload";
import { pathOf } from "./payload";
import { el } from "./dom";

interface Node {
  label: string;
  path: string;
  children: Map<string, Node>;
  variable?: VariableInfo;
}

const MAX_MATCHES = 400;

export class VariableTree {
  readonly root: HTMLElement;
  private list: HTMLElement;
  private status: HTMLElement;
  private top: Node = { label: "", path: "", children: new Map() };
  private query = "";

  constructor(
    variables: VariableInfo[],
    private isChecked: (name: string) => boolean,
    private onToggle: (name: string, on: boolean) => void,
  ) {
    for (const v of variables) {
      if (v.kind === "parameter" || v.kind === "constant") continue;
      let node = this.top;
      const parts = pathOf(v.name);
      parts.forEach((part, i) => {
        let next = node.children.get(part);
        if (!next) {
          next = { label: part, path: parts.slice(0, i + 1).join("."), children: new Map() };
          node.children.set(part, next);
        }
        node = next;
      });
      node.variable = v;
    }
    const search = el("input", {
      type: "search",
      class: "search",
      placeholder: "Search variables…",
      "aria-label": "Search variables",
      "data-role": "search",
    });
    search.addEventListener("input", () => {
      this.query = search.value.trim().toLowerCase();
      this.render();
    });
    this.status = el("div", { class: "tree-status" });
    this.list = el("div", { class: "tree", role: "tree" });
    this.root = el("div", { class: "variables" }, search, this.status, this.list);
    this.render();
  }

  /** Re-reads the check marks (after the active pane changed). */
  refresh(): void {
    for (const box of this.list.querySelectorAll<HTMLInputElement>("input[type=checkbox]")) {
      box.checked = this.isChecked(box.dataset.name ?? "");
    }
  }

  private render(): void {
    this.list.replaceChildren();
    if (!this.query) {
      this.status.textContent = "";
      this.list.append(this.children(this.top, false));
      return;
    }
    const matches: Node[] = [];
    const walk = (n: Node) => {
      if (matches.length >= MAX_MATCHES) return;
      const v = n.variable;
      if (v && (v.name.toLowerCase().includes(this.query) || (v.description ?? "").toLowerCase().includes(this.query))) {
        matches.push(n);
      }
      for (const c of n.children.values()) walk(c);
    };
    walk(this.top);
    this.status.textContent =
      matches.length === 0
        ? "No variable matches."
        : `${matches.length}${matches.length >= MAX_MATCHES ? "+" : ""} matching`;
    // The matches with their ancestors, expanded.
    const keep = new Set<Node>();
    const ancestors = (target: Node, n: Node, trail: Node[]): boolean => {
      if (n === target) {
        trail.forEach((t) => keep.add(t));
        keep.add(n);
        return true;
      }
      for (const c of n.children.values()) if (ancestors(target, c, [...trail, n])) return true;
      return false;
    };
    for (const m of matches) ancestors(m, this.top, []);
    this.list.append(this.children(this.top, true, keep));
  }

  private children(n: Node, open: boolean, keep?: Set<Node>): HTMLElement {
    const ul = el("ul", { role: "group" });
    const sorted = [...n.children.values()].sort((a, b) => a.label.localeCompare(b.label, undefined, { numeric: true }));
    for (const c of sorted) {
      if (keep && !keep.has(c)) continue;
      ul.append(this.item(c, open, keep));
    }
    return ul;
  }

  private item(n: Node, open: boolean, keep?: Set<Node>): HTMLElement {
    const li = el("li", { role: "treeitem" });
    if (n.variable) li.append(this.leaf(n.variable, n.label));
    if (n.children.size > 0) {
      const summary = el("summary", {}, el("span", { class: "group" }, n.label));
      const details = el("details", { "data-path": n.path }, summary);
      let filled = false;
      const fill = () => {
        if (filled) return;
        filled = true;
        details.append(this.children(n, open, keep));
      };
      if (open) {
        details.open = true;
        fill();
      }
      details.addEventListener("toggle", () => details.open && fill());
      li.append(details);
    }
    return li;
  }

  private leaf(v: VariableInfo, text: string): HTMLElement {
    const box = el("input", { type: "checkbox", "data-name": v.name });
    box.checked = this.isChecked(v.name);
    box.addEventListener("change", () => this.onToggle(v.name, box.checked));
    const title = [v.name, v.kind, v.unit ? `[${v.unit}]` : "", v.description ?? ""].filter(Boolean).join(" · ");
    return el(
      "label",
      { class: `leaf kind-${v.kind}`, title, "data-variable": v.name },
      box,
      el("span", { class: "name" }, text),
      v.unit ? el("span", { class: "unit" }, v.unit) : null,
      v.description ? el("span", { class: "desc" }, v.description) : null,
    );
  }
}
