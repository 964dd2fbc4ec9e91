// The repose viewer page: wires the wasm WebHandle (docs/web-api.md) to the panels, the canvas, the
// prepare worker, the URL fragment and the downloads. The page holds no model data of its own.
import init, { WebHandle } from './pkg/repose.js';
import { JointPanel, fmtDeg, isBeyond, postureRange } from './joints.js';
import { sourceFromFiles, sourceFromUrl } from './files.js';
import { zipStore } from './zip.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);

const state = {
  handle: null,
  info: null,
  source: null,
  prepared: false,
  pending: new Map(), // motion -> deg, applied in the next frame
  poseDirty: false,
  renderDirty: false,
  frameRequested: false,
  lost: false,
  teaching: '',
  heat: '',
  history: [],
  hIndex: -1,
  lastFragment: null,
  quality: null,
  animation: null,
  worker: null,
  prepareId: 0,
  /** The fragment whose refined positions are shown, or null. */
  refined: null,
  refining: false,
  loadId: 0,
  timings: { load: null, prepare: null, pose: null, render: null, frame: null },
  frameStats: null,
};

let readyResolve;
let readyReject;
const ready = new Promise((res, rej) => {
  readyResolve = res;
  readyReject = rej;
});
ready.catch(() => {}); // a failed start is shown in the page; tests see the rejection

const panel = new JointPanel($('joints'), {
  input: (id, deg) => {
    setTeaching(id);
    state.pending.set(id, deg);
    requestFrame();
  },
  commit: () => {
    flushPending();
    commitHistory();
  },
  reset: (id) => {
    state.pending.set(id, 0);
    flushPending();
    commitHistory();
  },
  focus: (id) => setTeaching(id),
  invalid: (id, text) => showBanner(`${id}: "${text}" is not a number of degrees.`, 'warn'),
});

// ---------- messages ----------

function showBanner(text, level = 'error') {
  const b = $('banner');
  $('banner-text').textContent = text;
  b.classList.toggle('warn', level === 'warn');
  b.hidden = false;
  b.dataset.level = level;
}
function hideBanner() {
  $('banner').hidden = true;
}
$('banner-close').addEventListener('click', hideBanner);

function setStatus(text) {
  $('status').textContent = text;
}
function setProgress(done, total) {
  const p = $('progress');
  if (total === null) {
    p.hidden = true;
    return;
  }
  p.hidden = false;
  p.max = total || 1;
  p.value = done;
}

function errText(err) {
  if (err === null || err === undefined) return 'unknown error';
  if (typeof err === 'string') return err;
  return err.message || String(err);
}

window.addEventListener('error', (e) => showBanner(`Unexpected error: ${e.message}`));
window.addEventListener('unhandledrejection', (e) => {
  e.preventDefault();
  showBanner(`Unexpected error: ${errText(e.reason)}`);
});

function updateTimings() {
  const t = state.timings;
  const part = (name, v) => (v === null ? null : `${name} ${v < 10 ? v.toFixed(2) : v.toFixed(0)} ms`);
  $('timings').textContent = [part('prepare', t.prepare), part('pose', t.pose), part('frame', t.frame)]
    .filter(Boolean)
    .join(' · ');
}

// ---------- frames: pose and draw only when something changed ----------

function requestFrame() {
  if (state.frameRequested || state.lost) return;
  state.frameRequested = true;
  requestAnimationFrame(frame);
}
function invalidate() {
  state.renderDirty = true;
  requestFrame();
}

function applyPending() {
  if (state.pending.size === 0) return false;
  for (const [id, deg] of state.pending) {
    try {
      const r = JSON.parse(state.handle.set_angle(id, deg));
      if (r.warnings && r.warnings.length) setStatus(r.warnings.join('; '));
    } catch (err) {
      showBanner(errText(err), 'warn');
    }
  }
  state.pending.clear();
  state.poseDirty = true;
  return true;
}

function poseNow() {
  state.timings.pose = state.handle.pose();
  if (state.refined !== null) {
    state.refined = null;
    $('refine-state').textContent = 'The posture changed: exports carry the plain pose until you refine again.';
  }
  state.poseDirty = false;
  state.renderDirty = true;
  syncPanel();
  scheduleFragment();
  scheduleQuality();
}

function renderNow() {
  if (state.lost) return;
  try {
    state.timings.render = state.handle.render();
  } catch (err) {
    gpuFailure(err);
    return;
  }
  state.renderDirty = false;
  placeLabels();
}

function frame(ts) {
  state.frameRequested = false;
  if (!state.handle || !state.info) return;
  const t0 = performance.now();
  if (state.animation) stepAnimation(ts);
  applyPending();
  const posed = state.poseDirty;
  if (posed) poseNow();
  const drawn = state.renderDirty;
  if (drawn) renderNow();
  if (posed || drawn) {
    // the frame's JS time: set_angle + pose + render (the GPU work runs after it)
    state.timings.frame = performance.now() - t0;
    if (state.frameStats) state.frameStats.push({ ts, work: state.timings.frame, pose: posed ? state.timings.pose : null });
    updateTimings();
  }
  if (state.animation || state.pending.size) requestFrame();
}

/** Applies pending slider values now (end of a drag, a reset, a test call). */
function flushPending() {
  if (!state.handle || !state.info) return;
  applyPending();
  if (state.poseDirty) poseNow();
  renderNow();
}

function gpuFailure(err) {
  const msg = errText(err);
  state.lost = true;
  showBanner(`The GPU device was lost or failed (${msg}). Reload the page to continue; the posture is kept in the link.`);
  setStatus('Rendering stopped');
}

// ---------- posture state ----------

function currentAngles() {
  return JSON.parse(state.handle.posture()).angles || {};
}

