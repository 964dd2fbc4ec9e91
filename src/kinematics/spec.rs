//! Joint definitions: the files of `joints/` (schema in `joints/README.md`), embedded so that wasm
//! needs no filesystem, and the same format from bytes for user overrides.
//!
//! A file with `"sides": "mirrored"` is written for the right side; [`JointSpec::mirrored`] makes the
//! left: every name ending in `_r` or `_l` swaps its side, and every direction given by two points
//! is reversed. A mirror M = diag(1, -1, 1) maps a rotation axis u to -M u: a two-point direction
//! becomes M u under the name swap, hence the reversal; a cross product of two reversed directions is
//! already -M (u x v) and stays as it is.

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};

/// The joint files shipped in `joints/`, by file name.
pub const JOINT_FILES: [(&str, &str); 10] = [
    ("hip.json", include_str!("../../joints/hip.json")),
    ("knee.json", include_str!("../../joints/knee.json")),
    (
        "patellofemoral.json",
        include_str!("../../joints/patellofemoral.json"),
    ),
    ("ankle.json", include_str!("../../joints/ankle.json")),
    ("subtalar.json", include_str!("../../joints/subtalar.json")),
    ("shoulder.json", include_str!("../../joints/shoulder.json")),
    ("elbow.json", include_str!("../../joints/elbow.json")),
    ("forearm.json", include_str!("../../joints/forearm.json")),
    ("wrist.json", include_str!("../../joints/wrist.json")),
    ("neck.json", include_str!("../../joints/neck.json")),
];

/// The joint-file format version this code reads.
pub const JOINT_FORMAT_VERSION: u64 = 1;

/// A joint file that cannot be used: the file and the JSON field at fault.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SpecError {
    /// Not JSON, or a field of the wrong type, missing or unknown.
    #[error("{file}: {field}: {reason}")]
    Json {
        file: String,
        field: String,
        reason: String,
    },
    /// Well-formed, but inconsistent (an unknown motion in `rotation_order`, a bad range, ...).
    #[error("{file}: {field}: {reason}")]
    Invalid {
        file: String,
        field: String,
        reason: String,
    },
}

impl SpecError {
    /// The file at fault.
    pub fn file(&self) -> &str {
        match self {
            SpecError::Json { file, .. } | SpecError::Invalid { file, .. } => file,
        }
    }

    /// The JSON field at fault (`motions[1].axis.direction`).
    pub fn field(&self) -> &str {
        match self {
            SpecError::Json { field, .. } | SpecError::Invalid { field, .. } => field,
        }
    }
}

/// A point from landmarks: one landmark, or the midpoint (mean) of several.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PointSpec {
    Landmark(String),
    Mid { mid: Vec<String> },
}

/// A direction: from one point to another, or the cross product of two directions (each a motion id
/// of the same level, meaning that motion's axis, or a direction).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum DirectionSpec {
    Points { from: PointSpec, to: PointSpec },
    Cross { cross: Box<[DirRef; 2]> },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum DirRef {
    Motion(String),
    Direction(DirectionSpec),
}

/// A motion axis: a point and a direction, or the line through two points (directed first to second).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AxisSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point: Option<PointSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<DirectionSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub through: Option<[PointSpec; 2]>,
}

/// The normal range of motion, degrees from neutral in each direction (both non-negative).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeDeg {
    pub positive: f64,
    pub negative: f64,
}

impl RangeDeg {
    /// The normal range as posture angles (relative to a reference posture whose anatomical angle
    /// is `reference_deg`): `(-negative - reference_deg, positive - reference_deg)`.
    pub fn in_posture(&self, reference_deg: f64) -> (f64, f64) {
        (
            -self.negative - reference_deg,
            self.positive - reference_deg,
        )
    }
}

/// A motion that follows another: angle = ratio x the driver's angle.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Coupling {
    pub to: String,
    pub ratio: f64,
}

/// How a motion of several levels is shared: the `first` level takes the angle up to
/// `first_up_to_deg` either way, the `rest` levels share what is left equally.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Distribution {
    pub first: String,
    pub first_up_to_deg: f64,
    pub rest: Vec<String>,
}

