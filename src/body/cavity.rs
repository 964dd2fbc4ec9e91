//! Joint spaces: where two articulating bones lie within a cell of each other, the flesh hexes
//! that touch both (the joint space) become a part of their own, and the mesh is split between
//! them and the other bone: they keep the nodes of one bone and get copies of the other's. A
//! `*CONTACT_AUTOMATIC_SURFACE_TO_SURFACE` lets them slide on that bone in the deck.
//!
//! Without it, a joint-space hex has nodes on both bones, and the bones' slide past each other
//! (r x angle: 25 mm at 60 deg of knee flexion across a 12 mm space) shears it inside out, whatever
//! the tissue blend does and with nothing left to move. Production HBMs model the same cavity:
//! cartilage on each bone, a sliding contact between them, the capsule around.
//!
//! At the knees, hips, shoulders, forearms and wrists ([`RIDING_JOINTS`]) the joint space rides on
//! the bone away from the joint's centre (the tibial plateau, the acetabulum, the glenoid): it joins
//! that bone's segment as rigid tissue and is cut from every other segment's tissue, so it slides on
//! the other bone (the femoral condyles, the femoral head, the humeral head). Where it will slide
//! within the joint's normal range (the joint space's nodes turned about each motion's axis through
//! its range, every 5 deg, passing within a cell of a node of the other bone), the flesh held to
//! that bone is cut from it as well: the lining (at the
//! knee the posterior condyles and the sides of the condyles, which the plateau reaches in flexion),
//! a part of its own that slides on the bone. Without it the riding joint space runs into flesh held
//! to the bone it slides on, and no placing of the soft nodes can keep that flesh's hexes whole
//! (the first inverted hex of the knee: 70 deg without the lining, none to 120 deg with it, stepped
//! and untangled at the standard level). Elsewhere it keeps the bone it shares more nodes with and
//! its copies are soft tissue, which the kriging moves with the other bone and the untangling after
//! a pose may move (riding there measured worse: docs/reference-body.md, "Joint spaces").
//!
//! Articulating pairs come from the joints of one level in `joints/`: a segment and its parent or
//! grandparent (humerus and radius), where segments held to a parent with no joint move as one with
//! it (the scapula and clavicle with the trunk, so the humerus articulates with all three; the
//! fibula with the tibia). The neck's discs stay continuous.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use super::binding::Binding;
use crate::kinematics::{Catalog, RIGID_ATTACHMENTS};
use crate::model::{ElementKind, FeModel, Part, PartKind, PartSet, VerbatimBlock};

/// Joints whose joint spaces ride on one bone and slide on the other (see [`open`]). Riding at the
/// elbows measured worse and at the ankles no different (docs/reference-body.md, "Joint spaces").
pub const RIDING_JOINTS: [&str; 5] = ["knee", "hip", "shoulder", "forearm", "wrist"];

/// First part id of the joint-space parts (bones are 11.., flesh 1, skin 2).
pub const FIRST_JOINT_SPACE_PART: u64 = 101;
/// Part-set ids of the bones each joint space slides on: this plus the part id.
pub const CONTACT_SET_BASE: u64 = 1000;

/// What [`open`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CavityReport {
    /// Per joint-space part: (title, hexes).
    pub parts: Vec<(String, usize)>,
    /// Per joint-space part: (part id, the segment it rides on).
    pub rides_on: Vec<(u64, String)>,
    /// Nodes duplicated along the cavities.
    pub split_nodes: usize,
}

/// The segment a segment moves as one body with: itself, or the parent it is held to with no joint
/// (the scapulae and clavicles to the trunk, the fibulae to the tibiae), followed to the end.
fn body(segment: &str) -> String {
    let mut s = segment.to_owned();
    while let Some((_, p)) = RIGID_ATTACHMENTS.iter().find(|(c, _)| *c == s) {
        s = (*p).to_owned();
    }
    s
}