function syncPanel() {
  let coupled = {};
  try {
    coupled = JSON.parse(state.handle.coupled());
  } catch {
    coupled = {};
  }
  panel.update(currentAngles(), coupled);
  if (state.teaching) updateTeachingValues();
}

function applyAngles(angles) {
  state.pending.clear();
  const r = JSON.parse(state.handle.set_posture(JSON.stringify({ version: 1, angles })));
  poseNow();
  renderNow();
  return r;
}

function commitHistory() {
  if (!state.handle) return;
  const s = JSON.stringify(currentAngles());
  if (state.hIndex >= 0 && state.history[state.hIndex] === s) return;
  state.history.length = state.hIndex + 1;
  state.history.push(s);
  if (state.history.length > 200) state.history.shift();
  state.hIndex = state.history.length - 1;
  updateUndoButtons();
  writeFragment();
}
function resetHistory() {
  state.history = [JSON.stringify(currentAngles())];
  state.hIndex = 0;
  updateUndoButtons();
}
function updateUndoButtons() {
  $('undo').disabled = state.hIndex <= 0;
  $('redo').disabled = state.hIndex >= state.history.length - 1;
}
function undo() {
  if (state.hIndex <= 0) return;
  state.hIndex -= 1;
  applyAngles(JSON.parse(state.history[state.hIndex]));
  updateUndoButtons();
  writeFragment();
}
function redo() {
  if (state.hIndex >= state.history.length - 1) return;
  state.hIndex += 1;
  applyAngles(JSON.parse(state.history[state.hIndex]));
  updateUndoButtons();
  writeFragment();
}
$('undo').addEventListener('click', undo);
$('redo').addEventListener('click', redo);

// ---------- the URL fragment ----------

let fragmentTimer = 0;
function scheduleFragment() {
  clearTimeout(fragmentTimer);
  fragmentTimer = setTimeout(writeFragment, 120);
}
function writeFragment() {
  clearTimeout(fragmentTimer);
  if (!state.handle || !state.info) return;
  let frag = state.handle.fragment();
  if (frag === '#pose=' || frag === '#') frag = '';
  if (frag === state.lastFragment) return;
  state.lastFragment = frag;
  history.replaceState(null, '', `${location.pathname}${location.search}${frag}`);
}
window.addEventListener('hashchange', () => {
  if (!state.handle || !state.info) return;
  const frag = location.hash;
  if (frag === state.lastFragment) return;
  applyFragment(frag);
  commitHistory();
});

function applyFragment(frag) {
  state.pending.clear();
  const r = JSON.parse(state.handle.set_fragment(frag || '#pose='));
  if (r.errors && r.errors.length) {
    showBanner(`The link's posture was applied without these parts:\n${r.errors.join('\n')}`, 'warn');
  }
  if (r.warnings && r.warnings.length) setStatus(r.warnings.join('; '));
  poseNow();
  renderNow();
  state.lastFragment = null;
  writeFragment();
  return r;
}

$('copy-link').addEventListener('click', async () => {
  writeFragment();
  const url = location.href;
  try {
    await navigator.clipboard.writeText(url);
    setStatus('Link copied: it opens this posture');
  } catch {
    // Clipboard refused (no permission, not a secure context): show it to copy by hand.
    window.prompt('Copy this link:', url);
  }
});

// ---------- quality ----------

let qualityTimer = 0;
function scheduleQuality() {
  clearTimeout(qualityTimer);
  $('q-state').textContent = '(updating…)';
  qualityTimer = setTimeout(runQuality, 150);
}
function fmtNum(v, digits = 4) {
  if (v === null || v === undefined || !Number.isFinite(v)) return '–';
  if (v !== 0 && (Math.abs(v) < 1e-3 || Math.abs(v) >= 1e5)) return v.toExponential(digits - 1);
  return String(Number(v.toPrecision(digits)));
}
function runQuality() {
  clearTimeout(qualityTimer);
  if (!state.handle || !state.info) return null;
  let q;
  try {
    q = JSON.parse(state.handle.quality());
  } catch (err) {
    $('q-state').textContent = '';
    showBanner(`Quality could not be evaluated: ${errText(err)}`);
    return null;
  }
  state.quality = q;
  if (q.error) {
    $('q-state').textContent = '';
    showBanner(`Quality could not be evaluated: ${q.error}`, 'warn');
    return q;
  }
  const set = (id, text, cls) => {
    const el = $(id);
    el.textContent = text;
    el.className = cls || '';
  };
  // Each figure is a number or {value, id} (the element it was found at).
  const val = (x) => (x !== null && typeof x === 'object' ? x.value : x);
  const at = (x, idKey) => {
    const id = x !== null && typeof x === 'object' ? x.id : q[idKey];
    return id !== undefined && id !== null ? ` (#${id})` : '';
  };
  const minJ = val(q.min_jacobian);
  const minSJ = val(q.min_scaled_jacobian);
  set('q-min_jacobian', `${fmtNum(minJ)}${at(q.min_jacobian)}`, minJ !== null && minJ <= 0 ? 'bad' : '');
  set('q-min_scaled_jacobian', `${fmtNum(minSJ)}${at(q.min_scaled_jacobian)}`, minSJ !== null && minSJ <= 0 ? 'bad' : '');
  const warp = val(q.max_warpage);
  set('q-max_warpage', warp === null || warp === undefined ? '–' : `${fmtNum(warp, 3)}°${at(q.max_warpage)}`);
  const inv = q.inverted ?? 0;
  const invIds = (q.inverted_ids || []).slice(0, 8).join(', ');
  set('q-inverted', inv ? `${inv}${invIds ? ` (${invIds}${inv > 8 ? ', …' : ''})` : ''}` : '0', inv ? 'bad' : 'good');
  const dt = val(q.min_time_step);
  set('q-min_time_step', dt === null || dt === undefined ? '–' : `${fmtNum(dt, 3)} ms${at(q.min_time_step, 'min_time_step_id')}`);
  const short = { scaled_jacobian: 'SJ', jacobian_ratio: 'J', warpage_deg: 'warp', time_step: 'dt' };
  set('q-worst', q.worst ? `#${q.worst.id} (${short[q.worst.metric] || q.worst.metric} ${fmtNum(q.worst.value, 3)})` : '–');
  $('q-worst').title = q.worst ? `element ${q.worst.id}: ${q.worst.metric} ${q.worst.value}` : '';
  $('q-state').textContent = `${q.elements ?? ''} elements, ${fmtNum(q.evaluated_ms, 3)} ms${state.prepared ? '' : '; tissue not smoothed yet'}`;
  // The heat map and the worst-element marker follow the positions here, not in every pose().
  try {
    const scale = JSON.parse(state.handle.refresh_quality_views() || 'null');
    if (state.heat) showLegend(state.heat, scale);
  } catch (err) {
    showBanner(`Heat map ${state.heat}: ${errText(err)}`, 'warn');
  }
  invalidate();
  return q;
}

