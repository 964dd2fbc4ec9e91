//! The positioner: a model, its binding and the joints prepared once into a blend table; every
//! posture is then forward kinematics plus one pass over the table.

use std::collections::BTreeMap;

use super::cache::{self, CacheError};
use super::prepare::{
    prepare_with_homes, prepare_with_progress, PrepareError, PrepareOptions, Prepared, Region,
};
use super::rotational::{pose_rotation_aware, RegionFrame};
use super::table::{Affine, PoseError};
use super::untangle::{refine_positions, RefineReport};
use crate::anatomy::{AnatomyError, Binding, SegmentNodes};
use crate::kinematics::{
    Catalog, ModelSkeletonError, PointSpec, Pose, Posture, PostureError, Skeleton,
};
use crate::model::FeModel;
use nalgebra::{Isometry3, Point3};

#[derive(Debug, thiserror::Error)]
pub enum PositionerError {
    #[error(transparent)]
    Skeleton(#[from] ModelSkeletonError),
    #[error(transparent)]
    Anatomy(#[from] AnatomyError),
    #[error("joint {joint}: its region centre names landmark '{landmark}', which the binding does not define")]
    MissingLandmark { joint: String, landmark: String },
    #[error(
        "segment '{segment}' of the binding is in no joint of the catalog, so nothing moves it"
    )]
    SegmentNotInTree { segment: String },
    #[error(transparent)]
    Prepare(#[from] PrepareError),
    #[error(transparent)]
    Posture(#[from] PostureError),
    #[error(transparent)]
    Pose(#[from] PoseError),
    #[error(transparent)]
    Cache(#[from] CacheError),
}

/// A prepared model: the skeleton and the blend table.
pub struct Positioner {
    pub skeleton: Skeleton,
    pub prepared: Prepared,
    /// The regions, named by joint, in the order of `prepared.regions`.
    pub regions: Vec<Region>,
    /// Per region, what the rotation-aware blend needs.
    pub frames: Vec<RegionFrame>,
    /// The segment of every bone node (by node index).
    pub bone: Vec<Option<u32>>,
    /// The fingerprint of the preparation's inputs (see [`super::cache`]).
    pub fingerprint: u64,
}

/// How region nodes follow the bones.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Blend {
    /// `Σ_s T_s h_s(x)`: exactly the paper's dual kriging of the posed control points.
    #[default]
    Kriging,
    /// The kriged segment weights applied to the joint's rotation (see [`pose_rotation_aware`]).
    RotationAware,
}

impl Blend {
    /// The other blend (kriging for rotation-aware and back).
    pub fn other(self) -> Self {
        match self {
            Blend::Kriging => Blend::RotationAware,
            Blend::RotationAware => Blend::Kriging,
        }
    }
}

fn point(
    p: &PointSpec,
    landmarks: &BTreeMap<String, [f64; 3]>,
    joint: &str,
) -> Result<[f64; 3], PositionerError> {
    p.position(landmarks)
        .map_err(|landmark| PositionerError::MissingLandmark {
            joint: joint.to_string(),
            landmark: landmark.to_string(),
        })
}

/// The segment (index into the skeleton's segments) of every bone node, and the bound segments
/// that are in no joint of the skeleton (their nodes get no segment).
pub fn bone_segments(
    model: &FeModel,
    nodes: &SegmentNodes,
    skeleton: &Skeleton,
) -> (Vec<Option<u32>>, Vec<String>) {
    let mut bone = vec![None; model.nodes.len()];
    let mut outside = Vec::new();
    for (name, list) in &nodes.by_segment {
        let Some(s) = skeleton.segment_index(name) else {
            outside.push(name.clone());
            continue;
        };
        for &i in list {
            if let Some(slot) = bone.get_mut(i) {
                *slot = Some(s as u32);
            }
        }
    }
    (bone, outside)
}

/// The segment transforms of a pose as the blend table takes them (3x4, row-major).
pub fn affines(pose: &Pose) -> Vec<Affine> {
    isometries_to_affines(&pose.world_from_segment)
}

fn isometries_to_affines(isos: &[Isometry3<f64>]) -> Vec<Affine> {
    isos.iter()
        .map(|iso| {
            let m = iso.to_homogeneous();
            [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)], m[(r, 3)]])
        })
        .collect()
}

