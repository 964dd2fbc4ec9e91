//! What the page works on: one model with its binding, the positioner, the posture and the posed
//! positions, live quality, exports and teaching geometry. Plain Rust on every target (tested
//! natively); `handle.rs` wraps it for JavaScript. Errors are messages for the page: they name the
//! file, line and field, or the motion.

use std::collections::{BTreeMap, BTreeSet};
use std::ops::Range;

use nalgebra::{Isometry3, Point3, Rotation3, Unit, Vector3};
use serde_json::{json, Value};

use crate::anatomy::Binding;
use crate::io::fegltf::{self, part_surfaces, Attachments};
use crate::io::keyword::{self, Deck, ReadOptions};
use crate::kinematics::{
    Catalog, Drive, MirrorRule, Pose, Posture, PostureError, RangeWarning, Skeleton, PRESET_FILES,
};
use crate::model::{FeModel, PartKind, Topology};
use crate::quality::{evaluate, Metric, QualityOptions, QualityReport, Thresholds};
use crate::smoothing::{
    affines, all_runs, bone_segments, home_segments, rigid_table, union_runs, Affine, Blend,
    BlendTable, Positioner, PrepareOptions, Refine, SegmentRows,
};

/// One part's outer surface, as the renderer draws it (triangles index the model's nodes).
#[derive(Clone, Debug, PartialEq)]
pub struct SurfacePart {
    pub index: usize,
    pub id: u64,
    pub name: String,
    pub kind: PartKind,
    pub triangles: Vec<[u32; 3]>,
}

/// Overlay geometry for the motion being taught: line-list vertices (position, rgba) and labels.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Teaching {
    pub lines: Vec<([f32; 3], [f32; 4])>,
    pub labels: Vec<(String, [f32; 3])>,
}

/// Where the model came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Source {
    Glb,
    Deck,
}

/// A model being posed in the page.
pub struct Session {
    catalog: Catalog,
    model: FeModel,
    deck: Option<Deck>,
    binding_json: Value,
    binding: Binding,
    source: Source,
    name: String,
    skeleton: Skeleton,
    /// Reference landmark positions and the segment each moves with.
    landmarks: BTreeMap<String, [f64; 3]>,
    landmark_segment: BTreeMap<String, String>,
    reference_angles: BTreeMap<String, f64>,
    positioner: Option<Positioner>,
    /// Every node rigid with its home segment: how the model poses until it is prepared.
    rigid: BlendTable,
    posture: Posture,
    blend: Blend,
    positions: Vec<[f64; 3]>,
    /// The segment transforms `positions` are the blend table's pose for (the prepared table's
    /// kriging, or the rigid table before), so that the next pose computes again only the nodes
    /// on segments that moved; `None` when the positions are anything else.
    posed_with: Option<Vec<Affine>>,
    /// The nodes on each segment of the table that poses (the prepared table once there is one,
    /// the rigid table before), made when the table is.
    rows: SegmentRows,
    /// The nodes whose positions changed since [`Session::take_changed`] last gave them:
    /// ascending runs of node indices.
    changed: Vec<Range<usize>>,
    pose: Pose,
    parts: Vec<SurfacePart>,
    topology: Topology,
    /// The quality report of the current positions, made on demand.
    report: Option<QualityReport>,
    warnings: Vec<String>,
}

/// Runs of changed nodes at most this far apart are uploaded as one, with the nodes between: fewer,
/// larger writes (a slider move at the knee changes about a tenth of the body in some 150 runs,
/// joined into a few).
const UPLOAD_GAP: usize = 256;

fn posture_error(e: PostureError) -> String {
    e.to_string()
}

/// A model as read: the deck it came from (if any), its binding JSON, warnings.
type ReadModel = (
    FeModel,
    Option<Deck>,
    Value,
    Source,
    Vec<String>,
    Option<Vec<u8>>,
);

/// The FE-glTF blob holding a cached blend table (`repose prepare` writes it).
pub const PREPARED_BLOB: &str = "prepared";

/// Files by name, as a deck is exported.
pub type Files = Vec<(String, Vec<u8>)>;