/// Two directions, one on each segment of a joint, that are parallel in the anatomical position:
/// the reference angle of a motion is the angle between them about its axis (projected onto the
/// plane of the motion, as a goniometer measures it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NeutralSpec {
    pub proximal: DirectionSpec,
    pub distal: DirectionSpec,
}

/// What a mirror does to an unsided motion's angle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MirrorRule {
    /// The angle stays (flexion of the neck).
    #[default]
    Keep,
    /// The angle changes sign (neck axial rotation: left becomes right).
    Negate,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionSpec {
    /// `<joint>_<side>.<motion>` or `neck.<motion>`.
    pub id: String,
    /// Names of the positive and the negative direction (`flexion`, `extension`).
    pub positive: String,
    pub negative: String,
    /// Anatomical plane of the motion, for teaching.
    pub plane: String,
    /// The axis (joints of one level; the neck gives axes per level).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis: Option<AxisSpec>,
    /// Normal range; absent only for a coupled motion.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub range_deg: Option<RangeDeg>,
    pub range_source: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupled: Option<Coupling>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distribution: Option<Distribution>,
    #[serde(default)]
    pub mirror: MirrorRule,
    /// For reading the model's reference posture; absent: not measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub neutral: Option<NeutralSpec>,
    pub teaching: String,
}

/// One articulation between two segments (the neck has several, one per level).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LevelSpec {
    pub name: String,
    pub proximal: String,
    pub distal: String,
    /// Motion id to its axis at this level; empty for a level held rigid.
    #[serde(default)]
    pub axes: std::collections::BTreeMap<String, AxisSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// The transitional region of the smoothing: nodes within `radius_mm` of `centre`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    pub centre: PointSpec,
    pub radius_mm: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Sides {
    /// Written for the right side; the loader adds the left as its mirror.
    Mirrored,
    /// One joint on the midline.
    None,
}

/// One file of `joints/`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointSpec {
    pub version: u64,
    /// Joint name (`hip`, `knee_r` after side expansion).
    pub joint: String,
    pub title: String,
    pub sides: Sides,
    /// Segments of a one-level joint (absent with `levels`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub proximal: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distal: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub levels: Option<Vec<LevelSpec>>,
    /// Motion ids in the order the rotations are composed (ISB: e1 fixed in the proximal segment
    /// first, e3 fixed in the distal segment last).
    #[serde(default)]
    pub rotation_order: Vec<String>,
    /// How the order follows the ISB recommendations.
    pub isb: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region: Option<RegionSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub region_note: Option<String>,
    pub motions: Vec<MotionSpec>,
}

fn err(file: &str, field: impl Into<String>, reason: impl Into<String>) -> SpecError {
    SpecError::Invalid {
        file: file.to_owned(),
        field: field.into(),
        reason: reason.into(),
    }
}

/// The other side's name: `femur_r` <-> `femur_l`, `knee_r.flexion` <-> `knee_l.flexion`; other
/// names unchanged.
pub fn mirror_name(name: &str) -> String {
    let (head, tail) = match name.split_once('.') {
        Some((h, t)) => (h, Some(t)),
        None => (name, None),
    };
    let head = if let Some(s) = head.strip_suffix("_r") {
        format!("{s}_l")
    } else if let Some(s) = head.strip_suffix("_l") {
        format!("{s}_r")
    } else {
        head.to_owned()
    };
    match tail {
        Some(t) => format!("{head}.{t}"),
        None => head,
    }
}

impl PointSpec {
    fn mirrored(&self) -> Self {
        match self {
            PointSpec::Landmark(n) => PointSpec::Landmark(mirror_name(n)),
            PointSpec::Mid { mid } => PointSpec::Mid {
                mid: mid.iter().map(|n| mirror_name(n)).collect(),
            },
        }
    }

    /// The landmark names this point uses.
    pub fn landmarks(&self) -> Vec<&str> {
        match self {
            PointSpec::Landmark(n) => vec![n.as_str()],
            PointSpec::Mid { mid } => mid.iter().map(String::as_str).collect(),
        }
    }

