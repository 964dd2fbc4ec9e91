//! Postures: one angle per motion (degrees, relative to the model's reference posture), as JSON
//! files (`{"version": 1, "angles": {"knee_r.flexion": 30}}`) and as the page's URL fragment
//! (`#pose=knee_r.flexion:30,hip_l.abduction:15`). A file with `"from": "anatomical"` counts its
//! angles from the anatomical position instead, every motion it leaves out at 0 there (the presets
//! do: a seated occupant is seated whatever posture the model stands in); it is turned into angles
//! from a model's reference posture by `Skeleton::solve_anatomical`.

use std::collections::BTreeMap;
use std::fmt;

use serde_json::{Map, Value};

use super::catalog::Catalog;
use super::spec::{mirror_name, MirrorRule};

/// The preset postures of `joints/presets/`, by file name.
pub const PRESET_FILES: [(&str, &str); 6] = [
    (
        "reference.json",
        include_str!("../../joints/presets/reference.json"),
    ),
    (
        "seated_occupant.json",
        include_str!("../../joints/presets/seated_occupant.json"),
    ),
    (
        "driver.json",
        include_str!("../../joints/presets/driver.json"),
    ),
    (
        "pedestrian_mid_stride.json",
        include_str!("../../joints/presets/pedestrian_mid_stride.json"),
    ),
    (
        "brace.json",
        include_str!("../../joints/presets/brace.json"),
    ),
    (
        "head_turned.json",
        include_str!("../../joints/presets/head_turned.json"),
    ),
];

/// The posture format version.
pub const POSTURE_VERSION: u64 = 1;

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum PostureError {
    #[error("posture JSON: {0}")]
    Json(String),
    #[error("posture: {field}: {reason}")]
    Field { field: String, reason: String },
    #[error("posture is version {found}; this reader knows version {POSTURE_VERSION}")]
    Version { found: String },
    #[error("unknown motion '{motion}' (`repose joints` lists them)")]
    UnknownMotion { motion: String },
    #[error("motion '{motion}' follows {driver} and cannot be set; set {driver} instead")]
    Coupled { motion: String, driver: String },
    #[error("motion '{motion}': the angle is not a finite number")]
    NonFinite { motion: String },
    #[error("URL fragment: {0}")]
    Fragment(String),
    #[error("the posture counts from the anatomical position; turn it into angles from the model's reference posture first (`Skeleton::solve_anatomical`)")]
    Anatomical,
}

/// An angle beyond a motion's normal range: allowed, but flagged.
///
/// Normal ranges are anatomical (degrees from the anatomical position), posture angles relative to
/// the model's reference posture; `reference_deg` is the model's reference angle of the motion
/// (`Skeleton::anatomical_angles_deg`; 0 when the model is not known, or the motion has no
/// neutral), so the angle reaches `reference_deg + angle_deg` anatomically.
#[derive(Clone, Debug, PartialEq)]
pub struct RangeWarning {
    pub motion: String,
    pub angle_deg: f64,
    /// The limit passed, as a posture angle (signed: -30 for 30 degrees of extension from a
    /// reference posture at the anatomical position).
    pub limit_deg: f64,
    /// The direction's name (`flexion`, `extension`).
    pub direction: String,
    /// The model's reference posture's anatomical angle of the motion.
    pub reference_deg: f64,
}

impl fmt::Display for RangeWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let end = self.limit_deg + self.reference_deg;
        write!(
            f,
            "{} = {} deg is beyond the normal range ({} {} deg",
            self.motion,
            self.angle_deg,
            self.direction,
            end.abs()
        )?;
        if self.reference_deg != 0.0 {
            write!(
                f,
                " from the anatomical position; this model's reference posture is at {:.1}, so \
                 the range ends at {:.1} deg from it",
                self.reference_deg, self.limit_deg
            )?;
        }
        write!(f, ")")
    }
}

/// A posture: angles in degrees by motion id, relative to the model's reference posture (or, when
/// `anatomical`, from the anatomical position). Sorted, so every output is deterministic.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Posture {
    pub description: Option<String>,
    pub angles_deg: BTreeMap<String, f64>,
    /// The angles count from the anatomical position, and a motion left out is at 0 there (a file's
    /// `"from": "anatomical"`); posing needs `Skeleton::solve_anatomical` first.
    pub anatomical: bool,
}

impl Posture {
    pub fn new() -> Self {
        Posture::default()
    }