/// What a preparation reads, besides the options: evaluated once per model.
struct Inputs {
    skeleton: Skeleton,
    bone: Vec<Option<u32>>,
    regions: Vec<Region>,
    frames: Vec<RegionFrame>,
    positions: Vec<[f64; 3]>,
}

impl Inputs {
    fn of(
        catalog: &Catalog,
        model: &FeModel,
        binding: &Binding,
    ) -> Result<Inputs, PositionerError> {
        let skeleton = Skeleton::on_model(catalog, model, binding)?;
        let landmarks = binding.landmarks_on(model)?;
        let nodes = binding.segment_nodes(model)?;
        let (bone, outside) = bone_segments(model, &nodes, &skeleton);
        if let Some(segment) = outside.into_iter().next() {
            return Err(PositionerError::SegmentNotInTree { segment });
        }
        let mut regions = Vec::new();
        let mut frames = Vec::new();
        for j in &catalog.joints {
            if let Some(r) = &j.region {
                let centre = point(&r.centre, &landmarks, &j.joint)?;
                regions.push(Region {
                    name: j.joint.clone(),
                    centre,
                    radius: r.radius_mm,
                });
                // The proximal segment: the joint's, or the level nearest the trunk.
                let levels = j.levels.as_deref().unwrap_or(&[]);
                let name = j.proximal.clone().or_else(|| {
                    levels
                        .iter()
                        .find(|l| !levels.iter().any(|m| m.distal == l.proximal))
                        .map(|l| l.proximal.clone())
                });
                let proximal = name
                    .as_deref()
                    .and_then(|n| skeleton.segment_index(n))
                    .ok_or_else(|| PositionerError::SegmentNotInTree {
                        segment: name
                            .clone()
                            .unwrap_or_else(|| format!("(proximal of {})", j.joint)),
                    })?;
                frames.push(RegionFrame {
                    centre,
                    proximal: proximal as u32,
                });
            }
        }
        Ok(Inputs {
            skeleton,
            bone,
            regions,
            frames,
            positions: model.positions(),
        })
    }

    fn fingerprint(&self, options: &PrepareOptions) -> u64 {
        cache::fingerprint(
            &self.positions,
            &self.bone,
            self.skeleton.segments.len(),
            &self.regions,
            options,
        )
    }

    fn into_positioner(self, prepared: Prepared, fingerprint: u64) -> Positioner {
        Positioner {
            skeleton: self.skeleton,
            prepared,
            regions: self.regions,
            frames: self.frames,
            bone: self.bone,
            fingerprint,
        }
    }
}

impl Positioner {
    /// Evaluate the joints on the model, find every joint's transitional region (its `region` in
    /// `joints/`), and prepare the blend table.
    pub fn prepare(
        catalog: &Catalog,
        model: &FeModel,
        binding: &Binding,
        options: &PrepareOptions,
    ) -> Result<Positioner, PositionerError> {
        Self::prepare_with_progress(catalog, model, binding, options, &mut |_, _| {})
    }

