// The Causa VS Code client: starts `causa lsp` and hands it `.mo` files.
// A thin client (DESIGN.md, "The editor"): no compiler logic here.
import * as vscode from "vscode";
import {
  LanguageClient,
  LanguageClientOptions,
  ServerOptions,
  TransportKind,
} from "vscode-languageclient/node";
import { findServer } from "./serverPath";
import { registerResults } from "./resultsPanel";
import { registerCodegen } from "./codegen";

let client: LanguageClient | undefined;

export async function activate(context: vscode.ExtensionContext): Promise<void> {
  context.subscriptions.push(
    vscode.commands.registerCommand("modelica.restartServer", async () => {
      await stop();
      await start(context);
    }),
    vscode.workspace.onDidChangeConfiguration(async (event) => {
      if (event.affectsConfiguration("causa.serverPath")) {
        await stop();
        await start(context);
      }
    }),
  );
  registerResults(context, () => client);
  registerCodegen(context, () => client);
  // The server was told the workspace is untrusted; granting trust
  // restarts it trusted (trust is never read from settings).
  context.subscriptions.push(
    vscode.workspace.onDidGrantWorkspaceTrust(async () => {
      await stop();
      await start(context);
    }),
  );
  await start(context);
}

async function start(context: vscode.ExtensionContext): Promise<void> {
  const config = vscode.workspace.getConfiguration("causa");
  const command = findServer(config.get<string>("serverPath"), context.extensionPath);
  if (!command) {
    void vscode.window.showErrorMessage(
      "Causa: cannot find the `causa` binary. Set `causa.serverPath`, or put `causa` on PATH.",
    );
    return;
  }
  const serverOptions: ServerOptions = {
    run: { command, args: ["lsp"], transport: TransportKind.stdio },
    debug: { command, args: ["lsp"], transport: TransportKind.stdio },
  };
  const clientOptions: LanguageClientOptions = {
    documentSelector: [
      { scheme: "file", language: "modelica" },
      { scheme: "untitled", language: "modelica" },
    ],
    initializationOptions: { libraries: config.get<string[]>("libraries") ?? [], trusted: vscode.workspace.isTrusted },
    // Files changed outside the editor update the server's session.
    synchronize: {
      configurationSection: "causa",
      fileEvents: vscode.workspace.createFileSystemWatcher("**/{*.mo,package.order}"),
    },
  };
  client = new LanguageClient("causa", "Causa Modelica", serverOptions, clientOptions);
  await client.start();
}

async function stop(): Promise<void> {
  if (client) {
    const running = client;
    client = undefined;
    await running.stop();
  }
}

export function deactivate(): Promise<void> | undefined {
  return client ? stop() : undefined;
}
