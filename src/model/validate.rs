//! Model validation: every finding, not the first.

use std::collections::{HashMap, HashSet};

use serde::Serialize;

use super::vec3::{cross, dot, norm, sub, V3};
use super::{ElementKind, FeModel};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FindingKind {
    DuplicateNodeId,
    DuplicateElementId,
    DuplicatePartId,
    DuplicateMaterialId,
    DuplicateSectionId,
    DuplicateSetId,
    NonFiniteCoordinate,
    DanglingNode,
    DanglingPart,
    DanglingMaterial,
    DanglingSection,
    DanglingSetMember,
    RepeatedNode,
    ZeroVolume,
}

/// One problem, with the entity it concerns.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Finding {
    pub kind: FindingKind,
    /// What the id names: "node", "element", "part", "material", "section", "node_set", "part_set".
    pub entity: &'static str,
    pub id: u64,
    pub message: String,
}

/// All findings of a model, in a deterministic order (by kind, then entity id).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ValidationReport {
    pub findings: Vec<Finding>,
}

impl ValidationReport {
    pub fn is_clean(&self) -> bool {
        self.findings.is_empty()
    }

    pub fn count(&self, kind: FindingKind) -> usize {
        self.findings.iter().filter(|f| f.kind == kind).count()
    }
}

fn duplicates<I: IntoIterator<Item = u64>>(ids: I) -> Vec<u64> {
    let mut seen = HashSet::new();
    let mut dup: Vec<u64> = ids.into_iter().filter(|&id| !seen.insert(id)).collect();
    dup.sort_unstable();
    dup.dedup();
    dup
}

/// Signed volume of a solid (divergence theorem over its faces, each split into triangles about its
/// centre), area of a shell, length of a beam. Positive for a correctly oriented solid.
pub fn measure(kind: ElementKind, p: &[V3]) -> f64 {
    match kind {
        ElementKind::Beam2 => norm(sub(p[1], p[0])),
        ElementKind::Tri3 => 0.5 * norm(cross(sub(p[1], p[0]), sub(p[2], p[0]))),
        ElementKind::Quad4 => 0.5 * norm(cross(sub(p[2], p[0]), sub(p[3], p[1]))),
        _ => {
            let mut six_v = 0.0;
            for face in kind.faces() {
                let n = face.len() as f64;
                let mut c = [0.0; 3];
                for &i in face.iter() {
                    for a in 0..3 {
                        c[a] += p[i][a] / n;
                    }
                }
                for k in 0..face.len() {
                    let a = p[face[k]];
                    let b = p[face[(k + 1) % face.len()]];
                    six_v += dot(c, cross(a, b));
                }
            }
            six_v / 6.0
        }
    }
}

fn longest_edge(p: &[V3]) -> f64 {
    let mut l: f64 = 0.0;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            l = l.max(norm(sub(p[i], p[j])));
        }
    }
    l
}

