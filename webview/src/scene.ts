// The 3D view: a Three.js scene driven by the user's scene script. The
// script runs in a Web Worker built from this page's prelude
// (sceneWorker.ts) plus the script text; the page receives only numbers
// per object and frame, and animates them with play, pause, scrub and speed.

import {
  AmbientLight,
  BoxGeometry,
  Color,
  CylinderGeometry,
  DirectionalLight,
  GridHelper,
  Mesh,
  MeshStandardMaterial,
  PerspectiveCamera,
  Scene,
  SphereGeometry,
  Vector3,
  WebGLRenderer,
} from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import type { Payload } from "./payload";
import { el } from "./dom";

declare const __SCENE_WORKER__: string;

interface SceneObject {
  name: string;
  kind: "box" | "sphere" | "cylinder";
  size: number[];
  color: string;
}

interface WorkerReply {
  ok: boolean;
  error?: string;
  objects?: SceneObject[];
  frames?: Float32Array;
  camera?: { position: number[]; target: number[] } | null;
  grid?: { size: number; divisions: number } | null;
}

const SPEEDS = [0.1, 0.25, 0.5, 1, 2, 4, 10];
/** A scene script that takes longer than this is stopped. */
const SCRIPT_TIMEOUT_MS = 10_000;

export class SceneView {
  readonly root: HTMLElement;
  readonly canvas: HTMLCanvasElement;
  state: "empty" | "loading" | "ready" | "error" = "empty";
  playing = false;
  speed = 1;
  /** The simulation time shown. */
  t: number;
  /** Rendered frames (for tests: it grows while playing). */
  renders = 0;
  private renderer: WebGLRenderer | null = null;
  private scene = new Scene();
  private camera = new PerspectiveCamera(45, 16 / 9, 0.01, 1000);
  private controls: OrbitControls | null = null;
  private meshes: Mesh[] = [];
  private frames: Float32Array | null = null;
  private status: HTMLElement;
  private scrub: HTMLInputElement;
  private timeLabel: HTMLElement;
  private playButton: HTMLButtonElement;
  private worker: Worker | null = null;
  private last = 0;
  private t0: number;
  private t1: number;
  private times: number[];

  constructor(private payload: Payload, private requestScene: () => void) {
    this.times = payload.time.map((t) => t ?? NaN);
    this.t0 = this.times[0] ?? 0;
    this.t1 = this.times[this.times.length - 1] ?? 1;
    this.t = this.t0;
    this.canvas = el("canvas", { class: "scene-canvas", "data-role": "scene-canvas", width: "800", height: "450" });
    this.playButton = el("button", { type: "button", "data-role": "play" }, "Play");
    this.playButton.addEventListener("click", () => (this.playing ? this.pause() : this.play()));
    this.scrub = el("input", { type: "range", min: "0", max: "1000", value: "0", step: "1", "data-role": "scrub", "aria-label": "time" });
    this.scrub.addEventListener("input", () => {
      this.seek(this.t0 + (Number(this.scrub.value) / 1000) * (this.t1 - this.t0));
    });
    const speed = el("select", { "data-role": "speed", "aria-label": "speed" });
    for (const s of SPEEDS) speed.append(el("option", { value: String(s) }, `${s}×`));
    speed.value = "1";
    speed.addEventListener("change", () => (this.speed = Number(speed.value)));
    this.timeLabel = el("span", { class: "scene-time" });
    const edit = el("button", { type: "button", "data-role": "open-scene" }, "Open scene script");
    edit.addEventListener("click", () => this.requestScene());
    this.status = el("div", { class: "scene-status", "aria-live": "polite" }, "No scene script loaded.");
    this.root = el(
      "section",
      { class: "scene", "data-state": "empty" },
      el("div", { class: "scene-controls" }, this.playButton, this.scrub, speed, this.timeLabel, edit),
      this.status,
      this.canvas,
    );
  }

  private setState(s: SceneView["state"], message: string): void {
    this.state = s;
    this.root.dataset.state = s;
    this.status.textContent = message;
  }

  /** Runs `source` in the sandbox and builds the scene from its objects. */
  load(source: string, name = "scene script"): Promise<void> {
    this.pause();
    this.worker?.terminate();
    this.setState("loading", `Running ${name}…`);
    const text = `${__SCENE_WORKER__}\nself.__causaSceneRun = function (scene) {\n"use strict";\n${source}\n};\n`;
    const url = URL.createObjectURL(new Blob([text], { type: "text/javascript" }));
    const worker = new Worker(url);
    this.worker = worker;
    return new Promise((resolve) => {
      const done = (msg: string | null, reply?: WorkerReply) => {
        clearTimeout(timer);
        worker.terminate();
        URL.revokeObjectURL(url);
        if (this.worker !== worker) return resolve();
        this.worker = null;
        if (msg !== null || !reply) this.setState("error", `Scene script error: ${msg ?? "no reply"}`);
        else {
          this.build(reply);
          this.setState("ready", `${name}: ${reply.objects?.length ?? 0} objects, ${this.times.length} frames.`);
        }
        resolve();
      };
      const timer = setTimeout(() => done(`stopped after ${SCRIPT_TIMEOUT_MS / 1000} s`), SCRIPT_TIMEOUT_MS);
      worker.onmessage = (e: MessageEvent<WorkerReply>) => (e.data?.ok ? done(null, e.data) : done(String(e.data?.error ?? "failed")));
      worker.onerror = (e) => {
        e.preventDefault();
        done(e.message || "the script does not load");
      };
      worker.postMessage({ time: this.payload.time, signals: this.payload.signals });
    });
  }