    /// The point's position from landmark positions (a landmark, or the mean of `mid`); `Err` names
    /// the first landmark `landmarks` lacks.
    pub fn position(&self, landmarks: &BTreeMap<String, [f64; 3]>) -> Result<[f64; 3], &str> {
        let names = self.landmarks();
        let mut c = [0.0; 3];
        for n in &names {
            let q = landmarks.get(*n).ok_or(*n)?;
            for a in 0..3 {
                c[a] += q[a] / names.len() as f64;
            }
        }
        Ok(c)
    }
}

impl DirectionSpec {
    fn mirrored(&self) -> Self {
        match self {
            // Reversed: see the module notes.
            DirectionSpec::Points { from, to } => DirectionSpec::Points {
                from: to.mirrored(),
                to: from.mirrored(),
            },
            DirectionSpec::Cross { cross } => {
                let [a, b] = &**cross;
                DirectionSpec::Cross {
                    cross: Box::new([a.mirrored(), b.mirrored()]),
                }
            }
        }
    }

    fn landmarks<'a>(&'a self, out: &mut Vec<&'a str>) {
        match self {
            DirectionSpec::Points { from, to } => {
                out.extend(from.landmarks());
                out.extend(to.landmarks());
            }
            DirectionSpec::Cross { cross } => {
                for r in cross.iter() {
                    if let DirRef::Direction(d) = r {
                        d.landmarks(out);
                    }
                }
            }
        }
    }

    fn motion_refs<'a>(&'a self, out: &mut Vec<&'a str>) {
        if let DirectionSpec::Cross { cross } = self {
            for r in cross.iter() {
                match r {
                    DirRef::Motion(m) => out.push(m),
                    DirRef::Direction(d) => d.motion_refs(out),
                }
            }
        }
    }
}

impl DirRef {
    fn mirrored(&self) -> Self {
        match self {
            DirRef::Motion(m) => DirRef::Motion(mirror_name(m)),
            DirRef::Direction(d) => DirRef::Direction(d.mirrored()),
        }
    }
}

impl AxisSpec {
    fn mirrored(&self) -> Self {
        AxisSpec {
            point: self.point.as_ref().map(PointSpec::mirrored),
            direction: self.direction.as_ref().map(DirectionSpec::mirrored),
            through: self
                .through
                .as_ref()
                .map(|[a, b]| [b.mirrored(), a.mirrored()]),
        }
    }

    /// Every landmark name the axis uses, in order of appearance.
    pub fn landmarks(&self) -> Vec<&str> {
        let mut out = Vec::new();
        if let Some([a, b]) = &self.through {
            out.extend(a.landmarks());
            out.extend(b.landmarks());
        }
        if let Some(p) = &self.point {
            out.extend(p.landmarks());
        }
        if let Some(d) = &self.direction {
            d.landmarks(&mut out);
        }
        out
    }

    /// Motion ids whose axes this axis refers to (in cross products).
    pub fn motion_refs(&self) -> Vec<&str> {
        let mut out = Vec::new();
        if let Some(d) = &self.direction {
            d.motion_refs(&mut out);
        }
        out
    }
}

impl MotionSpec {
    fn mirrored(&self) -> Self {
        MotionSpec {
            id: mirror_name(&self.id),
            axis: self.axis.as_ref().map(AxisSpec::mirrored),
            coupled: self.coupled.as_ref().map(|c| Coupling {
                to: mirror_name(&c.to),
                ratio: c.ratio,
            }),
            neutral: self.neutral.as_ref().map(|n| NeutralSpec {
                proximal: n.proximal.mirrored(),
                distal: n.distal.mirrored(),
            }),
            distribution: self.distribution.as_ref().map(|d| Distribution {
                first: mirror_name(&d.first),
                first_up_to_deg: d.first_up_to_deg,
                rest: d.rest.iter().map(|r| mirror_name(r)).collect(),
            }),
            ..self.clone()
        }
    }
}