/// Validate a model and collect every finding.
pub fn validate(model: &FeModel) -> ValidationReport {
    let mut f = Vec::new();
    let mut push = |kind, entity, id, message: String| {
        f.push(Finding {
            kind,
            entity,
            id,
            message,
        })
    };

    for id in duplicates(model.nodes.iter().map(|n| n.id)) {
        push(
            FindingKind::DuplicateNodeId,
            "node",
            id,
            format!("node id {id} is defined more than once"),
        );
    }
    for id in duplicates(model.elements.iter().map(|e| e.id)) {
        push(
            FindingKind::DuplicateElementId,
            "element",
            id,
            format!("element id {id} is defined more than once"),
        );
    }
    for id in duplicates(model.parts.iter().map(|p| p.id)) {
        push(
            FindingKind::DuplicatePartId,
            "part",
            id,
            format!("part id {id} is defined more than once"),
        );
    }
    for id in duplicates(model.materials.iter().map(|m| m.id)) {
        push(
            FindingKind::DuplicateMaterialId,
            "material",
            id,
            format!("material id {id} is defined more than once"),
        );
    }
    for id in duplicates(model.sections.iter().map(|s| s.id)) {
        push(
            FindingKind::DuplicateSectionId,
            "section",
            id,
            format!("section id {id} is defined more than once"),
        );
    }
    for id in duplicates(model.node_sets.iter().map(|s| s.id)) {
        push(
            FindingKind::DuplicateSetId,
            "node_set",
            id,
            format!("node set id {id} is defined more than once"),
        );
    }
    for id in duplicates(model.part_sets.iter().map(|s| s.id)) {
        push(
            FindingKind::DuplicateSetId,
            "part_set",
            id,
            format!("part set id {id} is defined more than once"),
        );
    }
    for n in &model.nodes {
        if !n.pos.iter().all(|c| c.is_finite()) {
            push(
                FindingKind::NonFiniteCoordinate,
                "node",
                n.id,
                format!("node {} has a non-finite coordinate {:?}", n.id, n.pos),
            );
        }
    }

    let pos: HashMap<u64, V3> = model.nodes.iter().map(|n| (n.id, n.pos)).collect();
    let parts: HashSet<u64> = model.parts.iter().map(|p| p.id).collect();
    let mut pts = Vec::with_capacity(8);
    for e in &model.elements {
        if !parts.contains(&e.part) {
            push(
                FindingKind::DanglingPart,
                "element",
                e.id,
                format!("element {} refers to undefined part {}", e.id, e.part),
            );
        }
        pts.clear();
        let mut complete = true;
        for &nid in e.node_ids() {
            match pos.get(&nid) {
                Some(&p) => pts.push(p),
                None => {
                    complete = false;
                    push(
                        FindingKind::DanglingNode,
                        "element",
                        e.id,
                        format!("element {} refers to undefined node {nid}", e.id),
                    );
                }
            }
        }
        if e.kind == ElementKind::Beam2 && e.nodes[2] != 0 && !pos.contains_key(&e.nodes[2]) {
            push(
                FindingKind::DanglingNode,
                "element",
                e.id,
                format!(
                    "beam {} refers to undefined orientation node {}",
                    e.id, e.nodes[2]
                ),
            );
        }
        let ids = e.node_ids();
        if (0..ids.len()).any(|i| ids[i + 1..].contains(&ids[i])) {
            push(
                FindingKind::RepeatedNode,
                "element",
                e.id,
                format!("{} {} repeats a node: {:?}", e.kind.name(), e.id, ids),
            );
            continue;
        }
        if complete && pts.iter().all(|p| p.iter().all(|c| c.is_finite())) {
            let m = measure(e.kind, &pts);
            let l = longest_edge(&pts);
            let dim = if e.kind.is_solid() {
                3
            } else if e.kind.is_shell() {
                2
            } else {
                1
            };
            if m.abs() <= 1e-12 * l.powi(dim) || l == 0.0 {
                let what = ["length", "area", "volume"][dim as usize - 1];
                push(
                    FindingKind::ZeroVolume,
                    "element",
                    e.id,
                    format!("{} {} has zero {what}", e.kind.name(), e.id),
                );
            }
        }
    }

    let materials: HashSet<u64> = model.materials.iter().map(|m| m.id).collect();
    let sections: HashSet<u64> = model.sections.iter().map(|s| s.id).collect();
    for p in &model.parts {
        if p.material != 0 && !materials.contains(&p.material) {
            push(
                FindingKind::DanglingMaterial,
                "part",
                p.id,
                format!("part {} refers to undefined material {}", p.id, p.material),
            );
        }
        if p.section != 0 && !sections.contains(&p.section) {
            push(
                FindingKind::DanglingSection,
                "part",
                p.id,
                format!("part {} refers to undefined section {}", p.id, p.section),
            );
        }
    }
    for s in &model.node_sets {
        for &n in &s.nodes {
            if !pos.contains_key(&n) {
                push(
                    FindingKind::DanglingSetMember,
                    "node_set",
                    s.id,
                    format!("node set {} lists undefined node {n}", s.id),
                );
            }
        }
    }
    for s in &model.part_sets {
        for &p in &s.parts {
            if !parts.contains(&p) {
                push(
                    FindingKind::DanglingSetMember,
                    "part_set",
                    s.id,
                    format!("part set {} lists undefined part {p}", s.id),
                );
            }
        }
    }
    f.sort_by(|a, b| (a.kind, a.entity, a.id).cmp(&(b.kind, b.entity, b.id)));
    ValidationReport { findings: f }
}

impl FeModel {
    /// Every validation finding of the model.
    pub fn validate(&self) -> ValidationReport {
        validate(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const CUBE: [V3; 8] = crate::model::UNIT_HEX;

    #[test]
    fn unit_solids_have_known_volumes() {
        assert!((measure(ElementKind::Hex8, &CUBE) - 1.0).abs() < 1e-14);
        // Penta6 in LS-DYNA order: quad 0 1 2 3 on y=0..1 at z=0, n5 above edge n1-n2, n6 above n3-n4.
        let wedge = [CUBE[0], CUBE[1], CUBE[2], CUBE[3], CUBE[4], CUBE[7]];
        // This wedge is the half cube whose top edge runs along y at x = 0 ... compute: quad base 1x1,
        // ridge from (0,0,1) to (0,1,1): volume 1/2.
        assert!(
            (measure(ElementKind::Penta6, &wedge) - 0.5).abs() < 1e-14,
            "{}",
            measure(ElementKind::Penta6, &wedge)
        );
        let tet = [CUBE[0], CUBE[1], CUBE[3], CUBE[4]];
        assert!((measure(ElementKind::Tet4, &tet) - 1.0 / 6.0).abs() < 1e-14);
        let mut inverted = CUBE;
        inverted.swap(0, 4);
        inverted.swap(1, 5);
        inverted.swap(2, 6);
        inverted.swap(3, 7);
        assert!((measure(ElementKind::Hex8, &inverted) + 1.0).abs() < 1e-14);
        assert!((measure(ElementKind::Quad4, &CUBE[..4]) - 1.0).abs() < 1e-14);
        assert!((measure(ElementKind::Tri3, &CUBE[..3]) - 0.5).abs() < 1e-14);
    }
}
