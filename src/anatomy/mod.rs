//! Bindings: which parts of a model move together (segments) and where its anatomical landmarks are.
//!
//! The format is `docs/binding.md`. A [`Binding`] is plain data (parse from bytes, serialise to JSON);
//! [`Binding::landmarks_on`] evaluates every landmark on a model (node, centroid, least-squares
//! sphere) and [`Binding::segment_nodes`] lists the node indices of each segment.

mod eval;

pub use eval::{fit_sphere, SegmentNodes};

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The binding format version this code reads and writes.
pub const BINDING_VERSION: u64 = 1;

/// Errors of reading a binding or evaluating it on a model.
#[derive(Debug, thiserror::Error)]
pub enum AnatomyError {
    #[error("binding JSON, {path}: {reason}")]
    Json { path: String, reason: String },
    #[error("binding is version {found}; this reader knows version {BINDING_VERSION}")]
    Version { found: u64 },
    #[error("landmark '{landmark}': node {node} is not in the model")]
    MissingNode { landmark: String, node: u64 },
    #[error("landmark '{landmark}': node set {set} is not in the model")]
    MissingNodeSet { landmark: String, set: u64 },
    #[error("landmark '{landmark}': {kind} needs at least {need} nodes, it has {got}")]
    TooFewPoints {
        landmark: String,
        kind: &'static str,
        need: usize,
        got: usize,
    },
    #[error(
        "landmark '{landmark}': the sphere is degenerate (its nodes are coplanar or collinear)"
    )]
    DegenerateSphere { landmark: String },
    #[error("landmark '{landmark}': a node position is not finite")]
    NonFinite { landmark: String },
    #[error("segment '{segment}': part {part} is not in the model")]
    MissingPart { segment: String, part: u64 },
    #[error("part {part} is in two segments, '{first}' and '{second}'")]
    PartInTwoSegments {
        part: u64,
        first: String,
        second: String,
    },
}

/// The nodes a landmark is computed from: a list of node ids or a node set of the model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum NodeSource {
    Ids(Vec<u64>),
    Set { node_set: u64 },
}

/// How a landmark is computed from the model's nodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum LandmarkDef {
    /// The position of one node.
    Node(u64),
    /// The mean position of the nodes.
    Centroid(NodeSource),
    /// The centre of the least-squares sphere through the nodes (at least 4, not coplanar).
    Sphere(NodeSource),
}

/// A segment: the parts whose nodes move rigidly with it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentDef {
    pub parts: Vec<u64>,
}

/// A binding (`docs/binding.md`, version 1). Maps are sorted, so serialising is deterministic.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Binding {
    pub version: u64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<String>,
    pub segments: BTreeMap<String, SegmentDef>,
    pub landmarks: BTreeMap<String, LandmarkDef>,
}

impl Binding {
    /// An empty binding of the current version.
    pub fn new(model: Option<String>) -> Self {
        Binding {
            version: BINDING_VERSION,
            model,
            segments: BTreeMap::new(),
            landmarks: BTreeMap::new(),
        }
    }

    /// Parse a binding from JSON bytes; errors name the JSON path at fault.
    pub fn from_slice(bytes: &[u8]) -> Result<Self, AnatomyError> {
        let de = &mut serde_json::Deserializer::from_slice(bytes);
        Self::check_version(serde_path_to_error::deserialize(de).map_err(json_err)?)
    }

    /// Parse a binding from a JSON value (the `extras.repose.binding` of an FE-glTF file).
    pub fn from_value(value: &serde_json::Value) -> Result<Self, AnatomyError> {
        Self::check_version(serde_path_to_error::deserialize(value).map_err(json_err)?)
    }

    fn check_version(b: Binding) -> Result<Self, AnatomyError> {
        if b.version != BINDING_VERSION {
            return Err(AnatomyError::Version { found: b.version });
        }
        Ok(b)
    }

    /// The binding as a JSON value (sorted keys).
    pub fn to_value(&self) -> serde_json::Value {
        // Serialising plain maps, strings and integers cannot fail.
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }

    /// The binding as pretty-printed JSON text.
    pub fn to_json_pretty(&self) -> String {
        serde_json::to_string_pretty(&self.to_value()).unwrap_or_default()
    }
}

fn json_err<E: std::fmt::Display>(e: serde_path_to_error::Error<E>) -> AnatomyError {
    let path = e.path().to_string();
    AnatomyError::Json {
        path: if path == "." {
            "(top level)".into()
        } else {
            path
        },
        reason: e.inner().to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_the_documented_example() {
        let text = r#"{
          "version": 1,
          "model": "example",
          "segments": { "femur_r": { "parts": [1201, 1202] }, "tibia_r": { "parts": [1301] } },
          "landmarks": {
            "femoral_head_r": { "sphere": [101, 102, 103, 104, 105] },
            "femur_lateral_epicondyle_r": { "node": 123456 },
            "capitate_r": { "centroid": [2001, 2002, 2003] },
            "asis_r": { "centroid": { "node_set": 77 } }
          }
        }"#;
        let b = Binding::from_slice(text.as_bytes()).expect("parses");
        assert_eq!(b.segments["femur_r"].parts, vec![1201, 1202]);
        assert_eq!(
            b.landmarks["asis_r"],
            LandmarkDef::Centroid(NodeSource::Set { node_set: 77 })
        );
        let again = Binding::from_value(&b.to_value()).expect("round trip");
        assert_eq!(again, b);
    }

    #[test]
    fn errors_name_the_field() {
        let text = r#"{"version": 1, "segments": {}, "landmarks": {"asis_r": {"nod": 3}}}"#;
        let e = Binding::from_slice(text.as_bytes()).expect_err("bad field");
        assert!(e.to_string().contains("landmarks.asis_r"), "{e}");
        let e = Binding::from_slice(br#"{"version": 2, "segments": {}, "landmarks": {}}"#)
            .expect_err("version");
        assert!(e.to_string().contains("version 2"), "{e}");
    }
}
