//! The finite-element model: nodes, elements, parts, sets, sections and materials.
//!
//! The model knows no file format. Ids are the model's own (LS-DYNA ids); element connectivity holds
//! node ids, exactly as the input gave them. Fast code works on [`Topology`], which resolves ids to
//! indices once.

mod topology;
mod validate;
pub mod vec3;

pub use topology::{Topology, TopologyError};
pub use validate::{measure, Finding, FindingKind, ValidationReport};

/// The unit cube as a hexahedron in LS-DYNA node order (the bottom face anticlockwise seen from
/// above, then the top face above it): the unit tests' reference element.
#[cfg(test)]
pub(crate) const UNIT_HEX: [vec3::V3; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.0, 1.0, 1.0],
];

use serde::{Deserialize, Serialize};

/// A node: its id and its position in millimetres.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Node {
    pub id: u64,
    pub pos: [f64; 3],
}

/// Element shapes. Node orders follow LS-DYNA:
/// - `Hex8`: bottom face n1..n4, top face n5..n8 above them (n1-n5 an edge);
/// - `Penta6`: quad n1..n4, n5 above edge n1-n2 and n6 above edge n3-n4
///   (LS-DYNA writes it as the degenerate hex n1 n2 n3 n4 n5 n5 n6 n6);
/// - `Tet4`: base n1 n2 n3, apex n4 (written n1 n2 n3 n4 n4 n4 n4 n4);
/// - `Quad4`, `Tri3`: shells (a triangle is written n1 n2 n3 n3);
/// - `Beam2`: n1, n2 and, in the third slot, the orientation node n3 (0 when the card has none).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ElementKind {
    Hex8,
    Penta6,
    Tet4,
    Quad4,
    Tri3,
    Beam2,
}

impl ElementKind {
    pub const ALL: [ElementKind; 6] = [
        ElementKind::Hex8,
        ElementKind::Penta6,
        ElementKind::Tet4,
        ElementKind::Quad4,
        ElementKind::Tri3,
        ElementKind::Beam2,
    ];

    /// Number of geometric nodes (the beam's orientation node is not counted).
    pub fn node_count(self) -> usize {
        match self {
            ElementKind::Hex8 => 8,
            ElementKind::Penta6 => 6,
            ElementKind::Tet4 => 4,
            ElementKind::Quad4 => 4,
            ElementKind::Tri3 => 3,
            ElementKind::Beam2 => 2,
        }
    }

    /// The faces of a solid kind as local corner lists in LS-DYNA node order, outward (counter-
    /// clockwise seen from outside) for an element of positive volume; empty for shells and beams.
    pub fn faces(self) -> &'static [&'static [usize]] {
        match self {
            ElementKind::Hex8 => &[
                &[0, 3, 2, 1],
                &[4, 5, 6, 7],
                &[0, 1, 5, 4],
                &[1, 2, 6, 5],
                &[2, 3, 7, 6],
                &[3, 0, 4, 7],
            ],
            ElementKind::Penta6 => &[
                &[0, 3, 2, 1],
                &[0, 1, 4],
                &[3, 5, 2],
                &[1, 2, 5, 4],
                &[0, 4, 5, 3],
            ],
            ElementKind::Tet4 => &[&[0, 2, 1], &[0, 1, 3], &[1, 2, 3], &[2, 0, 3]],
            ElementKind::Quad4 | ElementKind::Tri3 | ElementKind::Beam2 => &[],
        }
    }

    pub fn is_solid(self) -> bool {
        matches!(
            self,
            ElementKind::Hex8 | ElementKind::Penta6 | ElementKind::Tet4
        )
    }

    pub fn is_shell(self) -> bool {
        matches!(self, ElementKind::Quad4 | ElementKind::Tri3)
    }

    pub fn name(self) -> &'static str {
        match self {
            ElementKind::Hex8 => "hex8",
            ElementKind::Penta6 => "penta6",
            ElementKind::Tet4 => "tet4",
            ElementKind::Quad4 => "quad4",
            ElementKind::Tri3 => "tri3",
            ElementKind::Beam2 => "beam2",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// An element. `nodes[..kind.node_count()]` are its node ids; the remaining slots are 0, except that a
/// beam keeps its orientation node in `nodes[2]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Element {
    pub id: u64,
    pub part: u64,
    pub kind: ElementKind,
    pub nodes: [u64; 8],
}

