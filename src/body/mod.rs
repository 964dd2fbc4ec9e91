//! The reference body: a hexahedral FE human body built from the Anny skin and rig.
//!
//! [`build`] takes the skin OBJ and the rig JSON as bytes (the CLI reads them from the cache that
//! `scripts/fetch-anny.sh` fills) and returns the model, its binding (segments and landmarks, as
//! `docs/binding.md` fixes them) and a quality report. The method is in `docs/reference-body.md`:
//! a grid core shrunk inside the skin, made manifold, one pillow layer of hexes projected onto the
//! skin, quality-preserving smoothing and a local node optimisation with an edge-length barrier;
//! bones are cells of the same grid placed from the rig's joint centres.

mod binding;
mod bones;
mod cavity;
mod geom;
mod grid;
mod mesh;
mod paddle;
mod pockets;
mod quality;
mod source;
mod surface;

pub use binding::{Binding, LandmarkDef, Segment};
pub use cavity::{articulating_pairs, CavityReport};
pub use pockets::PocketReport;
pub(crate) use quality::hex_jacobians;
pub use quality::{hex_scaled_jacobian, hex_tangle, hex_tangle_and_sj, BodyReport, HEX_EDGES};
pub use source::{load as load_source, parse_obj, parse_rig, Skin, Source};

use crate::model::FeModel;

/// Errors of building the reference body.
#[derive(Debug, thiserror::Error)]
pub enum BodyError {
    #[error("skin OBJ, line {line}: {reason}")]
    Obj { line: usize, reason: String },
    #[error("rig JSON: {0}")]
    Rig(String),
    #[error("the rig has no bone '{name}'")]
    MissingJoint { name: String },
    #[error("the skin is not left-right symmetric: vertex {vertex} has no mirror image")]
    NotSymmetric { vertex: usize },
    #[error("the grid core is empty: the skin encloses no volume at this grid size")]
    EmptyCore,
    #[error("the bone '{bone}' found no room in the flesh at this grid size")]
    NoRoomForBone { bone: String },
    #[error("the joint files: {0}")]
    Joints(String),
    #[error("the grid would hold {cells} cells, more than {limit}")]
    TooLarge { cells: usize, limit: usize },
}

/// Mesh resolution.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Level {
    /// About 25-40k nodes: tests and browser tests.
    Coarse,
    /// About 120-200k nodes: the default in the page.
    Standard,
    /// About 1M nodes: scale benchmarks, on demand.
    Fine,
}

impl Level {
    pub const ALL: [Level; 3] = [Level::Coarse, Level::Standard, Level::Fine];

    /// The grid size, mm.
    pub fn grid_mm(self) -> f64 {
        match self {
            Level::Coarse => 14.0,
            Level::Standard => 8.0,
            Level::Fine => 3.9,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Level::Coarse => "coarse",
            Level::Standard => "standard",
            Level::Fine => "fine",
        }
    }

    pub fn from_name(s: &str) -> Option<Level> {
        Self::ALL.into_iter().find(|l| l.name() == s)
    }
}

/// The built body.
#[derive(Clone, Debug)]
pub struct Body {
    pub model: FeModel,
    pub binding: Binding,
    pub report: BodyReport,
    /// The joint spaces split from their bones.
    pub cavities: CavityReport,
    /// The skin's mouth and eye pockets, closed before meshing.
    pub pockets: PocketReport,
}

/// Build the reference body from the skin OBJ and rig JSON bytes. Deterministic.
pub fn build(obj: &[u8], rig: &[u8], level: Level) -> Result<Body, BodyError> {
    let source = source::load(obj, rig)?;
    build_from(&source, level.grid_mm())
}

/// Build with any grid size (mm).
pub fn build_from(source: &Source, h: f64) -> Result<Body, BodyError> {
    let joints = bones::Joints::new(source)?;
    let domain = grid::Domain::new(source, &joints, h);
    let core = grid::core(&domain)?;
    let placed = bones::place(&core, &joints, &domain)?;
    let mut hexmesh = mesh::assemble(&core, &domain, &placed);
    mesh::improve(&mut hexmesh, &domain);
    let mut model = mesh::to_model(&hexmesh, &placed);
    let mut binding = binding::make(&model, &hexmesh, &placed, &joints, &domain);
    let catalog =
        crate::kinematics::Catalog::builtin().map_err(|e| BodyError::Joints(e.to_string()))?;
    let landmarks = crate::anatomy::Binding::from_value(&binding.to_json())
        .and_then(|b| b.landmarks_on(&model))
        .map_err(|e| BodyError::Joints(e.to_string()))?;
    let cavities = cavity::open(&mut model, &binding, &catalog, &landmarks, h);
    // A joint space is its bone's cartilage cap: it moves rigidly with that bone and slides on
    // the other (its contact).
    for (part, segment) in &cavities.rides_on {
        if let Some(s) = binding.segments.get_mut(segment) {
            s.parts.push(*part);
        }
    }
    let report = quality::report(&model, &domain, h);
    Ok(Body {
        model,
        binding,
        report,
        cavities,
        pockets: domain.pockets.clone(),
    })
}
