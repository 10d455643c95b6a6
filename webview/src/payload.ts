// The result payload (schema "causa-result/1", webview/README.md): what
// `causa simulate -o RESULT.json` writes and the server hands to the view.
// The view only reads it; nothing in it is ever executed or parsed as HTML.

export type Kind =
  | "state"
  | "derivative"
  | "algebraic"
  | "discrete"
  | "parameter"
  | "constant"
  | "alias"
  | "other";

export interface VariableInfo {
  name: string;
  kind: Kind;
  unit?: string;
  description?: string;
  alias_of?: string;
  negated?: boolean;
}

export interface ParameterInfo {
  name: string;
  value: number | null;
  unit?: string;
  description?: string;
}

export interface Payload {
  schema: string;
  model: string;
  experiment?: { start: number; stop: number; interval?: number; tolerance: number };
  time: (number | null)[];
  signals: Record<string, (number | null)[]>;
  variables: VariableInfo[];
  parameters: ParameterInfo[];
  events?: number[];
}

export const SCHEMA = "causa-result/1";

const KINDS = new Set<string>([
  "state",
  "derivative",
  "algebraic",
  "discrete",
  "parameter",
  "constant",
  "alias",
  "other",
]);

function str(v: unknown): string | undefined {
  return typeof v === "string" ? v : undefined;
}

function nums(v: unknown, what: string): (number | null)[] {
  if (!Array.isArray(v)) throw new Error(`${what}: not an array`);
  return v.map((x) => (typeof x === "number" && Number.isFinite(x) ? x : null));
}

/** Checks and normalises an untrusted payload (from a message or a file). */
export function parsePayload(raw: unknown): Payload {
  if (typeof raw !== "object" || raw === null) throw new Error("payload: not an object");
  const o = raw as Record<string, unknown>;
  const schema = str(o.schema) ?? SCHEMA;
  if (!schema.startsWith("causa-result/")) throw new Error(`payload: unknown schema ${schema}`);
  const time = nums(o.time, "time");
  const signalsRaw = o.signals;
  if (typeof signalsRaw !== "object" || signalsRaw === null) throw new Error("signals: not an object");
  const given: Record<string, (number | null)[]> = Object.create(null);
  for (const [name, col] of Object.entries(signalsRaw as Record<string, unknown>)) {
    const values = nums(col, `signals[${name}]`);
    if (values.length !== time.length) throw new Error(`signals[${name}]: ${values.length} values for ${time.length} times`);
    given[name] = values;
  }
  // An alias's series may be left out (the editor's server does, to send
  // less): it is its `alias_of`'s, negated when `negated`. Rebuilt in the
  // variables' (column) order, then the signals no variable describes.
  const signals: Record<string, (number | null)[]> = Object.create(null);
  for (const v of Array.isArray(o.variables) ? o.variables : []) {
    if (typeof v !== "object" || v === null) continue;
    const r = v as Record<string, unknown>;
    const name = str(r.name);
    if (name === undefined || name in signals) continue;
    if (name in given) {
      signals[name] = given[name];
      continue;
    }
    const of = str(r.alias_of);
    const target = of !== undefined ? given[of] : undefined;
    if (target === undefined) continue;
    signals[name] = r.negated === true ? target.map((x) => (x === null ? null : -x)) : target;
  }
  for (const [name, values] of Object.entries(given)) {
    if (!(name in signals)) signals[name] = values;
  }
  const described = new Map<string, VariableInfo>();
  for (const v of Array.isArray(o.variables) ? o.variables : []) {
    if (typeof v !== "object" || v === null) continue;
    const r = v as Record<string, unknown>;
    const name = str(r.name);
    if (name === undefined || !(name in signals)) continue;
    const kind = str(r.kind);
    described.set(name, {
      name,
      kind: kind !== undefined && KINDS.has(kind) ? (kind as Kind) : "other",
      unit: str(r.unit),
      description: str(r.description),
      alias_of: str(r.alias_of),
      negated: r.negated === true,
    });
  }
  // Every signal is a variable, in the variables' order, then the rest.
  const variables: VariableInfo[] = [...described.values()];
  for (const name of Object.keys(signals)) {
    if (!described.has(name)) variables.push({ name, kind: "other" });
  }
  const parameters: ParameterInfo[] = [];
  for (const p of Array.isArray(o.parameters) ? o.parameters : []) {
    if (typeof p !== "object" || p === null) continue;
    const r = p as Record<string, unknown>;
    const name = str(r.name);
    if (name === undefined) continue;
    parameters.push({
      name,
      value: typeof r.value === "number" && Number.isFinite(r.value) ? r.value : null,
      unit: str(r.unit),
      description: str(r.description),
    });
  }
  const e = o.experiment as Record<string, unknown> | undefined;
  const experiment =
    e && typeof e.start === "number" && typeof e.stop === "number"
      ? {
          start: e.start,
          stop: e.stop,
          interval: typeof e.interval === "number" ? e.interval : undefined,
          tolerance: typeof e.tolerance === "number" ? e.tolerance : 0,
        }
      : undefined;
  return {
    schema,
    model: str(o.model) ?? "",
    experiment,
    time,
    signals,
    variables,
    parameters,
    events: Array.isArray(o.events) ? nums(o.events, "events").filter((x): x is number => x !== null) : [],
  };
}