impl Element {
    /// The geometric node ids.
    pub fn node_ids(&self) -> &[u64] {
        &self.nodes[..self.kind.node_count()]
    }
}

/// What a part is, anatomically. Decks do not say; the keyword reader guesses from the part title and
/// material (see [`PartKind::guess`]) and FE-glTF stores it.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
#[serde(rename_all = "lowercase")]
pub enum PartKind {
    Bone,
    Flesh,
    Skin,
    Ligament,
    #[default]
    Other,
}

impl PartKind {
    pub const ALL: [PartKind; 5] = [
        PartKind::Bone,
        PartKind::Flesh,
        PartKind::Skin,
        PartKind::Ligament,
        PartKind::Other,
    ];

    pub fn name(self) -> &'static str {
        match self {
            PartKind::Bone => "bone",
            PartKind::Flesh => "flesh",
            PartKind::Skin => "skin",
            PartKind::Ligament => "ligament",
            PartKind::Other => "other",
        }
    }

    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.name() == name)
    }

    /// A guess from a part title and its material keyword: rigid materials and bone words give bone,
    /// ligament and tendon words give ligament, skin gives skin, fat, muscle and soft-tissue words
    /// give flesh; anything else is other. A joint space is flesh even when its title names the
    /// bones it lies between (`joint space femur_r against tibia_r`).
    pub fn guess(title: &str, material_keyword: Option<&str>) -> PartKind {
        let t = title.to_ascii_lowercase();
        let has = |words: &[&str]| words.iter().any(|w| t.contains(w));
        if has(&["joint space", "joint_space"]) {
            PartKind::Flesh
        } else if has(&[
            "ligament", "lig_", "_lig", "tendon", "acl", "pcl", "mcl", "lcl",
        ]) {
            PartKind::Ligament
        } else if has(&["skin", "scalp"]) {
            PartKind::Skin
        } else if has(&[
            "bone",
            "cortical",
            "cortex",
            "trabecular",
            "cancellous",
            "femur",
            "tibia",
            "fibula",
            "humerus",
            "radius",
            "ulna",
            "pelvis",
            "vertebra",
            "skull",
            "patella",
            "rib",
            "sternum",
            "scapula",
            "clavicle",
            "talus",
            "calcaneus",
            "sacrum",
            "mandible",
        ]) {
            PartKind::Bone
        } else if has(&[
            "flesh",
            "muscle",
            "fat",
            "soft_tissue",
            "soft tissue",
            "adipose",
        ]) {
            PartKind::Flesh
        } else if material_keyword.is_some_and(|m| m.to_ascii_uppercase().starts_with("*MAT_RIGID"))
        {
            PartKind::Bone
        } else {
            PartKind::Other
        }
    }
}

/// A part (`*PART`): the fields of its main card.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Part {
    pub id: u64,
    pub title: String,
    pub kind: PartKind,
    pub section: u64,
    pub material: u64,
    pub eosid: u64,
    pub hgid: u64,
    pub grav: u64,
    pub adpopt: u64,
    pub tmid: u64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SectionKind {
    Shell,
    Solid,
    Beam,
}

/// A section (`*SECTION_SHELL/SOLID/BEAM`): the parsed essentials and the whole keyword block as it
/// was read, which is what a deck writer emits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Section {
    pub id: u64,
    pub kind: SectionKind,
    pub title: Option<String>,
    pub elform: Option<i64>,
    /// Shell thickness at the first node (T1), mm.
    pub thickness: Option<f64>,
    /// The keyword block verbatim, from its `*` line to the end of its last data line.
    pub text: String,
}

/// A material (`*MAT_*`): the parsed properties (mm-ms-kg-kN: density kg/mm^3, modulus GPa) and the
/// whole keyword block verbatim.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub id: u64,
    /// The keyword as written, upper case, without options after a space (`*MAT_ELASTIC_TITLE`).
    pub keyword: String,
    pub title: Option<String>,
    pub density: Option<f64>,
    pub youngs_modulus: Option<f64>,
    pub poisson_ratio: Option<f64>,
    pub text: String,
}

