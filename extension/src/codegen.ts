// "Modelica: Generate code…" (`modelica.codegen`, also the server's code
// lens): pick a target from the server's list (`modelica/codegenTargets`),
// have the server render it (`modelica/codegen`) and write the files into
// the workspace, under `generated/<Model>/<target>/` beside the model's
// workspace folder. The server renders; only this writes.
//
// Trust (DESIGN.md): in Restricted Mode the targets that compile native
// code (an FMU's shared library, `binary` in the list) are not offered, and
// the server refuses them too; text targets only write text.
import * as path from "node:path";
import * as vscode from "vscode";
import type { LanguageClient } from "vscode-languageclient/node";

export interface TargetInfo {
  name: string;
  description: string;
  binary: boolean;
}

interface CodegenAnswer {
  model: string;
  target: string;
  ok: boolean;
  files: { name: string; text: string }[];
  archive: { name: string; base64: string } | null;
  diagnostics: { code: string; message: string; severity: string }[];
}

export const RESTRICTED_CODEGEN =
  "In Restricted Mode Causa generates text targets only; targets that compile native code need a trusted workspace.";

/** The targets to offer: all when trusted, text targets in Restricted Mode. */
export function offeredTargets(targets: TargetInfo[], trusted: boolean): TargetInfo[] {
  return targets.filter((t) => trusted || !t.binary);
}

/** A generated file's name as a safe relative path, or undefined. */
export function safeRelative(name: string): string | undefined {
  const norm = path.posix.normalize(name.replace(/\\/g, "/"));
  if (norm === "." || norm.startsWith("../") || norm === ".." || path.posix.isAbsolute(norm) || /^[A-Za-z]:/.test(norm)) {
    return undefined;
  }
  return norm;
}

/** Where the files of `model` for `target` go. */
export function outputDir(doc: vscode.Uri, model: string, target: string): vscode.Uri {
  const folder = vscode.workspace.getWorkspaceFolder?.(doc);
  const base = folder ? folder.uri.fsPath : path.dirname(doc.fsPath);
  const short = (model.split(".").pop() ?? model).replace(/[^A-Za-z0-9_]/g, "_");
  return vscode.Uri.file(path.join(base, "generated", short, target.replace(/[^A-Za-z0-9_.-]/g, "_")));
}

export function registerCodegen(context: vscode.ExtensionContext, client: () => LanguageClient | undefined): void {
  context.subscriptions.push(
    vscode.commands.registerCommand("modelica.codegen", async (target?: vscode.Uri | string, model?: string) => {
      const uri = typeof target === "string" ? vscode.Uri.parse(target) : target;
      const doc = uri ?? vscode.window.activeTextEditor?.document.uri;
      const c = client();
      if (!doc || !c) {
        void vscode.window.showErrorMessage("Causa: open a Modelica file (with the server running) to generate code.");
        return;
      }
      await generate(c, doc, model);
    }),
  );
}

export async function generate(c: LanguageClient, doc: vscode.Uri, model?: string): Promise<vscode.Uri[] | undefined> {
  const trusted = vscode.workspace.isTrusted;
  const all = await c.sendRequest<TargetInfo[]>("modelica/codegenTargets", {});
  const offered = offeredTargets(all, trusted);
  if (!trusted && offered.length < all.length) void vscode.window.showInformationMessage(RESTRICTED_CODEGEN);
  const picked = await vscode.window.showQuickPick(
    offered.map((t) => ({ label: t.name, description: t.description, detail: t.binary ? "compiles native code" : undefined })),
    { placeHolder: "Generate code for which target?" },
  );
  if (!picked) return undefined;
  const answer = await vscode.window.withProgress(
    { location: vscode.ProgressLocation.Notification, title: `Generating ${picked.label}`, cancellable: true },
    (_progress, token) =>
      c.sendRequest<CodegenAnswer>("modelica/codegen", { textDocument: { uri: doc.toString() }, model, target: picked.label }, token),
  );
  if (!answer.ok) {
    const first = answer.diagnostics.find((d) => d.severity === "error") ?? answer.diagnostics[0];
    void vscode.window.showErrorMessage(
      `Causa: ${answer.model} did not generate for ${answer.target}${first ? `: ${first.code} ${first.message}` : ""}`,
    );
    return undefined;
  }
  const dir = outputDir(doc, answer.model, answer.target);
  const written: vscode.Uri[] = [];
  const write = async (name: string, bytes: Uint8Array) => {
    const rel = safeRelative(name);
    if (!rel) {
      void vscode.window.showWarningMessage(`Causa: skipped a generated file with an unsafe name: ${name}`);
      return;
    }
    const target = vscode.Uri.file(path.join(dir.fsPath, ...rel.split("/")));
    await vscode.workspace.fs.createDirectory(vscode.Uri.file(path.dirname(target.fsPath)));
    await vscode.workspace.fs.writeFile(target, bytes);
    written.push(target);
  };
  for (const f of answer.files) await write(f.name, new TextEncoder().encode(f.text));
  if (answer.archive) await write(answer.archive.name, new Uint8Array(Buffer.from(answer.archive.base64, "base64")));
  void vscode.window
    .showInformationMessage(`Causa: ${written.length} file${written.length === 1 ? "" : "s"} for ${answer.target} in ${dir.fsPath}`, "Open")
    .then((choice) => {
      if (choice === "Open" && answer.files.length > 0 && written[0]) void vscode.window.showTextDocument(written[0]);
    });
  return written;
}
