//! Mesh quality and LS-DYNA explicit time step: per-element metrics in two conventions and a report
//! over a model. Depends only on the model; works on any node positions (the model's own or posed
//! ones), so the positioner can judge each posture.
//!
//! - [`element_quality`]: the metrics of one element from its corner positions;
//! - [`evaluate`]: every element of a model, summarised overall and per part, with time steps;
//! - conventions: the pre-processor one (degrees, Jacobian ratio at corner nodes, as in the
//!   positioning paper's Table I) and Verdict's (as VTK's vtkMeshQuality computes it).

mod geom;
mod hex_batch;
mod hex_corners;
mod metrics;
mod penetration;
mod report;
pub mod timestep;
mod verdict;

pub use hex_batch::hex_qualities;
pub(crate) use hex_corners::HEX_CORNERS;
pub use metrics::{element_quality, ElementQuality, Metric, PENTA6_TO_VTK_WEDGE};
pub use penetration::{penetrations, push_out, MasterSolid, Penetration};
pub use report::{
    evaluate, ElementRecord, Extreme, Histogram, MaterialSource, MetricStats, PartSummary,
    QualityOptions, QualityReport, Summary, ThresholdCounts, Thresholds, CONVENTIONS,
};
pub use timestep::{DefaultReason, MaterialProps, PartMaterial};

use crate::model::ElementKind;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum QualityError {
    #[error("a {} needs {expected} corner positions, got {got}", kind.name())]
    WrongCornerCount {
        kind: ElementKind,
        expected: usize,
        got: usize,
    },
    #[error("{got} node positions given for a model with {expected} nodes")]
    PositionCount { expected: usize, got: usize },
    #[error("the topology holds {topology} elements, the model {elements}")]
    TopologyMismatch { elements: usize, topology: usize },
    #[error("element {element} refers to a node index outside the positions")]
    NodeIndex { element: u64 },
}
