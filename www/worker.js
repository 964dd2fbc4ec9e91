// The prepare worker: its own wasm instance solves the kriging regions of a model (the costly part of
// posing) so the page stays responsive. One message in:
//   {id, kind: "glb" | "deck", files: Map(name -> Uint8Array), main, binding: string | null}
// messages out: {id, type: "progress", done, total}, then {id, type: "done", bytes, ms} (the bytes'
// buffer transferred) or {id, type: "error", message}.
// With op: "refine" (and prepared: Uint8Array | null, posture: JSON string, rotationAware, maxStep)
// it refines the posture for export instead (stepped posing and untangling, as
// `repose pose --stepped DEG --untangle`): out {id, type: "done", positions, summary, ms}.
import init, { prepare_model, refine_model } from './pkg/repose.js';

const ready = init();

self.onmessage = async (event) => {
  const { id, kind, files, main, binding } = event.data;
  try {
    await ready;
    const t0 = performance.now();
    if (event.data.op === 'refine') {
      const { prepared, posture, rotationAware, maxStep } = event.data;
      const r = refine_model(kind, files, main, binding ?? null, prepared ?? null, posture, !!rotationAware, maxStep);
      const ms = performance.now() - t0;
      self.postMessage({ id, type: 'done', positions: r.positions, summary: r.summary, ms }, [r.positions.buffer]);
      return;
    }
    let last = 0;
    const progress = (done, total) => {
      // At most one message per 30 ms (besides the last), so a model of many small regions does
      // not flood the page.
      const now = performance.now();
      if (done === total || now - last > 30) {
        last = now;
        self.postMessage({ id, type: 'progress', done, total });
      }
    };
    const bytes = prepare_model(kind, files, main, binding ?? null, progress);
    const ms = performance.now() - t0;
    self.postMessage({ id, type: 'done', bytes, ms }, [bytes.buffer]);
  } catch (err) {
    self.postMessage({ id, type: 'error', message: String(err && err.message ? err.message : err) });
  }
};
