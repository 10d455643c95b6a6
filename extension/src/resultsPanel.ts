// The results panel and the simulation commands: "Modelica: Simulate"
// (`modelica.simulate`, through the server's `modelica/simulate`) shows the
// bundled results webview (media/results.js, built from webview/) under a
// strict CSP with a fresh nonce; "Modelica: Export HTML report"
// (`modelica.exportHtmlReport`) runs `causa simulate FILE --html OUT`.
//
// Trust (DESIGN.md): in Restricted Mode none of this runs: no simulation
// request, no process, no scene script is sent to the webview.
import * as vscode from "vscode";
import * as path from "node:path";
import * as os from "node:os";
import { execFile } from "node:child_process";
import type { LanguageClient } from "vscode-languageclient/node";
import { makeNonce, renderPage } from "./resultsPage";
import { findServer } from "./serverPath";

export const RESTRICTED =
  "Causa does not simulate, export reports or run scene scripts in Restricted Mode. Trust this workspace to enable them.";

interface SimulateAnswer {
  model: string;
  ok: boolean;
  rerun: boolean;
  payload: unknown;
  report: { error?: { message?: string; phase?: string } };
}

type FromView =
  | { type: "ready" }
  | { type: "rerun"; parameters: Record<string, number> }
  | { type: "exportCsv"; name: string; csv: string }
  | { type: "exportMat"; name: string; base64: string }
  | { type: "cancel" }
  | { type: "openScene" }
  | { type: "createScene"; source: string };

function modelicaDocument(uri?: vscode.Uri): vscode.TextDocument | undefined {
  if (uri) return vscode.workspace.textDocuments.find((d) => d.uri.toString() === uri.toString());
  const doc = vscode.window.activeTextEditor?.document;
  return doc && doc.languageId === "modelica" ? doc : undefined;
}

export function registerResults(
  context: vscode.ExtensionContext,
  client: () => LanguageClient | undefined,
): void {
  context.subscriptions.push(
    // From the palette (the active editor), the explorer (a Uri) or the
    // server's "Simulate" code lens (the document URI and the model name).
    vscode.commands.registerCommand("modelica.simulate", async (target?: vscode.Uri | string, model?: string) => {
      const uri = typeof target === "string" ? vscode.Uri.parse(target) : target;
      if (!vscode.workspace.isTrusted) {
        void vscode.window.showWarningMessage(RESTRICTED);
        return;
      }
      const doc = modelicaDocument(uri) ?? (uri ? await vscode.workspace.openTextDocument(uri) : undefined);
      if (!doc) {
        void vscode.window.showErrorMessage("Causa: open a Modelica file to simulate.");
        return;
      }
      const c = client();
      if (!c) {
        void vscode.window.showErrorMessage("Causa: the language server is not running.");
        return;
      }
      await ResultsPanel.show(context, doc.uri, c, typeof model === "string" ? model : undefined).run({});
    }),
    vscode.commands.registerCommand("modelica.exportHtmlReport", (uri?: vscode.Uri) => exportHtmlReport(context, uri)),
    vscode.workspace.onDidSaveTextDocument((doc) => ResultsPanel.sceneSaved(doc)),
  );
}

/** Runs `causa simulate FILE --html OUT`; never in Restricted Mode. */
export async function exportHtmlReport(context: vscode.ExtensionContext, uri?: vscode.Uri): Promise<void> {
  if (!vscode.workspace.isTrusted) {
    void vscode.window.showWarningMessage(RESTRICTED);
    return;
  }
  const doc = modelicaDocument(uri);
  const file = doc?.uri.fsPath ?? uri?.fsPath;
  if (!file) {
    void vscode.window.showErrorMessage("Causa: open a Modelica file to export its report.");
    return;
  }
  if (doc?.isDirty) await doc.save();
  const config = vscode.workspace.getConfiguration("causa");
  const command = findServer(config.get<string>("serverPath"), context.extensionPath);
  if (!command) {
    void vscode.window.showErrorMessage("Causa: cannot find the `causa` binary.");
    return;
  }
  const target = await vscode.window.showSaveDialog({
    defaultUri: vscode.Uri.file(file.replace(/\.mo$/, "") + ".html"),
    filters: { "HTML report": ["html"] },
  });
  if (!target) return;
  const args = ["simulate", file, "--html", target.fsPath, "-o", os.devNull];
  for (const lib of config.get<string[]>("libraries") ?? []) args.push("--lib", lib);
  await new Promise<void>((resolve) => {
    execFile(command, args, { timeout: 300_000 }, (error, _stdout, stderr) => {
      if (error && !String(stderr).length) {
        void vscode.window.showErrorMessage(`Causa: the report failed: ${error.message}`);
      } else {
        const failed = error ? " (the simulation failed; the report says why)" : "";
        void vscode.window.showInformationMessage(`Report written: ${target.fsPath}${failed}`, "Open").then((choice) => {
          if (choice === "Open") void vscode.env.openExternal(target);
        });
      }
      resolve();
    });
  });
}

