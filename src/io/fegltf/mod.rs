//! FE-glTF: a `.glb` that any glTF 2.0 viewer shows and that carries the FE model without loss.
//!
//! The glTF part is derived data for display: one `POSITION` and one `NORMAL` accessor over every
//! FE node, and per part a mesh whose triangle primitive covers the part's outer surface (see
//! [`part_surfaces`]). The exact model lives in `asset.extras.repose`: JSON for parts, sections,
//! materials, sets and verbatim blocks, and little-endian bufferViews for node ids and f64
//! coordinates, element ids, parts, kinds and connectivity. `docs/fe-gltf.md` is the specification.
//!
//! [`read_glb`] also imports a plain glTF / GLB without our extras: every triangle primitive
//! becomes a part of `Tri3` shells.

mod glb;
mod json;
mod plain;
mod read;
mod surface;
mod write;

pub use read::{read_glb, read_glb_full, read_glb_with};
pub use surface::{node_normals, part_surfaces, six_signed_volume, PartSurface};
pub use write::{write_glb, write_glb_full, write_glb_with};

use crate::model::{ElementKind, PartKind};

/// The version of the `repose` extras this code writes and reads.
pub const FORMAT_VERSION: u64 = 1;

/// JSON entries stored beside the model in `asset.extras.repose`, each under its own key: the
/// `binding` of `docs/binding.md`, say. The keys of the model itself ([`MODEL_KEYS`]) are reserved.
pub type Attachments = std::collections::BTreeMap<String, serde_json::Value>;

/// Binary entries stored beside the model, each in a bufferView that `asset.extras.repose.blobs`
/// names by key: the cached blend table (`prepared`), say.
pub type Blobs = std::collections::BTreeMap<String, Vec<u8>>;

/// The keys of `asset.extras.repose` that hold the model.
pub const MODEL_KEYS: [&str; 11] = [
    "blobs",
    "version",
    "title",
    "nodes",
    "elements",
    "parts",
    "sections",
    "materials",
    "node_sets",
    "part_sets",
    "verbatim",
];

/// Errors of reading or writing FE-glTF. `path` fields are JSON paths into the glTF document
/// (`asset.extras.repose.elements.kinds[12]`, `meshes[0].primitives[1].indices`).
#[derive(Debug, thiserror::Error)]
pub enum FeGltfError {
    #[error("not a glTF file: the magic number is {magic:#010x}, not \"glTF\"")]
    NotGltf { magic: u32 },
    #[error("GLB container version {version} is not supported (only 2)")]
    GlbVersion { version: u32 },
    #[error("the {what} at byte {offset} runs past the end of the data ({len} bytes)")]
    Truncated {
        what: &'static str,
        offset: usize,
        len: usize,
    },
    #[error("GLB chunk {index} (type {chunk_type:#010x}): {reason}")]
    GlbChunk {
        index: usize,
        chunk_type: u32,
        reason: &'static str,
    },
    #[error("glTF JSON: {0}")]
    Json(#[from] serde_json::Error),
    #[error("{path} is missing")]
    Missing { path: String },
    #[error("{path} should be {expected}")]
    Type {
        path: String,
        expected: &'static str,
    },
    #[error("{path}: {reason}")]
    Invalid { path: String, reason: String },
    #[error("{path} is version {found}; this reader knows version {FORMAT_VERSION}")]
    Version { path: String, found: u64 },
    #[error("{path}: bufferView {view} {reason}")]
    BufferView {
        path: String,
        view: u64,
        reason: &'static str,
    },
    #[error("{path}: {what} is not supported")]
    Unsupported { path: String, what: &'static str },
    #[error("the model is too large for glTF: {count} {what}, at most {limit}")]
    TooLarge {
        what: &'static str,
        count: usize,
        limit: usize,
    },
}

/// The code of an element kind in `elements.kinds` (one byte each).
pub(crate) fn kind_code(kind: ElementKind) -> u8 {
    match kind {
        ElementKind::Hex8 => 0,
        ElementKind::Penta6 => 1,
        ElementKind::Tet4 => 2,
        ElementKind::Quad4 => 3,
        ElementKind::Tri3 => 4,
        ElementKind::Beam2 => 5,
    }
}

pub(crate) fn kind_from_code(code: u8) -> Option<ElementKind> {
    ElementKind::ALL.into_iter().find(|&k| kind_code(k) == code)
}

/// The display colour of a part kind: linear RGBA for `baseColorFactor` (sRGB source in the
/// comments), and whether the material blends (skin, so that a viewer can make it see-through).
pub(crate) fn kind_colour(kind: PartKind) -> ([f64; 4], bool) {
    match kind {
        PartKind::Bone => ([0.871, 0.791, 0.578, 1.0], false), // ivory, sRGB 240 230 200
        PartKind::Flesh => ([0.376, 0.08, 0.053, 1.0], false), // red-brown, sRGB 165 80 65
        PartKind::Skin => ([0.753, 0.515, 0.352, 1.0], true),  // beige, sRGB 225 190 160
        PartKind::Ligament => ([0.68, 0.791, 0.956, 1.0], false), // white-blue, sRGB 215 230 250
        PartKind::Other => ([0.305, 0.305, 0.305, 1.0], false), // grey, sRGB 150 150 150
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kind_codes_round_trip() {
        for k in ElementKind::ALL {
            assert_eq!(kind_from_code(kind_code(k)), Some(k));
        }
        assert_eq!(kind_from_code(6), None);
    }
}