/// A node set (`*SET_NODE_LIST`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct NodeSet {
    pub id: u64,
    pub title: Option<String>,
    /// DA1..DA4, the set's attributes.
    pub attributes: [f64; 4],
    pub nodes: Vec<u64>,
}

/// A part set (`*SET_PART_LIST`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PartSet {
    pub id: u64,
    pub title: Option<String>,
    pub attributes: [f64; 4],
    pub parts: Vec<u64>,
}

/// A keyword block the model does not interpret, kept verbatim so a writer can emit it again.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct VerbatimBlock {
    /// The keyword, upper case (`*CONSTRAINED_JOINT_SPHERICAL_ID`).
    pub keyword: String,
    /// The block as read, keyword line included, `\n` line ends.
    pub text: String,
}

/// A whole FE model.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FeModel {
    pub title: Option<String>,
    pub nodes: Vec<Node>,
    pub elements: Vec<Element>,
    pub parts: Vec<Part>,
    pub sections: Vec<Section>,
    pub materials: Vec<Material>,
    pub node_sets: Vec<NodeSet>,
    pub part_sets: Vec<PartSet>,
    /// Keyword blocks kept verbatim, in the order read.
    pub verbatim: Vec<VerbatimBlock>,
}

impl FeModel {
    /// Number of elements of one kind.
    pub fn count(&self, kind: ElementKind) -> usize {
        self.elements.iter().filter(|e| e.kind == kind).count()
    }

    /// Axis-aligned bounding box of the finite node positions, or `None` without any.
    pub fn bounding_box(&self) -> Option<([f64; 3], [f64; 3])> {
        let mut it = self
            .nodes
            .iter()
            .map(|n| n.pos)
            .filter(|p| p.iter().all(|c| c.is_finite()));
        let first = it.next()?;
        Some(it.fold((first, first), |(mut lo, mut hi), p| {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
            (lo, hi)
        }))
    }

    /// Length of the bounding-box diagonal (0 for an empty model).
    pub fn diagonal(&self) -> f64 {
        self.bounding_box()
            .map(|(lo, hi)| (0..3).map(|a| (hi[a] - lo[a]).powi(2)).sum::<f64>().sqrt())
            .unwrap_or(0.0)
    }

    pub fn part(&self, id: u64) -> Option<&Part> {
        self.parts.iter().find(|p| p.id == id)
    }

    pub fn material(&self, id: u64) -> Option<&Material> {
        self.materials.iter().find(|m| m.id == id)
    }

    pub fn section(&self, id: u64) -> Option<&Section> {
        self.sections.iter().find(|s| s.id == id)
    }

    /// Node ids in the order of `nodes`.
    pub fn node_ids(&self) -> Vec<u64> {
        self.nodes.iter().map(|n| n.id).collect()
    }

    /// Node positions in the order of `nodes`.
    pub fn positions(&self) -> Vec<[f64; 3]> {
        self.nodes.iter().map(|n| n.pos).collect()
    }

    /// Each node id's index in `nodes` (of a repeated id, the last).
    pub fn node_index(&self) -> std::collections::HashMap<u64, usize> {
        self.nodes
            .iter()
            .enumerate()
            .map(|(i, n)| (n.id, i))
            .collect()
    }

    /// Per node (in the order of `nodes`): whether an element of a bone part uses it. `index` is
    /// [`FeModel::node_index`]; ids it lacks are skipped.
    pub fn bone_part_nodes(&self, index: &std::collections::HashMap<u64, usize>) -> Vec<bool> {
        let bone: std::collections::HashSet<u64> = self
            .parts
            .iter()
            .filter(|p| p.kind == PartKind::Bone)
            .map(|p| p.id)
            .collect();
        let mut on = vec![false; self.nodes.len()];
        for e in self.elements.iter().filter(|e| bone.contains(&e.part)) {
            for id in e.node_ids() {
                if let Some(&i) = index.get(id) {
                    on[i] = true;
                }
            }
        }
        on
    }
}
