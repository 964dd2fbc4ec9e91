//! Anatomical postures on a model: the angles from the model's reference posture at which its
//! landmarks read a posture's anatomical angles.
//!
//! A model's reference posture reads back as anatomical angles (`Skeleton::anatomical_angles_deg`:
//! each motion's planar angle about its own axis from its neutral directions). Taking those off an
//! anatomical posture's angles is exact for a hinge, but not for a joint turned about two or three
//! axes at rest: the A-pose body's shoulders stand flexed 9.3, abducted 42.1 and internally rotated
//! 30.6 deg, and the motions, turned one after another about their own axes, do not commute (taken
//! off, a seated occupant's shoulders read 4.0 deg of adduction, 8.6 of internal rotation and no
//! flexion where the preset asks for 20; measured). So the angles are solved for: Gauss-Newton on
//! the readings of the posed landmarks, from the subtraction, with a finite-difference Jacobian.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::{DMatrix, DVector, Point3};

use super::{Catalog, ModelSkeletonError, Posture, PostureError, Skeleton};
use crate::anatomy::Binding;
use crate::model::FeModel;

/// How closely the solve aims to meet the posture's angles, degrees.
pub const ANATOMICAL_TOL_DEG: f64 = 1e-6;
/// How far off a reading may end before its motion counts as unmet, degrees.
const MET_DEG: f64 = 1e-3;
/// The finite-difference step, degrees.
const STEP_DEG: f64 = 1e-4;
/// The largest change of one angle in one iteration, degrees.
const MAX_MOVE_DEG: f64 = 20.0;
/// The most iterations.
const ITERATIONS: usize = 40;

/// An anatomical posture as angles from the reference posture, and the motions whose anatomical
/// angle it could not meet there (their reading undefined in that posture, as hip abduction at 90
/// deg of flexion, where the thigh lies along the abduction axis; or more than 1e-3 deg off), with
/// the angle read (None: undefined).
#[derive(Clone, Debug, PartialEq)]
pub struct SolvedAnatomical {
    pub posture: Posture,
    pub unmet: Vec<(String, Option<f64>)>,
}

impl Skeleton {
    /// `posture` (angles from the anatomical position, every motion read back that it leaves out
    /// at 0 there) as angles from this skeleton's reference posture, the model's landmarks
    /// `landmarks` (at rest, each on the segment `landmark_segment` names) reading the posture's
    /// angle for every motion they read in it. Motions the reference does not read back keep their
    /// angles (from their neutral either way). A posture that is not anatomical is returned as it
    /// is.
    pub fn solve_anatomical(
        &self,
        catalog: &Catalog,
        landmarks: &BTreeMap<String, [f64; 3]>,
        landmark_segment: &BTreeMap<String, String>,
        bound_segments: &BTreeSet<String>,
        posture: &Posture,
    ) -> Result<SolvedAnatomical, PostureError> {
        if !posture.anatomical {
            return Ok(SolvedAnatomical {
                posture: posture.clone(),
                unmet: Vec::new(),
            });
        }
        let read = |p: &Posture| -> Result<BTreeMap<String, f64>, PostureError> {
            let pose = self.forward(p)?;
            let moved: BTreeMap<String, [f64; 3]> = landmarks
                .iter()
                .map(|(name, &x)| {
                    let t = landmark_segment
                        .get(name)
                        .and_then(|s| pose.world_from(self, s));
                    let y = t.map_or(x, |t| {
                        let q = t * Point3::from(x);
                        [q.x, q.y, q.z]
                    });
                    (name.clone(), y)
                })
                .collect();
            Skeleton::anatomical_angles_deg(catalog, &moved, bound_segments).map_err(|e| {
                PostureError::Field {
                    field: "from".into(),
                    reason: format!("the posed landmarks do not read back: {e}"),
                }
            })
        };
        let reference = read(&Posture::new())?;
        let unknowns: Vec<&String> = reference
            .keys()
            .filter(|id| catalog.motion(id).is_some_and(|m| m.coupled.is_none()))
            .collect();
        let target = |id: &str| posture.angles_deg.get(id).copied().unwrap_or(0.0);
        let mut p = posture.on_reference(catalog, &reference);
        let mut now = read(&p)?;
        for _ in 0..ITERATIONS {
            let rows: Vec<&String> = unknowns
                .iter()
                .copied()
                .filter(|id| now.contains_key(*id))
                .collect();
            let e = DVector::from_iterator(rows.len(), rows.iter().map(|id| now[*id] - target(id)));
            if e.amax() <= ANATOMICAL_TOL_DEG {
                break;
            }
            let mut jac = DMatrix::zeros(rows.len(), unknowns.len());
            for (c, id) in unknowns.iter().enumerate() {
                let mut q = p.clone();
                *q.angles_deg.entry((*id).clone()).or_insert(0.0) += STEP_DEG;
                let g = read(&q)?;
                for (r, rid) in rows.iter().enumerate() {
                    if let Some(v) = g.get(*rid) {
                        jac[(r, c)] = (v - now[*rid]) / STEP_DEG;
                    }
                }
            }
            let Ok(dx) = jac.svd(true, true).solve(&(-e), 1e-9) else {
                break;
            };
            let scale = (MAX_MOVE_DEG / dx.amax().max(MAX_MOVE_DEG)).min(1.0);
            for (c, id) in unknowns.iter().enumerate() {
                *p.angles_deg.entry((*id).clone()).or_insert(0.0) += scale * dx[c];
            }
            now = read(&p)?;
        }
        let unmet = unknowns
            .iter()
            .filter_map(|id| match now.get(*id) {
                Some(&v) if (v - target(id)).abs() <= MET_DEG => None,
                got => Some(((*id).clone(), got.copied())),
            })
            .collect();
        Ok(SolvedAnatomical { posture: p, unmet })
    }

    /// [`Skeleton::solve_anatomical`] on `model` under `binding` as loaded.
    pub fn solve_anatomical_on_model(
        catalog: &Catalog,
        model: &FeModel,
        binding: &Binding,
        posture: &Posture,
    ) -> Result<SolvedAnatomical, ModelSkeletonError> {
        let skeleton = Skeleton::on_model(catalog, model, binding)?;
        let nodes = binding.segment_nodes(model)?;
        let landmarks = binding.landmarks_on(model)?;
        let on = binding.landmark_segments(model, &nodes);
        let bound: BTreeSet<String> = binding.segments.keys().cloned().collect();
        Ok(skeleton.solve_anatomical(catalog, &landmarks, &on, &bound, posture)?)
    }
}
