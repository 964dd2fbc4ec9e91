//! The quality report of a whole model: per-element records, overall and per-part summaries.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;

use serde::Serialize;

use super::hex_batch::{HexLanes, LANES};
use super::metrics::{element_quality, ElementQuality, Metric};
use super::timestep::{DefaultReason, MaterialProps, PartMaterial};
use super::QualityError;
use crate::model::{Element, ElementKind, FeModel, Material, Part, PartKind, Topology};

/// Limits beyond which an element counts as poor (pre-processor convention).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Thresholds {
    /// Count elements whose Jacobian ratio is below this (default 0.3).
    pub jacobian_ratio_min: f64,
    /// Count elements whose warpage is above this, degrees (default 30).
    pub warpage_deg_max: f64,
    /// Count elements whose aspect ratio is above this (default 5).
    pub aspect_ratio_max: f64,
    /// Count elements whose skew is above this, degrees (default 60).
    pub skew_deg_max: f64,
    /// Count elements whose time step is below this, in the model's time unit (default: none).
    pub time_step_min: Option<f64>,
}

impl Default for Thresholds {
    fn default() -> Self {
        Thresholds {
            jacobian_ratio_min: 0.3,
            warpage_deg_max: 30.0,
            aspect_ratio_max: 5.0,
            skew_deg_max: 60.0,
            time_step_min: None,
        }
    }
}

/// Options of [`evaluate`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct QualityOptions {
    pub thresholds: Thresholds,
    /// Bins of each overall histogram (default 10; 0 leaves the histograms out).
    pub histogram_bins: usize,
    /// LS-DYNA's time-step scale factor TSSFAC applied to the smallest element time step (0.9).
    pub tssfac: f64,
}

impl Default for QualityOptions {
    fn default() -> Self {
        QualityOptions {
            thresholds: Thresholds::default(),
            histogram_bins: 10,
            tssfac: 0.9,
        }
    }
}

/// One element's results.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ElementRecord {
    pub id: u64,
    pub part: u64,
    pub kind: ElementKind,
    pub quality: ElementQuality,
    /// LS-DYNA's element time-step estimate (NaN for rigid materials).
    pub time_step: f64,
}

impl ElementRecord {
    pub fn value(&self, metric: Metric) -> f64 {
        match metric {
            Metric::TimeStep => self.time_step,
            m => m.of(&self.quality),
        }
    }

    /// Every metric's value, in [`Metric::ALL`] order (what the report loops read).
    pub fn values(&self) -> [f64; Metric::ALL.len()] {
        let q = &self.quality;
        [
            q.warpage_deg,
            q.aspect_ratio,
            q.skew_deg,
            q.jacobian_ratio,
            q.scaled_jacobian,
            q.jacobian,
            q.verdict_aspect_ratio,
            q.verdict_skew,
            q.verdict_warpage,
            q.verdict_face_warpage,
            q.verdict_face_skew,
            q.measure,
            q.characteristic_length,
            self.time_step,
        ]
    }
}

/// A metric's extreme value and the element where it occurs (the lowest id on ties).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Extreme {
    pub value: f64,
    pub element: u64,
}

/// Equal-width bins between the metric's finite minimum and maximum; a constant metric puts every
/// value in the first bin.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Histogram {
    pub lo: f64,
    pub hi: f64,
    pub counts: Vec<usize>,
}

/// Statistics of one metric over the non-degenerate elements it applies to (degenerate elements
/// are listed in [`Summary::degenerate`] instead); non-finite values are left out.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MetricStats {
    pub metric: Metric,
    /// Elements with a finite value.
    pub count: usize,
    pub min: Option<Extreme>,
    pub max: Option<Extreme>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub histogram: Option<Histogram>,
}

/// Counts of elements beyond the thresholds (degenerate elements are counted as degenerate only).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct ThresholdCounts {
    pub jacobian_ratio_below: usize,
    pub warpage_deg_above: usize,
    pub aspect_ratio_above: usize,
    pub skew_deg_above: usize,
    pub time_step_below: usize,
}