function applyHeatmap(metric) {
  state.heat = metric;
  let scale = null;
  try {
    scale = JSON.parse(state.handle.set_heatmap(metric) || 'null');
  } catch (err) {
    showBanner(`Heat map ${metric}: ${errText(err)}`, 'warn');
    state.heat = '';
    $('heatmap').value = '';
  }
  showLegend(state.heat, scale);
  invalidate();
}

function showLegend(metric, scale) {
  const legend = $('heat-legend');
  if (!state.heat || !scale) {
    legend.hidden = true;
  } else {
    legend.hidden = false;
    // The colour runs from the scale's best (blue) to its worst (red); grey: no value for the element kind.
    const best = scale.best ?? (scale.worse === 'low' ? scale.max : scale.min);
    const worst = scale.worst ?? (scale.worse === 'low' ? scale.min : scale.max);
    $('heat-min').textContent = fmtNum(best, 3);
    $('heat-max').textContent = fmtNum(worst, 3);
    $('heat-note').textContent = `${metric}: blue best, red worst; values ${fmtNum(scale.min, 3)} to ${fmtNum(scale.max, 3)} (follows a moving slider once it rests)`;
  }
}
$('heatmap').addEventListener('change', (e) => applyHeatmap(e.target.value));
$('focus-worst').addEventListener('click', () => {
  try {
    const w = JSON.parse(state.handle.focus_worst());
    if (w) setStatus(`Worst element #${w.id}: ${w.metric} ${fmtNum(w.value, 3)}`);
    $('clear-marker').hidden = !w;
  } catch (err) {
    showBanner(errText(err), 'warn');
  }
  invalidate();
});

$('clear-marker').addEventListener('click', () => {
  state.handle?.clear_marker();
  $('clear-marker').hidden = true;
  invalidate();
});

// ---------- view ----------

for (const b of document.querySelectorAll('#view-tools [data-view]')) {
  b.addEventListener('click', () => {
    state.handle?.view(b.dataset.view);
    invalidate();
  });
}
$('fit').addEventListener('click', () => {
  state.handle?.fit();
  invalidate();
});
for (const r of document.querySelectorAll('input[name=mode]')) {
  r.addEventListener('change', () => {
    if (r.checked && state.handle) {
      state.handle.set_mode(r.value);
      invalidate();
    }
  });
}

const canvas = $('view');
// WebGL2 reports a lost context on the canvas (WebGPU's device loss comes through render()).
canvas.addEventListener('webglcontextlost', (e) => {
  e.preventDefault();
  gpuFailure(new Error('the WebGL2 context was lost'));
});
const drag = { id: null, x: 0, y: 0, pan: false };
canvas.addEventListener('pointerdown', (e) => {
  if (!state.handle) return;
  canvas.focus({ preventScroll: true });
  drag.id = e.pointerId;
  drag.x = e.clientX;
  drag.y = e.clientY;
  drag.pan = e.shiftKey || e.button === 1 || e.button === 2;
  canvas.setPointerCapture(e.pointerId);
  e.preventDefault();
});
canvas.addEventListener('pointermove', (e) => {
  if (drag.id !== e.pointerId || !state.handle) return;
  const dx = e.clientX - drag.x;
  const dy = e.clientY - drag.y;
  drag.x = e.clientX;
  drag.y = e.clientY;
  if (drag.pan || e.shiftKey) state.handle.pan(dx, dy);
  else state.handle.orbit(dx, dy);
  invalidate();
});
const endDrag = (e) => {
  if (drag.id === e.pointerId) drag.id = null;
};
canvas.addEventListener('pointerup', endDrag);
canvas.addEventListener('pointercancel', endDrag);
canvas.addEventListener('contextmenu', (e) => e.preventDefault());
canvas.addEventListener(
  'wheel',
  (e) => {
    if (!state.handle) return;
    e.preventDefault();
    const dy = e.deltaMode === 1 ? e.deltaY * 16 : e.deltaY;
    state.handle.zoom(Math.exp(-dy * 0.0015));
    invalidate();
  },
  { passive: false },
);
canvas.addEventListener('keydown', (e) => {
  if (!state.handle) return;
  const step = 12;
  const k = e.key;
  const move = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] }[k];
  if (move) {
    if (e.shiftKey) state.handle.pan(move[0], move[1]);
    else state.handle.orbit(move[0], move[1]);
  } else if (k === '+' || k === '=') state.handle.zoom(1.15);
  else if (k === '-' || k === '_') state.handle.zoom(1 / 1.15);
  else if (k === 'f' || k === 'F') state.handle.fit();
  else return;
  e.preventDefault();
  invalidate();
});

