//! The positioner: a model, its binding and the joints prepared once into a blend table; every
//! posture is then forward kinematics plus one pass over the table.

use std::collections::BTreeMap;

use super::prepare::{prepare, PrepareError, PrepareOptions, Prepared, Region};
use super::table::{Affine, PoseError};
use crate::anatomy::{AnatomyError, Binding, SegmentNodes};
use crate::kinematics::{Catalog, ModelSkeletonError, PointSpec, Posture, PostureError, Skeleton};
use crate::model::FeModel;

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
}

/// A prepared model: the skeleton and the blend table.
pub struct Positioner {
    pub skeleton: Skeleton,
    pub prepared: Prepared,
    /// The regions, named by joint, in the order of `prepared.regions`.
    pub regions: Vec<Region>,
    /// The segment of every bone node (by node index).
    pub bone: Vec<Option<u32>>,
}

fn point(
    p: &PointSpec,
    landmarks: &BTreeMap<String, [f64; 3]>,
    joint: &str,
) -> Result<[f64; 3], PositionerError> {
    let names: Vec<&String> = match p {
        PointSpec::Landmark(n) => vec![n],
        PointSpec::Mid { mid } => mid.iter().collect(),
    };
    let mut c = [0.0; 3];
    for n in &names {
        let q = landmarks
            .get(*n)
            .ok_or_else(|| PositionerError::MissingLandmark {
                joint: joint.to_string(),
                landmark: (*n).clone(),
            })?;
        for a in 0..3 {
            c[a] += q[a] / names.len() as f64;
        }
    }
    Ok(c)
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

impl Positioner {
    /// Evaluate the joints on the model, find every joint's transitional region (its `region` in
    /// `joints/`), and prepare the blend table.
    pub fn prepare(
        catalog: &Catalog,
        model: &FeModel,
        binding: &Binding,
        options: &PrepareOptions,
    ) -> Result<Positioner, PositionerError> {
        let skeleton = Skeleton::on_model(catalog, model, binding)?;
        let landmarks = binding.landmarks_on(model)?;
        let nodes = binding.segment_nodes(model)?;
        let (bone, outside) = bone_segments(model, &nodes, &skeleton);
        if let Some(segment) = outside.into_iter().next() {
            return Err(PositionerError::SegmentNotInTree { segment });
        }
        let mut regions = Vec::new();
        for j in &catalog.joints {
            if let Some(r) = &j.region {
                regions.push(Region {
                    name: j.joint.clone(),
                    centre: point(&r.centre, &landmarks, &j.joint)?,
                    radius: r.radius_mm,
                });
            }
        }
        let prepared = prepare(
            &model.positions(),
            &bone,
            skeleton.segments.len(),
            &regions,
            options,
        )?;
        Ok(Positioner {
            skeleton,
            prepared,
            regions,
            bone,
        })
    }

    /// The segment transforms of a posture, as the table takes them.
    pub fn transforms(&self, posture: &Posture) -> Result<Vec<Affine>, PositionerError> {
        let pose = self.skeleton.forward(posture)?;
        Ok(pose
            .world_from_segment
            .iter()
            .map(|iso| {
                let m = iso.to_homogeneous();
                [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)], m[(r, 3)]])
            })
            .collect())
    }

    /// Node positions (aligned with the model's nodes) in a posture.
    pub fn pose(&self, posture: &Posture) -> Result<Vec<[f64; 3]>, PositionerError> {
        Ok(self.prepared.table.pose(&self.transforms(posture)?)?)
    }
}