/// A summary over a set of elements (the whole model or one part).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub elements: usize,
    pub by_kind: BTreeMap<ElementKind, usize>,
    pub metrics: Vec<MetricStats>,
    pub beyond_thresholds: ThresholdCounts,
    /// Ids of elements with a negative corner Jacobian, sorted.
    pub inverted: Vec<u64>,
    /// Ids of degenerate elements (see [`ElementQuality::degenerate`]), sorted.
    pub degenerate: Vec<u64>,
}

impl Summary {
    pub fn stats(&self, metric: Metric) -> Option<&MetricStats> {
        self.metrics.iter().find(|s| s.metric == metric)
    }
}

/// Where a part's time-step material came from.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "source", rename_all = "snake_case")]
pub enum MaterialSource {
    Own {
        material: u64,
        props: MaterialProps,
    },
    Rigid {
        material: u64,
    },
    Typical {
        kind: PartKind,
        props: MaterialProps,
        #[serde(flatten)]
        reason: DefaultReason,
    },
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PartSummary {
    pub part: u64,
    pub title: String,
    pub kind: PartKind,
    pub material: MaterialSource,
    pub summary: Summary,
}

/// The quality report of a model. Serialises to JSON without the per-element records (see
/// [`QualityReport::to_csv`] for those).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct QualityReport {
    /// Which conventions the fields use.
    pub conventions: &'static str,
    pub options: QualityOptions,
    pub overall: Summary,
    /// By part id.
    pub parts: Vec<PartSummary>,
    /// Parts with elements whose time step uses typical values of their kind (each part's
    /// `material` says why), by part id.
    pub parts_with_default_material: Vec<u64>,
    /// Parts with elements and a rigid material (no time step), by part id.
    pub rigid_parts: Vec<u64>,
    /// TSSFAC x the smallest element time step, with that element.
    pub solver_time_step: Option<Extreme>,
    #[serde(skip)]
    pub elements: Vec<ElementRecord>,
}

pub const CONVENTIONS: &str = "warpage_deg, aspect_ratio, skew_deg, jacobian_ratio: pre-processor \
convention (degrees; Jacobian ratio at corner nodes); scaled_jacobian, jacobian, verdict_*: Verdict \
(VTK vtkMeshQuality); time_step: LS-DYNA element estimate without TSSFAC, in the model's time unit";

/// Evaluate every element of `model` at `positions` (aligned with `model.nodes`; the model's own
/// positions or posed ones).
pub fn evaluate(
    model: &FeModel,
    topo: &Topology,
    positions: &[[f64; 3]],
    options: &QualityOptions,
) -> Result<QualityReport, QualityError> {
    evaluate_in_chunks(model, topo, positions, options, CHUNK)
}