  private ensureRenderer(): WebGLRenderer {
    if (!this.renderer) {
      this.renderer = new WebGLRenderer({ canvas: this.canvas, antialias: true, preserveDrawingBuffer: true });
      this.renderer.setPixelRatio(1);
      this.controls = new OrbitControls(this.camera, this.canvas);
      this.controls.addEventListener("change", () => this.render());
    }
    return this.renderer;
  }

  private build(reply: WorkerReply): void {
    const renderer = this.ensureRenderer();
    const bg = getComputedStyle(document.documentElement).getPropertyValue("--causa-scene-bg").trim() || "#20232a";
    this.scene = new Scene();
    this.scene.background = new Color(bg);
    this.scene.add(new AmbientLight(0xffffff, 0.6));
    const sun = new DirectionalLight(0xffffff, 1.6);
    sun.position.set(3, 5, 4);
    this.scene.add(sun);
    if (reply.grid) this.scene.add(new GridHelper(reply.grid.size, reply.grid.divisions, 0x888888, 0x555555));
    this.meshes = (reply.objects ?? []).map((o) => {
      const geometry =
        o.kind === "sphere"
          ? new SphereGeometry(o.size[0], 32, 16)
          : o.kind === "cylinder"
            ? new CylinderGeometry(o.size[0], o.size[0], o.size[1], 32)
            : new BoxGeometry(o.size[0], o.size[1], o.size[2]);
      const mesh = new Mesh(geometry, new MeshStandardMaterial({ color: new Color(o.color), roughness: 0.5 }));
      mesh.name = o.name;
      this.scene.add(mesh);
      return mesh;
    });
    this.frames = reply.frames ?? null;
    const cam = reply.camera ?? { position: [3, 2.5, 4], target: [0, 0.5, 0] };
    this.camera.position.set(cam.position[0], cam.position[1], cam.position[2]);
    this.controls?.target.copy(new Vector3(cam.target[0], cam.target[1], cam.target[2]));
    this.controls?.update();
    const w = this.canvas.clientWidth || 800;
    const h = this.canvas.clientHeight || 450;
    renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.seek(this.t0);
  }

  /** The frame pair around `t` and the blend between them. */
  private locate(t: number): [number, number, number] {
    const ts = this.times;
    let lo = 0;
    let hi = ts.length - 1;
    if (hi <= 0 || t <= ts[0]) return [0, 0, 0];
    if (t >= ts[hi]) return [hi, hi, 0];
    while (hi - lo > 1) {
      const mid = (lo + hi) >> 1;
      if (ts[mid] <= t) lo = mid;
      else hi = mid;
    }
    const span = ts[hi] - ts[lo];
    return [lo, hi, span > 0 ? (t - ts[lo]) / span : 0];
  }

  seek(t: number): void {
    this.t = Math.min(this.t1, Math.max(this.t0, t));
    const frames = this.frames;
    const m = this.meshes.length;
    if (frames && m > 0) {
      const [a, b, f] = this.locate(this.t);
      for (let j = 0; j < m; j++) {
        const pa = (a * m + j) * 9;
        const pb = (b * m + j) * 9;
        const v = (q: number) => frames[pa + q] * (1 - f) + frames[pb + q] * f;
        const mesh = this.meshes[j];
        mesh.position.set(v(0), v(1), v(2));
        mesh.rotation.set(v(3), v(4), v(5));
        mesh.scale.set(v(6), v(7), v(8));
      }
    }
    const span = this.t1 - this.t0;
    this.scrub.value = String(span > 0 ? Math.round(((this.t - this.t0) / span) * 1000) : 0);
    this.timeLabel.textContent = `t = ${this.t.toFixed(3)} s`;
    this.render();
  }

  private render(): void {
    if (!this.renderer || this.state === "error") return;
    this.renderer.render(this.scene, this.camera);
    this.renders++;
  }

  play(): void {
    if (this.playing || !this.frames) return;
    if (this.t >= this.t1) this.t = this.t0;
    this.playing = true;
    this.playButton.textContent = "Pause";
    this.last = performance.now();
    const step = (now: number) => {
      if (!this.playing) return;
      const dt = (now - this.last) / 1000;
      this.last = now;
      this.seek(this.t + dt * this.speed);
      if (this.t >= this.t1) {
        this.pause();
        return;
      }
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }

  pause(): void {
    this.playing = false;
    this.playButton.textContent = "Play";
  }
}
