//! The skeleton: joints evaluated on a model's landmarks (axes in the world frame of the reference
//! posture) and the kinematic tree of segments.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::{Point3, Unit, Vector3};

use super::catalog::Catalog;
use super::spec::{AxisSpec, DirRef, DirectionSpec, MotionSpec, PointSpec};

/// Segments that move rigidly with a parent, with no joint between them (`docs/binding.md`): the
/// pelvis, clavicles and scapulae with the trunk (the shoulder girdle is held fixed), the fibulae
/// with the tibiae.
pub const RIGID_ATTACHMENTS: [(&str, &str); 7] = [
    ("pelvis", "trunk"),
    ("clavicle_r", "trunk"),
    ("clavicle_l", "trunk"),
    ("scapula_r", "trunk"),
    ("scapula_l", "trunk"),
    ("fibula_r", "tibia_r"),
    ("fibula_l", "tibia_l"),
];

/// The root of the kinematic tree; it does not move.
pub const ROOT_SEGMENT: &str = "trunk";

#[derive(Debug, thiserror::Error)]
pub enum SkeletonError {
    #[error(
        "landmark '{landmark}' is missing from the binding; joint '{joint}' needs it for {motion}"
    )]
    MissingLandmark {
        landmark: String,
        joint: String,
        motion: String,
    },
    #[error("segment '{segment}' is missing from the binding; joint '{joint}' needs it")]
    MissingSegment { segment: String, joint: String },
    #[error("joint '{joint}', {motion}: the axis is degenerate ({reason})")]
    DegenerateAxis {
        joint: String,
        motion: String,
        reason: &'static str,
    },
    #[error("motion '{motion}' is coupled to '{driver}', which no joint defines")]
    UnknownCoupling { motion: String, driver: String },
    #[error("segment '{segment}' has two parents, '{first}' and '{second}'")]
    TwoParents {
        segment: String,
        first: String,
        second: String,
    },
    #[error("segment '{segment}' is not connected to the root segment '{ROOT_SEGMENT}'")]
    Unrooted { segment: String },
}

/// A motion axis in the world frame of the reference posture: a point on it and its unit direction
/// (positive angles turn right-handed about it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    pub point: Point3<f64>,
    pub direction: Unit<Vector3<f64>>,
}

/// One articulation: the distal segment turns relative to the proximal about `axes`, composed in
/// this order (the joint's ISB rotation order).
#[derive(Clone, Debug, PartialEq)]
pub struct Articulation {
    /// The joint (`hip_r`, `neck`) and the level within it (`hip_r`, `c1_c2`).
    pub joint: String,
    pub level: String,
    pub proximal: usize,
    pub distal: usize,
    /// (index into [`Skeleton::motions`], axis).
    pub axes: Vec<(usize, Axis)>,
}

/// A segment of the tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    pub name: String,
    pub parent: Option<usize>,
    /// The articulation that moves it relative to its parent (`None`: rigid with the parent).
    pub articulation: Option<usize>,
}

/// How a motion's angle reaches the articulations.
#[derive(Clone, Debug, PartialEq)]
pub enum Drive {
    /// Set by the posture.
    Free,
    /// `ratio` x the angle of motion `driver`.
    Coupled { driver: usize, ratio: f64 },
}

#[derive(Clone, Debug, PartialEq)]
pub struct Motion {
    pub spec: MotionSpec,
    pub joint: String,
    pub drive: Drive,
    /// The articulations with an axis for this motion (several for a distributed neck motion; how
    /// the angle is shared is in `spec.distribution`).
    pub levels: Vec<usize>,
}

/// Joints evaluated on one model: the tree, the motions and their axes.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    /// Parents before children; `segments[0]` is the root.
    pub segments: Vec<Segment>,
    pub articulations: Vec<Articulation>,
    pub motions: Vec<Motion>,
}

