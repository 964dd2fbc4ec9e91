// The joint panel: one slider, number field and reset button per motion of the model's skeleton,
// grouped by joint and side; coupled motions (the patella) and the driven neck levels read-only.

const SIDE_NAMES = { r: 'right', l: 'left', R: 'right', L: 'left', right: 'right', left: 'left' };

export function fmtDeg(v, digits = 1) {
  if (v === null || v === undefined || !Number.isFinite(v)) return '–';
  const r = Number(v.toFixed(digits));
  return `${Object.is(r, -0) ? 0 : r}`;
}

function cap(s) {
  return s ? s[0].toUpperCase() + s.slice(1) : s;
}

/** Slider limits: the normal range plus a beyond-normal zone on each side. */
export function sliderLimits(range) {
  if (!range) return { min: -90, max: 90, lo: null, hi: null };
  const pos = range.positive;
  const neg = range.negative;
  const span = pos + neg;
  const extra = Math.max(10, Math.round(span * 0.25));
  // Whole-degree ends: a range input's steps count from its min, and the normal range's ends
  // (from the model's reference posture) are fractional.
  const max = Math.min(180, Math.ceil(pos + extra));
  const min = Math.max(-180, Math.floor(-neg - extra));
  return { min, max, lo: -neg, hi: pos };
}

/**
 * The normal range as slider angles: the anatomical range from the model's reference posture (the
 * session's `posture_range`; an A-pose body's shoulder abduction, 0-180 from the anatomical
 * position, is -42.1…137.9 from its reference posture).
 */
export function postureRange(spec) {
  return spec.posture_range ?? spec.range;
}

export function isBeyond(spec, deg) {
  const r = postureRange(spec);
  if (!r) return false;
  return deg > r.positive + 1e-9 || deg < -r.negative - 1e-9;
}

export class JointPanel {
  /**
   * root: the container; callbacks: {input(id, deg), commit(), reset(id), focus(id), invalid(id, text)}
   */
  constructor(root, callbacks) {
    this.root = root;
    this.cb = callbacks;
    this.rows = new Map(); // motion id -> {spec, joint, row, slider, number, output}
    this.groups = []; // {details, joint, changed}
    this.levelBoxes = new Map(); // joint id -> element for driven levels
    this.dragging = null;
  }

  build(info) {
    this.root.textContent = '';
    this.rows.clear();
    this.groups = [];
    this.levelBoxes.clear();
    for (const joint of info.joints) {
      const details = document.createElement('details');
      details.open = true;
      details.dataset.joint = joint.joint;
      const summary = document.createElement('summary');
      const title = document.createElement('span');
      title.textContent = joint.title.replace(/\s*\(.*\)\s*$/, '');
      title.title = joint.title;
      const side = SIDE_NAMES[joint.side];
      if (side) {
        const s = document.createElement('span');
        s.className = 'side';
        s.textContent = ` ${side}`;
        title.append(s);
      }
      const changed = document.createElement('span');
      changed.className = 'changed';
      summary.append(title, changed);
      details.append(summary);
      for (const m of joint.motions) details.append(this.motionRow(joint, m));
      if (joint.motions.some((m) => m.distributed)) {
        const levels = document.createElement('div');
        levels.className = 'levels';
        levels.setAttribute('aria-label', `${joint.title}: driven levels`);
        details.append(levels);
        this.levelBoxes.set(joint.joint, levels);
      }
      this.root.append(details);
      this.groups.push({ details, joint, changed });
    }
  }