    /// Builder: set one angle.
    pub fn with(mut self, motion: &str, angle_deg: f64) -> Self {
        self.angles_deg.insert(motion.to_owned(), angle_deg);
        self
    }

    /// The first estimate of an anatomical posture as angles from the reference posture of a model
    /// whose reference posture has the anatomical angles `reference`
    /// (`Skeleton::anatomical_angles_deg`): its angle minus the reference's, for every motion read
    /// back (one it leaves out brought to 0 anatomically), the other motions as given (their angles
    /// count from their neutral either way). Exact for a hinge; for a joint turned about more than
    /// one axis at rest `Skeleton::solve_anatomical` solves for the angles from here. A posture
    /// that is not anatomical is returned as it is.
    pub fn on_reference(&self, catalog: &Catalog, reference: &BTreeMap<String, f64>) -> Posture {
        if !self.anatomical {
            return self.clone();
        }
        let mut angles_deg = self.angles_deg.clone();
        for (id, &r) in reference {
            if catalog.motion(id).is_none_or(|m| m.coupled.is_some()) {
                continue;
            }
            let given = self.angles_deg.get(id).copied();
            let deg = given.unwrap_or(0.0) - r;
            if given.is_some() || deg != 0.0 {
                angles_deg.insert(id.clone(), deg);
            }
        }
        Posture {
            description: self.description.clone(),
            angles_deg,
            anatomical: false,
        }
    }

    /// Refuse unknown or coupled motions and non-finite angles (naming the motion); return a warning
    /// for each angle beyond its normal range, the reference posture taken to be the anatomical
    /// position (`validate_on` with no reference angles).
    pub fn validate(&self, catalog: &Catalog) -> Result<Vec<RangeWarning>, PostureError> {
        self.validate_on(catalog, &BTreeMap::new())
    }

    /// `validate` for a model whose reference posture has the anatomical angles `reference`
    /// (`Skeleton::anatomical_angles_deg`; a motion not in it is taken to be at its neutral): an
    /// angle is beyond the normal range when the angle it reaches anatomically is.
    pub fn validate_on(
        &self,
        catalog: &Catalog,
        reference: &BTreeMap<String, f64>,
    ) -> Result<Vec<RangeWarning>, PostureError> {
        let mut warnings = Vec::new();
        for (id, &deg) in &self.angles_deg {
            let m = catalog
                .motion(id)
                .ok_or_else(|| PostureError::UnknownMotion { motion: id.clone() })?;
            if let Some(c) = &m.coupled {
                return Err(PostureError::Coupled {
                    motion: id.clone(),
                    driver: c.to.clone(),
                });
            }
            if !deg.is_finite() {
                return Err(PostureError::NonFinite { motion: id.clone() });
            }
            if let Some(r) = m.range_deg {
                let reference_deg = reference.get(id).copied().unwrap_or(0.0);
                let (lo, hi) = r.in_posture(reference_deg);
                let beyond = if deg > hi {
                    Some((hi, &m.positive))
                } else if deg < lo {
                    Some((lo, &m.negative))
                } else {
                    None
                };
                if let Some((limit_deg, direction)) = beyond {
                    warnings.push(RangeWarning {
                        motion: id.clone(),
                        angle_deg: deg,
                        limit_deg,
                        direction: direction.clone(),
                        reference_deg,
                    });
                }
            }
        }
        Ok(warnings)
    }