impl Skeleton {
    /// Evaluate `catalog` on landmark positions (mm, reference posture). `bound_segments` are the
    /// segments the binding defines; each segment a joint names must be among them.
    pub fn build(
        catalog: &Catalog,
        landmarks: &BTreeMap<String, [f64; 3]>,
        bound_segments: &BTreeSet<String>,
    ) -> Result<Skeleton, SkeletonError> {
        // Motions first, so that articulations can refer to them by index.
        let mut motions: Vec<Motion> = Vec::new();
        for j in &catalog.joints {
            for m in &j.motions {
                motions.push(Motion {
                    spec: m.clone(),
                    joint: j.joint.clone(),
                    drive: Drive::Free,
                    levels: Vec::new(),
                });
            }
        }
        let index: BTreeMap<String, usize> = motions
            .iter()
            .enumerate()
            .map(|(i, m)| (m.spec.id.clone(), i))
            .collect();
        for m in motions.iter_mut() {
            if let Some(c) = m.spec.coupled.clone() {
                let driver = *index
                    .get(&c.to)
                    .ok_or_else(|| SkeletonError::UnknownCoupling {
                        motion: m.spec.id.clone(),
                        driver: c.to.clone(),
                    })?;
                m.drive = Drive::Coupled {
                    driver,
                    ratio: c.ratio,
                };
            }
        }

        let mut names: Vec<String> = vec![ROOT_SEGMENT.to_owned()];
        let mut parent_of: BTreeMap<String, (String, Option<usize>)> = BTreeMap::new();
        let need_segment = |s: &str, joint: &str| {
            if bound_segments.contains(s) {
                Ok(())
            } else {
                Err(SkeletonError::MissingSegment {
                    segment: s.to_owned(),
                    joint: joint.to_owned(),
                })
            }
        };
        let mut set_parent = |child: &str, parent: &str, art: Option<usize>| {
            if let Some((first, _)) = parent_of.get(child) {
                return Err(SkeletonError::TwoParents {
                    segment: child.to_owned(),
                    first: first.clone(),
                    second: parent.to_owned(),
                });
            }
            parent_of.insert(child.to_owned(), (parent.to_owned(), art));
            Ok(())
        };

        let mut articulations: Vec<(String, String, Articulation)> = Vec::new();
        for j in &catalog.joints {
            for level in j.articulations() {
                need_segment(&level.proximal, &j.joint)?;
                need_segment(&level.distal, &j.joint)?;
                let mut raw: BTreeMap<&str, (Point3<f64>, Vector3<f64>)> = BTreeMap::new();
                // Axes without cross references first, then the cross products that use them.
                let mut keys: Vec<(&String, &AxisSpec)> = level.axes.iter().collect();
                keys.sort_by_key(|(_, a)| !a.motion_refs().is_empty());
                for (m, axis) in keys {
                    let ctx = Ctx {
                        joint: &j.joint,
                        motion: m,
                        landmarks,
                    };
                    let value = ctx.axis(axis, &raw)?;
                    raw.insert(m, value);
                }
                // Gram-Schmidt in rotation order: later axes perpendicular to earlier ones.
                let mut axes: Vec<(usize, Axis)> = Vec::new();
                for (m, &(point, d)) in j
                    .rotation_order
                    .iter()
                    .filter_map(|m| raw.get(m.as_str()).map(|v| (m, v)))
                {
                    let mut v = d;
                    for (_, a) in &axes {
                        v -= a.direction.into_inner() * a.direction.dot(&v);
                    }
                    let degenerate = |reason| SkeletonError::DegenerateAxis {
                        joint: j.joint.clone(),
                        motion: m.clone(),
                        reason,
                    };
                    if !(d.norm() > 1e-9 && d.norm().is_finite()) {
                        return Err(degenerate("its two points coincide"));
                    }
                    if v.norm() < 0.05 * d.norm() {
                        return Err(degenerate("it is parallel to an earlier axis of the joint"));
                    }
                    let mi = *index
                        .get(m.as_str())
                        .ok_or_else(|| degenerate("it is not a motion of its joint"))?;
                    motions[mi].levels.push(articulations.len());
                    axes.push((
                        mi,
                        Axis {
                            point,
                            direction: Unit::new_normalize(v),
                        },
                    ));
                }
                articulations.push((
                    level.proximal.clone(),
                    level.distal.clone(),
                    Articulation {
                        joint: j.joint.clone(),
                        level: level.name.clone(),
                        proximal: 0,
                        distal: 0,
                        axes,
                    },
                ));
            }
        }
        for (i, (p, d, _)) in articulations.iter().enumerate() {
            set_parent(d, p, Some(i))?;
        }
        for (child, parent) in RIGID_ATTACHMENTS {
            if bound_segments.contains(child) {
                set_parent(child, parent, None)?;
            }
        }
        // Order parents before children, from the root.
        let mut parent_idx: Vec<Option<usize>> = vec![None];
        let mut art_of: Vec<Option<usize>> = vec![None];
        let mut frontier = 0;
        while frontier < names.len() {
            let current = names[frontier].clone();
            for (child, (parent, art)) in &parent_of {
                if *parent == current {
                    names.push(child.clone());
                    parent_idx.push(Some(frontier));
                    art_of.push(*art);
                }
            }
            frontier += 1;
        }
        if let Some(child) = parent_of.keys().find(|c| !names.contains(c)) {
            return Err(SkeletonError::Unrooted {
                segment: child.clone(),
            });
        }
        let seg_index: BTreeMap<&str, usize> = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.as_str(), i))
            .collect();
        let find = |name: &str| {
            seg_index
                .get(name)
                .copied()
                .ok_or_else(|| SkeletonError::Unrooted {
                    segment: name.to_owned(),
                })
        };
        let articulations: Vec<Articulation> = articulations
            .into_iter()
            .map(|(p, d, mut a)| {
                a.proximal = find(&p)?;
                a.distal = find(&d)?;
                Ok(a)
            })
            .collect::<Result<_, SkeletonError>>()?;
        let segments = names
            .iter()
            .zip(parent_idx)
            .zip(art_of)
            .map(|((n, parent), articulation)| Segment {
                name: n.clone(),
                parent,
                articulation,
            })
            .collect();
        Ok(Skeleton {
            segments,
            articulations,
            motions,
        })
    }

    pub fn segment_index(&self, name: &str) -> Option<usize> {
        self.segments.iter().position(|s| s.name == name)
    }

    pub fn motion_index(&self, id: &str) -> Option<usize> {
        self.motions.iter().position(|m| m.spec.id == id)
    }

    /// The axis of a motion at its (first) level, in the reference world frame.
    pub fn axis(&self, motion: &str) -> Option<Axis> {
        let mi = self.motion_index(motion)?;
        self.articulations
            .iter()
            .flat_map(|a| a.axes.iter())
            .find(|(m, _)| *m == mi)
            .map(|(_, a)| *a)
    }
}