function resizeView() {
  if (!state.handle) return;
  const r = canvas.getBoundingClientRect();
  if (r.width < 1 || r.height < 1) return;
  const dpr = window.devicePixelRatio || 1;
  state.handle.resize(r.width, r.height, dpr);
  invalidate();
}
new ResizeObserver(resizeView).observe($('viewport'));
(function watchDpr() {
  const mq = matchMedia(`(resolution: ${window.devicePixelRatio || 1}dppx)`);
  mq.addEventListener('change', () => {
    resizeView();
    watchDpr();
  }, { once: true });
})();

// ---------- parts ----------

function buildParts(info) {
  const list = $('parts');
  list.textContent = '';
  const kinds = new Map();
  for (const p of info.parts) {
    const li = document.createElement('li');
    const cb = document.createElement('input');
    cb.type = 'checkbox';
    cb.checked = true;
    cb.id = `part-${p.index}`;
    cb.dataset.kind = p.kind;
    cb.addEventListener('change', () => {
      state.handle.set_part_visible(p.index, cb.checked);
      invalidate();
    });
    const label = document.createElement('label');
    label.htmlFor = cb.id;
    label.textContent = p.name || `part ${p.id}`;
    label.title = `part id ${p.id}, ${p.triangles} surface triangles`;
    const kind = document.createElement('span');
    kind.className = 'kind';
    kind.textContent = p.kind;
    li.append(cb, label, kind);
    list.append(li);
    kinds.set(p.kind, (kinds.get(p.kind) || 0) + 1);
  }
  $('parts-count').textContent = `(${info.parts.length})`;
  const toggles = $('kind-toggles');
  toggles.textContent = '';
  for (const [kind, n] of kinds) {
    const b = document.createElement('button');
    b.type = 'button';
    b.textContent = `${kind} (${n})`;
    b.title = `Show or hide every ${kind} part`;
    b.addEventListener('click', () => {
      const boxes = [...list.querySelectorAll(`input[data-kind="${CSS.escape(kind)}"]`)];
      const show = !boxes.every((c) => c.checked);
      for (const c of boxes) {
        c.checked = show;
        state.handle.set_part_visible(Number(c.id.slice(5)), show);
      }
      invalidate();
    });
    toggles.append(b);
  }
}

// ---------- teaching ----------

function setTeaching(id) {
  if (!state.handle || id === state.teaching) return;
  const spec = panel.spec(id);
  if (!spec) return;
  state.teaching = id;
  panel.setTeaching(id);
  state.handle.set_teaching($('teach-overlay').checked ? id : '');
  const body = $('teach-body');
  body.className = '';
  body.textContent = '';
  const h = document.createElement('h3');
  h.textContent = `${spec.positive} / ${spec.negative}`;
  const idLine = document.createElement('div');
  idLine.className = 'muted small';
  idLine.textContent = `${spec.id} · ${spec.plane} plane`;
  const dl = document.createElement('dl');
  const add = (k, v, id2) => {
    const dt = document.createElement('dt');
    dt.textContent = k;
    const dd = document.createElement('dd');
    dd.textContent = v;
    if (id2) dd.id = id2;
    dl.append(dt, dd);
  };
  add('angle', '', 'teach-angle');
  if (spec.range) {
    add('normal', `${spec.positive} ${spec.range.positive}° / ${spec.negative} ${spec.range.negative}° (from the anatomical position)`);
    const r = postureRange(spec);
    add('from here', `${fmtDeg(-r.negative)}° to ${fmtDeg(r.positive)}° (slider angles, from the model's reference posture)`);
  }
  if (spec.coupled) add('coupled', `${spec.coupled.ratio} × ${spec.coupled.to}`);
  if (spec.distributed) add('levels', 'shared over the cervical levels');
  const ref = state.info.reference?.[id];
  if (ref !== undefined && ref !== null) add('reference', `${fmtDeg(ref, 1)}° (the model's own posture)`);
  const p = document.createElement('p');
  p.textContent = spec.teaching;
  const src = document.createElement('div');
  src.className = 'src';
  src.textContent = spec.range_source ? `Range source: ${spec.range_source}` : '';
  body.append(h, idLine, dl, p, src);
  $('animate').disabled = !!spec.coupled;
  updateTeachingValues();
  invalidate();
}
function updateTeachingValues() {
  const el = $('teach-angle');
  if (!el || !state.teaching) return;
  const spec = panel.spec(state.teaching);
  const a = currentAngles()[state.teaching] ?? 0;
  el.textContent = `${fmtDeg(a, 2)}°${isBeyond(spec, a) ? ' (beyond normal)' : ''}`;
}
$('teach-overlay').addEventListener('change', () => {
  if (!state.handle) return;
  state.handle.set_teaching($('teach-overlay').checked ? state.teaching : '');
  invalidate();
});

const labelEls = [];
function placeLabels() {
  const root = $('labels');
  let labels = [];
  if (state.teaching && $('teach-overlay').checked) {
    try {
      labels = JSON.parse(state.handle.teaching_labels());
    } catch {
      labels = [];
    }
  }
  while (labelEls.length < labels.length) {
    const d = document.createElement('div');
    d.className = 'lm';
    root.append(d);
    labelEls.push(d);
  }
  const placed = [];
  labelEls.forEach((d, i) => {
    const l = labels[i];
    if (!l) {
      d.hidden = true;
      return;
    }
    d.hidden = false;
    d.textContent = l.name.replace(/_/g, ' ');
    // Landmarks that project close together (the two epicondyles seen from the side): stack the labels.
    let y = l.y;
    while (placed.some((p) => Math.abs(p.x - l.x) < 120 && Math.abs(p.y - y) < 15)) y += 15;
    placed.push({ x: l.x, y });
    d.style.left = `${l.x}px`;
    d.style.top = `${y}px`;
  });
}