/// [`evaluate`] with `chunk` elements per parallel chunk (any count from 1 gives the same report).
fn evaluate_in_chunks(
    model: &FeModel,
    topo: &Topology,
    positions: &[[f64; 3]],
    options: &QualityOptions,
    chunk: usize,
) -> Result<QualityReport, QualityError> {
    let chunk = chunk.max(1);
    if positions.len() != model.nodes.len() {
        return Err(QualityError::PositionCount {
            expected: model.nodes.len(),
            got: positions.len(),
        });
    }
    if topo.element_nodes.len() != model.elements.len() {
        return Err(QualityError::TopologyMismatch {
            elements: model.elements.len(),
            topology: topo.element_nodes.len(),
        });
    }

    // Part ids in order, each with its material and wave speeds, resolved once. Elements come in
    // runs of one part, so the runs' ids are few to sort.
    let mut part_ids: Vec<u64> = model.parts.iter().map(|p| p.id).collect();
    let mut run: Option<u64> = None;
    for e in &model.elements {
        if run != Some(e.part) {
            part_ids.push(e.part);
            run = Some(e.part);
        }
    }
    part_ids.sort_unstable();
    part_ids.dedup();
    let part_slot: HashMap<u64, usize> = part_ids
        .iter()
        .enumerate()
        .map(|(i, &id)| (id, i))
        .collect();
    // Parts and materials by id, the first of each id as `FeModel::part` and `material` find it
    // (a body model has thousands of each: one search per part would be quadratic).
    let mut part_of: HashMap<u64, &Part> = HashMap::with_capacity(model.parts.len());
    for p in &model.parts {
        part_of.entry(p.id).or_insert(p);
    }
    let mut material_of: HashMap<u64, &Material> = HashMap::with_capacity(model.materials.len());
    for m in &model.materials {
        material_of.entry(m.id).or_insert(m);
    }
    let materials: Vec<PartMaterial> = part_ids
        .iter()
        .map(|id| {
            PartMaterial::resolve_from(part_of.get(id).copied(), |m| material_of.get(&m).copied())
        })
        .collect();
    // Each part's wave speed by element kind (NaN for rigid parts, so that their time step is NaN).
    let wave_speeds: Vec<[f64; ElementKind::ALL.len()]> = materials
        .iter()
        .map(|m| ElementKind::ALL.map(|k| m.props().map_or(f64::NAN, |p| p.wave_speed(k))))
        .collect();

    // Chunks of elements, in parallel natively: each chunk's records and per-part accumulation;
    // the parts' accumulations are the chunks' merged and the overall summary is the parts'
    // merged. Merging does not depend on the order (extremes take the lowest id on ties, id lists
    // are sorted when finished), so the report is the same however the elements are split.
    let ctx = Chunk {
        positions,
        part_slot: &part_slot,
        wave_speeds: &wave_speeds,
        thresholds: &options.thresholds,
    };
    let n = model.elements.len();
    let mut elements: Vec<ElementRecord> = Vec::with_capacity(n);
    // Natively each chunk writes its records in place (the placeholders are written in parallel
    // too); in wasm the chunks run in turn and append theirs.
    #[cfg(not(target_arch = "wasm32"))]
    let done: Vec<ChunkResult> = {
        use rayon::prelude::*;
        let placeholder = ElementRecord {
            id: 0,
            part: 0,
            kind: ElementKind::Hex8,
            quality: ElementQuality::NAN,
            time_step: f64::NAN,
        };
        elements.par_extend(rayon::iter::repeat_n(placeholder, n));
        elements
            .par_chunks_mut(chunk)
            .zip(model.elements.par_chunks(chunk))
            .zip(topo.element_nodes.par_chunks(chunk))
            .map(|((out, e), idx)| ctx.run(e, idx, &mut out.iter_mut()))
            .collect()
    };
    #[cfg(target_arch = "wasm32")]
    let done: Vec<ChunkResult> = model
        .elements
        .chunks(chunk)
        .zip(topo.element_nodes.chunks(chunk))
        .map(|(e, idx)| ctx.run(e, idx, &mut elements))
        .collect();
    let mut per_part: Vec<Accumulator> = part_ids.iter().map(|_| Accumulator::default()).collect();
    // The first bad element in model order is the one reported.
    for accs in done {
        for (slot, c) in &accs? {
            if let Some(acc) = per_part.get_mut(*slot) {
                acc.merge(c);
            }
        }
    }

    let mut overall = Accumulator::default();
    for acc in &per_part {
        overall.merge(acc);
    }
    let mut overall = overall.finish();
    if options.histogram_bins > 0 {
        histograms(
            &elements,
            &mut overall.metrics,
            options.histogram_bins,
            chunk,
        );
    }

    let mut parts = Vec::new();
    let mut parts_with_default_material = Vec::new();
    let mut rigid_parts = Vec::new();
    for ((&id, material), acc) in part_ids.iter().zip(materials).zip(per_part) {
        let part = part_of.get(&id).copied();
        let material = match material {
            PartMaterial::Own(props) => MaterialSource::Own {
                material: part.map_or(0, |p| p.material),
                props,
            },
            PartMaterial::Rigid { material } => {
                if acc.elements > 0 {
                    rigid_parts.push(id);
                }
                MaterialSource::Rigid { material }
            }
            PartMaterial::Typical {
                kind,
                props,
                reason,
            } => {
                if acc.elements > 0 {
                    parts_with_default_material.push(id);
                }
                MaterialSource::Typical {
                    kind,
                    props,
                    reason,
                }
            }
        };
        parts.push(PartSummary {
            part: id,
            title: part.map(|p| p.title.clone()).unwrap_or_default(),
            kind: part.map(|p| p.kind).unwrap_or_default(),
            material,
            summary: acc.finish(),
        });
    }

    let solver_time_step = overall
        .stats(Metric::TimeStep)
        .and_then(|s| s.min)
        .map(|m| Extreme {
            value: options.tssfac * m.value,
            element: m.element,
        });
    Ok(QualityReport {
        conventions: CONVENTIONS,
        options: *options,
        overall,
        parts,
        parts_with_default_material,
        rigid_parts,
        solver_time_step,
        elements,
    })
}