    /// As [`Positioner::prepare`], calling `progress(done, total)` as region solves finish.
    pub fn prepare_with_progress(
        catalog: &Catalog,
        model: &FeModel,
        binding: &Binding,
        options: &PrepareOptions,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Positioner, PositionerError> {
        let inputs = Inputs::of(catalog, model, binding)?;
        let prepared = prepare_with_progress(
            &inputs.positions,
            &inputs.bone,
            inputs.skeleton.segments.len(),
            &inputs.regions,
            options,
            progress,
        )?;
        let fp = inputs.fingerprint(options);
        Ok(inputs.into_positioner(prepared, fp))
    }

    /// A positioner from a table prepared earlier ([`Positioner::cache_bytes`]), refused unless it was
    /// made from this model, binding, joint set and options.
    pub fn from_cache(
        catalog: &Catalog,
        model: &FeModel,
        binding: &Binding,
        options: &PrepareOptions,
        bytes: &[u8],
    ) -> Result<Positioner, PositionerError> {
        let inputs = Inputs::of(catalog, model, binding)?;
        let fp = inputs.fingerprint(options);
        let prepared = cache::from_bytes(bytes, fp, model.nodes.len())?;
        if prepared.table.segments != inputs.skeleton.segments.len()
            || prepared.regions.len() != inputs.regions.len()
        {
            return Err(PositionerError::Cache(CacheError::Invalid(
                "segment or region count differs from the model's".into(),
            )));
        }
        Ok(inputs.into_positioner(prepared, fp))
    }

    /// The prepared table as bytes (see [`super::cache`]), for [`Positioner::from_cache`].
    pub fn cache_bytes(&self) -> Vec<u8> {
        cache::to_bytes(&self.prepared, self.fingerprint)
    }

    /// The segment transforms of a posture, as the table takes them.
    pub fn transforms(&self, posture: &Posture) -> Result<Vec<Affine>, PositionerError> {
        Ok(affines(&self.skeleton.forward(posture)?))
    }

    /// Node positions (aligned with the model's nodes) in a posture.
    pub fn pose(&self, posture: &Posture) -> Result<Vec<[f64; 3]>, PositionerError> {
        self.pose_with(posture, Blend::Kriging)
    }

    /// Node positions in a posture with the given blend.
    pub fn pose_with(
        &self,
        posture: &Posture,
        blend: Blend,
    ) -> Result<Vec<[f64; 3]>, PositionerError> {
        let mut out = Vec::new();
        self.pose_transforms_into(&self.transforms(posture)?, blend, &mut out)?;
        Ok(out)
    }

    /// Node positions in a posture reached in `steps` equal steps, the soft tissue re-kriged from
    /// where the previous step left it (the paper's incremental positioning, automated): each step
    /// is a small rotation, which a blend of the segments' motions follows without the shrinkage a
    /// single large one causes. The first step uses the prepared table; every later one solves again
    /// the regions whose segments move relative to each other in that step (the others move
    /// rigidly). Every node keeps the home segment of the prepared table: the tissue outside the
    /// regions moves rigidly with the bone it hangs on at rest. Posture-dependent, so for exports
    /// and sweeps, not for every slider move. `steps` 1 is [`Positioner::pose_with`].
    pub fn pose_stepped(
        &self,
        posture: &Posture,
        blend: Blend,
        steps: usize,
        options: &PrepareOptions,
    ) -> Result<Vec<[f64; 3]>, PositionerError> {
        self.pose_stepped_each(posture, blend, steps, options, &mut |_, _| true)
    }

    /// As [`Positioner::pose_stepped`], calling `each(k, positions)` after step `k` (1..=steps);
    /// it stops early when `each` returns false. `each` may change the positions: the next step
    /// starts from them (untangling after every step). The positions returned are those of the
    /// last step made.
    pub fn pose_stepped_each(
        &self,
        posture: &Posture,
        blend: Blend,
        steps: usize,
        options: &PrepareOptions,
        each: &mut dyn FnMut(usize, &mut Vec<[f64; 3]>) -> bool,
    ) -> Result<Vec<[f64; 3]>, PositionerError> {
        let steps = steps.max(1);
        let at = |k: usize| -> Result<Pose, PositionerError> {
            let t = k as f64 / steps as f64;
            let p = Posture {
                description: None,
                anatomical: posture.anatomical,
                angles_deg: posture
                    .angles_deg
                    .iter()
                    .map(|(m, a)| (m.clone(), a * t))
                    .collect(),
            };
            Ok(self.skeleton.forward(&p)?)
        };
        let mut prev = at(1)?;
        let mut x = Vec::new();
        self.pose_transforms_into(&affines(&prev), blend, &mut x)?;
        if !each(1, &mut x) {
            return Ok(x);
        }
        let segments = self.skeleton.segments.len();
        for k in 2..=steps {
            let next = at(k)?;
            let delta: Vec<Isometry3<f64>> = next
                .world_from_segment
                .iter()
                .zip(&prev.world_from_segment)
                .map(|(n, p)| n * p.inverse())
                .collect();
            let mut regions = Vec::new();
            let mut frames = Vec::new();
            for (r, f) in self.regions.iter().zip(&self.frames) {
                let moved = |c: [f64; 3]| {
                    let q = prev.world_from_segment[f.proximal as usize] * Point3::from(c);
                    [q.x, q.y, q.z]
                };
                let centre = moved(r.centre);
                if !region_deforms(
                    &x,
                    &self.bone,
                    &delta,
                    centre,
                    r.radius * (1.0 + options.bone_reach),
                ) {
                    continue;
                }
                regions.push(Region {
                    centre,
                    ..r.clone()
                });
                frames.push(RegionFrame {
                    centre: moved(f.centre),
                    proximal: f.proximal,
                });
            }
            let prepared = prepare_with_homes(
                &x,
                &self.bone,
                &self.prepared.home,
                segments,
                &regions,
                options,
            )?;
            let d = isometries_to_affines(&delta);
            x = match blend {
                Blend::Kriging => prepared.table.pose(&d)?,
                Blend::RotationAware => {
                    pose_rotation_aware(&prepared.table, &prepared.region_of, &frames, &d)?
                }
            };
            prev = next;
            if !each(k, &mut x) {
                break;
            }
        }
        Ok(x)
    }

    /// The posture reached in [`steps_for`]`(posture, refine.max_step_deg)` steps, then refined
    /// ([`refine_positions`] aiming at `refine.target`): what `repose pose --stepped DEG
    /// --untangle` and the page's "Refine for export" give. Stepped kriging is sensitive to the
    /// step count near a motion's limit: shoulder abduction 75.5 deg in 8 steps leaves 5 hexes
    /// below 0.2 after the refinement, in 9 none (measured). So when a try leaves a hex inverted or
    /// below the target, the posture is reached again in one step more, up to `refine.tries` tries
    /// in all, and the best kept (fewest inverted hexes, then fewest below the target; the earlier
    /// on a tie). A try that leaves none ends the search: a posture the first try refines cleanly
    /// costs one try, one past the motion's limit all `refine.tries` of them. With
    /// `refine.other_blend`, when every try in `blend` leaves a hex bad, the same tries are made in
    /// the other blend ([`Blend::other`]) and the best of all kept (`blend`'s on a tie): the two
    /// blends put the tissue differently, so near a limit one may refine cleanly where the other
    /// does not (right shoulder abduction 91.1 deg: the eight kriged tries leave a hex at 0.198,
    /// the first rotation-aware try none). A posture `blend` refines cleanly is refined exactly as
    /// without it.
    pub fn pose_refined(
        &self,
        model: &FeModel,
        posture: &Posture,
        blend: Blend,
        options: &PrepareOptions,
        refine: &Refine,
    ) -> Result<RefinedPose, PositionerError> {
        let attempt = |blend: Blend, steps: usize| -> Result<RefinedPose, PositionerError> {
            let mut positions = self.pose_stepped(posture, blend, steps, options)?;
            let report = refine_positions(
                model,
                &self.bone,
                &self.prepared.region_of,
                &mut positions,
                refine.target,
            );
            Ok(RefinedPose {
                positions,
                blend,
                steps,
                tries: 1,
                refine: report,
            })
        };
        let first = steps_for(posture, refine.max_step_deg);
        let tries_in = |blend: Blend| -> Result<RefinedPose, PositionerError> {
            let mut best = attempt(blend, first)?;
            for steps in first + 1..first + refine.tries.max(1) {
                if best.badness() == (0, 0) {
                    break;
                }
                let next = attempt(blend, steps)?;
                let tries = best.tries + 1;
                if next.badness() < best.badness() {
                    best = next;
                }
                best.tries = tries;
            }
            Ok(best)
        };
        let mut best = tries_in(blend)?;
        if refine.other_blend && best.badness() != (0, 0) {
            let other = tries_in(blend.other())?;
            let tries = best.tries + other.tries;
            if other.badness() < best.badness() {
                best = other;
            }
            best.tries = tries;
        }
        Ok(best)
    }

    /// Node positions for segment transforms already computed (see [`affines`]), into `out`.
    pub fn pose_transforms_into(
        &self,
        transforms: &[Affine],
        blend: Blend,
        out: &mut Vec<[f64; 3]>,
    ) -> Result<(), PoseError> {
        match blend {
            Blend::Kriging => self.prepared.table.pose_into(transforms, out),
            Blend::RotationAware => {
                *out = pose_rotation_aware(
                    &self.prepared.table,
                    &self.prepared.region_of,
                    &self.frames,
                    transforms,
                )?;
                Ok(())
            }
        }
    }
}

/// How [`Positioner::pose_refined`] refines: steps of at most `max_step_deg` (infinite: one
/// step), the scaled Jacobian the untangling aims for, the most tries, each in one step more
/// than the one before, and whether the same tries are made in the other blend when all of them
/// leave a hex bad.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refine {
    pub max_step_deg: f64,
    pub target: f64,
    pub tries: usize,
    pub other_blend: bool,
}