// Animate through range: from the current angle to the positive end, the negative end, and back.
$('animate').addEventListener('click', () => {
  if (state.animation) {
    stopAnimation();
    return;
  }
  const id = state.teaching;
  const spec = panel.spec(id);
  if (!spec || spec.coupled) return;
  const start = currentAngles()[id] ?? 0;
  const r = postureRange(spec);
  const pos = r ? r.positive : 45;
  const neg = r ? -r.negative : -45;
  const stops = [start, pos, neg, start];
  const speed = 60; // deg per second
  const legs = [];
  let total = 0;
  for (let i = 1; i < stops.length; i++) {
    const d = Math.abs(stops[i] - stops[i - 1]) / speed;
    legs.push({ from: stops[i - 1], to: stops[i], t0: total, d });
    total += d;
  }
  state.animation = { id, start, legs, total, t0: null };
  $('animate').textContent = 'Stop';
  $('animate').classList.add('active');
  requestFrame();
});
function stepAnimation(ts) {
  const a = state.animation;
  if (a.t0 === null) a.t0 = ts;
  const t = (ts - a.t0) / 1000;
  if (t >= a.total) {
    state.pending.set(a.id, a.start);
    stopAnimation();
    return;
  }
  const leg = a.legs.find((l) => t < l.t0 + l.d) || a.legs[a.legs.length - 1];
  const f = leg.d > 0 ? (t - leg.t0) / leg.d : 1;
  state.pending.set(a.id, Math.round((leg.from + (leg.to - leg.from) * f) * 100) / 100);
}
function stopAnimation() {
  if (!state.animation) return;
  const a = state.animation;
  state.animation = null;
  state.pending.set(a.id, a.start);
  $('animate').textContent = 'Animate through range';
  $('animate').classList.remove('active');
  requestFrame();
}

function buildReference(info) {
  const t = $('reference');
  t.textContent = '';
  const entries = Object.entries(info.reference || {});
  for (const [id, deg] of entries) {
    const tr = document.createElement('tr');
    const th = document.createElement('th');
    th.scope = 'row';
    th.textContent = id;
    const td = document.createElement('td');
    td.textContent = `${fmtDeg(deg, 1)}°`;
    tr.append(th, td);
    t.append(tr);
  }
  if (!entries.length) t.textContent = 'Not measured for this model.';
}

// ---------- joint tools ----------

function mirrorNegates(id) {
  for (const j of state.info?.joints || []) {
    for (const m of j.motions) if (m.id === id) return m.mirror === 'negate';
  }
  return false;
}

function mirroredAngles(angles, mode) {
  const swap = (id) => id.replace(/^([a-z]+)_(l|r)\./, (_, j, s) => `${j}_${s === 'l' ? 'r' : 'l'}.`);
  const out = {};
  if (mode === 'mirror') {
    for (const [id, deg] of Object.entries(angles)) {
      const other = swap(id);
      // Midline motions whose joint file says so change sign in a mirror (neck.axial_rotation).
      const negate = other === id && mirrorNegates(id);
      out[other] = negate ? -deg : deg;
    }
    return out;
  }
  const from = mode === 'lr' ? 'l' : 'r';
  Object.assign(out, angles);
  for (const id of panel.motionIds()) {
    const m = /^[a-z]+_(l|r)\./.exec(id);
    if (m && m[1] !== from) delete out[id];
  }
  for (const [id, deg] of Object.entries(angles)) {
    const m = /^[a-z]+_(l|r)\./.exec(id);
    if (m && m[1] === from) out[swap(id)] = deg;
  }
  return out;
}
function postureAction(angles) {
  const r = applyAngles(angles);
  if (r.errors && r.errors.length) showBanner(r.errors.join('\n'), 'warn');
  commitHistory();
}
$('reset-all').addEventListener('click', () => postureAction({}));
$('mirror').addEventListener('click', () => postureAction(mirroredAngles(currentAngles(), 'mirror')));
$('copy-lr').addEventListener('click', () => postureAction(mirroredAngles(currentAngles(), 'lr')));
$('copy-rl').addEventListener('click', () => postureAction(mirroredAngles(currentAngles(), 'rl')));
$('preset').addEventListener('change', (e) => {
  const name = e.target.value;
  const preset = state.info?.presets?.[name];
  // {description, angles} (or a bare {motion: deg})
  const angles = preset && preset.angles && typeof preset.angles === 'object' ? preset.angles : preset;
  if (angles) {
    postureAction({ ...angles });
    setStatus(`Preset ${name.replace(/_/g, ' ')}`);
  }
  e.target.value = '';
});
$('rotation-aware').addEventListener('change', (e) => {
  state.handle.set_rotation_aware(e.target.checked);
  state.poseDirty = true;
  requestFrame();
});

function buildPresets(info) {
  const sel = $('preset');
  sel.length = 1;
  for (const name of Object.keys(info.presets || {}).sort()) {
    const o = document.createElement('option');
    o.value = name;
    o.textContent = name.replace(/_/g, ' ');
    const d = info.presets[name]?.description;
    if (d) o.title = d;
    sel.append(o);
  }
}

document.addEventListener('keydown', (e) => {
  const t = e.target;
  const typing = t instanceof HTMLInputElement && (t.type === 'number' || t.type === 'text');
  if (typing || !(e.ctrlKey || e.metaKey)) return;
  const k = e.key.toLowerCase();
  if (k === 'z' && !e.shiftKey) {
    e.preventDefault();
    undo();
  } else if ((k === 'z' && e.shiftKey) || k === 'y') {
    e.preventDefault();
    redo();
  }
});

