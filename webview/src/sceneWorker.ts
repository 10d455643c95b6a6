// The scene script sandbox: this prelude and the user's `Model.scene.js`
// run together in a dedicated Web Worker (no DOM, and the view's CSP leaves
// it no network, no eval and no importScripts). The script describes
// objects and an update function; the worker evaluates the update at every
// output point and posts back plain numbers (positions, rotations, scales),
// which the page applies to its Three.js scene. Nothing the script returns
// is ever executed or inserted as markup.

interface Obj {
  name: string;
  kind: "box" | "sphere" | "cylinder";
  size: number[];
  color: string;
  position: number[];
  rotation: number[];
  scale: number[];
}

interface Ctx {
  objects: Obj[];
  updates: ((v: Record<string, number>, t: number, k: number) => void)[];
  camera: { position: number[]; target: number[] } | null;
  grid: { size: number; divisions: number } | null;
}

// The worker's global scope, typed by what this file uses (the page's
// tsconfig has the DOM library, not the worker one).
const scope = self as unknown as {
  onmessage: ((e: MessageEvent) => void) | null;
  postMessage(message: unknown, transfer?: Transferable[]): void;
  __causaSceneRun?: (scene: unknown) => void;
};

const COLOR = /^#[0-9a-fA-F]{3,8}$|^[a-zA-Z]{3,20}$/;

function vec(v: unknown, fallback: number[]): number[] {
  if (!Array.isArray(v)) return fallback.slice();
  return fallback.map((f, i) => (typeof v[i] === "number" && Number.isFinite(v[i]) ? v[i] : f));
}

function num(v: unknown, fallback: number): number {
  return typeof v === "number" && Number.isFinite(v) && v > 0 ? v : fallback;
}

function makeApi(ctx: Ctx) {
  const add = (kind: Obj["kind"], name: unknown, opts: Record<string, unknown> | undefined, size: number[]): Obj => {
    const color = typeof opts?.color === "string" && COLOR.test(opts.color) ? opts.color : "#4f8ef7";
    const o: Obj = {
      name: String(name ?? kind).slice(0, 200),
      kind,
      size,
      color,
      position: vec(opts?.position, [0, 0, 0]),
      rotation: vec(opts?.rotation, [0, 0, 0]),
      scale: vec(opts?.scale, [1, 1, 1]),
    };
    ctx.objects.push(o);
    return o;
  };
  return Object.freeze({
    box: (name: unknown, o?: Record<string, unknown>) => add("box", name, o, vec(o?.size, [0.3, 0.3, 0.3])),
    sphere: (name: unknown, o?: Record<string, unknown>) => add("sphere", name, o, [num(o?.radius, 0.2)]),
    cylinder: (name: unknown, o?: Record<string, unknown>) =>
      add("cylinder", name, o, [num(o?.radius, 0.1), num(o?.height, 0.5)]),
    camera: (o?: Record<string, unknown>) => {
      ctx.camera = { position: vec(o?.position, [3, 2, 4]), target: vec(o?.target, [0, 0, 0]) };
    },
    grid: (o?: Record<string, unknown>) => {
      ctx.grid = { size: num(o?.size, 4), divisions: Math.min(200, Math.round(num(o?.divisions, 8))) };
    },
    update: (f: unknown) => {
      if (typeof f === "function") ctx.updates.push(f as Ctx["updates"][number]);
    },
  });
}

scope.onmessage = (e: MessageEvent) => {
  const { time, signals } = e.data as { time: (number | null)[]; signals: Record<string, (number | null)[]> };
  const ctx: Ctx = { objects: [], updates: [], camera: null, grid: null };
  try {
    const run = scope.__causaSceneRun;
    if (typeof run !== "function") throw new Error("the scene script did not load");
    run(makeApi(ctx));
    const n = time.length;
    const m = ctx.objects.length;
    const frames = new Float32Array(n * m * 9);
    let k = 0;
    const values = new Proxy({} as Record<string, number>, {
      get: (_t, name) => {
        const col = typeof name === "string" ? signals[name] : undefined;
        const v = col ? col[k] : undefined;
        return typeof v === "number" ? v : NaN;
      },
      has: (_t, name) => typeof name === "string" && name in signals,
    });
    for (k = 0; k < n; k++) {
      for (const f of ctx.updates) f(values, time[k] ?? NaN, k);
      for (let j = 0; j < m; j++) {
        const o = ctx.objects[j];
        const base = (k * m + j) * 9;
        const parts = [vec(o.position, [0, 0, 0]), vec(o.rotation, [0, 0, 0]), vec(o.scale, [1, 1, 1])];
        for (let q = 0; q < 3; q++) for (let r = 0; r < 3; r++) frames[base + q * 3 + r] = parts[q][r];
      }
    }
    const objects = ctx.objects.map((o) => ({ name: o.name, kind: o.kind, size: o.size, color: o.color }));
    scope.postMessage({ ok: true, objects, frames, camera: ctx.camera, grid: ctx.grid }, [frames.buffer]);
  } catch (err) {
    scope.postMessage({ ok: false, error: String((err as Error)?.message ?? err) });
  }
};