/// How far off a motion's axis a neutral direction must be to be read (sine of the angle).
const OFF_AXIS: f64 = 0.25;

impl Skeleton {
    /// The anatomical angle (degrees) of every motion with a `neutral` in its joint file, in the
    /// posture that `landmarks` show: the angle about the motion's axis, evaluated on these
    /// landmarks, from the proximal to the distal neutral direction (both projected onto the plane
    /// perpendicular to the axis). For a model as loaded, this is its reference posture (an A-pose
    /// body reads about 45 degrees of shoulder abduction). Motions without a neutral are left out,
    /// and so are those whose neutral directions lie within about 15 degrees of the axis.
    pub fn anatomical_angles_deg(
        catalog: &Catalog,
        landmarks: &BTreeMap<String, [f64; 3]>,
        bound_segments: &BTreeSet<String>,
    ) -> Result<BTreeMap<String, f64>, SkeletonError> {
        let skeleton = Skeleton::build(catalog, landmarks, bound_segments)?;
        let mut out = BTreeMap::new();
        for (j, m) in catalog.motions() {
            let (Some(n), Some(axis)) = (&m.neutral, skeleton.axis(&m.id)) else {
                continue;
            };
            let ctx = Ctx {
                joint: &j.joint,
                motion: &m.id,
                landmarks,
            };
            let none = BTreeMap::new();
            let u = axis.direction.into_inner();
            let flat = |v: Vector3<f64>| v - u * u.dot(&v);
            let (p0, d0) = (
                ctx.direction(&n.proximal, &none)?,
                ctx.direction(&n.distal, &none)?,
            );
            if p0.norm() < 1e-9 || d0.norm() < 1e-9 {
                return Err(SkeletonError::DegenerateAxis {
                    joint: j.joint.clone(),
                    motion: m.id.clone(),
                    reason: "a neutral direction joins two coincident points",
                });
            }
            let (p, d) = (flat(p0), flat(d0));
            // A direction within about 15 deg of the axis has no angle worth reading about it (the
            // coarse body's radial styloid lies near its radial head, along the forearm): the
            // motion is left out, as one without a neutral.
            if p.norm() < OFF_AXIS * p0.norm() || d.norm() < OFF_AXIS * d0.norm() {
                continue;
            }
            let angle = u.dot(&p.cross(&d)).atan2(p.dot(&d));
            out.insert(m.id.clone(), angle.to_degrees());
        }
        Ok(out)
    }
}