impl JointSpec {
    /// Parse one joint file. `file` names it in errors; every error names the JSON field.
    pub fn from_slice(file: &str, bytes: &[u8]) -> Result<Self, SpecError> {
        let de = &mut serde_json::Deserializer::from_slice(bytes);
        let spec: JointSpec = serde_path_to_error::deserialize(de).map_err(|e| {
            let path = e.path().to_string();
            SpecError::Json {
                file: file.to_owned(),
                field: if path == "." {
                    "(top level)".into()
                } else {
                    path
                },
                reason: e.inner().to_string(),
            }
        })?;
        spec.validate(file)?;
        Ok(spec)
    }

    /// The other side's joint (see the module notes); a midline joint is returned as it is.
    pub fn mirrored(&self) -> Self {
        if self.sides == Sides::None {
            return self.clone();
        }
        JointSpec {
            joint: mirror_name(&self.joint),
            proximal: self.proximal.as_deref().map(mirror_name),
            distal: self.distal.as_deref().map(mirror_name),
            levels: self.levels.as_ref().map(|ls| {
                ls.iter()
                    .map(|l| LevelSpec {
                        name: mirror_name(&l.name),
                        proximal: mirror_name(&l.proximal),
                        distal: mirror_name(&l.distal),
                        axes: l
                            .axes
                            .iter()
                            .map(|(k, a)| (mirror_name(k), a.mirrored()))
                            .collect(),
                        note: l.note.clone(),
                    })
                    .collect()
            }),
            rotation_order: self.rotation_order.iter().map(|m| mirror_name(m)).collect(),
            region: self.region.as_ref().map(|r| RegionSpec {
                centre: r.centre.mirrored(),
                radius_mm: r.radius_mm,
            }),
            motions: self.motions.iter().map(MotionSpec::mirrored).collect(),
            ..self.clone()
        }
    }

    /// The articulations of this joint: the `levels`, or the one level a one-level joint describes
    /// with its motions' axes.
    pub fn articulations(&self) -> Vec<LevelSpec> {
        if let Some(levels) = &self.levels {
            return levels.clone();
        }
        vec![LevelSpec {
            name: self.joint.clone(),
            proximal: self.proximal.clone().unwrap_or_default(),
            distal: self.distal.clone().unwrap_or_default(),
            axes: self
                .motions
                .iter()
                .filter_map(|m| m.axis.clone().map(|a| (m.id.clone(), a)))
                .collect(),
            note: None,
        }]
    }