// ---------- exports ----------

function baseName() {
  return (state.source?.name || 'model').replace(/\.(glb|k|key|dyn)$/i, '');
}
function download(data, name, type) {
  const blob = data instanceof Blob ? data : new Blob([data], { type });
  const url = URL.createObjectURL(blob);
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
  setStatus(`Saved ${name}`);
}
function exportGuard(fn) {
  return () => {
    if (!state.handle || !state.info) return;
    try {
      flushPending();
      const q = state.quality;
      fn();
      if (q && q.inverted > 0) {
        showBanner(`Exported with ${q.inverted} inverted element(s): ${(q.inverted_ids || []).slice(0, 20).join(', ')}`, 'warn');
      }
    } catch (err) {
      showBanner(`Export failed: ${errText(err)}`);
    }
  };
}
$('ex-glb').addEventListener('click', exportGuard(() => download(state.handle.export_glb(), `${baseName()}-posed.glb`, 'model/gltf-binary')));
$('ex-k').addEventListener('click', exportGuard(() => download(state.handle.export_nodes_k(), `${baseName()}-posed-nodes.k`, 'text/plain')));
$('ex-deck').addEventListener('click', exportGuard(() => {
  const files = state.handle.export_deck();
  if (!files) throw new Error('the model did not come from a deck');
  download(zipStore(files.entries()), `${baseName()}-posed-deck.zip`, 'application/zip');
}));
$('ex-posture').addEventListener('click', exportGuard(() => download(state.handle.export_posture(), `${baseName()}-posture.json`, 'application/json')));
$('ex-csv').addEventListener('click', exportGuard(() => download(state.handle.export_quality_csv(), `${baseName()}-quality.csv`, 'text/csv')));
$('ex-png').addEventListener('click', exportGuard(() => {
  // Draw and read back in the same task, while the canvas still holds the frame.
  renderNow();
  canvas.toBlob((blob) => {
    if (blob) download(blob, `${baseName()}-view.png`, 'image/png');
    else showBanner('The view could not be captured as PNG.');
  }, 'image/png');
}));

// ---------- the prepare worker ----------

/**
 * One request to the worker (see worker.js): `message` gets an id, progress messages go to
 * `onProgress`, and the promise resolves to the "done" message or rejects with the error.
 */
function callWorker(message, onProgress = null) {
  const id = ++state.prepareId;
  if (!state.worker) state.worker = new Worker(new URL('./worker.js', import.meta.url), { type: 'module' });
  const worker = state.worker;
  return new Promise((resolve, reject) => {
    const onMessage = (e) => {
      const m = e.data;
      if (m.id !== id) return;
      if (m.type === 'progress') {
        if (onProgress) onProgress(m.done, m.total);
        return;
      }
      worker.removeEventListener('message', onMessage);
      worker.removeEventListener('error', onError);
      if (m.type === 'done') resolve(m);
      else reject(new Error(m.message));
    };
    const onError = (e) => {
      worker.removeEventListener('message', onMessage);
      worker.removeEventListener('error', onError);
      state.worker = null;
      worker.terminate();
      reject(new Error(e.message || 'the worker failed to start'));
    };
    worker.addEventListener('message', onMessage);
    worker.addEventListener('error', onError);
    worker.postMessage({ id, ...message });
  });
}

const sourceMessage = (source) => ({ kind: source.kind, files: source.files, main: source.main, binding: source.binding });

/** Prepare the blend table in the worker; resolves to {bytes, ms}. */
async function prepareInWorker(source) {
  const m = await callWorker(sourceMessage(source), (done, total) => {
    setProgress(done, total);
    setStatus(`Preparing the blend table: region ${done} of ${total}`);
  });
  return { bytes: m.bytes, ms: m.ms };
}

/** Refine the posture in the worker; resolves to {positions, summary, ms}. */
async function refineInWorker(source, prepared, posture, rotationAware, maxStep) {
  const m = await callWorker({ ...sourceMessage(source), op: 'refine', prepared, posture, rotationAware, maxStep });
  return { positions: m.positions, summary: JSON.parse(m.summary), ms: m.ms };
}

/** Refine the current posture for export; the summary, or null when it was overtaken or failed. */
async function refine(maxStep = 10) {
  if (!state.handle || !state.info || state.refining) return null;
  if (!state.prepared) {
    showBanner('Refining needs the blend table: wait until the model is prepared.', 'warn');
    return null;
  }
  flushPending();
  const loadId = state.loadId;
  const fragment = state.handle.fragment();
  state.refining = true;
  $('refine').disabled = true;
  $('refine-state').textContent = 'Refining in the background…';
  setStatus('Refining the posture for export (stepped posing, untangling)…');
  try {
    const aware = $('rotation-aware').checked;
    const r = await refineInWorker(state.source, state.handle.prepared_bytes() ?? null, state.handle.posture(), aware, maxStep);
    if (loadId !== state.loadId || state.handle.fragment() !== fragment) {
      $('refine-state').textContent = 'The posture changed while refining: refine again.';
      return null;
    }
    state.handle.adopt_positions(r.positions);
    state.refined = fragment;
    const s = r.summary;
    const text = `Refined in ${s.steps} step${s.steps === 1 ? '' : 's'}${s.tries > 1 ? ` (the best of ${s.tries} tries)` : ''}${s.rotation_aware !== aware ? (s.rotation_aware ? ', rotation-aware' : ', plain kriging') : ''}, ${(r.ms / 1000).toFixed(1)} s: inverted hexes ${s.inverted_before} → ${s.inverted_after}, below 0.2 ${s.below_before} → ${s.below_after} (${s.relaxed ? 'tissue relaxed first, ' : ''}${s.moved} soft-tissue nodes moved${s.pushed_out ? `, ${s.pushed_out} out of the bones they slide on` : ''}). Exports carry it until the next change.`;
    $('refine-state').textContent = text;
    setStatus(text);
    invalidate();
    runQuality();
    return s;
  } catch (err) {
    showBanner(`Refining failed: ${errText(err)}`);
    $('refine-state').textContent = 'Refining failed; exports carry the plain pose.';
    return null;
  } finally {
    state.refining = false;
    $('refine').disabled = false;
  }
}
$('refine').addEventListener('click', () => { refine(10); });

