// GLSL sources live in web/shaders/*.glsl; `#include "file.glsl"` pulls in another of them
// (three.js's own `#include <chunk>` lines are left alone).
const cache = new Map();

async function fetchText(name) {
  if (!cache.has(name)) {
    cache.set(name, fetch(new URL(`./shaders/${name}`, import.meta.url)).then((r) => {
      if (!r.ok) throw new Error(`shader ${name}: HTTP ${r.status}`);
      return r.text();
    }));
  }
  return cache.get(name);
}

export async function loadShader(name, seen = new Set()) {
  if (seen.has(name)) throw new Error(`shader include cycle at ${name}`);
  seen.add(name);
  const lines = (await fetchText(name)).split('\n');
  const out = [];
  for (const line of lines) {
    const m = line.match(/^\s*#include\s+"([^"]+)"\s*$/);
    out.push(m ? await loadShader(m[1], new Set(seen)) : line);
  }
  return out.join('\n');
}

export async function loadShaders(names) {
  const sources = await Promise.all(names.map((n) => loadShader(n)));
  return Object.fromEntries(names.map((n, i) => [n, sources[i]]));
}

// A loaded shader's source, or an error that names the pass that did not list it in its `shaders`.
export function shaderSource(shaders, name, pass) {
  if (typeof shaders[name] !== 'string') throw new Error(`${pass.name}: shader ${name} not loaded (list it in ${pass.name}.shaders)`);
  return shaders[name];
}