export class ResultsPanel {
  static readonly panels = new Map<string, ResultsPanel>();
  readonly panel: vscode.WebviewPanel;
  private ready = false;
  private queue: unknown[] = [];
  private cancelRun: vscode.CancellationTokenSource | undefined;

  static show(context: vscode.ExtensionContext, doc: vscode.Uri, client: LanguageClient, model?: string): ResultsPanel {
    const key = `${doc.toString()}#${model ?? ""}`;
    const existing = ResultsPanel.panels.get(key);
    if (existing) {
      existing.client = client;
      existing.panel.reveal(undefined, true);
      return existing;
    }
    const made = new ResultsPanel(context, doc, client, model);
    made.panel.onDidDispose(() => ResultsPanel.panels.delete(key));
    ResultsPanel.panels.set(key, made);
    return made;
  }

  /** A saved scene script reloads in the panels that show it. */
  static sceneSaved(doc: vscode.TextDocument): void {
    if (!vscode.workspace.isTrusted) return;
    for (const p of ResultsPanel.panels.values()) {
      const scene = p.sceneUri();
      if (scene && scene.toString() === doc.uri.toString()) {
        p.post({ type: "scene", source: doc.getText(), name: path.basename(doc.uri.fsPath) });
      }
    }
  }

  private constructor(
    context: vscode.ExtensionContext,
    private readonly doc: vscode.Uri,
    private client: LanguageClient,
    private model: string | undefined,
  ) {
    const media = vscode.Uri.joinPath(context.extensionUri, "media");
    this.panel = vscode.window.createWebviewPanel(
      "causa.results",
      `Results: ${path.basename(doc.fsPath)}`,
      { viewColumn: vscode.ViewColumn.Beside, preserveFocus: true },
      { enableScripts: true, retainContextWhenHidden: true, localResourceRoots: [media] },
    );
    const webview = this.panel.webview;
    webview.html = renderPage({
      nonce: makeNonce(),
      cspSource: webview.cspSource,
      scriptUri: webview.asWebviewUri(vscode.Uri.joinPath(media, "results.js")).toString(),
      styleUri: webview.asWebviewUri(vscode.Uri.joinPath(media, "results.css")).toString(),
      title: `Results: ${path.basename(doc.fsPath)}`,
    });
    webview.onDidReceiveMessage((msg: FromView) => this.onMessage(msg));
  }

  post(message: unknown): void {
    if (this.ready) void this.panel.webview.postMessage(message);
    else this.queue.push(message);
  }