impl Refine {
    /// The tries a refined pose makes by default: the first and three in more steps.
    pub const DEFAULT_TRIES: usize = 4;
    /// The scaled Jacobian the untangling aims for by default (`repose pose --untangle`, the page).
    pub const TARGET: f64 = 0.2;

    /// Steps of at most `max_step_deg`, aiming at a scaled Jacobian of 0.2, with the default tries,
    /// in the other blend too when they fail.
    pub fn stepped(max_step_deg: f64) -> Self {
        Refine {
            max_step_deg,
            target: Self::TARGET,
            tries: Self::DEFAULT_TRIES,
            other_blend: true,
        }
    }
}

/// What [`Positioner::pose_refined`] gives: the positions of the best try, its blend and step
/// count, the tries made (in both blends) and what the refinement of the best try did.
#[derive(Clone, Debug)]
pub struct RefinedPose {
    pub positions: Vec<[f64; 3]>,
    pub blend: Blend,
    pub steps: usize,
    pub tries: usize,
    pub refine: RefineReport,
}

impl RefinedPose {
    /// Inverted hexes and hexes below the target that the refinement left.
    pub fn badness(&self) -> (usize, usize) {
        let r = &self.refine.untangle;
        (r.inverted_after, r.below_after)
    }
}

/// Steps of at most `max_step_deg` degrees of any motion of `posture` (at least one).
pub fn steps_for(posture: &Posture, max_step_deg: f64) -> usize {
    let largest = posture
        .angles_deg
        .values()
        .fold(0.0_f64, |m, a| m.max(a.abs()));
    if max_step_deg > 0.0 && largest.is_finite() {
        ((largest / max_step_deg).ceil() as usize).clamp(1, 1000)
    } else {
        1
    }
}

/// Whether the bones within `reach` of `centre` move differently in `delta` (so the region's soft
/// tissue deforms and must be solved).
fn region_deforms(
    x: &[[f64; 3]],
    bone: &[Option<u32>],
    delta: &[Isometry3<f64>],
    centre: [f64; 3],
    reach: f64,
) -> bool {
    let mut first: Option<&Isometry3<f64>> = None;
    for (p, s) in x.iter().zip(bone) {
        let Some(s) = s else { continue };
        let d2 =
            (p[0] - centre[0]).powi(2) + (p[1] - centre[1]).powi(2) + (p[2] - centre[2]).powi(2);
        if d2 >= reach * reach {
            continue;
        }
        let Some(t) = delta.get(*s as usize) else {
            continue;
        };
        match first {
            None => first = Some(t),
            Some(f) => {
                let m = (f.to_homogeneous() - t.to_homogeneous()).abs().max();
                if m > 1e-12 {
                    return true;
                }
            }
        }
    }
    false
}