struct Ctx<'a> {
    joint: &'a str,
    motion: &'a str,
    landmarks: &'a BTreeMap<String, [f64; 3]>,
}

impl Ctx<'_> {
    fn landmark(&self, name: &str) -> Result<Point3<f64>, SkeletonError> {
        self.landmarks
            .get(name)
            .map(|p| Point3::new(p[0], p[1], p[2]))
            .ok_or_else(|| SkeletonError::MissingLandmark {
                landmark: name.to_owned(),
                joint: self.joint.to_owned(),
                motion: self.motion.to_owned(),
            })
    }

    fn point(&self, p: &PointSpec) -> Result<Point3<f64>, SkeletonError> {
        let names = p.landmarks();
        let mut sum = Vector3::zeros();
        for n in &names {
            sum += self.landmark(n)?.coords;
        }
        Ok(Point3::from(sum / names.len().max(1) as f64))
    }

    fn direction(
        &self,
        d: &DirectionSpec,
        raw: &BTreeMap<&str, (Point3<f64>, Vector3<f64>)>,
    ) -> Result<Vector3<f64>, SkeletonError> {
        match d {
            DirectionSpec::Points { from, to } => Ok(self.point(to)? - self.point(from)?),
            DirectionSpec::Cross { cross } => {
                let [a, b] = &**cross;
                let v = |r: &DirRef| match r {
                    DirRef::Motion(m) => raw.get(m.as_str()).map(|x| x.1).ok_or_else(|| {
                        SkeletonError::DegenerateAxis {
                            joint: self.joint.to_owned(),
                            motion: self.motion.to_owned(),
                            reason: "it refers to a motion without an axis at this level",
                        }
                    }),
                    DirRef::Direction(d) => self.direction(d, raw),
                };
                let (a, b) = (v(a)?, v(b)?);
                let c = a.cross(&b);
                if c.norm() < 0.05 * a.norm() * b.norm() {
                    return Err(SkeletonError::DegenerateAxis {
                        joint: self.joint.to_owned(),
                        motion: self.motion.to_owned(),
                        reason: "the two directions of its cross product are parallel",
                    });
                }
                Ok(c)
            }
        }
    }

    fn axis(
        &self,
        a: &AxisSpec,
        raw: &BTreeMap<&str, (Point3<f64>, Vector3<f64>)>,
    ) -> Result<(Point3<f64>, Vector3<f64>), SkeletonError> {
        match (&a.through, &a.point, &a.direction) {
            (Some([p, q]), _, _) => {
                let (p, q) = (self.point(p)?, self.point(q)?);
                Ok((Point3::from((p.coords + q.coords) / 2.0), q - p))
            }
            (None, Some(p), Some(d)) => Ok((self.point(p)?, self.direction(d, raw)?)),
            _ => Err(SkeletonError::DegenerateAxis {
                joint: self.joint.to_owned(),
                motion: self.motion.to_owned(),
                reason: "it has neither `through` nor `point` and `direction`",
            }),
        }
    }
}
