//! Joint spaces: where two articulating bones lie within a cell of each other, the flesh hexes
//! that touch both (the joint space) become a part of their own, and the mesh is split between
//! them and one of the two bones: they keep the nodes of the bone they share more nodes with (on a
//! tie, the proximal one) and get copies of the other bone's nodes, which are soft tissue. A
//! `*CONTACT_AUTOMATIC_SURFACE_TO_SURFACE` lets them slide on that bone in the deck.
//!
//! Without it, a joint-space hex has nodes on both bones, and the bones' slide past each other
//! (r x angle: 25 mm at 60 deg of knee flexion across a 12 mm space) shears it inside out, whatever
//! the tissue blend does and with nothing left to move. With the split, the copies follow the
//! kriged tissue like any soft node (in the reference posture, and under any blend, exactly where
//! the bone is), and the untangling after a pose may move them. Production HBMs model the same
//! cavity: cartilage on each bone, a sliding contact between them, the capsule around.
//!
//! Articulating pairs come from the joints of one level in `joints/`: a segment and its parent or
//! grandparent (humerus and radius), where segments held to a parent with no joint move as one with
//! it (the scapula and clavicle with the trunk, so the humerus articulates with all three; the
//! fibula with the tibia). The neck's discs stay continuous.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use super::binding::Binding;
use crate::kinematics::{Catalog, RIGID_ATTACHMENTS};
use crate::model::{ElementKind, FeModel, Part, PartKind, PartSet, VerbatimBlock};

/// First part id of the joint-space parts (bones are 11.., flesh 1, skin 2).
pub const FIRST_JOINT_SPACE_PART: u64 = 101;
/// Part-set ids of the bones each joint space slides on: this plus the part id.
pub const CONTACT_SET_BASE: u64 = 1000;

/// What [`open`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CavityReport {
    /// Per joint-space part: (title, hexes).
    pub parts: Vec<(String, usize)>,
    /// Nodes duplicated along the cavities.
    pub split_nodes: usize,
}

/// Pairs (proximal, distal) of segments that move relative to each other across a synovial joint:
/// by the joints of one level in `joints/`, a segment and its parent or grandparent (humerus and
/// radius, ulna and hand), segments held rigidly to a parent (`RIGID_ATTACHMENTS`) counting as
/// that parent (the humerus against the scapula, the clavicle and the trunk; the femur against the
/// tibia and the fibula). Leveled joints (the neck) keep their discs continuous.
pub fn articulating_pairs(catalog: &Catalog) -> BTreeSet<(String, String)> {
    // Segments held to a parent with no joint (the scapulae and clavicles to the trunk, the
    // fibulae to the tibiae) move as one body with it.
    let body = |s: &str| -> String {
        let mut s = s.to_owned();
        while let Some((_, p)) = RIGID_ATTACHMENTS.iter().find(|(c, _)| *c == s) {
            s = (*p).to_owned();
        }
        s
    };
    let mut parent: BTreeMap<String, String> = BTreeMap::new();
    let mut names: BTreeSet<String> = RIGID_ATTACHMENTS
        .iter()
        .flat_map(|(c, p)| [(*c).to_owned(), (*p).to_owned()])
        .collect();
    for j in &catalog.joints {
        if j.levels.is_some() {
            continue;
        }
        if let (Some(p), Some(d)) = (&j.proximal, &j.distal) {
            parent.insert(body(d), body(p));
            names.insert(p.clone());
            names.insert(d.clone());
        }
    }
    // Whether body `a` is the parent or grandparent of body `b`.
    let above = |a: &str, b: &str| -> bool {
        let p = parent.get(b);
        p.is_some_and(|p| p == a) || p.and_then(|p| parent.get(p)).is_some_and(|g| g == a)
    };
    let mut pairs = BTreeSet::new();
    for x in &names {
        for y in &names {
            let (bx, by) = (body(x), body(y));
            // Bones of opposite sides never meet across a joint.
            let crossed = (x.ends_with("_l") && y.ends_with("_r"))
                || (x.ends_with("_r") && y.ends_with("_l"));
            if bx != by && !crossed && above(&bx, &by) {
                pairs.insert((x.clone(), y.clone()));
            }
        }
    }
    pairs
}

