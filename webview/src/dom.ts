// DOM construction without HTML parsing: attributes are set one by one and
// strings become text nodes, so model text can never become markup.

type Child = Node | string | null | undefined | false;

export function el<K extends keyof HTMLElementTagNameMap>(
  tag: K,
  attrs: Record<string, string> = {},
  ...children: Child[]
): HTMLElementTagNameMap[K] {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    // Event handlers are attached with addEventListener, never as attributes.
    if (k.toLowerCase().startsWith("on")) throw new Error(`refusing attribute ${k}`);
    e.setAttribute(k, v);
  }
  for (const c of children) {
    if (c === null || c === undefined || c === false) continue;
    e.append(typeof c === "string" ? document.createTextNode(c) : c);
  }
  return e;
}
