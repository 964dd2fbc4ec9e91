//! Soft-tissue smoothing: local dual kriging and the posture-independent blend table.

pub mod cache;
mod decimate;
mod kriging;
mod pairs;
mod positioner;
mod prepare;
mod relax;
mod rotational;
mod table;
mod untangle;

pub use cache::CacheError;
pub use decimate::voxel_decimate;
pub use kriging::{segment_blend, Fit, Kernel, Kriging, KrigingError};
pub use pairs::{drifting, joint_pairs, merge, tolerance, Drift, NodePair};
pub use positioner::{
    affines, bone_segments, steps_for, Blend, Positioner, PositionerError, Refine, RefinedPose,
};
pub use prepare::{
    home_segments, prepare, prepare_with_homes, prepare_with_progress, rigid_table, PrepareError,
    PrepareOptions, Prepared, Region, RegionSetup,
};
pub use relax::{relax, RelaxReport};
pub use rotational::{pose_rotation_aware, RegionFrame};
pub(crate) use table::{all_runs, union_runs};
pub use table::{Affine, BlendTable, PoseError, SegmentRows, Term, IDENTITY};
pub use untangle::{
    refine_positions, untangle, untangle_model, untangle_model_sliding, untangle_sliding,
    RefineReport, UntangleReport, PUSH_OUT_TOL,
};