/// Pairs (proximal, distal) of segments that move relative to each other across a synovial joint:
/// by the joints of one level in `joints/`, a segment and its parent or grandparent (humerus and
/// radius, ulna and hand), segments held rigidly to a parent (`RIGID_ATTACHMENTS`) counting as
/// that parent (the humerus against the scapula, the clavicle and the trunk; the femur against the
/// tibia and the fibula). Leveled joints (the neck) keep their discs continuous.
pub fn articulating_pairs(catalog: &Catalog) -> BTreeSet<(String, String)> {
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

/// The joint across which each articulating pair moves, and its centre (by `pairs`' names): the
/// joint and region centre of the joint from the upper body of the pair to the lower one or to its parent
/// (the elbow for the humerus against the radius). Pairs without one are left out.
pub fn pair_centres(
    catalog: &Catalog,
    landmarks: &BTreeMap<String, [f64; 3]>,
    pairs: &BTreeSet<(String, String)>,
) -> BTreeMap<(String, String), (String, [f64; 3])> {
    // (upper body, lower body) -> (joint, centre), and each body's parent body.
    let mut joint_at: BTreeMap<(String, String), (String, [f64; 3])> = BTreeMap::new();
    let mut parent: BTreeMap<String, String> = BTreeMap::new();
    for j in catalog.joints.iter().filter(|j| j.levels.is_none()) {
        if let (Some(p), Some(d), Some(r)) = (&j.proximal, &j.distal, &j.region) {
            parent.insert(body(d), body(p));
            if let Ok(c) = r.centre.position(landmarks) {
                joint_at.insert((body(p), body(d)), (j.joint.clone(), c));
            }
        }
    }
    pairs
        .iter()
        .filter_map(|(x, y)| {
            let (bx, by) = (body(x), body(y));
            let c = joint_at.get(&(bx.clone(), by.clone())).or_else(|| {
                let p = parent.get(&by)?;
                joint_at.get(&(bx, p.clone()))
            })?;
            Some(((x.clone(), y.clone()), c.clone()))
        })
        .collect()
}

/// Open the joint cavities of the body (see the module doc): the joint-space hexes move to one
/// part per articulating pair, side and kept bone. A riding pair's part keeps the bone that does not
/// hold the joint's centre (the tibial plateau, not the condyles) and is listed in `rides_on`; its
/// soft nodes shared with tissue of another segment are copied too. One
/// `*CONTACT_AUTOMATIC_SURFACE_TO_SURFACE` per part slides it on the bones it was cut from.
pub fn open(
    model: &mut FeModel,
    binding: &Binding,
    catalog: &Catalog,
    landmarks: &BTreeMap<String, [f64; 3]>,
    h: f64,
) -> CavityReport {
    let pairs = articulating_pairs(catalog);
    let centres = pair_centres(catalog, landmarks, &pairs);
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
    // Which bone of each riding pair a joint space rides on (true: the upper): the one whose
    // nodes stay farther from the joint's centre.
    let nearest = |seg: &str, c: [f64; 3]| -> f64 {
        (0..n_nodes)
            .filter(|&i| bone_of[i] == Some(seg))
            .map(|i| {
                let p = model.nodes[i].pos;
                (0..3).map(|a| (p[a] - c[a]).powi(2)).sum::<f64>()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let ride: BTreeMap<(String, String), bool> = centres
        .iter()
        .filter(|(_, (joint, _))| {
            RIDING_JOINTS
                .iter()
                .any(|r| joint == r || joint.strip_prefix(r).is_some_and(|s| s.starts_with('_')))
        })
        .map(|((x, y), (_, c))| ((x.clone(), y.clone()), nearest(x, *c) >= nearest(y, *c)))
        .collect();
    let mut report = CavityReport::default();
    let mut next_id = model.nodes.iter().map(|n| n.id).max().unwrap_or(0) + 1;
    // Copies by (original node, the segment whose joint space uses it).
    let mut copies: BTreeMap<(usize, &str), u64> = BTreeMap::new();
    let mut space_parts: BTreeMap<(String, String), u64> = BTreeMap::new();
    let mut hexes_of: BTreeMap<u64, usize> = BTreeMap::new();
    // The segments whose bones each joint-space part lies on.
    let mut facing: BTreeMap<u64, BTreeSet<String>> = BTreeMap::new();
    // Joint-space hexes of riding pairs and the segment each rides on; the riding parts.
    let mut cut: Vec<(usize, &str)> = Vec::new();
    let mut riding_parts: BTreeSet<u64> = BTreeSet::new();
    // The nodes (original indices) of each riding part.
    let mut riding_nodes: BTreeMap<u64, BTreeSet<usize>> = BTreeMap::new();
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
        // A hex that bridges an articulating pair is a joint space: it rides on one bone of the
        // pair (of the first pair by name where it bridges two, as femur, tibia and patella), and
        // every node it has of another bone is copied.
        let mut segs: Vec<&str> = ns.iter().filter_map(|&i| bone_of[i]).collect();
        segs.sort_unstable();
        segs.dedup();
        let mut best: Option<(&str, &str, bool)> = None;
        for (x, &a) in segs.iter().enumerate() {
            for &b in &segs[x + 1..] {
                let (upper, lower) = if pairs.contains(&(a.to_owned(), b.to_owned())) {
                    (a, b)
                } else if pairs.contains(&(b.to_owned(), a.to_owned())) {
                    (b, a)
                } else {
                    continue;
                };
                // A riding pair's joint space rides on the bone `ride` names; another stays with
                // the bone it shares more nodes with (on a tie, the upper one).
                let count = |s: &str| ns.iter().filter(|&&i| bone_of[i] == Some(s)).count();
                let rides = ride.get(&(upper.to_owned(), lower.to_owned())).copied();
                let on_upper = rides.unwrap_or_else(|| count(upper) >= count(lower));
                let pick = if on_upper {
                    (upper, lower, rides.is_some())
                } else {
                    (lower, upper, rides.is_some())
                };
                if best.is_none_or(|q| pick < q) {
                    best = Some(pick);
                }
            }
        }
        let Some((own, other, riding)) = best else {
            continue;
        };
        let next_part = FIRST_JOINT_SPACE_PART + space_parts.len() as u64;
        let part = *space_parts
            .entry((own.to_owned(), other.to_owned()))
            .or_insert(next_part);
        if riding {
            riding_parts.insert(part);
        }
        for (slot, &i) in ns.iter().enumerate() {
            if let Some(seg) = bone_of[i].filter(|&s| s != own) {
                facing.entry(part).or_default().insert(seg.to_owned());
                let id = *copies.entry((i, own)).or_insert_with(|| {
                    next_id += 1;
                    next_id - 1
                });
                model.elements[e].nodes[slot] = id;
            }
        }
        model.elements[e].part = part;
        *hexes_of.entry(part).or_default() += 1;
        if riding {
            cut.push((e, own));
            riding_nodes
                .entry(part)
                .or_default()
                .extend(ns.iter().copied());
        }
    }
    // The soft nodes a joint space shares with tissue of another segment (the flesh on the bone
    // it slides on, a joint space riding on another bone) are copied too: it is cut from all but
    // its own bone's side.
    let riding: HashMap<usize, &str> = cut.iter().copied().collect();
    let mut touches: HashMap<usize, BTreeSet<&str>> = HashMap::new();
    for (e, el) in model.elements.iter().enumerate() {
        if el.kind != ElementKind::Hex8 || kind.get(&el.part) != Some(&PartKind::Flesh) {
            continue;
        }
        let ns: Vec<usize> = el
            .nodes
            .iter()
            .filter_map(|id| index.get(id).copied())
            .collect();
        let segs: BTreeSet<&str> = match riding.get(&e) {
            Some(&r) => [r].into(),
            None => ns.iter().filter_map(|&i| bone_of[i]).collect(),
        };
        for &i in ns.iter().filter(|&&i| bone_of[i].is_none()) {
            touches.entry(i).or_default().extend(&segs);
        }
    }
    for &(e, rides) in &cut {
        for slot in 0..model.elements[e].nodes.len() {
            let Some(&i) = index.get(&model.elements[e].nodes[slot]) else {
                continue; // already a copy
            };
            let shared = touches
                .get(&i)
                .is_some_and(|t| t.iter().any(|&s| s != rides));
            if bone_of[i].is_none() && shared {
                let id = *copies.entry((i, rides)).or_insert_with(|| {
                    next_id += 1;
                    next_id - 1
                });
                model.elements[e].nodes[slot] = id;
            }
        }
    }
    // The lining: where a riding joint space will slide over the other bone within the joint's
    // range of motion, the flesh on that bone is cut from it too (its own part, which slides on the
    // bone), or the joint space would run into tissue held to the bone it slides on.
    let mut linings: Vec<(u64, String, String)> = Vec::new();
    for ((upper, lower), &on_upper) in &ride {
        let (own, slid) = if on_upper {
            (upper.as_str(), lower.as_str())
        } else {
            (lower.as_str(), upper.as_str())
        };
        let Some(&space) = space_parts.get(&(own.to_owned(), slid.to_owned())) else {
            continue;
        };
        let Some((joint, _)) = centres.get(&(upper.clone(), lower.clone())) else {
            continue;
        };
        let rest: Vec<[f64; 3]> = riding_nodes
            .get(&space)
            .into_iter()
            .flatten()
            .map(|&i| model.nodes[i].pos)
            .collect();
        let swept = sweep(catalog, landmarks, joint, own, &rest);
        if swept.is_empty() {
            continue;
        }
        let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&swept);
        let reach2 = (LINING_REACH * h).powi(2);
        let lining = FIRST_JOINT_SPACE_PART + (space_parts.len() + linings.len()) as u64;
        let mut hexes = 0;
        for e in 0..model.elements.len() {
            let el = &model.elements[e];
            if el.kind != ElementKind::Hex8 || kind.get(&el.part) != Some(&PartKind::Flesh) {
                continue;
            }
            let mut any = false;
            for slot in 0..model.elements[e].nodes.len() {
                let Some(&i) = index.get(&model.elements[e].nodes[slot]) else {
                    continue;
                };
                if bone_of[i] != Some(slid) {
                    continue;
                }
                let q = model.nodes[i].pos;
                if tree.nearest_one::<SquaredEuclidean>(&q).distance > reach2 {
                    continue;
                }
                let id = *copies.entry((i, LINING)).or_insert_with(|| {
                    next_id += 1;
                    next_id - 1
                });
                model.elements[e].nodes[slot] = id;
                any = true;
            }
            if any {
                model.elements[e].part = lining;
                hexes += 1;
            }
        }
        if hexes > 0 {
            hexes_of.insert(lining, hexes);
            facing.entry(lining).or_default().insert(slid.to_owned());
            linings.push((lining, slid.to_owned(), own.to_owned()));
        }
    }
    report.split_nodes = copies.len();
    let mut new_nodes: Vec<(u64, usize)> = copies.iter().map(|(&(i, _), &id)| (id, i)).collect();
    new_nodes.sort_unstable();
    for (id, i) in new_nodes {
        let pos = model.nodes[i].pos;
        model.nodes.push(crate::model::Node { id, pos });
    }
    let (flesh_section, flesh_material) = model
        .parts
        .iter()
        .find(|p| p.kind == PartKind::Flesh)
        .map_or((1, 1), |p| (p.section, p.material));
    // A joint-space part, its part set of the bones it slides on (by `facing`) and the contact.
    let mut add = |model: &mut FeModel, id: u64, title: &str| {
        model.parts.push(Part {
            id,
            title: title.to_owned(),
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
        model.verbatim.push(contact_block(id, set, title));
        report
            .parts
            .push((title.to_owned(), hexes_of.get(&id).copied().unwrap_or(0)));
    };
    let mut by_id: Vec<((String, String), u64)> = space_parts.into_iter().collect();
    by_id.sort_unstable_by_key(|&(_, id)| id);
    let mut rides_on = Vec::new();
    for ((own, other), id) in by_id {
        add(model, id, &format!("joint space {own} against {other}"));
        if riding_parts.contains(&id) {
            rides_on.push((id, own));
        }
    }
    for (id, slid, facing_bone) in linings {
        add(
            model,
            id,
            &format!("joint space lining {slid} under {facing_bone}"),
        );
    }
    report.rides_on = rides_on;
    report
}

/// How close (in grid cells) a riding joint space must pass to a node of the bone it slides on,
/// somewhere in the joint's range, for the flesh on that node to become lining. Half a cell left
/// the flesh on the sides of the condyles, near the axis, held to the femur: at 100 deg of knee
/// flexion one hex inverted there (standard level, stepped and untangled); one cell and one and a
/// half gave none.
const LINING_REACH: f64 = 1.0;
/// The key of lining copies (no segment is called so).
const LINING: &str = "(lining)";
/// The step of the sweep through a joint's range, degrees.
const SWEEP_STEP_DEG: f64 = 5.0;

/// Where the nodes `rest` of a joint space riding on segment `own` pass relative to the other
/// bone of `joint`, over the normal range of each of its motions whose axis is the line through
/// two landmark points or a landmark point and a direction between two: every
/// [`SWEEP_STEP_DEG`] and at the ends. Motions about other axes are not swept.
fn sweep(
    catalog: &Catalog,
    landmarks: &BTreeMap<String, [f64; 3]>,
    joint: &str,
    own: &str,
    rest: &[[f64; 3]],
) -> Vec<[f64; 3]> {
    use crate::kinematics::DirectionSpec;
    use nalgebra::{Point3, Unit, UnitQuaternion, Vector3};
    let Some(j) = catalog.joints.iter().find(|j| j.joint == joint) else {
        return Vec::new();
    };
    // The motions turn the distal bone relative to the proximal one.
    let sign = if j.distal.as_deref().map(body).as_deref() == Some(&body(own)) {
        1.0
    } else {
        -1.0
    };
    let mut out = Vec::new();
    for m in &j.motions {
        let (Some(a), Some(range)) = (&m.axis, &m.range_deg) else {
            continue;
        };
        let line = match (&a.through, &a.point, &a.direction) {
            (Some([p, q]), _, _) => p
                .position(landmarks)
                .ok()
                .zip(q.position(landmarks).ok())
                .map(|(p, q)| (p, [q[0] - p[0], q[1] - p[1], q[2] - p[2]])),
            (None, Some(p), Some(DirectionSpec::Points { from, to })) => p
                .position(landmarks)
                .ok()
                .zip(
                    from.position(landmarks)
                        .ok()
                        .zip(to.position(landmarks).ok()),
                )
                .map(|(p, (f, t))| (p, [t[0] - f[0], t[1] - f[1], t[2] - f[2]])),
            _ => None,
        };
        let Some((p, d)) = line else { continue };
        let Some(u) = Unit::try_new(Vector3::from(d), 1e-9) else {
            continue;
        };
        let p = Point3::from(p);
        let (lo, hi) = (-range.negative, range.positive);
        let n = ((hi - lo) / SWEEP_STEP_DEG).ceil().max(1.0) as usize;
        for k in 0..=n {
            let angle = (lo + (hi - lo) * k as f64 / n as f64).to_radians() * sign;
            let r = UnitQuaternion::from_axis_angle(&u, angle);
            for q in rest {
                let x = p + r * (Point3::from(*q) - p);
                out.push([x.x, x.y, x.z]);
            }
        }
    }
    out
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
