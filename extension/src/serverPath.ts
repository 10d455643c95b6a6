// Where the `causa` binary is: the `causa.serverPath` setting, else the
// binary bundled in the extension's bin/ folder, else `causa` on PATH.
// No VS Code API here, so node tests can import it.
import * as fs from "node:fs";
import * as path from "node:path";

export function findServer(
  setting: string | undefined,
  extensionDir: string,
  envPath: string = process.env.PATH ?? "",
  platform: NodeJS.Platform = process.platform,
): string | undefined {
  const exe = platform === "win32" ? "causa.exe" : "causa";
  if (setting && setting.trim() !== "") {
    return setting;
  }
  const bundled = path.join(extensionDir, "bin", exe);
  if (isExecutable(bundled)) {
    return bundled;
  }
  for (const dir of envPath.split(path.delimiter)) {
    if (dir === "") continue;
    const candidate = path.join(dir, exe);
    if (isExecutable(candidate)) {
      return candidate;
    }
  }
  return undefined;
}

function isExecutable(file: string): boolean {
  try {
    fs.accessSync(file, fs.constants.X_OK);
    return fs.statSync(file).isFile();
  } catch {
    return false;
  }
}