/// Parse the model and its binding: a glb (`files` holds it under `main`) or a deck (`main` and its
/// includes, looked up by name, by path or by file name).
fn read_model(
    kind: &str,
    files: &BTreeMap<String, Vec<u8>>,
    main: &str,
    binding: Option<&str>,
) -> Result<ReadModel, String> {
    let bytes = files
        .get(main)
        .ok_or_else(|| format!("{main}: no such file was given"))?;
    let own_binding = |b: Option<Value>, what: &str| -> Result<Value, String> {
        match binding {
            Some(text) => {
                serde_json::from_str(text).map_err(|e| format!("binding file: not valid JSON: {e}"))
            }
            None => b.ok_or_else(|| {
                format!("{main}: {what}; open a binding file with it (format: docs/binding.md)")
            }),
        }
    };
    match kind {
        "glb" => {
            let (model, attachments, mut blobs) =
                fegltf::read_glb_full(bytes).map_err(|e| format!("{main}: {e}"))?;
            let b = own_binding(attachments.get("binding").cloned(), "it carries no binding")?;
            let cached = blobs.remove(PREPARED_BLOB);
            Ok((model, None, b, Source::Glb, Vec::new(), cached))
        }
        "deck" => {
            let base = |p: &str| p.rsplit(['/', '\\']).next().unwrap_or(p).to_string();
            let mut loader = |p: &str| -> Option<Vec<u8>> {
                files
                    .get(p)
                    .or_else(|| files.get(&base(p)))
                    .or_else(|| {
                        files
                            .iter()
                            .find(|(k, _)| base(k) == base(p))
                            .map(|(_, v)| v)
                    })
                    .cloned()
            };
            let deck = keyword::read_deck(
                main,
                bytes.clone(),
                &mut loader,
                &ReadOptions {
                    follow_includes: true,
                },
            )
            .map_err(|e| e.to_string())?;
            let warnings = deck
                .warnings
                .iter()
                .map(|w| format!("{}:{}: {}", w.file, w.line, w.message))
                .collect();
            let b = own_binding(None, "a deck needs a binding")?;
            Ok((
                deck.model.clone(),
                Some(deck),
                b,
                Source::Deck,
                warnings,
                None,
            ))
        }
        other => Err(format!(
            "{main}: unknown model kind '{other}' (expected glb or deck)"
        )),
    }
}

/// Refine a posture for export (what the page's worker runs on request): the posture reached in
/// steps of at most `max_step_deg` with the tissue re-kriged at each, then untangled, exactly as
/// `repose pose --stepped DEG --untangle [--rotation-aware]`. `prepared` is the blend table the page
/// holds (prepared again here when absent or refused). Returns the positions (x, y, z per node)
/// and a JSON summary `{steps, pushed_out, relaxed, moved, below_before, below_after, inverted_before,
/// inverted_after}`.
#[allow(clippy::too_many_arguments)]
pub fn refine_model(
    kind: &str,
    files: BTreeMap<String, Vec<u8>>,
    main: &str,
    binding: Option<&str>,
    prepared: Option<&[u8]>,
    posture_json: &str,
    rotation_aware: bool,
    max_step_deg: f64,
) -> Result<(Vec<f64>, String), String> {
    if !(max_step_deg.is_finite() && max_step_deg > 0.0) {
        return Err(format!(
            "refine: the step must be a positive number of degrees, not {max_step_deg}"
        ));
    }
    let (model, _, b, _, _, _) = read_model(kind, &files, main, binding)?;
    let binding = Binding::from_value(&b).map_err(|e| format!("binding: {e}"))?;
    let catalog = Catalog::builtin().map_err(|e| e.to_string())?;
    let (posture, _) =
        Posture::from_json(posture_json.as_bytes(), &catalog).map_err(posture_error)?;
    let options = PrepareOptions::default();
    let cached = prepared
        .and_then(|bytes| Positioner::from_cache(&catalog, &model, &binding, &options, bytes).ok());
    let p = match cached {
        Some(p) => p,
        None => Positioner::prepare(&catalog, &model, &binding, &options)
            .map_err(|e| format!("{main}: preparing the soft-tissue smoothing: {e}"))?,
    };
    let blend = if rotation_aware {
        Blend::RotationAware
    } else {
        Blend::Kriging
    };
    let refined = p
        .pose_refined(
            &model,
            &posture,
            blend,
            &options,
            &Refine::stepped(max_step_deg),
        )
        .map_err(|e| e.to_string())?;
    let (x, q) = (refined.positions, refined.refine);
    let r = &q.untangle;
    let summary = json!({
        "steps": refined.steps,
        "tries": refined.tries,
        "rotation_aware": refined.blend == Blend::RotationAware,
        "pushed_out": q.pushed_out,
        "relaxed": q.relaxed,
        "moved": r.moved,
        "below_before": r.below_before,
        "below_after": r.below_after,
        "inverted_before": r.inverted_before,
        "inverted_after": r.inverted_after,
    });
    Ok((x.into_iter().flatten().collect(), summary.to_string()))
}

