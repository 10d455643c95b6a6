// The scene script created on first use (`Model.scene.js` beside the
// model): binds the first states to the positions of a few bodies. Names
// enter the script only as JSON string literals.

import type { Payload } from "./payload";

function oneLine(s: string): string {
  return s.replace(/[\r\n\u2028\u2029]+/g, " ");
}

export function sceneTemplate(p: Payload): string {
  const states = p.variables.filter((v) => v.kind === "state");
  const pool = states.length > 0 ? states : p.variables.filter((v) => v.kind !== "parameter" && v.kind !== "constant");
  const chosen = pool.slice(0, 4);
  const colors = ["#4f8ef7", "#ef6b4f", "#37b26c", "#b45ff0"];
  const lines: string[] = [];
  lines.push(`// Scene script for ${oneLine(p.model || "the model")}, created by Causa.`);
  lines.push("// It runs inside the results view's sandbox (a Web Worker without network or");
  lines.push("// page access): describe objects, then move them from result variables.");
  lines.push("//   scene.box(name, {size: [x, y, z], color})   scene.sphere(name, {radius, color})");
  lines.push("//   scene.cylinder(name, {radius, height, color})   scene.grid({size})");
  lines.push("//   scene.camera({position: [x, y, z], target: [x, y, z]})");
  lines.push("//   scene.update((v, t) => { body.position = [x, y, z]; body.rotation = [rx, ry, rz]; })");
  lines.push("// v[\"a.b\"] is variable a.b at time t; rotations are in radians (XYZ order).");
  lines.push("");
  lines.push("scene.grid({ size: 4 });");
  lines.push("scene.camera({ position: [3, 2.5, 4], target: [0, 0.5, 0] });");
  lines.push("");
  if (chosen.length === 0) {
    lines.push('const body = scene.box("body", { size: [0.3, 0.3, 0.3] });');
    lines.push("scene.update((v, t) => { body.rotation = [0, t, 0]; });");
    return lines.join("\n") + "\n";
  }
  chosen.forEach((v, i) => {
    const col = p.signals[v.name] ?? [];
    let max = 0;
    for (const x of col) if (x !== null) max = Math.max(max, Math.abs(x));
    const scale = max > 0 ? +(1 / max).toPrecision(3) : 1;
    lines.push(`// ${oneLine(v.name)}${v.unit ? ` [${oneLine(v.unit)}]` : ""}, scaled to about one unit`);
    lines.push(
      `const body${i} = scene.box(${JSON.stringify(v.name)}, { size: [0.3, 0.3, 0.3], color: "${colors[i % colors.length]}" });`,
    );
    lines.push(`const scale${i} = ${scale};`);
  });
  lines.push("");
  lines.push("scene.update((v, t) => {");
  chosen.forEach((v, i) => {
    const x = +((i - (chosen.length - 1) / 2) * 0.8).toFixed(2);
    lines.push(`  body${i}.position = [${x}, 0.15 + scale${i} * v[${JSON.stringify(v.name)}], 0];`);
  });
  lines.push("});");
  return lines.join("\n") + "\n";
}