  motionRow(joint, m) {
    const row = document.createElement('div');
    row.className = 'motion';
    row.dataset.motion = m.id;
    const safe = m.id.replace(/[^a-zA-Z0-9_-]/g, '-');
    const label = document.createElement('label');
    const name = document.createElement('span');
    // The joint and side are in the group header; screen readers get them in the label too.
    const where = document.createElement('span');
    where.className = 'visually-hidden';
    const side = SIDE_NAMES[joint.side];
    where.textContent = `${joint.title.replace(/\s*\(.*\)\s*$/, '')}${side ? ` ${side}` : ''}: `;
    name.append(where, `${cap(m.positive)} / ${m.negative}`);
    const rangeText = document.createElement('span');
    rangeText.className = 'range';
    label.append(name, rangeText);
    label.title = m.id;
    row.append(label);
    const entry = { spec: m, joint, row, label, rangeText };
    if (m.coupled) {
      row.classList.add('coupled');
      const note = document.createElement('span');
      note.className = 'note';
      note.textContent = `coupled: ${m.coupled.ratio} × ${m.coupled.to}`;
      const out = document.createElement('output');
      out.id = `m-${safe}`;
      out.textContent = '0';
      out.setAttribute('aria-label', `${m.id} (coupled, read-only) degrees`);
      label.htmlFor = out.id;
      rangeText.textContent = 'read-only';
      row.append(note, out);
      entry.output = out;
      this.rows.set(m.id, entry);
      return row;
    }
    const r = postureRange(m);
    const lim = sliderLimits(r);
    const slider = document.createElement('input');
    slider.type = 'range';
    slider.id = `m-${safe}`;
    slider.min = String(lim.min);
    slider.max = String(lim.max);
    slider.step = '0.5';
    slider.value = '0';
    slider.dataset.motion = m.id;
    const pct = (v) => `${(((v - lim.min) / (lim.max - lim.min)) * 100).toFixed(2)}%`;
    if (lim.lo !== null) {
      slider.style.setProperty('--lo', pct(lim.lo));
      slider.style.setProperty('--hi', pct(lim.hi));
      rangeText.textContent = `${fmtDeg(-r.negative)}…${fmtDeg(r.positive)}°`;
      slider.title = `normal range ${m.positive} ${m.range.positive} / ${m.negative} ${m.range.negative} deg from the anatomical position (${m.range_source}); from this model's reference posture ${fmtDeg(-r.negative)} to ${fmtDeg(r.positive)} deg; hatched: beyond normal`;
    } else {
      slider.classList.add('no-range');
      rangeText.textContent = 'no range';
    }
    slider.style.setProperty('--zero', pct(0));
    label.htmlFor = slider.id;
    slider.setAttribute('aria-valuetext', '0 degrees');
    const number = document.createElement('input');
    number.type = 'number';
    number.step = '0.5';
    number.value = '0';
    number.setAttribute('aria-label', `${where.textContent}${m.positive} / ${m.negative} (${m.id}) in degrees`);
    const reset = document.createElement('button');
    reset.type = 'button';
    reset.className = 'reset';
    reset.textContent = '↺';
    reset.title = `Reset ${m.id}`;
    reset.setAttribute('aria-label', `Reset ${m.id}`);
    row.append(slider, number, reset);
    Object.assign(entry, { slider, number, reset });

    slider.addEventListener('input', () => {
      this.dragging = m.id;
      const v = Number(slider.value);
      number.value = fmtDeg(v, 2);
      this.cb.input(m.id, v);
    });
    slider.addEventListener('change', () => {
      this.dragging = null;
      this.cb.commit();
    });
    slider.addEventListener('focus', () => this.cb.focus(m.id));
    slider.addEventListener('pointerdown', () => this.cb.focus(m.id));
    number.addEventListener('focus', () => this.cb.focus(m.id));
    number.addEventListener('change', () => {
      const text = number.value.trim();
      const v = Number(text);
      if (text === '' || !Number.isFinite(v)) {
        number.classList.add('invalid');
        this.cb.invalid(m.id, text);
        return;
      }
      number.classList.remove('invalid');
      this.cb.input(m.id, v);
      this.cb.commit();
    });
    number.addEventListener('keydown', (e) => {
      if (e.key === 'Enter') number.dispatchEvent(new Event('change'));
    });
    reset.addEventListener('click', () => this.cb.reset(m.id));
    this.rows.set(m.id, entry);
    return row;
  }

  /** Shows angles (posture angles; coupled: the driven values). */
  update(angles, coupled) {
    for (const [id, e] of this.rows) {
      if (e.output) {
        const v = coupled[id] ?? 0;
        e.output.textContent = fmtDeg(v, 2);
        continue;
      }
      const v = angles[id] ?? 0;
      if (this.dragging !== id) e.slider.value = String(v);
      if (document.activeElement !== e.number || !e.number.matches(':focus')) e.number.value = fmtDeg(v, 2);
      e.number.classList.remove('invalid');
      e.slider.setAttribute('aria-valuetext', `${fmtDeg(v, 2)} degrees${isBeyond(e.spec, v) ? ', beyond the normal range' : ''}`);
      e.row.classList.toggle('beyond', isBeyond(e.spec, v));
      e.row.classList.toggle('set', v !== 0);
    }
    for (const g of this.groups) {
      const n = g.joint.motions.filter((m) => !m.coupled && (angles[m.id] ?? 0) !== 0).length;
      g.changed.textContent = n ? `${n} set` : '';
    }
    // Driven levels and other coupled values that have no row of their own.
    for (const box of this.levelBoxes.values()) box.textContent = '';
    for (const [key, v] of Object.entries(coupled)) {
      if (this.rows.has(key)) continue;
      let box = null;
      for (const [jid, b] of this.levelBoxes) {
        const j = this.groups.find((g) => g.joint.joint === jid).joint;
        if (key.startsWith(jid) || j.motions.some((m) => key.includes(m.id))) box = b;
      }
      if (!box) box = [...this.levelBoxes.values()][0];
      if (!box) continue;
      const d = document.createElement('div');
      const k = document.createElement('span');
      // neck.axial_rotation@c1_c2 -> "axial rotation, C1–C2"
      const [motion, level] = key.split('@');
      const what = (motion.split('.').pop() || motion).replace(/_/g, ' ');
      k.textContent = level ? `${what}, ${level.toUpperCase().replace(/_/g, '–')}` : key;
      k.title = key;
      const val = document.createElement('span');
      val.textContent = `${fmtDeg(v, 2)}°`;
      d.append(k, val);
      box.append(d);
    }
  }

  setTeaching(id) {
    for (const [mid, e] of this.rows) e.row.classList.toggle('teaching', mid === id);
  }

  spec(id) {
    return this.rows.get(id)?.spec;
  }

  motionIds() {
    return [...this.rows.values()].filter((e) => !e.output).map((e) => e.spec.id);
  }
}