// ---------- loading a model ----------

const nextFrame = () => new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0)));

async function openModel(source, { fragment = null, keepPosture = false } = {}) {
  const loadId = ++state.loadId;
  const handle = state.handle;
  const previous = state.info ? currentAngles() : null;
  setStatus(`Reading ${source.name}…`);
  setProgress(0, null);
  await nextFrame();
  const t0 = performance.now();
  let info;
  try {
    info = JSON.parse(handle.load(source.kind, source.files, source.main, source.binding));
  } catch (err) {
    throw new Error(`Could not open ${source.name}: ${errText(err)}`);
  }
  state.timings.load = performance.now() - t0;
  state.timings.prepare = null;
  stopAnimation();
  state.info = info;
  state.source = source;
  state.prepared = !!info.prepared;
  state.refined = null;
  state.teaching = '';
  state.quality = null;
  $('teach-body').className = 'muted';
  $('teach-body').textContent = 'Move or focus a slider to see its motion here.';
  $('animate').disabled = true;
  $('model-name').textContent = `${info.name || source.name} · ${info.nodes.toLocaleString()} nodes · ${info.elements.toLocaleString()} elements`;
  $('ex-deck').hidden = info.source !== 'deck';
  panel.build(info);
  buildParts(info);
  $('clear-marker').hidden = true;
  buildPresets(info);
  buildReference(info);
  if (Array.isArray(info.metrics)) {
    for (const o of $('heatmap').options) o.hidden = o.value !== '' && !info.metrics.includes(o.value);
  }
  if (state.heat) applyHeatmap(state.heat);
  if (info.warnings && info.warnings.length) showBanner(`${source.name}:\n${info.warnings.join('\n')}`, 'warn');
  if (source.missing && source.missing.length) showBanner(`Includes not given (open them together with the main file): ${source.missing.join(', ')}`, 'warn');
  resizeView();
  if (fragment !== null) applyFragment(fragment);
  else if (keepPosture && previous) applyAngles(previous);
  else applyAngles({});
  resetHistory();
  writeFragment();
  if (!state.prepared) {
    setStatus('Preparing the blend table…');
    setProgress(0, 1);
    const w0 = performance.now();
    let result;
    try {
      result = await prepareInWorker(source);
    } catch (err) {
      result = null;
      setProgress(0, null);
      if (loadId === state.loadId) {
        // The model stays usable: bones move, the soft tissue follows its segment rigidly.
        showBanner(`Prepare failed for ${source.name}: ${errText(err)}\nThe bones still move; the soft tissue moves rigidly with them.`);
      }
    }
    if (loadId !== state.loadId) return info; // another model was opened meanwhile
    if (result) {
      try {
        state.handle.adopt_prepared(result.bytes);
      } catch (err) {
        showBanner(`The prepared blend table of ${source.name} was refused: ${errText(err)}`);
      }
      state.prepared = state.handle.prepared();
      state.timings.prepare = performance.now() - w0;
      state.timings.prepareWorker = result.ms;
    }
  }
  setProgress(0, null);
  state.poseDirty = true;
  flushPending();
  runQuality();
  setStatus(`${source.name}: ready${state.prepared ? '' : ' (rigid)'}; load ${state.timings.load.toFixed(0)} ms${state.timings.prepare !== null ? `, prepare ${state.timings.prepare.toFixed(0)} ms` : ''}`);
  updateTimings();
  return info;
}

async function openFiles(fileList) {
  hideBanner();
  let source;
  try {
    source = await sourceFromFiles(fileList);
  } catch (err) {
    showBanner(errText(err));
    return;
  }
  try {
    await openModel(source, { keepPosture: true });
    let opt = $('model-picker').querySelector('option[data-user]');
    if (!opt) {
      opt = document.createElement('option');
      opt.dataset.user = '1';
      $('model-picker').insertBefore(opt, $('model-picker').lastElementChild);
    }
    opt.value = `user:${source.name}`;
    opt.textContent = `File: ${source.name}`;
    $('model-picker').value = opt.value;
    pickerValue = opt.value;
    const u = new URL(location.href);
    u.searchParams.delete('model');
    history.replaceState(null, '', u.pathname + u.search + (state.lastFragment || ''));
  } catch (err) {
    showBanner(errText(err));
    setStatus('The file could not be opened; the previous model stays.');
  }
}

$('file-input').addEventListener('change', (e) => {
  const files = e.target.files;
  if (files && files.length) openFiles(files);
  e.target.value = '';
});
let pickerValue = 'standard';
$('model-picker').addEventListener('change', async (e) => {
  const v = e.target.value;
  if (v === 'file') {
    e.target.value = pickerValue;
    $('file-input').click();
    return;
  }
  if (v.startsWith('user:')) {
    // the file opened before: open it again from what is kept
    e.target.value = pickerValue;
    return;
  }
  pickerValue = v;
  hideBanner();
  try {
    const source = await fetchModel(v);
    await openModel(source, { keepPosture: true });
    const u = new URL(location.href);
    u.searchParams.set('model', v);
    history.replaceState(null, '', u.pathname + u.search + (state.lastFragment || ''));
  } catch (err) {
    showBanner(errText(err));
  }
});