    /// Parse and validate a posture file.
    pub fn from_json(
        bytes: &[u8],
        catalog: &Catalog,
    ) -> Result<(Posture, Vec<RangeWarning>), PostureError> {
        let v: Value =
            serde_json::from_slice(bytes).map_err(|e| PostureError::Json(e.to_string()))?;
        let obj = v.as_object().ok_or_else(|| PostureError::Field {
            field: "(top level)".into(),
            reason: "should be an object".into(),
        })?;
        for k in obj.keys() {
            if !matches!(k.as_str(), "version" | "angles" | "description" | "from") {
                return Err(PostureError::Field {
                    field: k.clone(),
                    reason: "is not a posture field (version, description, from, angles)".into(),
                });
            }
        }
        match obj.get("version") {
            Some(Value::Number(n)) if n.as_u64() == Some(POSTURE_VERSION) => {}
            Some(other) => {
                return Err(PostureError::Version {
                    found: other.to_string(),
                })
            }
            None => {
                return Err(PostureError::Field {
                    field: "version".into(),
                    reason: "is missing".into(),
                })
            }
        }
        let description = match obj.get("description") {
            None | Some(Value::Null) => None,
            Some(Value::String(s)) => Some(s.clone()),
            Some(_) => {
                return Err(PostureError::Field {
                    field: "description".into(),
                    reason: "should be a string".into(),
                })
            }
        };
        let angles = obj
            .get("angles")
            .and_then(Value::as_object)
            .ok_or_else(|| PostureError::Field {
                field: "angles".into(),
                reason: "should be an object of motion ids to degrees".into(),
            })?;
        let anatomical = match obj.get("from") {
            None | Some(Value::Null) => false,
            Some(Value::String(s)) if s == "reference" => false,
            Some(Value::String(s)) if s == "anatomical" => true,
            Some(other) => {
                return Err(PostureError::Field {
                    field: "from".into(),
                    reason: format!(
                        "should be \"reference\" (the model's reference posture, the default) or \"anatomical\", not {other}"
                    ),
                })
            }
        };
        let mut p = Posture {
            description,
            angles_deg: BTreeMap::new(),
            anatomical,
        };
        for (id, value) in angles {
            let deg = match value {
                Value::Number(n) => n.as_f64().unwrap_or(f64::NAN),
                // JSON has no NaN or infinity; the strings some writers use for them are refused
                // with the motion named, as is anything else that is not a number.
                _ => {
                    if catalog.motion(id).is_none() {
                        return Err(PostureError::UnknownMotion { motion: id.clone() });
                    }
                    return Err(PostureError::NonFinite { motion: id.clone() });
                }
            };
            p.angles_deg.insert(id.clone(), deg);
        }
        let warnings = p.validate(catalog)?;
        Ok((p, warnings))
    }

    /// The posture file text (pretty JSON, sorted, with every angle given).
    pub fn to_json(&self) -> String {
        let mut angles = Map::new();
        for (id, &deg) in &self.angles_deg {
            angles.insert(id.clone(), Value::from(deg));
        }
        let mut top = Map::new();
        top.insert("version".into(), Value::from(POSTURE_VERSION));
        if let Some(d) = &self.description {
            top.insert("description".into(), Value::from(d.as_str()));
        }
        if self.anatomical {
            top.insert("from".into(), Value::from("anatomical"));
        }
        top.insert("angles".into(), Value::Object(angles));
        let mut text = serde_json::to_string_pretty(&Value::Object(top)).unwrap_or_default();
        text.push('\n');
        text
    }

    /// The URL fragment: `#pose=` and `id:deg` pairs, degrees rounded to 2 decimals, only motions
    /// whose rounded angle is not zero, sorted by id.
    pub fn to_fragment(&self) -> String {
        let items: Vec<String> = self
            .angles_deg
            .iter()
            .filter_map(|(id, &deg)| {
                let r = (deg * 100.0).round() / 100.0;
                (r != 0.0 && r.is_finite()).then(|| format!("{id}:{r}"))
            })
            .collect();
        format!("#pose={}", items.join(","))
    }

    /// Parse and validate a URL fragment (with or without the leading `#`).
    pub fn from_fragment(
        fragment: &str,
        catalog: &Catalog,
    ) -> Result<(Posture, Vec<RangeWarning>), PostureError> {
        let s = fragment.strip_prefix('#').unwrap_or(fragment);
        let body = s
            .strip_prefix("pose=")
            .ok_or_else(|| PostureError::Fragment("it should start with `pose=`".into()))?;
        let mut p = Posture::new();
        for item in body.split(',').filter(|i| !i.is_empty()) {
            let (id, deg) = item.split_once(':').ok_or_else(|| {
                PostureError::Fragment(format!("'{item}' should be <motion>:<degrees>"))
            })?;
            if catalog.motion(id).is_none() {
                return Err(PostureError::UnknownMotion { motion: id.into() });
            }
            let deg: f64 = deg
                .parse()
                .map_err(|_| PostureError::NonFinite { motion: id.into() })?;
            if p.angles_deg.insert(id.to_owned(), deg).is_some() {
                return Err(PostureError::Fragment(format!("'{id}' is given twice")));
            }
        }
        let warnings = p.validate(catalog)?;
        Ok((p, warnings))
    }