/// Elements per parallel chunk (a multiple of [`LANES`]).
const CHUNK: usize = 64 * LANES;

/// A chunk's accumulations, each with its part slot: only the parts the chunk holds (elements
/// come in runs of one part, so they are few; a model with thousands of parts would otherwise
/// hold an accumulator per part and chunk).
type ChunkResult = Result<Vec<(usize, Accumulator)>, QualityError>;

/// Where a chunk's records go.
trait Sink {
    fn put(&mut self, record: ElementRecord);
}

/// The chunk's slots of the records, in order.
impl Sink for std::slice::IterMut<'_, ElementRecord> {
    #[inline(always)]
    fn put(&mut self, record: ElementRecord) {
        if let Some(slot) = self.next() {
            *slot = record;
        }
    }
}

/// Appended.
impl Sink for Vec<ElementRecord> {
    #[inline(always)]
    fn put(&mut self, record: ElementRecord) {
        self.push(record);
    }
}

/// What every chunk of [`evaluate`] reads.
struct Chunk<'a> {
    positions: &'a [[f64; 3]],
    part_slot: &'a HashMap<u64, usize>,
    /// Per part slot, the wave speed by element kind.
    wave_speeds: &'a [[f64; ElementKind::ALL.len()]],
    thresholds: &'a Thresholds,
}

impl Chunk<'_> {
    /// The records of `elements` (with their node indices `nodes`) into `out`, and their
    /// accumulation by part slot.
    fn run(&self, elements: &[Element], nodes: &[[u32; 8]], out: &mut impl Sink) -> ChunkResult {
        let mut accs: Vec<(usize, Accumulator)> = Vec::new();
        // Where each part slot's accumulation is in `accs`.
        let mut at: HashMap<usize, usize> = HashMap::new();
        let mut last: Option<(u64, usize, usize)> = None;
        let mut push = |e: &Element, quality: ElementQuality| {
            let (slot, k) = match last {
                Some((id, slot, k)) if id == e.part => (slot, k),
                _ => {
                    let slot = self.part_slot.get(&e.part).copied().unwrap_or_default();
                    let k = *at.entry(slot).or_insert_with(|| {
                        accs.push((slot, Accumulator::default()));
                        accs.len() - 1
                    });
                    last = Some((e.part, slot, k));
                    (slot, k)
                }
            };
            // MaterialProps::time_step with the part's wave speed looked up.
            let wave_speed = self
                .wave_speeds
                .get(slot)
                .map_or(f64::NAN, |w| w[e.kind as usize]);
            let record = ElementRecord {
                id: e.id,
                part: e.part,
                kind: e.kind,
                quality,
                time_step: quality.characteristic_length / wave_speed,
            };
            if let Some((_, acc)) = accs.get_mut(k) {
                acc.add(&record, self.thresholds);
            }
            out.put(record);
        };
        // Runs of hexahedra go through the batched metrics, [`LANES`] at a time; other kinds one
        // by one.
        let positions = self.positions;
        let mut lanes = HexLanes::new();
        let mut batch = [ElementQuality::NAN; LANES];
        let mut corners = [[0.0; 3]; 8];
        let mut rest = elements.iter().zip(nodes).peekable();
        while let Some((e, idx)) = rest.next() {
            if e.kind == ElementKind::Hex8 {
                let mut run = [e; LANES];
                let mut n = 0;
                let mut next = Some((e, idx));
                while let Some((e, idx)) = next {
                    for (c, &i) in corners.iter_mut().zip(idx) {
                        match positions.get(i as usize) {
                            Some(&p) => *c = p,
                            None => return Err(QualityError::NodeIndex { element: e.id }),
                        }
                    }
                    lanes.set(n, &corners);
                    run[n] = e;
                    n += 1;
                    next = if n < LANES {
                        rest.next_if(|(e, _)| e.kind == ElementKind::Hex8)
                    } else {
                        None
                    };
                }
                lanes.qualities(&mut batch[..n]);
                for (e, &quality) in run.iter().zip(&batch).take(n) {
                    push(e, quality);
                }
                continue;
            }
            let n = e.kind.node_count();
            let mut complete = true;
            for (c, &i) in corners.iter_mut().zip(&idx[..n]) {
                match positions.get(i as usize) {
                    Some(&p) => *c = p,
                    None => complete = false,
                }
            }
            if !complete {
                return Err(QualityError::NodeIndex { element: e.id });
            }
            push(e, element_quality(e.kind, &corners[..n])?);
        }
        Ok(accs)
    }
}

