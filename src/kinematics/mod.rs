//! Kinesiology: joint definitions (`joints/`), the skeleton evaluated on a model's landmarks,
//! forward kinematics from a posture to one rigid transform per segment, postures, and the read-back
//! of anatomical angles from landmarks.
//!
//! Frames and units: millimetres; Z up, X anterior, Y to the body's left; angles in degrees in
//! postures and files, radians inside. Transforms are `world_from_segment`: they take a point of the
//! segment in the reference posture to its posed position.

mod anatomical;
mod catalog;
mod forward;
mod posture;
mod readback;
mod skeleton;
mod spec;

pub use anatomical::{SolvedAnatomical, ANATOMICAL_TOL_DEG};
pub use catalog::Catalog;
pub use forward::{apply_rigid, rotation_about, Pose};
pub use posture::{Posture, PostureError, RangeWarning, POSTURE_VERSION, PRESET_FILES};
pub use readback::{read_back, ReadBack, ReadBackError};
pub use skeleton::{
    Articulation, Axis, Drive, Motion, Segment, Skeleton, SkeletonError, RIGID_ATTACHMENTS,
    ROOT_SEGMENT,
};
pub use spec::{
    builtin_joints, mirror_name, AxisSpec, Coupling, DirRef, DirectionSpec, Distribution,
    JointSpec, LevelSpec, MirrorRule, MotionSpec, NeutralSpec, PointSpec, RangeDeg, RegionSpec,
    Sides, SpecError, JOINT_FILES, JOINT_FORMAT_VERSION,
};

use std::collections::{BTreeMap, BTreeSet};

use crate::anatomy::{AnatomyError, Binding};
use crate::model::FeModel;

/// Errors of building a skeleton on a model.
#[derive(Debug, thiserror::Error)]
pub enum ModelSkeletonError {
    #[error(transparent)]
    Anatomy(#[from] AnatomyError),
    #[error(transparent)]
    Skeleton(#[from] SkeletonError),
    #[error(transparent)]
    Posture(#[from] PostureError),
}

impl Skeleton {
    /// The skeleton of `model` under `binding`: landmarks evaluated on the model as loaded.
    pub fn on_model(
        catalog: &Catalog,
        model: &FeModel,
        binding: &Binding,
    ) -> Result<Skeleton, ModelSkeletonError> {
        let (landmarks, segments) = on_model(model, binding)?;
        Ok(Skeleton::build(catalog, &landmarks, &segments)?)
    }

    /// `anatomical_angles_deg` of `model` under `binding`: its reference posture as anatomical
    /// angles, landmarks evaluated on the model as loaded.
    pub fn anatomical_angles_on_model(
        catalog: &Catalog,
        model: &FeModel,
        binding: &Binding,
    ) -> Result<BTreeMap<String, f64>, ModelSkeletonError> {
        let (landmarks, segments) = on_model(model, binding)?;
        Ok(Skeleton::anatomical_angles_deg(
            catalog, &landmarks, &segments,
        )?)
    }
}

/// The landmarks of `binding` evaluated on `model` as loaded, and its segments' names.
type OnModel = (BTreeMap<String, [f64; 3]>, BTreeSet<String>);
fn on_model(model: &FeModel, binding: &Binding) -> Result<OnModel, AnatomyError> {
    let segments = binding.segments.keys().cloned().collect();
    Ok((binding.landmarks_on(model)?, segments))
}