/** `a.b[2].c` → ["a", "b[2]", "c"]; `der(a.b)` → ["a", "der(b)"]. */
export function pathOf(name: string): string[] {
  const der = /^der\((.*)\)$/.exec(name);
  if (der) {
    const inner = pathOf(der[1]);
    inner[inner.length - 1] = `der(${inner[inner.length - 1]})`;
    return inner;
  }
  const parts: string[] = [];
  let depth = 0;
  let quoted = false;
  let cur = "";
  for (const c of name) {
    if (c === "'" ) quoted = !quoted;
    if (!quoted) {
      if (c === "[" || c === "(") depth++;
      if (c === "]" || c === ")") depth--;
      if (c === "." && depth === 0) {
        parts.push(cur);
        cur = "";
        continue;
      }
    }
    cur += c;
  }
  parts.push(cur);
  return parts;
}

/** CSV of `names` (time first), quoting names as the CSV writer does. */
export function toCsv(p: Payload, names: string[]): string {
  const quote = (s: string) => (/[",\n]/.test(s) ? `"${s.replace(/"/g, '""')}"` : s);
  const lines = [["time", ...names].map(quote).join(",")];
  const cols = names.map((n) => p.signals[n]);
  for (let k = 0; k < p.time.length; k++) {
    const row = [fmt(p.time[k])];
    for (const c of cols) row.push(fmt(c[k]));
    lines.push(row.join(","));
  }
  return lines.join("\n") + "\n";
}

function fmt(v: number | null): string {
  return v === null ? "NaN" : String(v);
}

/**
 * MAT v4 bytes of `names` in the Dymola/OpenModelica layout the CLI writes
 * (`compiler/causa-sim/src/result.rs`, `write_mat`): `Aclass`, `name`,
 * `description`, `dataInfo`, `data_1` (time and the parameters at start and
 * stop), `data_2` (time and the signals, one column per time point).
 * Little-endian; a missing value is NaN.
 */
export function toMat(p: Payload, names: string[]): Uint8Array {
  const enc = new TextEncoder();
  const chunks: Uint8Array[] = [];
  const header = (type: number, rows: number, cols: number, name: string) => {
    const n = enc.encode(name);
    const h = new DataView(new ArrayBuffer(20));
    [type, rows, cols, 0, n.length + 1].forEach((v, i) => h.setInt32(i * 4, v, true));
    chunks.push(new Uint8Array(h.buffer), n, new Uint8Array([0]));
  };
  // Type 51 text; `transposed`: one string per column (binTrans).
  const text = (name: string, strings: string[], transposed: boolean) => {
    const bytes = strings.map((s) => enc.encode(s));
    const len = Math.max(1, ...bytes.map((b) => b.length));
    const padded = bytes.map((b) => {
      const out = new Uint8Array(len).fill(0x20);
      out.set(b);
      return out;
    });
    if (transposed) {
      header(51, len, strings.length, name);
      padded.forEach((b) => chunks.push(b));
    } else {
      header(51, strings.length, len, name);
      const out = new Uint8Array(len * strings.length);
      for (let c = 0; c < len; c++) for (let r = 0; r < strings.length; r++) out[c * strings.length + r] = padded[r][c];
      chunks.push(out);
    }
  };
  const doubles = (values: number[]) => {
    const v = new DataView(new ArrayBuffer(values.length * 8));
    values.forEach((x, i) => v.setFloat64(i * 8, x, true));
    chunks.push(new Uint8Array(v.buffer));
  };
  const params = p.parameters;
  const signals = names.filter((n) => p.signals[n] !== undefined);
  const described = new Map(p.variables.map((v) => [v.name, v]));
  const description = (name: string, unit?: string, desc?: string) =>
    [desc ?? "", unit ? `[${unit}]` : ""].filter((s) => s !== "").join(" ");
  text("Aclass", ["Atrajectory", "1.1", "", "binTrans"], false);
  text("name", ["time", ...params.map((q) => q.name), ...signals], true);
  text(
    "description",
    [
      "Time in [s]",
      ...params.map((q) => description(q.name, q.unit, q.description)),
      ...signals.map((n) => description(n, described.get(n)?.unit, described.get(n)?.description)),
    ],
    true,
  );
  const info: number[] = [0, 1, 0, -1];
  params.forEach((_, k) => info.push(1, k + 2, 0, 0));
  signals.forEach((_, k) => info.push(2, k + 2, 0, -1));
  header(20, 4, 1 + params.length + signals.length, "dataInfo");
  const iv = new DataView(new ArrayBuffer(info.length * 4));
  info.forEach((x, i) => iv.setInt32(i * 4, x, true));
  chunks.push(new Uint8Array(iv.buffer));
  const num = (v: number | null | undefined) => (typeof v === "number" ? v : NaN);
  const t0 = num(p.time[0]);
  const t1 = num(p.time[p.time.length - 1]);
  header(0, 1 + params.length, 2, "data_1");
  for (const t of [t0, t1]) doubles([t, ...params.map((q) => num(q.value))]);
  header(0, 1 + signals.length, p.time.length, "data_2");
  const cols = signals.map((n) => p.signals[n]);
  for (let k = 0; k < p.time.length; k++) doubles([num(p.time[k]), ...cols.map((c) => num(c[k]))]);
  const total = chunks.reduce((s, c) => s + c.length, 0);
  const out = new Uint8Array(total);
  let at = 0;
  for (const c of chunks) {
    out.set(c, at);
    at += c.length;
  }
  return out;
}

/** Base64 of bytes (for messages to the host, which carry JSON only). */
export function toBase64(bytes: Uint8Array): string {
  let s = "";
  for (let i = 0; i < bytes.length; i += 0x8000) s += String.fromCharCode(...bytes.subarray(i, i + 0x8000));
  return btoa(s);
}