#[derive(Default)]
struct Accumulator {
    elements: usize,
    /// Elements by kind, in [`ElementKind::ALL`] order.
    by_kind: [usize; ElementKind::ALL.len()],
    stats: [Stat; Metric::ALL.len()],
    beyond: ThresholdCounts,
    inverted: Vec<u64>,
    degenerate: Vec<u64>,
}

/// Running extremes of one metric; meaningful once `count > 0`.
#[derive(Clone, Copy)]
struct Stat {
    count: usize,
    min: Extreme,
    max: Extreme,
}

impl Default for Stat {
    fn default() -> Self {
        Stat {
            count: 0,
            min: Extreme {
                value: f64::INFINITY,
                element: u64::MAX,
            },
            max: Extreme {
                value: f64::NEG_INFINITY,
                element: u64::MAX,
            },
        }
    }
}

impl Stat {
    /// Take in a value of element `id`: lower (higher) values win, and the lower id on ties.
    #[inline]
    fn add(&mut self, value: f64, id: u64) {
        self.count += 1;
        let (min, max) = (&mut self.min, &mut self.max);
        // Most values are neither: one comparison each then.
        if value <= min.value && (value < min.value || id < min.element) {
            *min = Extreme { value, element: id };
        }
        if value >= max.value && (value > max.value || id < max.element) {
            *max = Extreme { value, element: id };
        }
    }

    /// Take in another set's statistics: the same as adding its values one by one.
    fn merge(&mut self, other: &Stat) {
        if other.count > 0 {
            let count = self.count + other.count;
            self.add(other.min.value, other.min.element);
            self.add(other.max.value, other.max.element);
            self.count = count;
        }
    }
}

impl Accumulator {
    #[inline]
    fn add(&mut self, r: &ElementRecord, t: &Thresholds) {
        self.elements += 1;
        self.by_kind[r.kind as usize] += 1;
        if r.quality.degenerate {
            self.degenerate.push(r.id);
            return;
        }
        for (stat, v) in self.stats.iter_mut().zip(r.values()) {
            if v.is_finite() {
                stat.add(v, r.id);
            }
        }
        let q = &r.quality;
        let b = &mut self.beyond;
        b.jacobian_ratio_below += usize::from(q.jacobian_ratio < t.jacobian_ratio_min);
        b.warpage_deg_above += usize::from(q.warpage_deg > t.warpage_deg_max);
        b.aspect_ratio_above += usize::from(q.aspect_ratio > t.aspect_ratio_max);
        b.skew_deg_above += usize::from(q.skew_deg > t.skew_deg_max);
        b.time_step_below += usize::from(t.time_step_min.is_some_and(|m| r.time_step < m));
        if q.is_inverted() {
            self.inverted.push(r.id);
        }
    }

    /// Take in another set of elements' accumulation (the order does not matter: ids are sorted
    /// when finished).
    fn merge(&mut self, other: &Accumulator) {
        self.elements += other.elements;
        for (n, m) in self.by_kind.iter_mut().zip(other.by_kind) {
            *n += m;
        }
        for (s, o) in self.stats.iter_mut().zip(&other.stats) {
            s.merge(o);
        }
        let (b, o) = (&mut self.beyond, &other.beyond);
        b.jacobian_ratio_below += o.jacobian_ratio_below;
        b.warpage_deg_above += o.warpage_deg_above;
        b.aspect_ratio_above += o.aspect_ratio_above;
        b.skew_deg_above += o.skew_deg_above;
        b.time_step_below += o.time_step_below;
        self.inverted.extend_from_slice(&other.inverted);
        self.degenerate.extend_from_slice(&other.degenerate);
    }