  /** Simulates (or, with parameters, re-runs) and shows the result. The
   * notification's Cancel and the view's "Cancel run" cancel the request
   * (`$/cancelRequest`), which stops the server's simulation thread. */
  async run(parameters: Record<string, number>): Promise<void> {
    if (!vscode.workspace.isTrusted) return;
    this.cancelRun?.cancel();
    const source = new vscode.CancellationTokenSource();
    this.cancelRun = source;
    await vscode.window.withProgress(
      { location: vscode.ProgressLocation.Notification, title: "Simulating", cancellable: true },
      async (_progress, progressToken) => {
        progressToken.onCancellationRequested(() => source.cancel());
        const token = source.token;
        let answer: SimulateAnswer;
        this.post({ type: "running", running: true });
        try {
          answer = await this.client.sendRequest<SimulateAnswer>(
            "modelica/simulate",
            { textDocument: { uri: this.doc.toString() }, model: this.model, parameters },
            token,
          );
        } catch (error) {
          if (!token.isCancellationRequested) {
            void vscode.window.showErrorMessage(`Causa: simulation failed: ${(error as Error).message}`);
          }
          return;
        } finally {
          this.post({ type: "running", running: false });
          if (this.cancelRun === source) this.cancelRun = undefined;
          source.dispose();
        }
        this.model = answer.model;
        if (!answer.ok) {
          const e = answer.report?.error;
          void vscode.window.showErrorMessage(`Causa: ${answer.model} did not simulate (${e?.phase ?? "?"}): ${e?.message ?? ""}`);
        }
        if (answer.payload) this.post({ type: "result", payload: answer.payload });
      },
    );
  }

  private sceneUri(): vscode.Uri | undefined {
    if (!this.model) return undefined;
    const short = this.model.split(".").pop() ?? this.model;
    return vscode.Uri.file(path.join(path.dirname(this.doc.fsPath), `${short.replace(/[^A-Za-z0-9_]/g, "_")}.scene.js`));
  }

  private async onMessage(msg: FromView): Promise<void> {
    if (typeof msg !== "object" || msg === null) return;
    switch (msg.type) {
      case "ready":
        this.ready = true;
        for (const m of this.queue.splice(0)) void this.panel.webview.postMessage(m);
        return;
      case "rerun": {
        const changes: Record<string, number> = {};
        for (const [k, v] of Object.entries(msg.parameters ?? {})) if (typeof v === "number" && Number.isFinite(v)) changes[k] = v;
        await this.run(changes);
        return;
      }
      case "exportCsv": {
        if (typeof msg.csv !== "string") return;
        const target = await vscode.window.showSaveDialog({
          defaultUri: vscode.Uri.file(path.join(path.dirname(this.doc.fsPath), path.basename(String(msg.name || "result.csv")))),
          filters: { CSV: ["csv"] },
        });
        if (target) await vscode.workspace.fs.writeFile(target, new TextEncoder().encode(msg.csv));
        return;
      }
      case "exportMat": {
        if (typeof msg.base64 !== "string") return;
        const target = await vscode.window.showSaveDialog({
          defaultUri: vscode.Uri.file(path.join(path.dirname(this.doc.fsPath), path.basename(String(msg.name || "result.mat")))),
          filters: { "MAT v4 (Dymola/OpenModelica)": ["mat"] },
        });
        if (target) await vscode.workspace.fs.writeFile(target, new Uint8Array(Buffer.from(msg.base64, "base64")));
        return;
      }
      case "cancel":
        this.cancelRun?.cancel();
        return;
      case "openScene":
        await this.openScene();
        return;
      case "createScene":
        if (typeof msg.source === "string") await this.createScene(msg.source);
        return;
    }
  }

  private async openScene(): Promise<void> {
    const scene = this.sceneUri();
    if (!vscode.workspace.isTrusted || !scene) {
      this.post({ type: "scene", blocked: true, reason: vscode.workspace.isTrusted ? "Simulate first." : RESTRICTED });
      return;
    }
    try {
      const text = new TextDecoder().decode(await vscode.workspace.fs.readFile(scene));
      this.post({ type: "scene", source: text, name: path.basename(scene.fsPath) });
      await vscode.window.showTextDocument(scene, { viewColumn: vscode.ViewColumn.Beside, preview: false, preserveFocus: true });
    } catch {
      this.post({ type: "scene", source: null });
    }
  }

  /** Saves the template beside the model (never over an existing script). */
  private async createScene(source: string): Promise<void> {
    const scene = this.sceneUri();
    if (!vscode.workspace.isTrusted || !scene) {
      this.post({ type: "scene", blocked: true, reason: RESTRICTED });
      return;
    }
    try {
      await vscode.workspace.fs.stat(scene);
    } catch {
      await vscode.workspace.fs.writeFile(scene, new TextEncoder().encode(source));
    }
    await this.openScene();
  }
}