/// Prepare the blend table of a model (what the page's worker runs): the bytes
/// [`Session::adopt_prepared`] takes.
pub fn prepare_model(
    kind: &str,
    files: BTreeMap<String, Vec<u8>>,
    main: &str,
    binding: Option<&str>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Vec<u8>, String> {
    let (model, _, b, _, _, _) = read_model(kind, &files, main, binding)?;
    let binding = Binding::from_value(&b).map_err(|e| format!("binding: {e}"))?;
    let catalog = Catalog::builtin().map_err(|e| e.to_string())?;
    let p = Positioner::prepare_with_progress(
        &catalog,
        &model,
        &binding,
        &PrepareOptions::default(),
        progress,
    )
    .map_err(|e| format!("{main}: preparing the soft-tissue smoothing: {e}"))?;
    Ok(p.cache_bytes())
}

impl Session {
    /// Read a model (`kind` "glb" or "deck") and make it ready to pose rigidly; the soft-tissue
    /// smoothing follows once a prepared table is adopted (or found cached in the glb).
    pub fn load(
        kind: &str,
        files: BTreeMap<String, Vec<u8>>,
        main: &str,
        binding: Option<&str>,
    ) -> Result<Session, String> {
        let (model, deck, binding_json, source, mut warnings, cached) =
            read_model(kind, &files, main, binding)?;
        let binding = Binding::from_value(&binding_json).map_err(|e| format!("binding: {e}"))?;
        let catalog = Catalog::builtin().map_err(|e| e.to_string())?;
        let skeleton = Skeleton::on_model(&catalog, &model, &binding)
            .map_err(|e| format!("{main}: evaluating the joints: {e}"))?;
        let nodes = binding
            .segment_nodes(&model)
            .map_err(|e| format!("binding: {e}"))?;
        let landmarks = binding
            .landmarks_on(&model)
            .map_err(|e| format!("binding: {e}"))?;
        let landmark_segment = binding.landmark_segments(&model, &nodes);
        let bound: BTreeSet<String> = binding.segments.keys().cloned().collect();
        let reference_angles = match Skeleton::anatomical_angles_deg(&catalog, &landmarks, &bound) {
            Ok(a) => a,
            Err(e) => {
                warnings.push(format!("reference posture not read back: {e}"));
                BTreeMap::new()
            }
        };
        let topology = Topology::new(&model).map_err(|e| format!("{main}: {e}"))?;
        let surfaces = part_surfaces(&model);
        let parts = surfaces
            .into_iter()
            .enumerate()
            .map(|(index, s)| {
                let part = model.parts.iter().find(|p| p.id == s.part);
                SurfacePart {
                    index,
                    id: s.part,
                    name: part.map_or_else(|| format!("part {}", s.part), |p| p.title.clone()),
                    kind: part.map_or(PartKind::Other, |p| p.kind),
                    triangles: s.triangles,
                }
            })
            .collect();
        for part in &nodes.unbound_bone_parts {
            warnings.push(format!(
                "bone part {part} is in no segment of the binding; it stays in place"
            ));
        }
        let reference = model.positions();
        let pose = skeleton.forward_rad(&[]);
        let bone = bone_segments(&model, &nodes, &skeleton).0;
        let rigid = rigid_table(
            &reference,
            &home_segments(&reference, &bone),
            skeleton.segments.len(),
        );
        let rows = SegmentRows::new(&rigid);
        let mut s = Session {
            catalog,
            name: main.rsplit(['/', '\\']).next().unwrap_or(main).to_string(),
            model,
            deck,
            binding_json,
            binding,
            source,
            skeleton,
            landmarks,
            landmark_segment,
            reference_angles,
            positioner: None,
            rigid,
            posture: Posture::new(),
            blend: Blend::Kriging,
            changed: all_runs(reference.len()),
            positions: reference,
            posed_with: None,
            rows,
            pose,
            parts,
            topology,
            report: None,
            warnings,
        };
        if let Some(bytes) = cached {
            // A table made for another binding or joint set is not an error: prepare again.
            if let Err(e) = s.adopt_prepared(&bytes) {
                s.warnings
                    .push(format!("the cached blend table is not used: {e}"));
            }
        }
        Ok(s)
    }

    pub fn info_json(&self) -> String {
        let joints: Vec<Value> = self
            .catalog
            .joints
            .iter()
            .map(|j| {
                let motions: Vec<Value> = j
                    .motions
                    .iter()
                    .map(|m| {
                        // The normal range (anatomical) as slider angles, from this model's
                        // reference posture.
                        let reference = self.reference_angles.get(&m.id).copied().unwrap_or(0.0);
                        let posture_range = m.range_deg.map(|r| {
                            let (lo, hi) = r.in_posture(reference);
                            json!({"positive": hi, "negative": -lo})
                        });
                        json!({
                            "id": m.id,
                            "positive": m.positive,
                            "negative": m.negative,
                            "plane": m.plane,
                            "range": m.range_deg.map(|r| json!({"positive": r.positive, "negative": r.negative})),
                            "posture_range": posture_range,
                            "range_source": m.range_source,
                            "teaching": m.teaching,
                            "coupled": m.coupled.as_ref().map(|c| json!({"to": c.to, "ratio": c.ratio})),
                            "distributed": m.distribution.is_some(),
                            "mirror": match m.mirror {
                                MirrorRule::Keep => "keep",
                                MirrorRule::Negate => "negate",
                            },
                        })
                    })
                    .collect();
                let side = j
                    .joint
                    .rsplit_once('_')
                    .map(|(_, s)| s)
                    .filter(|s| *s == "l" || *s == "r");
                json!({"joint": j.joint, "title": j.title, "side": side, "motions": motions})
            })
            .collect();
        let presets: serde_json::Map<String, Value> = PRESET_FILES
            .iter()
            .filter_map(|(file, text)| {
                let (p, _) = Posture::from_json(text.as_bytes(), &self.catalog).ok()?;
                // As slider angles: an anatomical preset from this model's reference posture.
                let (p, _) = self.solve_anatomical(&p).ok()?;
                let name = file.trim_end_matches(".json").to_string();
                Some((
                    name,
                    json!({"description": p.description, "angles": p.angles_deg}),
                ))
            })
            .collect();
        let parts: Vec<Value> = self
            .parts
            .iter()
            .map(|p| {
                json!({"index": p.index, "id": p.id, "name": p.name, "kind": p.kind.name(),
                       "triangles": p.triangles.len()})
            })
            .collect();
        json!({
            "name": self.name,
            "source": match self.source { Source::Glb => "glb", Source::Deck => "deck" },
            "nodes": self.model.nodes.len(),
            "elements": self.model.elements.len(),
            "parts": parts,
            "joints": joints,
            "presets": presets,
            "reference": self.reference_angles,
            "prepared": self.prepared(),
            "warnings": self.warnings,
            "metrics": Metric::ALL.iter().map(|m| m.name()).collect::<Vec<_>>(),
        })
        .to_string()
    }

    pub fn parts(&self) -> &[SurfacePart] {
        &self.parts
    }

    pub fn model(&self) -> &FeModel {
        &self.model
    }

    /// The bounding box of the current positions.
    pub fn bounds(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &self.positions {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        if !lo[0].is_finite() {
            return ([0.0; 3], [0.0; 3]);
        }
        (lo, hi)
    }

    /// Take a prepared table (from [`prepare_model`] or a cache); posing smooths from now on.
    pub fn adopt_prepared(&mut self, bytes: &[u8]) -> Result<(), String> {
        let p = Positioner::from_cache(
            &self.catalog,
            &self.model,
            &self.binding,
            &PrepareOptions::default(),
            bytes,
        )
        .map_err(|e| e.to_string())?;
        self.adopt_positioner(p)
    }

    /// Prepare here (natively, or where no worker is at hand).
    pub fn prepare(&mut self, progress: &mut dyn FnMut(usize, usize)) -> Result<(), String> {
        let p = Positioner::prepare_with_progress(
            &self.catalog,
            &self.model,
            &self.binding,
            &PrepareOptions::default(),
            progress,
        )
        .map_err(|e| format!("{}: preparing the soft-tissue smoothing: {e}", self.name))?;
        self.adopt_positioner(p)
    }

    /// Pose through `p`'s table from now on (its nodes by segment listed here, once).
    fn adopt_positioner(&mut self, p: Positioner) -> Result<(), String> {
        self.rows = SegmentRows::new(&p.prepared.table);
        self.posed_with = None;
        self.positioner = Some(p);
        self.pose()
    }

    pub fn prepared(&self) -> bool {
        self.positioner.is_some()
    }

    /// The prepared table's bytes, if prepared.
    pub fn prepared_bytes(&self) -> Option<Vec<u8>> {
        self.positioner.as_ref().map(Positioner::cache_bytes)
    }

    fn warnings_json(w: &[RangeWarning]) -> Vec<String> {
        w.iter().map(ToString::to_string).collect()
    }

    /// Check one motion and angle: known, settable, finite; warned about when beyond the normal
    /// range from this model's reference posture.
    fn check(&self, motion: &str, deg: f64) -> Result<Vec<RangeWarning>, String> {
        Posture::new()
            .with(motion, deg)
            .validate_on(&self.catalog, &self.reference_angles)
            .map_err(posture_error)
    }

    /// Set one angle (0 removes it); the warnings as JSON `{warnings}`.
    pub fn set_angle(&mut self, motion: &str, deg: f64) -> Result<String, String> {
        let w = self.check(motion, deg)?;
        if deg == 0.0 {
            self.posture.angles_deg.remove(motion);
        } else {
            self.posture.angles_deg.insert(motion.to_string(), deg);
        }
        Ok(json!({"warnings": Self::warnings_json(&w)}).to_string())
    }

    /// An anatomical posture as angles from this model's reference posture
    /// (`Skeleton::solve_anatomical`), with a warning for each angle it cannot meet.
    fn solve_anatomical(&self, posture: &Posture) -> Result<(Posture, Vec<String>), String> {
        let bound: BTreeSet<String> = self.binding.segments.keys().cloned().collect();
        let solved = self
            .skeleton
            .solve_anatomical(
                &self.catalog,
                &self.landmarks,
                &self.landmark_segment,
                &bound,
                posture,
            )
            .map_err(posture_error)?;
        let unmet = solved
            .unmet
            .iter()
            .map(|(id, got)| match got {
                None => format!("{id}: the anatomical angle cannot be read in this posture (the limb lies along its axis) and is not met"),
                Some(a) => format!("{id}: the anatomical angle is met only to {a:.3} deg"),
            })
            .collect();
        Ok((solved.posture, unmet))
    }

    /// Replace the posture with every valid angle of `angles`; the bad ones are reported, after
    /// `errors` and `warnings` found before.
    fn replace(
        &mut self,
        angles: Vec<(String, Result<f64, String>)>,
        mut errors: Vec<String>,
        mut warnings: Vec<String>,
    ) -> String {
        let mut posture = Posture::new();
        for (id, deg) in angles {
            match deg.and_then(|d| self.check(&id, d).map(|w| (d, w))) {
                Ok((d, w)) => {
                    warnings.extend(Self::warnings_json(&w));
                    if d != 0.0 {
                        posture.angles_deg.insert(id, d);
                    }
                }
                Err(e) => errors.push(e),
            }
        }
        self.posture = posture;
        json!({"warnings": warnings, "errors": errors}).to_string()
    }

    /// Replace the posture from posture JSON (a file's text, or `{"angles": {...}}`; with `"from":
    /// "anatomical"` its angles count from the anatomical position and are turned into angles from
    /// this model's reference posture, `Skeleton::solve_anatomical`).
    pub fn set_posture(&mut self, text: &str) -> String {
        let v: Value = match serde_json::from_str(text) {
            Ok(v) => v,
            Err(e) => {
                return json!({"warnings": [], "errors": [format!("posture JSON: {e}")]})
                    .to_string()
            }
        };
        let mut errors = Vec::new();
        if let Some(version) = v.get("version") {
            if version.as_u64() != Some(crate::kinematics::POSTURE_VERSION) {
                errors.push(format!(
                    "posture is version {version}; this reader knows version {}",
                    crate::kinematics::POSTURE_VERSION
                ));
            }
        }
        let Some(angles) = v.get("angles").and_then(Value::as_object) else {
            errors.push("posture: angles: should be an object of motion ids to degrees".into());
            return json!({"warnings": [], "errors": errors}).to_string();
        };
        let anatomical = match v.get("from") {
            None | Some(Value::Null) => false,
            Some(f) if f == "reference" => false,
            Some(f) if f == "anatomical" => true,
            Some(other) => {
                errors.push(format!(
                    "posture: from: should be \"reference\" (the model's reference posture, the default) or \"anatomical\", not {other}"
                ));
                return json!({"warnings": [], "errors": errors}).to_string();
            }
        };
        let mut items: Vec<(String, Result<f64, String>)> = angles
            .iter()
            .map(|(id, value)| {
                let deg = value
                    .as_f64()
                    .ok_or_else(|| format!("motion '{id}': the angle is not a finite number"));
                (id.clone(), deg)
            })
            .collect();
        let mut warnings = Vec::new();
        if anatomical {
            // The settable angles solved for from this model's reference posture, as `repose
            // pose` does; the rest stay for `replace` to report.
            let settable = |id: &str| self.catalog.motion(id).is_some_and(|m| m.coupled.is_none());
            let given = Posture {
                anatomical: true,
                angles_deg: items
                    .iter()
                    .filter(|(id, _)| settable(id))
                    .filter_map(|(id, d)| d.as_ref().ok().map(|&d| (id.clone(), d)))
                    .collect(),
                ..Posture::new()
            };
            match self.solve_anatomical(&given) {
                Ok((solved, unmet)) => {
                    items.retain(|(id, d)| !settable(id) || d.is_err());
                    items.extend(solved.angles_deg.into_iter().map(|(id, d)| (id, Ok(d))));
                    warnings = unmet;
                }
                Err(e) => {
                    errors.push(e);
                    return json!({"warnings": [], "errors": errors}).to_string();
                }
            }
        }
        self.replace(items, errors, warnings)
    }

    /// Replace the posture from a URL fragment (`#pose=id:deg,...`); bad items are reported and
    /// the rest applied.
    pub fn set_fragment(&mut self, fragment: &str) -> String {
        let s = fragment.strip_prefix('#').unwrap_or(fragment);
        let Some(body) = s.strip_prefix("pose=") else {
            let errors = if s.is_empty() {
                vec![]
            } else {
                vec![format!(
                    "URL fragment '{fragment}': it should start with `pose=`"
                )]
            };
            return self.replace(Vec::new(), errors, Vec::new());
        };
        let mut errors = Vec::new();
        let mut seen = BTreeSet::new();
        let mut items = Vec::new();
        for item in body.split(',').filter(|i| !i.is_empty()) {
            let item = percent_decode(item);
            let Some((id, deg)) = item.split_once(':') else {
                errors.push(format!(
                    "URL fragment: '{item}' should be <motion>:<degrees>"
                ));
                continue;
            };
            if !seen.insert(id.to_string()) {
                errors.push(format!(
                    "URL fragment: '{id}' is given twice; the first is used"
                ));
                continue;
            }
            let d = deg
                .parse::<f64>()
                .ok()
                .filter(|d| d.is_finite())
                .ok_or_else(|| format!("motion '{id}': '{deg}' is not a finite number of degrees"));
            items.push((id.to_string(), d));
        }
        self.replace(items, errors, Vec::new())
    }

    pub fn posture(&self) -> &Posture {
        &self.posture
    }

    pub fn posture_json(&self) -> String {
        self.posture.to_json()
    }

    pub fn fragment(&self) -> String {
        self.posture.to_fragment()
    }

    /// The coupled and distributed motions as the posture drives them: `{motion: deg}`.
    pub fn coupled_json(&self) -> String {
        let mut out = serde_json::Map::new();
        for m in &self.skeleton.motions {
            if let Drive::Coupled { driver, ratio } = m.drive {
                let d = self
                    .skeleton
                    .motions
                    .get(driver)
                    .and_then(|dm| self.posture.angles_deg.get(&dm.spec.id))
                    .copied()
                    .unwrap_or(0.0);
                out.insert(m.spec.id.clone(), json!(d * ratio));
            }
        }
        // Distributed motions: the angle at each level.
        for (a, angles) in self
            .skeleton
            .articulations
            .iter()
            .zip(&self.pose.axis_angles_rad)
        {
            for ((mi, _), q) in a.axes.iter().zip(angles) {
                if let Some(m) = self.skeleton.motions.get(*mi) {
                    if m.spec.distribution.is_some() {
                        out.insert(format!("{}@{}", m.spec.id, a.level), json!(q.to_degrees()));
                    }
                }
            }
        }
        Value::Object(out).to_string()
    }

    pub fn set_rotation_aware(&mut self, on: bool) {
        self.blend = if on {
            Blend::RotationAware
        } else {
            Blend::Kriging
        };
    }

    pub fn rotation_aware(&self) -> bool {
        self.blend == Blend::RotationAware
    }

    /// Move the nodes to the posture: through the blend table once prepared, the bones alone before.
    pub fn pose(&mut self) -> Result<(), String> {
        self.pose = self
            .skeleton
            .forward(&self.posture)
            .map_err(posture_error)?;
        // The positioner's skeleton is this one (same model, binding and joints), so the
        // transforms of the pose just computed are the table's; positions are written in place.
        let t = affines(&self.pose);
        let rotation_aware = self.positioner.is_some() && self.blend == Blend::RotationAware;
        // Without the transforms of the last table pose (none yet, or positions of another kind
        // since), the table poses every node.
        let previous = self.posed_with.take().unwrap_or_default();
        let written = match &self.positioner {
            Some(p) if rotation_aware => p
                .pose_transforms_into(&t, self.blend, &mut self.positions)
                .map(|()| all_runs(self.positions.len())),
            p => p
                .as_ref()
                .map_or(&self.rigid, |p| &p.prepared.table)
                .pose_changed_into(&t, &previous, &self.rows, &mut self.positions, UPLOAD_GAP),
        }
        .map_err(|e| e.to_string())?;
        self.posed_with = (!rotation_aware).then_some(t);
        if !written.is_empty() {
            self.changed = union_runs(&self.changed, &written, UPLOAD_GAP);
            self.report = None;
        }
        Ok(())
    }

    pub fn positions(&self) -> &[[f64; 3]] {
        &self.positions
    }

    /// Take positions computed elsewhere for the current posture (the worker's refinement):
    /// x, y, z per node, finite. They stay until the next pose.
    pub fn adopt_positions(&mut self, flat: &[f64]) -> Result<(), String> {
        let n = self.model.nodes.len();
        if flat.len() != 3 * n {
            return Err(format!(
                "refined positions: {} values for {n} nodes (expected {})",
                flat.len(),
                3 * n
            ));
        }
        if let Some(i) = flat.iter().position(|v| !v.is_finite()) {
            return Err(format!("refined positions: node {} is not finite", i / 3));
        }
        for (p, c) in self.positions.iter_mut().zip(flat.chunks_exact(3)) {
            *p = [c[0], c[1], c[2]];
        }
        self.posed_with = None;
        self.changed = all_runs(n);
        self.report = None;
        Ok(())
    }

    /// The nodes whose positions changed since the last call, as ascending runs of indices (all
    /// of them at first; empty: none), for the view to upload only those.
    pub fn take_changed(&mut self) -> Vec<Range<usize>> {
        std::mem::take(&mut self.changed)
    }

    /// The positions of `nodes` as f32 triples (what the GPU takes) into `out` (3 per node).
    pub fn positions_f32(&self, nodes: Range<usize>, out: &mut [f32]) {
        let from = self.positions.get(nodes).unwrap_or(&[]);
        for (o, p) in out.chunks_exact_mut(3).zip(from) {
            for (o, &c) in o.iter_mut().zip(p) {
                *o = c as f32;
            }
        }
    }

    fn report(&mut self) -> Result<&QualityReport, String> {
        if self.report.is_none() {
            let options = QualityOptions {
                histogram_bins: 0,
                ..QualityOptions::default()
            };
            let r = evaluate(&self.model, &self.topology, &self.positions, &options)
                .map_err(|e| e.to_string())?;
            self.report = Some(r);
        }
        self.report
            .as_ref()
            .ok_or_else(|| "no quality report".to_string())
    }

    /// The live quality figures as JSON.
    pub fn quality_json(&mut self) -> String {
        let t0 = super::now_ms();
        let r = match self.report() {
            Ok(r) => r,
            Err(e) => return json!({"error": e}).to_string(),
        };
        let ms = super::now_ms() - t0;
        let stat = |m: Metric, max: bool| {
            r.overall
                .stats(m)
                .and_then(|s| if max { s.max } else { s.min })
        };
        let ext = |e: Option<crate::quality::Extreme>| {
            e.map_or(Value::Null, |e| json!({"value": e.value, "id": e.element}))
        };
        let sj = stat(Metric::ScaledJacobian, false);
        json!({
            "elements": r.elements.len(),
            "min_jacobian": ext(stat(Metric::JacobianRatio, false)),
            "min_scaled_jacobian": ext(sj),
            "max_warpage": ext(stat(Metric::WarpageDeg, true)),
            "inverted": r.overall.inverted.len(),
            "inverted_ids": r.overall.inverted.iter().take(100).collect::<Vec<_>>(),
            "degenerate": r.overall.degenerate.len(),
            "min_time_step": ext(stat(Metric::TimeStep, false)),
            "solver_time_step": ext(r.solver_time_step),
            "worst": sj.map_or(Value::Null, |e| json!({"id": e.element, "metric": "scaled_jacobian", "value": e.value})),
            "evaluated_ms": ms,
        })
        .to_string()
    }

    /// Per node a badness in [0, 1] for a heat map of `metric` (the worst over the node's
    /// elements; below 0 where no element of the node has the metric), and the scale as JSON.
    pub fn heat_values(&mut self, metric: &str) -> Result<(Vec<f32>, String), String> {
        let m = Metric::ALL
            .into_iter()
            .find(|m| m.name() == metric)
            .ok_or_else(|| format!("unknown metric '{metric}'"))?;
        // Which way is worse, and the span of the colour scale: thresholds where the metric has one,
        // otherwise the values' own range.
        let high_is_worse = matches!(
            m,
            Metric::WarpageDeg
                | Metric::AspectRatio
                | Metric::SkewDeg
                | Metric::VerdictAspectRatio
                | Metric::VerdictSkew
                | Metric::VerdictFaceSkew
        );
        let n = self.positions.len();
        let values: Vec<f64> = self.report()?.elements.iter().map(|e| e.value(m)).collect();
        let finite = values.iter().copied().filter(|v| v.is_finite());
        let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        let t = Thresholds::default();
        let (best, worst) = match m {
            Metric::JacobianRatio | Metric::ScaledJacobian => (1.0, lo.min(t.jacobian_ratio_min)),
            Metric::WarpageDeg => (0.0, hi.max(t.warpage_deg_max)),
            Metric::AspectRatio => (1.0, hi.max(t.aspect_ratio_max)),
            Metric::SkewDeg => (0.0, hi.max(t.skew_deg_max)),
            _ if high_is_worse => (lo, hi),
            _ => (hi, lo),
        };
        let span = worst - best;
        let mut out = vec![-1.0f32; n];
        for (i, v) in values.iter().enumerate() {
            if !v.is_finite() {
                continue;
            }
            let b = if span.abs() > 0.0 {
                ((v - best) / span).clamp(0.0, 1.0)
            } else {
                0.0
            } as f32;
            for &k in self.topology.nodes_of(&self.model, i) {
                if let Some(o) = out.get_mut(k as usize) {
                    *o = o.max(b);
                }
            }
        }
        let scale = json!({"metric": metric, "best": best, "worst": worst,
                           "min": lo.is_finite().then_some(lo), "max": hi.is_finite().then_some(hi),
                           "worse": if best <= worst { "high" } else { "low" }});
        Ok((out, scale.to_string()))
    }

    /// The worst element (lowest scaled Jacobian): JSON, its centre and size (mm).
    pub fn worst(&mut self) -> Option<(String, [f64; 3], f64)> {
        let e = self
            .report()
            .ok()?
            .overall
            .stats(Metric::ScaledJacobian)?
            .min?;
        let i = self.model.elements.iter().position(|x| x.id == e.element)?;
        let nodes = self.topology.nodes_of(&self.model, i);
        let pts: Vec<[f64; 3]> = nodes
            .iter()
            .filter_map(|&k| self.positions.get(k as usize).copied())
            .collect();
        if pts.is_empty() {
            return None;
        }
        let mut c = [0.0; 3];
        for p in &pts {
            for a in 0..3 {
                c[a] += p[a] / pts.len() as f64;
            }
        }
        let size = pts
            .iter()
            .map(|p| crate::model::vec3::norm(crate::model::vec3::sub(*p, c)))
            .fold(0.0, f64::max);
        let j = json!({"id": e.element, "metric": "scaled_jacobian", "value": e.value});
        Some((j.to_string(), c, size))
    }

    /// The posed transform of a segment by name.
    fn world_from(&self, segment: &str) -> Isometry3<f64> {
        self.pose
            .world_from(&self.skeleton, segment)
            .unwrap_or_else(Isometry3::identity)
    }

    /// A landmark's posed position.
    fn landmark(&self, name: &str) -> Option<Point3<f64>> {
        let p = self.landmarks.get(name)?;
        let t = self
            .landmark_segment
            .get(name)
            .map_or_else(Isometry3::identity, |s| self.world_from(s));
        Some(t * Point3::new(p[0], p[1], p[2]))
    }

    /// The overlay of a motion: its axis (posed), the plane of motion, an arc of the current angle,
    /// and its landmarks labelled.
    pub fn teaching(&self, motion: &str) -> Option<Teaching> {
        let mi = self.skeleton.motion_index(motion)?;
        let m = self.skeleton.motions.get(mi)?;
        let &level = m.levels.first()?;
        let a = self.skeleton.articulations.get(level)?;
        let k = a.axes.iter().position(|(x, _)| *x == mi)?;
        let angles = self.pose.axis_angles_rad.get(level)?;
        // The k-th axis turns with the proximal segment and the rotations before it.
        let parent = self
            .skeleton
            .segments
            .get(a.proximal)
            .map_or_else(Isometry3::identity, |s| self.world_from(&s.name));
        let mut frame = parent;
        for ((_, axis), &q) in a.axes.iter().zip(angles).take(k) {
            frame *= crate::kinematics::rotation_about(axis, q);
        }
        let axis = a.axes[k].1;
        let p = frame * axis.point;
        let d = frame * axis.direction.into_inner();
        let q = angles.get(k).copied().unwrap_or(0.0);
        // Size: the distance to the distal segment's landmarks, within reason.
        let distal_name = self
            .skeleton
            .segments
            .get(a.distal)
            .map(|s| s.name.as_str());
        let distal: Vec<Point3<f64>> = self
            .landmark_segment
            .iter()
            .filter(|(_, s)| Some(s.as_str()) == distal_name)
            .filter_map(|(n, _)| self.landmarks.get(n))
            .map(|x| frame * Point3::new(x[0], x[1], x[2]))
            .collect();
        let flat = |v: Vector3<f64>| v - d * d.dot(&v);
        let mut r0 = distal
            .iter()
            .map(|x| flat(x - p))
            .fold(Vector3::zeros(), |acc, v| acc + v);
        if r0.norm() < 1e-6 {
            r0 = flat(Vector3::z())
                .try_normalize(1e-9)
                .unwrap_or_else(|| flat(Vector3::x()));
        }
        let r0 = r0.try_normalize(1e-12).unwrap_or_else(Vector3::y);
        let radius = 90.0;
        let f = |v: Point3<f64>| [v.x as f32, v.y as f32, v.z as f32];
        let mut lines = Vec::new();
        let axis_c = [1.0, 0.85, 0.1, 1.0];
        let plane_c = [0.3, 0.8, 1.0, 0.6];
        let arc_c = [1.0, 0.35, 0.9, 1.0];
        lines.push((f(p - d * 1.6 * radius), axis_c));
        lines.push((f(p + d * 1.6 * radius), axis_c));
        let ud = Unit::new_normalize(d);
        let segs = 48;
        for i in 0..segs {
            let t0 = i as f64 / segs as f64 * std::f64::consts::TAU;
            let t1 = (i + 1) as f64 / segs as f64 * std::f64::consts::TAU;
            let a0 = Rotation3::from_axis_angle(&ud, t0) * r0;
            let a1 = Rotation3::from_axis_angle(&ud, t1) * r0;
            lines.push((f(p + a0 * radius), plane_c));
            lines.push((f(p + a1 * radius), plane_c));
        }
        let steps = ((q.abs().to_degrees() / 3.0).ceil() as usize).max(1);
        for i in 0..steps {
            let t0 = q * i as f64 / steps as f64;
            let t1 = q * (i + 1) as f64 / steps as f64;
            let a0 = Rotation3::from_axis_angle(&ud, t0) * r0;
            let a1 = Rotation3::from_axis_angle(&ud, t1) * r0;
            lines.push((f(p + a0 * radius * 0.8), arc_c));
            lines.push((f(p + a1 * radius * 0.8), arc_c));
        }
        // The spokes at 0 and at the current angle.
        lines.push((f(p), arc_c));
        lines.push((f(p + r0 * radius), arc_c));
        lines.push((f(p), arc_c));
        lines.push((
            f(p + Rotation3::from_axis_angle(&ud, q) * r0 * radius),
            arc_c,
        ));
        let mut labels = Vec::new();
        if let Some(spec) = self.catalog.joints.iter().find(|j| j.joint == m.joint) {
            for lv in spec.articulations() {
                if lv.name != a.level {
                    continue;
                }
                if let Some(ax) = lv.axes.get(motion) {
                    for name in ax.landmarks() {
                        if labels.iter().any(|(n, _)| n == name) {
                            continue;
                        }
                        if let Some(x) = self.landmark(name) {
                            labels.push((name.to_string(), f(x)));
                        }
                    }
                }
            }
        }
        Some(Teaching { lines, labels })
    }

    /// The positioned model as FE-glTF (with its binding), as `repose pose -o x.glb` writes it.
    pub fn export_glb(&self) -> Result<Vec<u8>, String> {
        let mut model = self.model.clone();
        for (n, p) in model.nodes.iter_mut().zip(&self.positions) {
            n.pos = *p;
        }
        let attachments: Attachments = [("binding".to_string(), self.binding_json.clone())]
            .into_iter()
            .collect();
        fegltf::write_glb_with(&model, &attachments).map_err(|e| e.to_string())
    }

    /// The `*NODE` include of the positioned model, as `repose pose -o x.k` writes it.
    pub fn export_nodes_k(&self) -> Result<String, String> {
        let bytes = keyword::write_node_include(&self.model, Some(&self.positions))
            .map_err(|e| e.to_string())?;
        String::from_utf8(bytes).map_err(|e| e.to_string())
    }

    /// The whole deck with only the node cards changed (`None` for a model not read from a deck).
    pub fn export_deck(&self) -> Result<Option<Files>, String> {
        match &self.deck {
            None => Ok(None),
            Some(d) => d
                .write_with_positions(&self.positions)
                .map(Some)
                .map_err(|e| e.to_string()),
        }
    }

    pub fn export_posture(&self) -> String {
        self.posture.to_json()
    }

    pub fn export_quality_csv(&mut self) -> String {
        match self.report() {
            Ok(r) => r.to_csv(),
            Err(e) => format!("error,{e}\n"),
        }
    }
}

/// `%3A` and friends, as browsers may write them into a fragment.
fn percent_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            if let Some(v) = s
                .get(i + 1..i + 3)
                .and_then(|h| u8::from_str_radix(h, 16).ok())
            {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}