    fn finish(mut self) -> Summary {
        self.inverted.sort_unstable();
        self.degenerate.sort_unstable();
        Summary {
            elements: self.elements,
            by_kind: ElementKind::ALL
                .into_iter()
                .zip(self.by_kind)
                .filter(|&(_, n)| n > 0)
                .collect(),
            metrics: Metric::ALL
                .iter()
                .zip(self.stats)
                .map(|(&metric, s)| MetricStats {
                    metric,
                    count: s.count,
                    min: (s.count > 0).then_some(s.min),
                    max: (s.count > 0).then_some(s.max),
                    histogram: None,
                })
                .collect(),
            beyond_thresholds: self.beyond,
            inverted: self.inverted,
            degenerate: self.degenerate,
        }
    }
}

/// Fill every metric's histogram in one pass over the elements.
fn histograms(elements: &[ElementRecord], metrics: &mut [MetricStats], bins: usize, chunk: usize) {
    const M: usize = Metric::ALL.len();
    // Per metric with values: the low end and bins per unit (0 for a constant metric: every value
    // in bin 0); `scale` stays NaN for a metric without values.
    let mut lo = [0.0; M];
    let mut scale = [f64::NAN; M];
    for ((s, lo), scale) in metrics.iter().zip(&mut lo).zip(&mut scale) {
        if let (Some(min), Some(max)) = (s.min, s.max) {
            *lo = min.value;
            *scale = if max.value > min.value {
                bins as f64 / (max.value - min.value)
            } else {
                0.0
            };
        }
    }
    let top = (bins - 1) as f64;
    // Counts by metric, then bin.
    let count = |records: &[ElementRecord]| {
        let mut counts = vec![0usize; M * bins];
        for r in records.iter().filter(|r| !r.quality.degenerate) {
            let values = r.values();
            for m in 0..M {
                let v = values[m];
                // A metric's values are at least its minimum; NaN (0 x inf) goes to bin 0 and
                // beyond the top to the last bin.
                if v.is_finite() && !scale[m].is_nan() {
                    let bin = ((v - lo[m]) * scale[m]).max(0.0).min(top) as u32 as usize;
                    if let Some(slot) = counts.get_mut(m * bins + bin) {
                        *slot += 1;
                    }
                }
            }
        }
        counts
    };
    let add = |mut a: Vec<usize>, b: Vec<usize>| {
        for (x, y) in a.iter_mut().zip(b) {
            *x += y;
        }
        a
    };
    let zero = || vec![0usize; M * bins];
    #[cfg(not(target_arch = "wasm32"))]
    let counts = {
        use rayon::prelude::*;
        elements.par_chunks(chunk).map(count).reduce(zero, add)
    };
    #[cfg(target_arch = "wasm32")]
    let counts = elements.chunks(chunk).map(count).fold(zero(), add);
    for ((s, counts), &lo) in metrics.iter_mut().zip(counts.chunks_exact(bins)).zip(&lo) {
        s.histogram = match (s.min, s.max) {
            (Some(_), Some(max)) => Some(Histogram {
                lo,
                hi: max.value,
                counts: counts.to_vec(),
            }),
            _ => None,
        };
    }
}