    fn validate(&self, file: &str) -> Result<(), SpecError> {
        if self.version != JOINT_FORMAT_VERSION {
            return Err(err(
                file,
                "version",
                format!(
                    "is {}; this reader knows version {JOINT_FORMAT_VERSION}",
                    self.version
                ),
            ));
        }
        if self.motions.is_empty() {
            return Err(err(file, "motions", "is empty"));
        }
        let ids: BTreeSet<&str> = self.motions.iter().map(|m| m.id.as_str()).collect();
        if ids.len() != self.motions.len() {
            return Err(err(file, "motions", "has a motion id twice"));
        }
        match (&self.levels, &self.proximal, &self.distal) {
            (Some(levels), None, None) => {
                if levels.is_empty() {
                    return Err(err(file, "levels", "is empty"));
                }
                for (i, l) in levels.iter().enumerate() {
                    for (m, axis) in &l.axes {
                        let field = format!("levels[{i}].axes.{m}");
                        if !ids.contains(m.as_str()) {
                            return Err(err(file, field, "is not one of this file's motions"));
                        }
                        check_axis(file, &field, axis, &l.axes)?;
                    }
                }
            }
            (None, Some(_), Some(_)) => {}
            _ => {
                return Err(err(
                    file,
                    "proximal",
                    "give either `proximal` and `distal` (one level) or `levels`",
                ))
            }
        }
        for m in &self.rotation_order {
            if !ids.contains(m.as_str()) {
                return Err(err(
                    file,
                    "rotation_order",
                    format!("'{m}' is not one of this file's motions"),
                ));
            }
        }
        for (i, l) in self.articulations().iter().enumerate() {
            for m in l.axes.keys() {
                if !self.rotation_order.contains(m) {
                    return Err(err(
                        file,
                        "rotation_order",
                        format!("lacks '{m}', which has an axis (level {i})"),
                    ));
                }
            }
        }
        let one_level_axes = self
            .articulations()
            .pop()
            .map(|l| l.axes)
            .unwrap_or_default();
        for (i, m) in self.motions.iter().enumerate() {
            let at = |f: &str| format!("motions[{i}].{f}");
            if !valid_id(&m.id, self.sides) {
                return Err(err(
                    file,
                    at("id"),
                    format!(
                        "'{}' is not of the form <joint>_r.<motion> (mirrored files) or <joint>.<motion>",
                        m.id
                    ),
                ));
            }
            if m.teaching.split_whitespace().count() < 12 {
                return Err(err(file, at("teaching"), "is missing or too short"));
            }
            match (&m.axis, &self.levels) {
                (Some(a), None) => check_axis(file, &at("axis"), a, &one_level_axes)?,
                (None, None) => return Err(err(file, at("axis"), "is missing")),
                (Some(_), Some(_)) => {
                    return Err(err(
                        file,
                        at("axis"),
                        "give axes per level in `levels` for a joint with levels",
                    ))
                }
                (None, Some(_)) => {}
            }
            match (&m.range_deg, &m.coupled) {
                (Some(r), _) => {
                    if !(r.positive.is_finite()
                        && r.negative.is_finite()
                        && r.positive >= 0.0
                        && r.negative >= 0.0)
                    {
                        return Err(err(
                            file,
                            at("range_deg"),
                            "needs finite, non-negative degrees each way",
                        ));
                    }
                }
                (None, None) => return Err(err(file, at("range_deg"), "is missing")),
                (None, Some(_)) => {}
            }
            if let Some(n) = &m.neutral {
                let mut refs = Vec::new();
                n.proximal.motion_refs(&mut refs);
                n.distal.motion_refs(&mut refs);
                if !refs.is_empty() {
                    return Err(err(
                        file,
                        at("neutral"),
                        "directions here are built from landmarks only",
                    ));
                }
            }
            if let Some(c) = &m.coupled {
                if !c.ratio.is_finite() {
                    return Err(err(file, at("coupled.ratio"), "is not finite"));
                }
            }
            if let Some(d) = &m.distribution {
                let names: BTreeSet<&str> = self
                    .levels
                    .iter()
                    .flatten()
                    .map(|l| l.name.as_str())
                    .collect();
                for (f, n) in
                    std::iter::once(("first", &d.first)).chain(d.rest.iter().map(|r| ("rest", r)))
                {
                    if !names.contains(n.as_str()) {
                        return Err(err(
                            file,
                            at(&format!("distribution.{f}")),
                            format!("'{n}' is not a level of this file"),
                        ));
                    }
                }
                if d.rest.is_empty() || d.first_up_to_deg.is_nan() || d.first_up_to_deg < 0.0 {
                    return Err(err(
                        file,
                        at("distribution"),
                        "needs `rest` levels and a non-negative `first_up_to_deg`",
                    ));
                }
            }
        }
        if let Some(r) = &self.region {
            if !(r.radius_mm > 0.0 && r.radius_mm.is_finite()) {
                return Err(err(file, "region.radius_mm", "must be a positive length"));
            }
        }
        Ok(())
    }
}

fn valid_id(id: &str, sides: Sides) -> bool {
    let Some((joint, motion)) = id.split_once('.') else {
        return false;
    };
    let word = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_lowercase() || c == '_');
    match sides {
        Sides::Mirrored => joint.strip_suffix("_r").is_some_and(word) && word(motion),
        Sides::None => {
            word(joint) && !joint.ends_with("_r") && !joint.ends_with("_l") && word(motion)
        }
    }
}

