//! Soft-tissue smoothing: local dual kriging and the posture-independent blend vectors.

mod decimate;
mod kriging;

pub use decimate::voxel_decimate;
pub use kriging::{segment_blend, Fit, Kernel, Kriging, KrigingError};