impl QualityReport {
    /// One row per element: `element_id, part_id, kind`, one column per [`Metric`], then
    /// `inverted, degenerate`; metrics without a value are empty.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("element_id,part_id,kind");
        for m in Metric::ALL {
            out.push(',');
            out.push_str(m.name());
        }
        out.push_str(",inverted,degenerate\n");
        for r in &self.elements {
            let _ = write!(out, "{},{},{}", r.id, r.part, r.kind.name());
            for m in Metric::ALL {
                let v = r.value(m);
                if v.is_finite() {
                    let _ = write!(out, ",{v}");
                } else {
                    out.push(',');
                }
            }
            let _ = writeln!(out, ",{},{}", r.quality.is_inverted(), r.quality.degenerate);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_counts_and_wave_speeds_index_by_kind_order() {
        // `kind as usize` indexes arrays laid out in `ElementKind::ALL` order.
        for (i, kind) in ElementKind::ALL.into_iter().enumerate() {
            assert_eq!(kind as usize, i, "{kind:?}");
        }
    }

    #[test]
    fn merged_stats_match_one_pass() {
        // Lowest value wins, the lowest id on ties, whichever part an element is in.
        let record = |id: u64, measure: f64| {
            let mut quality =
                element_quality(ElementKind::Beam2, &[[0.0; 3], [1.0, 0.0, 0.0]]).expect("corners");
            quality.measure = measure;
            ElementRecord {
                id,
                part: 1,
                kind: ElementKind::Beam2,
                quality,
                time_step: 1.0,
            }
        };
        let records = [
            record(7, 2.0),
            record(3, 1.0),
            record(9, 1.0),
            record(2, 5.0),
            record(5, 5.0),
        ];
        let t = Thresholds::default();
        let mut one = Accumulator::default();
        let (mut a, mut b) = (Accumulator::default(), Accumulator::default());
        for (i, r) in records.iter().enumerate() {
            one.add(r, &t);
            if i % 2 == 0 {
                a.add(r, &t)
            } else {
                b.add(r, &t)
            }
        }
        let mut merged = Accumulator::default();
        merged.merge(&b);
        merged.merge(&a);
        assert_eq!(merged.finish(), one.finish());
    }

    /// A model of `n` hexahedra in runs of three parts, with a quad and a beam between them, every
    /// tenth hex inverted, every seventeenth flattened, and many identical elements (ties).
    fn mixed_model(n: usize) -> FeModel {
        use crate::model::{Node, Part};
        let cube = crate::model::UNIT_HEX;
        let mut nodes = Vec::new();
        let mut elements = Vec::new();
        for i in 0..n {
            let base = nodes.len() as u64 + 1;
            let mut p = cube;
            // Four shapes repeat, so equal values occur in every chunk.
            p[6][0] += 0.1 * (i % 4) as f64;
            if i % 10 == 3 {
                // Top and bottom swapped: inside out.
                for k in 0..4 {
                    p.swap(k, k + 4);
                }
            }
            if i % 17 == 5 {
                for c in p.iter_mut().skip(4) {
                    c[2] = 0.0;
                }
            }
            for (k, c) in p.iter().enumerate() {
                nodes.push(Node {
                    id: base + k as u64,
                    pos: [c[0] + 2.0 * i as f64, c[1], c[2]],
                });
            }
            // Ids not in element order, so that ties are broken by id, not by position.
            let id = 1 + ((i * 7919) % n) as u64 * 3;
            elements.push(Element {
                id,
                part: [1, 2, 3][(i / 37) % 3],
                kind: ElementKind::Hex8,
                nodes: std::array::from_fn(|k| base + k as u64),
            });
            if i % 101 == 50 {
                elements.push(Element {
                    id: id + 1,
                    part: 2,
                    kind: ElementKind::Quad4,
                    nodes: [base, base + 1, base + 2, base + 3, 0, 0, 0, 0],
                });
                elements.push(Element {
                    id: id + 2,
                    part: 4,
                    kind: ElementKind::Beam2,
                    nodes: [base, base + 6, 0, 0, 0, 0, 0, 0],
                });
            }
        }
        let parts = (1..=4)
            .map(|id| Part {
                id,
                title: format!("part {id}"),
                material: 1,
                ..Part::default()
            })
            .collect();
        let materials = vec![crate::model::Material {
            id: 1,
            keyword: "*MAT_ELASTIC".into(),
            title: None,
            density: Some(1.0e-6),
            youngs_modulus: Some(1.0),
            poisson_ratio: Some(0.3),
            text: String::new(),
        }];
        FeModel {
            nodes,
            elements,
            parts,
            materials,
            ..FeModel::default()
        }
    }

    #[test]
    fn the_report_does_not_depend_on_the_chunks() {
        let model = mixed_model(1000);
        let topo = Topology::new(&model).expect("topology");
        let positions = model.positions();
        let options = QualityOptions::default();
        let whole =
            evaluate_in_chunks(&model, &topo, &positions, &options, usize::MAX).expect("one chunk");
        for chunk in [1, 7, 64, 100, 333] {
            let split =
                evaluate_in_chunks(&model, &topo, &positions, &options, chunk).expect("chunks");
            // Debug text: NaN fields compare equal there.
            assert_eq!(format!("{split:?}"), format!("{whole:?}"), "chunk {chunk}");
        }
        let report = evaluate(&model, &topo, &positions, &options).expect("report");
        assert_eq!(format!("{report:?}"), format!("{whole:?}"));
        // Against the elements one by one: extremes with the lowest id on ties, sorted lists.
        let one_by_one: Vec<(u64, ElementQuality)> = model
            .elements
            .iter()
            .map(|e| {
                let p: Vec<[f64; 3]> = e
                    .node_ids()
                    .iter()
                    .map(|id| positions[(*id - 1) as usize])
                    .collect();
                (e.id, element_quality(e.kind, &p).expect("corners"))
            })
            .collect();
        let min = one_by_one
            .iter()
            .filter(|(_, q)| !q.degenerate && q.scaled_jacobian.is_finite())
            .map(|&(id, q)| (q.scaled_jacobian, id))
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
            .expect("a minimum");
        let stats = whole.overall.stats(Metric::ScaledJacobian).expect("stats");
        assert_eq!(stats.min.map(|m| (m.value, m.element)), Some(min));
        let mut inverted: Vec<u64> = one_by_one
            .iter()
            .filter(|(_, q)| !q.degenerate && q.is_inverted())
            .map(|&(id, _)| id)
            .collect();
        inverted.sort_unstable();
        assert!(
            inverted.len() > 50,
            "{} inverted, {} degenerate",
            inverted.len(),
            whole.overall.degenerate.len()
        );
        assert_eq!(whole.overall.inverted, inverted);
        assert_eq!(whole.elements.len(), model.elements.len());
        for (r, (id, q)) in whole.elements.iter().zip(&one_by_one) {
            assert_eq!(r.id, *id);
            assert_eq!(format!("{:?}", r.quality), format!("{q:?}"));
        }
        let counts = |m: Metric| {
            whole
                .overall
                .stats(m)
                .and_then(|s| s.histogram.as_ref())
                .map(|h| h.counts.iter().sum::<usize>())
        };
        assert_eq!(counts(Metric::ScaledJacobian), Some(stats.count));
    }

    #[test]
    fn values_follow_metric_order() {
        let quality = element_quality(
            ElementKind::Quad4,
            &[
                [0.0, 0.0, 0.0],
                [2.0, 0.0, 0.0],
                [2.0, 1.0, 0.3],
                [0.0, 1.0, 0.0],
            ],
        )
        .expect("corners");
        let r = ElementRecord {
            id: 1,
            part: 1,
            kind: ElementKind::Quad4,
            quality,
            time_step: 0.5,
        };
        for (m, v) in Metric::ALL.into_iter().zip(r.values()) {
            assert!(
                v == r.value(m) || (v.is_nan() && r.value(m).is_nan()),
                "{m:?}"
            );
        }
    }

    #[test]
    fn constant_metric_histogram_uses_the_first_bin() {
        let quality =
            element_quality(ElementKind::Beam2, &[[0.0; 3], [1.0, 0.0, 0.0]]).expect("corners");
        let records: Vec<ElementRecord> = (1..=3)
            .map(|id| ElementRecord {
                id,
                part: 1,
                kind: ElementKind::Beam2,
                quality,
                time_step: 1.0,
            })
            .collect();
        let mut acc = Accumulator::default();
        for r in &records {
            acc.add(r, &Thresholds::default());
        }
        let mut summary = acc.finish();
        histograms(&records, &mut summary.metrics, 4, 2);
        let measure = summary.stats(Metric::Measure).expect("stats");
        assert_eq!(
            measure.min.map(|e| e.element),
            Some(1),
            "lowest id wins ties"
        );
        let h = measure.histogram.as_ref().expect("histogram");
        assert_eq!(h.counts, vec![3, 0, 0, 0]);
        assert!(summary
            .stats(Metric::ScaledJacobian)
            .is_some_and(|s| s.histogram.is_none()));
    }
}