fn check_axis(
    file: &str,
    field: &str,
    axis: &AxisSpec,
    level_axes: &std::collections::BTreeMap<String, AxisSpec>,
) -> Result<(), SpecError> {
    match (&axis.point, &axis.direction, &axis.through) {
        (Some(_), Some(_), None) | (None, None, Some(_)) => {}
        _ => {
            return Err(err(
                file,
                field,
                "give `point` and `direction`, or `through` (two points)",
            ))
        }
    }
    for m in axis.motion_refs() {
        match level_axes.get(m) {
            None => {
                return Err(err(
                    file,
                    format!("{field}.direction"),
                    format!("refers to '{m}', which has no axis here"),
                ))
            }
            Some(other) if !other.motion_refs().is_empty() => {
                return Err(err(
                    file,
                    format!("{field}.direction"),
                    format!("refers to '{m}', whose axis is itself a cross product"),
                ))
            }
            Some(_) => {}
        }
    }
    Ok(())
}

/// Every joint of `joints/`, both sides: the right side as written, then its mirror.
pub fn builtin_joints() -> Result<Vec<JointSpec>, SpecError> {
    let mut out = Vec::new();
    for (file, text) in JOINT_FILES {
        let spec = JointSpec::from_slice(file, text.as_bytes())?;
        expand_sides(spec, &mut out);
    }
    Ok(out)
}

/// Push a joint and, for a mirrored file, its left side.
pub fn expand_sides(spec: JointSpec, out: &mut Vec<JointSpec>) {
    if spec.sides == Sides::Mirrored {
        let left = spec.mirrored();
        out.push(spec);
        out.push(left);
    } else {
        out.push(spec);
    }
}

impl std::fmt::Display for PointSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PointSpec::Landmark(n) => write!(f, "{n}"),
            PointSpec::Mid { mid } => write!(f, "mid({})", mid.join(", ")),
        }
    }
}

impl std::fmt::Display for DirectionSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            DirectionSpec::Points { from, to } => write!(f, "{from} -> {to}"),
            DirectionSpec::Cross { cross } => {
                let [a, b] = &**cross;
                let side = |r: &DirRef| match r {
                    DirRef::Motion(m) => format!("axis of {m}"),
                    DirRef::Direction(d) => d.to_string(),
                };
                write!(f, "({}) x ({})", side(a), side(b))
            }
        }
    }
}

impl std::fmt::Display for AxisSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (&self.through, &self.point, &self.direction) {
            (Some([a, b]), _, _) => write!(f, "line through {a} and {b}, directed {a} -> {b}"),
            (None, Some(p), Some(d)) => write!(f, "through {p}, along {d}"),
            _ => write!(f, "(incomplete axis)"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirror_names() {
        assert_eq!(mirror_name("femur_r"), "femur_l");
        assert_eq!(mirror_name("asis_l"), "asis_r");
        assert_eq!(mirror_name("knee_r.flexion"), "knee_l.flexion");
        assert_eq!(mirror_name("neck.flexion"), "neck.flexion");
        assert_eq!(mirror_name("pelvis"), "pelvis");
    }

    #[test]
    fn every_builtin_file_loads() {
        let joints = builtin_joints().expect("joints/ loads");
        assert_eq!(joints.len(), 19);
    }

    #[test]
    fn a_bad_file_names_file_and_field() {
        let text = JOINT_FILES[0]
            .1
            .replace("\"positive\": 120", "\"positive\": \"x\"");
        let e = JointSpec::from_slice("hip.json", text.as_bytes()).expect_err("bad");
        let s = e.to_string();
        assert!(
            s.starts_with("hip.json: motions[0].range_deg.positive"),
            "{s}"
        );
        assert_eq!(
            (e.file(), e.field()),
            ("hip.json", "motions[0].range_deg.positive")
        );
        let text = JOINT_FILES[0].1.replace(
            "\"hip_r.abduction\", \"hip_r.internal",
            "\"hip_r.abd\", \"hip_r.internal",
        );
        let e = JointSpec::from_slice("hip.json", text.as_bytes()).expect_err("bad");
        assert!(e.to_string().contains("rotation_order"), "{e}");
    }
}
