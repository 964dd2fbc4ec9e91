// Turning what a user opens or drops into the arguments of WebHandle.load / prepare_model:
// {kind: "glb" | "deck", files: Map(name -> Uint8Array), main, binding: string | null, name}.

const DECK_EXT = /\.(k|key|dyn|inc|kw|i)$/i;
const GLB_EXT = /\.glb$/i;
const JSON_EXT = /\.json$/i;

export class InputError extends Error {}

function baseName(path) {
  const parts = path.split(/[\\/]/);
  return parts[parts.length - 1];
}

/** The file names the *INCLUDE cards of a deck name (as written there). */
export function includeNames(bytes) {
  const text = new TextDecoder('latin1').decode(bytes);
  const names = [];
  const lines = text.split(/\r?\n/);
  for (let i = 0; i < lines.length; i++) {
    const card = lines[i].trim().toUpperCase();
    if (!card.startsWith('*INCLUDE') || card.startsWith('*INCLUDE_PATH')) continue;
    // The first data line (comments skipped) is the file name; a name ending in " +" continues.
    let name = '';
    for (let j = i + 1; j < lines.length; j++) {
      const line = lines[j];
      if (line.startsWith('$')) continue;
      if (line.startsWith('*')) break;
      const t = line.trimEnd();
      if (t.endsWith(' +')) {
        name += t.slice(0, -2).trim();
        continue;
      }
      name += t.trim();
      break;
    }
    if (name) names.push(name);
  }
  return names;
}

/** Files (File objects from an input or a drop) to a load source. */
export async function sourceFromFiles(fileList) {
  const files = [...fileList];
  if (files.length === 0) throw new InputError('No file was given.');
  const read = await Promise.all(
    files.map(async (f) => ({ name: f.webkitRelativePath || f.name, bytes: new Uint8Array(await f.arrayBuffer()) })),
  );
  const glbs = read.filter((f) => GLB_EXT.test(f.name));
  const decks = read.filter((f) => DECK_EXT.test(f.name));
  const jsons = read.filter((f) => JSON_EXT.test(f.name));
  const others = read.filter((f) => !GLB_EXT.test(f.name) && !DECK_EXT.test(f.name) && !JSON_EXT.test(f.name));
  if (jsons.length > 1) throw new InputError(`More than one binding file: ${jsons.map((f) => f.name).join(', ')}; give one.`);
  const binding = jsons.length ? new TextDecoder().decode(jsons[0].bytes) : null;
  if (glbs.length > 1) throw new InputError(`More than one .glb: ${glbs.map((f) => f.name).join(', ')}; open one model at a time.`);
  if (glbs.length === 1) {
    if (decks.length) throw new InputError('Open either an FE-glTF (.glb) or an LS-DYNA deck, not both.');
    const g = glbs[0];
    return { kind: 'glb', files: new Map([[baseName(g.name), g.bytes]]), main: baseName(g.name), binding, name: baseName(g.name) };
  }
  if (decks.length === 0) {
    const names = read.map((f) => f.name).join(', ');
    throw new InputError(
      `${names}: not a model. Open an FE-glTF (.glb), or an LS-DYNA deck (.k, .key, .dyn) with its includes and a binding file (.json).`,
    );
  }
  // Includes may name files by a relative path; key each given file by the name its *INCLUDE card uses.
  const referenced = new Map(); // base name -> name as written in the card
  for (const d of [...decks, ...others]) {
    for (const n of includeNames(d.bytes)) referenced.set(baseName(n), n);
  }
  const map = new Map();
  for (const f of [...decks, ...others]) {
    const key = referenced.get(baseName(f.name)) ?? baseName(f.name);
    map.set(key, f.bytes);
  }
  const mains = decks.filter((d) => !referenced.has(baseName(d.name)));
  if (mains.length === 0) throw new InputError('Every deck file given is included by another: no main file.');
  // Several unreferenced files: the one with the most includes is the main file.
  mains.sort((a, b) => includeNames(b.bytes).length - includeNames(a.bytes).length);
  const main = baseName(mains[0].name);
  const missing = [...referenced.values()].filter((n) => !map.has(n));
  return { kind: 'deck', files: map, main, binding, name: main, missing };
}

/** A .glb fetched from a URL (the ?model= parameter or the picker). */
export async function sourceFromUrl(url, label, onProgress) {
  let response;
  try {
    response = await fetch(url);
  } catch (err) {
    throw new InputError(`Could not fetch ${label}: ${err.message}`);
  }
  if (!response.ok) throw new InputError(`Could not fetch ${label}: HTTP ${response.status} ${response.statusText}`);
  const total = Number(response.headers.get('content-length')) || 0;
  let bytes;
  if (response.body && total > 0 && onProgress) {
    const reader = response.body.getReader();
    bytes = new Uint8Array(total);
    let got = 0;
    for (;;) {
      const { done, value } = await reader.read();
      if (done) break;
      if (got + value.length > bytes.length) {
        const grown = new Uint8Array(Math.max(bytes.length * 2, got + value.length));
        grown.set(bytes.subarray(0, got));
        bytes = grown;
      }
      bytes.set(value, got);
      got += value.length;
      onProgress(got, total);
    }
    bytes = bytes.subarray(0, got);
  } else {
    bytes = new Uint8Array(await response.arrayBuffer());
  }
  let name = label;
  try {
    name = baseName(new URL(url, location.href).pathname) || label;
  } catch {
    /* keep the label */
  }
  return { kind: 'glb', files: new Map([[name, bytes]]), main: name, binding: null, name };
}