/// Open the joint cavities of the body (see the module doc): the joint-space hexes move to one
/// part per articulating pair and side, the other bone's nodes they used are copied, and one
/// `*CONTACT_AUTOMATIC_SURFACE_TO_SURFACE` per part slides it on that bone.
pub fn open(model: &mut FeModel, binding: &Binding, catalog: &Catalog) -> CavityReport {
    let pairs = articulating_pairs(catalog);
    let mut part_segment: HashMap<u64, &str> = HashMap::new();
    for (name, seg) in &binding.segments {
        for &p in &seg.parts {
            part_segment.insert(p, name.as_str());
        }
    }
    let kind: HashMap<u64, PartKind> = model.parts.iter().map(|p| (p.id, p.kind)).collect();
    let index: HashMap<u64, usize> = model
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.id, i))
        .collect();
    let n_nodes = model.nodes.len();
    // The bone segment of every node.
    let mut bone_of: Vec<Option<&str>> = vec![None; n_nodes];
    for e in &model.elements {
        if kind.get(&e.part) == Some(&PartKind::Bone) {
            for id in e.node_ids() {
                if let Some(&i) = index.get(id) {
                    bone_of[i] = part_segment.get(&e.part).copied();
                }
            }
        }
    }
    let mut report = CavityReport::default();
    let mut copies: BTreeMap<usize, u64> = BTreeMap::new();
    let mut next_id = model.nodes.iter().map(|n| n.id).max().unwrap_or(0) + 1;
    let mut space_parts: BTreeMap<(String, String), u64> = BTreeMap::new();
    let mut hexes_of: BTreeMap<u64, usize> = BTreeMap::new();
    // The segments whose bones each joint-space part lies on.
    let mut facing: BTreeMap<u64, BTreeSet<String>> = BTreeMap::new();
    for e in 0..model.elements.len() {
        let el = &model.elements[e];
        if el.kind != ElementKind::Hex8 || kind.get(&el.part) != Some(&PartKind::Flesh) {
            continue;
        }
        let Some(ns) = el
            .nodes
            .iter()
            .map(|id| index.get(id).copied())
            .collect::<Option<Vec<usize>>>()
        else {
            continue;
        };
        // Split off one bridged bone at a time until the hex bridges no articulating pair (a hex
        // may touch three bones: femur, tibia and patella).
        let mut ns = ns;
        let mut first: Option<u64> = None;
        loop {
            let mut count: Vec<(&str, usize)> = Vec::new();
            for &i in &ns {
                if let Some(s) = bone_of.get(i).copied().flatten() {
                    match count.iter_mut().find(|c| c.0 == s) {
                        Some(c) => c.1 += 1,
                        None => count.push((s, 1)),
                    }
                }
            }
            let mut best: Option<(&str, &str)> = None;
            for (x, &(a, na)) in count.iter().enumerate() {
                for &(b, nb) in &count[x + 1..] {
                    let ab = pairs.contains(&(a.to_owned(), b.to_owned()));
                    if !ab && !pairs.contains(&(b.to_owned(), a.to_owned())) {
                        continue;
                    }
                    // It stays on the bone it shares more nodes with; on a tie, the proximal one.
                    let own_a = na > nb || (na == nb && ab);
                    let pick = if own_a { (a, b) } else { (b, a) };
                    if best.is_none_or(|q| pick < q) {
                        best = Some(pick);
                    }
                }
            }
            let Some((own, other)) = best else { break };
            let part = *first.get_or_insert_with(|| {
                let next_part = FIRST_JOINT_SPACE_PART + space_parts.len() as u64;
                *space_parts
                    .entry((own.to_owned(), other.to_owned()))
                    .or_insert(next_part)
            });
            facing.entry(part).or_default().insert(other.to_owned());
            for (slot, i) in ns.iter_mut().enumerate() {
                if bone_of.get(*i).copied().flatten() == Some(other) {
                    let id = *copies.entry(*i).or_insert_with(|| {
                        next_id += 1;
                        next_id - 1
                    });
                    model.elements[e].nodes[slot] = id;
                    // A copy is soft tissue: it bridges nothing.
                    *i = usize::MAX;
                }
            }
        }
        if let Some(part) = first {
            model.elements[e].part = part;
            *hexes_of.entry(part).or_default() += 1;
        }
    }
    report.split_nodes = copies.len();
    for (&i, &id) in &copies {
        let pos = model.nodes[i].pos;
        model.nodes.push(crate::model::Node { id, pos });
    }
    let (flesh_section, flesh_material) = model
        .parts
        .iter()
        .find(|p| p.kind == PartKind::Flesh)
        .map_or((1, 1), |p| (p.section, p.material));
    let mut by_id: Vec<((String, String), u64)> = space_parts.into_iter().collect();
    by_id.sort_unstable_by_key(|&(_, id)| id);
    for ((own, other), id) in by_id {
        let title = format!("joint space {own} against {other}");
        model.parts.push(Part {
            id,
            title: title.clone(),
            kind: PartKind::Flesh,
            section: flesh_section,
            material: flesh_material,
            ..Part::default()
        });
        let bones: Vec<u64> = facing
            .get(&id)
            .into_iter()
            .flatten()
            .filter_map(|seg| binding.segments.get(seg))
            .flat_map(|g| g.parts.iter().copied())
            .filter(|p| kind.get(p) == Some(&PartKind::Bone))
            .collect();
        let set = CONTACT_SET_BASE + id;
        model.part_sets.push(PartSet {
            id: set,
            title: Some(format!("bones under {title}")),
            attributes: [0.0; 4],
            parts: bones,
        });
        model.verbatim.push(contact_block(id, set, &title));
        report
            .parts
            .push((title, hexes_of.get(&id).copied().unwrap_or(0)));
    }
    report
}

/// A sliding contact between a joint-space part (slave) and the bone parts it lies on (a part set).
fn contact_block(cartilage: u64, set: u64, title: &str) -> VerbatimBlock {
    let keyword = "*CONTACT_AUTOMATIC_SURFACE_TO_SURFACE_ID".to_owned();
    let heading: String = title.chars().take(70).collect();
    let text = format!(
        "{keyword}\n{cartilage:>10}{heading}\n$#    ssid      msid     sstyp     mstyp\n{cartilage:>10}{set:>10}         3         2\n$#      fs        fd\n       0.0       0.0\n$#     sfs       sfm\n       1.0       1.0\n"
    );
    VerbatimBlock { keyword, text }
}