const viewport = $('viewport');
let dragDepth = 0;
document.addEventListener('dragenter', (e) => {
  if (![...(e.dataTransfer?.types || [])].includes('Files')) return;
  dragDepth++;
  $('dropzone').hidden = false;
});
document.addEventListener('dragleave', () => {
  dragDepth = Math.max(0, dragDepth - 1);
  if (!dragDepth) $('dropzone').hidden = true;
});
document.addEventListener('dragover', (e) => e.preventDefault());
document.addEventListener('drop', (e) => {
  e.preventDefault();
  dragDepth = 0;
  $('dropzone').hidden = true;
  const files = e.dataTransfer?.files;
  if (files && files.length) openFiles(files);
});
viewport.setAttribute('aria-dropeffect', 'copy');

function fetchModel(name) {
  const known = { coarse: 'models/coarse.glb', standard: 'models/standard.glb' };
  const url = known[name] || name;
  const label = known[name] ? `the ${name} reference body` : name;
  return sourceFromUrl(url, label, (got, total) => {
    setProgress(got, total);
    setStatus(`Loading ${label}: ${(got / 1e6).toFixed(1)} of ${(total / 1e6).toFixed(1)} MB`);
  }).catch((err) => {
    if (known[name]) err.message += ' (build it with scripts/web.sh build)';
    throw err;
  });
}

// ---------- the test API ----------

window.repose = {
  ready,
  setPosture(obj) {
    const angles = obj && typeof obj === 'object' && obj.angles ? obj.angles : obj || {};
    const r = applyAngles(angles);
    commitHistory();
    writeFragment();
    return r;
  },
  posture: () => JSON.parse(state.handle.posture()),
  nodePositions: () => state.handle.node_positions(),
  exportNodesK: () => state.handle.export_nodes_k(),
  /** Refine for export (as the button does); resolves to the summary or null. */
  refine: (maxStep = 10) => refine(maxStep),
  exportGlb: () => state.handle.export_glb(),
  exportDeck: () => state.handle.export_deck(),
  exportPosture: () => state.handle.export_posture(),
  exportQualityCsv: () => state.handle.export_quality_csv(),
  quality: () => JSON.parse(state.handle.quality()),
  backend: () => state.handle.backend(),
  timings: () => ({ ...state.timings }),
  info: () => state.info,
  /** Perf: moves one slider through n frames (one step per animation frame), as a drag does. */
  async benchSlider(motion, n = 60, from = 0, to = 30) {
    const samples = [];
    state.frameStats = samples;
    for (let i = 0; i < n; i++) {
      state.pending.set(motion, from + ((to - from) * (i + 1)) / n);
      requestFrame();
      await new Promise((r) => requestAnimationFrame(() => r()));
    }
    await new Promise((r) => requestAnimationFrame(() => r()));
    state.frameStats = null;
    state.pending.set(motion, 0);
    flushPending();
    const intervals = samples.slice(1).map((s, i) => s.ts - samples[i].ts);
    return { pose: samples.map((s) => s.pose), work: samples.map((s) => s.work), interval: intervals };
  },
};

// ---------- offline ----------

// A service worker keeps the page's own files so that a page once loaded opens again offline.
if ('serviceWorker' in navigator && window.isSecureContext && params.get('offline') !== '0') {
  navigator.serviceWorker.register('sw.js').catch(() => {
    /* offline use is a convenience; the page works without it */
  });
}

// ---------- start ----------

// The smallest module with WebAssembly SIMD instructions (i8x16.splat, i8x16.popcnt): the library
// is built with SIMD (.cargo/config.toml), and a browser that cannot validate this cannot compile it.
const SIMD_PROBE = new Uint8Array([0, 97, 115, 109, 1, 0, 0, 0, 1, 5, 1, 96, 0, 1, 123, 3, 2, 1, 0, 10, 10, 1, 8, 0, 65, 0, 253, 15, 253, 98, 11]);

async function start() {
  const backend = params.get('backend') === 'webgl' ? 'webgl' : 'auto';
  setStatus('Starting WebAssembly…');
  if (!WebAssembly.validate(SIMD_PROBE)) {
    throw new Error('This browser has no WebAssembly SIMD, which the page needs (Chrome or Edge 91, Firefox 89, Safari 16.4 or later).');
  }
  try {
    await init();
  } catch (err) {
    throw new Error(`The WebAssembly module failed to load (${errText(err)}). Run scripts/web.sh build.`);
  }
  try {
    state.handle = await WebHandle.create(canvas, backend);
  } catch (err) {
    throw new Error(`No GPU rendering is available (${errText(err)}): the page needs WebGPU or WebGL2.`);
  }
  const b = state.handle.backend();
  $('backend-badge').textContent = b === 'webgl' ? 'WebGL2' : 'WebGPU';
  $('backend-badge').title = b === 'webgl' ? 'Rendering with WebGL2 (WebGPU unavailable or ?backend=webgl)' : 'Rendering with WebGPU';
  const model = params.get('model') || 'standard';
  if (model === 'coarse' || model === 'standard') {
    $('model-picker').value = model;
    pickerValue = model;
  } else {
    const o = document.createElement('option');
    o.value = model;
    o.textContent = model.split('/').pop();
    $('model-picker').insertBefore(o, $('model-picker').lastElementChild);
    $('model-picker').value = model;
    pickerValue = model;
  }
  const source = await fetchModel(model);
  await openModel(source, { fragment: location.hash || '' });
}

start().then(
  () => readyResolve(),
  (err) => {
    const msg = errText(err);
    if ($('banner').hidden || $('banner').dataset.level !== 'error') showBanner(msg);
    setStatus('Not ready');
    setProgress(0, null);
    readyReject(new Error(msg));
  },
);