    /// The mirror image: left and right swap; a midline motion keeps or negates its angle as its
    /// joint file says (neck axial rotation to the left becomes rotation to the right).
    pub fn mirrored(&self, catalog: &Catalog) -> Posture {
        let angles_deg = self
            .angles_deg
            .iter()
            .map(|(id, &deg)| {
                let other = mirror_name(id);
                if other != *id {
                    (other, deg)
                } else {
                    let negate = catalog
                        .motion(id)
                        .is_some_and(|m| m.mirror == MirrorRule::Negate);
                    (other, if negate { -deg } else { deg })
                }
            })
            .collect();
        Posture {
            description: self.description.clone(),
            angles_deg,
            anatomical: self.anatomical,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fragments_round_to_two_decimals_and_drop_zeros() {
        let p = Posture::new()
            .with("wrist_r.flexion", 0.004)
            .with("hip_r.flexion", 0.1 + 0.2)
            .with("elbow_l.flexion", -0.0)
            .with("knee_l.flexion", 12.345)
            .with("neck.flexion", -7.0);
        assert_eq!(
            p.to_fragment(),
            "#pose=hip_r.flexion:0.3,knee_l.flexion:12.35,neck.flexion:-7"
        );
        assert_eq!(Posture::new().to_fragment(), "#pose=");
    }

    #[test]
    fn every_preset_is_valid_json_of_version_1() {
        let cat = Catalog::builtin().expect("joints load");
        for (name, text) in PRESET_FILES {
            let (p, _) = Posture::from_json(text.as_bytes(), &cat).expect(name);
            let (again, _) = Posture::from_json(p.to_json().as_bytes(), &cat).expect(name);
            assert_eq!(again, p, "{name}");
        }
    }

    /// An anatomical posture on a model whose reference posture is abducted 42.1 deg at the right
    /// shoulder and flexed 2.2 at the right knee (the A-pose body): each angle less the reference's,
    /// the shoulder it leaves out brought to 0 anatomically, a motion not read back as given.
    #[test]
    fn an_anatomical_posture_counts_from_the_models_reference() {
        let cat = Catalog::builtin().expect("joints load");
        let text = br#"{"version": 1, "from": "anatomical",
            "angles": {"knee_r.flexion": 90, "knee_r.internal_rotation": 10}}"#;
        let (p, warnings) = Posture::from_json(text, &cat).expect("reads");
        assert!(p.anatomical && warnings.is_empty());
        let reference: BTreeMap<String, f64> = [
            ("shoulder_r.abduction".to_string(), 42.1),
            ("knee_r.flexion".to_string(), 2.2),
            ("hip_r.flexion".to_string(), 0.0),
        ]
        .into();
        let q = p.on_reference(&cat, &reference);
        assert!(!q.anatomical);
        let want: BTreeMap<String, f64> = [
            ("knee_r.flexion".to_string(), 90.0 - 2.2),
            ("knee_r.internal_rotation".to_string(), 10.0),
            ("shoulder_r.abduction".to_string(), -42.1),
        ]
        .into();
        assert_eq!(q.angles_deg, want);
        // Not anatomical: as it is.
        let rel = Posture::new().with("knee_r.flexion", 90.0);
        assert_eq!(rel.on_reference(&cat, &reference), rel);
        // The file round trip keeps where it counts from; an unknown origin is refused by name.
        let (again, _) = Posture::from_json(p.to_json().as_bytes(), &cat).expect("json");
        assert_eq!(again, p);
        let e = Posture::from_json(br#"{"version": 1, "from": "seated", "angles": {}}"#, &cat)
            .expect_err("from");
        assert!(
            matches!(e, PostureError::Field { ref field, .. } if field == "from"),
            "{e}"
        );
    }

    #[test]
    fn bad_fragments_say_why() {
        let cat = Catalog::builtin().expect("joints load");
        let e = Posture::from_fragment("#knee_r.flexion:3", &cat).expect_err("prefix");
        assert!(matches!(e, PostureError::Fragment(_)));
        let e = Posture::from_fragment("#pose=knee_r.flexion", &cat).expect_err("no colon");
        assert!(e.to_string().contains("<motion>:<degrees>"));
        let e = Posture::from_fragment("#pose=knee_r.flexion:1,knee_r.flexion:2", &cat)
            .expect_err("twice");
        assert!(e.to_string().contains("twice"));
        let e = Posture::from_fragment("#pose=patella_r.flexion:10", &cat).expect_err("coupled");
        assert!(matches!(e, PostureError::Coupled { .. }));
    }
}
