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
  const signals: Record<string, (number | null)[]> = Object.create(null);
  for (const [name, col] of Object.entries(signalsRaw as Record<string, unknown>)) {
    const values = nums(col, `signals[${name}]`);
    if (values.length !== time.length) throw new Error(`signals[${name}]: ${values.length} values for ${time.length} times`);
    signals[name] = values;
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
