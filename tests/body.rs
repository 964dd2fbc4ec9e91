//! The reference body at the coarse level: quality floors, bones, landmarks, mirror symmetry, the
//! closed skin, determinism, and the FE-glTF with its binding.
//!
//! Needs the Anny data: the cache of `scripts/fetch-anny.sh` (`$REPOSE_CACHE`, else
//! `$XDG_CACHE_HOME/repose`, else `~/.cache/repose`). When it is missing the test runs the script
//! (which downloads from PyPI) and fails if that does not work: it never passes without the data.

mod common;

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::PathBuf;
use std::process::Command;
use std::sync::OnceLock;

use repose::body::{self, Body, Level};
use repose::model::vec3::dist;
use repose::model::{ElementKind, PartKind};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn coarse() -> &'static Body {
    static BODY: OnceLock<Body> = OnceLock::new();
    BODY.get_or_init(|| {
        let (obj, rig) = common::anny_source();
        body::build(&obj, &rig, Level::Coarse).expect("coarse body")
    })
}

/// The standard level, for the kinematic tests: at the coarse level the foot, talus and forearm
/// bones are a cell or two thick, too few distinct landmark nodes to tell every motion apart.
fn standard() -> &'static Body {
    static BODY: OnceLock<Body> = OnceLock::new();
    BODY.get_or_init(|| {
        let (obj, rig) = common::anny_source();
        body::build(&obj, &rig, Level::Standard).expect("standard body")
    })
}

fn positions(b: &Body) -> HashMap<u64, [f64; 3]> {
    b.model.nodes.iter().map(|n| (n.id, n.pos)).collect()
}

fn hex_points(pos: &HashMap<u64, [f64; 3]>, e: &repose::model::Element) -> [[f64; 3]; 8] {
    let mut p = [[0.0; 3]; 8];
    for (q, id) in p.iter_mut().zip(e.node_ids()) {
        *q = pos[id];
    }
    p
}

#[test]
fn coarse_size_and_element_kinds() {
    let b = coarse();
    let n = b.model.nodes.len();
    assert!((20_000..=40_000).contains(&n), "{n} nodes");
    assert!(b.model.count(ElementKind::Hex8) > 15_000);
    assert!(b.model.count(ElementKind::Quad4) > 4_000);
    assert_eq!(
        b.model.count(ElementKind::Penta6) + b.model.count(ElementKind::Tet4),
        0
    );
}

#[test]
fn no_inverted_hex_and_scaled_jacobian_floor() {
    let b = coarse();
    let pos = positions(b);
    let mut worst = f64::INFINITY;
    for e in b
        .model
        .elements
        .iter()
        .filter(|e| e.kind == ElementKind::Hex8)
    {
        let q = body::hex_scaled_jacobian(&hex_points(&pos, e));
        worst = worst.min(q);
        assert!(q > 0.0, "hex {} inverted ({q})", e.id);
    }
    assert!(worst >= 0.2, "min scaled Jacobian {worst}");
    assert_eq!(b.report.inverted, 0);
}

#[test]
fn no_edge_shorter_than_a_tenth_of_the_grid() {
    let b = coarse();
    let pos = positions(b);
    let h = Level::Coarse.grid_mm();
    const EDGES: [[usize; 2]; 12] = [
        [0, 1],
        [1, 2],
        [2, 3],
        [3, 0],
        [4, 5],
        [5, 6],
        [6, 7],
        [7, 4],
        [0, 4],
        [1, 5],
        [2, 6],
        [3, 7],
    ];
    for e in b
        .model
        .elements
        .iter()
        .filter(|e| e.kind == ElementKind::Hex8)
    {
        let p = hex_points(&pos, e);
        for [a, c] in EDGES {
            let l = (0..3)
                .map(|k| (p[a][k] - p[c][k]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(l >= 0.1 * h, "hex {} has an edge of {l} mm", e.id);
        }
    }
}

/// Parts of each segment, and the segment of each bone part.
fn segments(b: &Body) -> (BTreeMap<String, Vec<u64>>, HashMap<u64, String>) {
    let mut of_part = HashMap::new();
    let mut seg = BTreeMap::new();
    for (name, s) in &b.binding.segments {
        for &p in &s.parts {
            of_part.insert(p, name.clone());
        }
        seg.insert(name.clone(), s.parts.clone());
    }
    (seg, of_part)
}

/// The segment each landmark of docs/binding.md lies on.
fn landmark_segment(name: &str) -> String {
    let side = if name.ends_with("_l") {
        "_l"
    } else if name.ends_with("_r") {
        "_r"
    } else {
        ""
    };
    let base = name.trim_end_matches(side);
    let seg = match base {
        "asis" | "pubic_symphysis" => "pelvis",
        "femoral_head" | "femur_medial_epicondyle" | "femur_lateral_epicondyle" => "femur",
        "tibia_eminence_medial" | "medial_malleolus" => "tibia",
        "lateral_malleolus" => "fibula",
        "patella_centre" => "patella",
        "navicular" | "calcaneus_posterior" | "toe_tip" => "foot",
        "humeral_head" | "humerus_medial_epicondyle" | "humerus_lateral_epicondyle" => "humerus",
        "radial_head" | "radial_styloid" => "radius",
        "ulnar_head" => "ulna",
        "capitate" | "lunate" | "middle_finger_tip" => "hand",
        "acromion" => "scapula",
        "jugular_notch" | "xiphoid" | "t1_body" | "t8_body" | "l1_body" | "l5_body" => "trunk",
        "c1_centre" => "c1",
        "dens_tip" | "c2_body" => "c2",
        "c3_body" => "c3",
        "c4_body" => "c4",
        "c5_body" => "c5",
        "c6_body" => "c6",
        "c7_body" => "c7",
        "occipital_condyle" | "vertex" | "sellion" => "head",
        other => panic!("landmark {other} is not in docs/binding.md"),
    };
    if base == "occipital_condyle" || seg == "pelvis" {
        return seg.to_owned();
    }
    format!("{seg}{side}")
}

const SIDED: [&str; 24] = [
    "asis",
    "femoral_head",
    "femur_medial_epicondyle",
    "femur_lateral_epicondyle",
    "tibia_eminence_medial",
    "medial_malleolus",
    "lateral_malleolus",
    "patella_centre",
    "navicular",
    "calcaneus_posterior",
    "toe_tip",
    "humeral_head",
    "humerus_medial_epicondyle",
    "humerus_lateral_epicondyle",
    "radial_head",
    "ulnar_head",
    "radial_styloid",
    "capitate",
    "lunate",
    "middle_finger_tip",
    "acromion",
    "occipital_condyle",
    "",
    "",
];
const MIDLINE: [&str; 17] = [
    "pubic_symphysis",
    "jugular_notch",
    "xiphoid",
    "t1_body",
    "t8_body",
    "l1_body",
    "l5_body",
    "c1_centre",
    "c2_body",
    "c3_body",
    "c4_body",
    "c5_body",
    "c6_body",
    "c7_body",
    "dens_tip",
    "vertex",
    "sellion",
];

#[test]
fn binding_has_every_segment_and_landmark_of_docs_binding_md() {
    let b = coarse();
    let mut want_segments: Vec<String> = ["trunk", "pelvis", "head"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    want_segments.extend((1..=7).map(|k| format!("c{k}")));
    for s in [
        "clavicle", "scapula", "humerus", "ulna", "radius", "hand", "femur", "patella", "tibia",
        "fibula", "talus", "foot",
    ] {
        want_segments.push(format!("{s}_l"));
        want_segments.push(format!("{s}_r"));
    }
    for s in &want_segments {
        let seg = b
            .binding
            .segments
            .get(s)
            .unwrap_or_else(|| panic!("segment {s} missing"));
        assert!(!seg.parts.is_empty());
    }
    let mut want: Vec<String> = MIDLINE.iter().map(|s| s.to_string()).collect();
    for s in SIDED.iter().filter(|s| !s.is_empty()) {
        want.push(format!("{s}_l"));
        want.push(format!("{s}_r"));
    }
    for name in &want {
        assert!(
            b.binding.landmarks.contains_key(name),
            "landmark {name} missing"
        );
    }
    assert_eq!(b.binding.landmarks.len(), want.len());
    // Every bone part belongs to a segment.
    let (_, of_part) = segments(b);
    for p in b.model.parts.iter().filter(|p| p.kind == PartKind::Bone) {
        assert!(
            of_part.contains_key(&p.id),
            "bone part {} in no segment",
            p.title
        );
    }
}

#[test]
fn every_landmark_inside_or_on_its_bone() {
    let b = coarse();
    let pos = positions(b);
    let (seg, _) = segments(b);
    let lm = b.binding.evaluate(&b.model);
    for (name, p) in &lm {
        let s = landmark_segment(name);
        let parts: HashSet<u64> = seg[&s].iter().copied().collect();
        let mut ok = false;
        for e in b.model.elements.iter().filter(|e| parts.contains(&e.part)) {
            let q = hex_points(&pos, e);
            // On a node of the bone.
            if q.iter().any(|n| (0..3).all(|k| (n[k] - p[k]).abs() < 1e-9)) {
                ok = true;
                break;
            }
            // Inside one of its hexes (bone hexes are grid cubes: their box).
            let inside = (0..3).all(|k| {
                let lo = q.iter().map(|n| n[k]).fold(f64::INFINITY, f64::min);
                let hi = q.iter().map(|n| n[k]).fold(f64::NEG_INFINITY, f64::max);
                p[k] >= lo - 1e-9 && p[k] <= hi + 1e-9
            });
            if inside {
                ok = true;
                break;
            }
        }
        assert!(ok, "landmark {name} at {p:?} is not inside or on {s}");
    }
}

/// At the coarse level too, each long bone reaches both of its joints: the elbow's, knee's and ankle's
/// landmarks sit at those joints, not at the other end of the bone (the coarse humerus was once its
/// head alone, which put the elbow's axis at the shoulder).
#[test]
fn long_bones_reach_both_joints_at_the_coarse_level() {
    let b = coarse();
    let lm = b.binding.evaluate(&b.model);
    let d = |a: &str, c: &str| dist(lm[a], lm[c]);
    for s in ["l", "r"] {
        let n = |x: &str| format!("{x}_{s}");
        let humerus = d(&n("humeral_head"), &n("radial_head"));
        for e in ["humerus_lateral_epicondyle", "humerus_medial_epicondyle"] {
            let (to_elbow, to_shoulder) =
                (d(&n(e), &n("radial_head")), d(&n(e), &n("humeral_head")));
            assert!(
                to_elbow < 0.3 * humerus && to_shoulder > 0.6 * humerus,
                "{e}_{s}: {to_elbow:.0} mm from the radial head, {to_shoulder:.0} mm from the humeral head"
            );
        }
        let femur = d(&n("femoral_head"), &n("tibia_eminence_medial"));
        for e in ["femur_lateral_epicondyle", "femur_medial_epicondyle"] {
            assert!(
                d(&n(e), &n("tibia_eminence_medial")) < 0.3 * femur,
                "{e}_{s}"
            );
        }
        let tibia = d(&n("tibia_eminence_medial"), &n("navicular"));
        assert!(
            d(&n("medial_malleolus"), &n("navicular")) < 0.35 * tibia,
            "medial_malleolus_{s}: {:.0} mm from the navicular, tibia {tibia:.0} mm",
            d(&n("medial_malleolus"), &n("navicular"))
        );
    }
}

#[test]
fn left_and_right_landmarks_mirror_each_other() {
    let b = coarse();
    let lm = b.binding.evaluate(&b.model);
    let mut pairs = 0;
    for (name, p) in &lm {
        if let Some(base) = name.strip_suffix("_l") {
            let q = lm[&format!("{base}_r")];
            let d = ((p[0] - q[0]).powi(2) + (p[1] + q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            assert!(
                d < 1.0,
                "{base}: left {p:?} and right {q:?} differ by {d} mm after reflection"
            );
            assert!(p[1] > 0.0, "{name} is not on the left (+Y)");
            pairs += 1;
        }
    }
    assert_eq!(pairs, 22);
    for m in MIDLINE {
        assert!(lm[m][1].abs() < 1.0, "{m} is off the midplane: {:?}", lm[m]);
    }
}

#[test]
fn bones_are_enclosed_by_flesh_and_joint_spaces_are_flesh() {
    let b = coarse();
    let kind: HashMap<u64, PartKind> = b.model.parts.iter().map(|p| (p.id, p.kind)).collect();
    let (_, of_part) = segments(b);
    let pos = positions(b);
    const FACES: [[usize; 4]; 6] = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 4, 7, 3],
        [1, 2, 6, 5],
    ];
    let mut faces: HashMap<[u64; 4], Vec<u64>> = HashMap::new();
    // Faces by corner positions: where a joint space is split from a bone, the two faces
    // coincide without sharing nodes.
    let mut by_place: HashMap<[[u64; 3]; 4], Vec<u64>> = HashMap::new();
    for e in b
        .model
        .elements
        .iter()
        .filter(|e| e.kind == ElementKind::Hex8)
    {
        for f in FACES {
            let mut key = f.map(|i| e.nodes[i]);
            key.sort_unstable();
            faces.entry(key).or_default().push(e.part);
            let mut place = f.map(|i| pos[&e.nodes[i]].map(f64::to_bits));
            place.sort_unstable();
            by_place.entry(place).or_default().push(e.part);
        }
    }
    let mut split = 0;
    for (key, parts) in &faces {
        if parts.iter().any(|p| kind[p] == PartKind::Bone) {
            let others = if parts.len() == 2 {
                parts.clone()
            } else {
                // A bone face against a joint space: the joint space's face lies on it.
                assert_eq!(parts.len(), 1, "bone face {key:?} in {} hexes", parts.len());
                let mut place = key.map(|id| pos[&id].map(f64::to_bits));
                place.sort_unstable();
                let there = &by_place[&place];
                assert_eq!(there.len(), 2, "bone face {key:?} on the outside");
                let title = |id: u64| b.model.part(id).map_or("", |p| p.title.as_str());
                let space = there.iter().copied().find(|&p| p != parts[0]);
                assert!(
                    space.is_some_and(|p| title(p).starts_with("joint space")),
                    "bone face {key:?} is against part {:?}, not a joint space",
                    space.map(title)
                );
                split += 1;
                there.clone()
            };
            let other = if kind[&others[0]] == PartKind::Bone {
                others[1]
            } else {
                others[0]
            };
            assert!(
                other == others[0] && other == others[1] || kind[&other] == PartKind::Flesh,
                "bone face {key:?} touches part {other} of kind {:?}",
                kind[&other]
            );
        }
    }
    assert!(split > 0, "no joint space is split from its bone");
    // No node belongs to bones of two segments.
    let mut seg_of_node: HashMap<u64, &str> = HashMap::new();
    for e in b
        .model
        .elements
        .iter()
        .filter(|e| kind[&e.part] == PartKind::Bone)
    {
        let s = of_part[&e.part].as_str();
        for n in e.node_ids() {
            let prev = seg_of_node.entry(*n).or_insert(s);
            assert_eq!(*prev, s, "node {n} is in bones of {prev} and {s}");
        }
    }
}

/// Joint spaces: no soft-tissue hex has nodes on both bones of an articulating pair (the knee's
/// femur and tibia), every copied node lies where its bone node is, and the deck slides every
/// joint space on its bone.
#[test]
fn joint_spaces_touch_one_bone_of_each_articulating_pair() {
    let b = coarse();
    let catalog = repose::kinematics::Catalog::builtin().expect("joints");
    let pairs = body::articulating_pairs(&catalog);
    assert!(pairs.contains(&("femur_r".to_string(), "tibia_r".to_string())));
    assert!(pairs.contains(&("humerus_l".to_string(), "radius_l".to_string())));
    // Segments held to a parent without a joint move with it.
    assert!(pairs.contains(&("trunk".to_string(), "humerus_r".to_string())));
    assert!(pairs.contains(&("femur_l".to_string(), "fibula_l".to_string())));
    assert!(!pairs.contains(&("tibia_r".to_string(), "fibula_r".to_string())));
    assert!(!pairs
        .iter()
        .any(|(a, b)| a.ends_with("_l") && b.ends_with("_r")));
    assert!(!pairs
        .iter()
        .any(|(a, b)| a.starts_with('c') && b.starts_with('c')));
    let kind: HashMap<u64, PartKind> = b.model.parts.iter().map(|p| (p.id, p.kind)).collect();
    let (_, of_part) = segments(b);
    let mut bone_of: HashMap<u64, &str> = HashMap::new();
    for e in &b.model.elements {
        if kind[&e.part] == PartKind::Bone {
            for n in e.node_ids() {
                bone_of.insert(*n, of_part[&e.part].as_str());
            }
        }
    }
    for e in b
        .model
        .elements
        .iter()
        .filter(|e| kind[&e.part] == PartKind::Flesh)
    {
        let segs: HashSet<&str> = e
            .node_ids()
            .iter()
            .filter_map(|n| bone_of.get(n).copied())
            .collect();
        for (x, y) in &pairs {
            assert!(
                !(segs.contains(x.as_str()) && segs.contains(y.as_str())),
                "element {} touches {x} and {y}",
                e.id
            );
        }
    }
    let spaces: Vec<&repose::model::Part> = b
        .model
        .parts
        .iter()
        .filter(|p| p.title.starts_with("joint space "))
        .collect();
    assert_eq!(spaces.len(), b.cavities.parts.len());
    for side in ["_l", "_r"] {
        assert!(
            spaces.iter().any(|p| p.title
                == format!("joint space femur{side} against tibia{side}")
                || p.title == format!("joint space tibia{side} against femur{side}")),
            "no knee joint space on side {side}"
        );
    }
    // Copies: each where an original node is, used only by joint-space hexes.
    let pos = positions(b);
    let max_original = b.model.nodes.len() as u64 - b.cavities.split_nodes as u64;
    let places: HashSet<[u64; 3]> = b
        .model
        .nodes
        .iter()
        .filter(|n| n.id <= max_original)
        .map(|n| n.pos.map(f64::to_bits))
        .collect();
    let mut copies = 0;
    for e in &b.model.elements {
        for n in e.node_ids() {
            if *n > max_original {
                copies += 1;
                assert!(
                    places.contains(&pos[n].map(f64::to_bits)),
                    "copy {n} lies on no original node"
                );
                assert!(b
                    .model
                    .part(e.part)
                    .is_some_and(|p| p.title.starts_with("joint space ")));
            }
        }
    }
    assert!(copies >= b.cavities.split_nodes);
    let contacts = b
        .model
        .verbatim
        .iter()
        .filter(|v| v.keyword == "*CONTACT_AUTOMATIC_SURFACE_TO_SURFACE_ID")
        .count();
    assert_eq!(contacts, spaces.len());
    for p in &spaces {
        let set = b
            .model
            .part_sets
            .iter()
            .find(|s| s.id == 1000 + p.id)
            .expect("part set");
        assert!(!set.parts.is_empty() && set.parts.iter().all(|q| kind[q] == PartKind::Bone));
    }
}

/// The knees' linings: the flesh on the femoral condyles that the riding joint space reaches in
/// the knee's range is its own part, each hex with a node cut from the femur (a copy on a femur
/// node), belonging to no segment and sliding on the femur by a contact; behind the condyles
/// (where the plateau goes in flexion) no other flesh is held to the femur.
#[test]
fn the_knees_linings_are_cut_from_the_femur_where_the_plateau_slides() {
    let b = coarse();
    let kind: HashMap<u64, PartKind> = b.model.parts.iter().map(|p| (p.id, p.kind)).collect();
    let (_, of_part) = segments(b);
    let pos = positions(b);
    let mut bone_of: HashMap<u64, &str> = HashMap::new();
    for e in &b.model.elements {
        if kind[&e.part] == PartKind::Bone {
            for n in e.node_ids() {
                bone_of.insert(*n, of_part[&e.part].as_str());
            }
        }
    }
    let binding =
        repose::anatomy::Binding::from_value(&b.binding.to_json()).expect("binding reads back");
    let landmarks = binding.landmarks_on(&b.model).expect("landmarks");
    for side in ["_l", "_r"] {
        let title = format!("joint space lining femur{side} under tibia{side}");
        let lining = b
            .model
            .parts
            .iter()
            .find(|p| p.title == title)
            .unwrap_or_else(|| panic!("no part {title}"));
        assert_eq!(lining.kind, PartKind::Flesh);
        assert!(
            !of_part.contains_key(&lining.id),
            "{title} belongs to a segment"
        );
        let set = b
            .model
            .part_sets
            .iter()
            .find(|s| s.id == 1000 + lining.id)
            .expect("part set");
        assert!(!set.parts.is_empty());
        assert!(set
            .parts
            .iter()
            .all(|q| of_part[q] == format!("femur{side}") && kind[q] == PartKind::Bone));
        let femur = format!("femur{side}");
        let femur_places: HashSet<[u64; 3]> = bone_of
            .iter()
            .filter(|(_, s)| **s == femur)
            .map(|(n, _)| pos[n].map(f64::to_bits))
            .collect();
        let mut hexes = 0;
        for e in b.model.elements.iter().filter(|e| e.part == lining.id) {
            hexes += 1;
            assert!(
                e.node_ids().iter().any(|n| !bone_of.contains_key(n)
                    && femur_places.contains(&pos[n].map(f64::to_bits))),
                "lining hex {} has no node cut from the femur",
                e.id
            );
        }
        assert!(hexes > 0, "{title}: no hexes");
        // Behind the condyles: femur nodes behind the flexion axis (through the epicondyles) and
        // below the top of the epicondyles' level by a condyle's radius, within 30 mm of the axis.
        let (lat, med) = (
            landmarks[&format!("femur_lateral_epicondyle{side}")],
            landmarks[&format!("femur_medial_epicondyle{side}")],
        );
        let mid = [0, 1, 2].map(|a| (lat[a] + med[a]) / 2.0);
        let (lo, hi) = (lat[1].min(med[1]), lat[1].max(med[1]));
        for e in b
            .model
            .elements
            .iter()
            .filter(|e| kind[&e.part] == PartKind::Flesh && e.part != lining.id)
        {
            for n in e.node_ids() {
                if bone_of.get(n) != Some(&femur.as_str()) {
                    continue;
                }
                let p = pos[n];
                let r = ((p[0] - mid[0]).powi(2) + (p[2] - mid[2]).powi(2)).sqrt();
                let behind = p[0] < mid[0] - 1.0 && p[2] < mid[2] + 1.0;
                assert!(
                    !(behind && r < 30.0 && p[1] > lo && p[1] < hi),
                    "flesh hex {} is held to femur node {n} at {p:?} behind the condyles",
                    e.id
                );
            }
        }
    }
}

/// The joint spaces of the knees, hips, shoulders, forearms and wrists ride on one bone of their
/// pair, the one away from the joint's centre (the tibial plateau, sliding on the femoral condyles;
/// the acetabulum, sliding on the femoral head), as a part of that bone's segment, and share no node
/// with bone or tissue of another segment. The other joint spaces (the elbows' and ankles') belong
/// to no segment (their copies are soft tissue).
#[test]
fn joint_spaces_ride_on_one_bone_and_are_cut_from_the_rest() {
    let b = coarse();
    let kind: HashMap<u64, PartKind> = b.model.parts.iter().map(|p| (p.id, p.kind)).collect();
    let (_, of_part) = segments(b);
    let all: Vec<&repose::model::Part> = b
        .model
        .parts
        .iter()
        .filter(|p| p.title.starts_with("joint space "))
        .collect();
    let spaces: Vec<&repose::model::Part> = all
        .iter()
        .copied()
        .filter(|p| of_part.contains_key(&p.id))
        .collect();
    for side in ["_l", "_r"] {
        for title in [
            format!("joint space tibia{side} against femur{side}"),
            format!("joint space pelvis against femur{side}"),
        ] {
            assert!(
                spaces.iter().any(|p| p.title == title),
                "no riding part {title}"
            );
        }
    }
    // The pairs across the riding joints (knee, hip, shoulder, forearm, wrist), either way round.
    let rides = |own: &str, other: &str| {
        let bone = |s: &str| s.trim_end_matches("_l").trim_end_matches("_r").to_owned();
        let mut pair = [bone(own), bone(other)];
        pair.sort();
        matches!(
            [pair[0].as_str(), pair[1].as_str()],
            ["femur", "tibia"]
                | ["femur", "pelvis"]
                | ["humerus", "scapula"]
                | ["humerus", "trunk"]
                | ["radius", "ulna"]
                | ["hand", "radius"]
                | ["hand", "ulna"]
        )
    };
    for p in all
        .iter()
        .filter(|p| !p.title.starts_with("joint space lining "))
    {
        let rest = p.title.trim_start_matches("joint space ");
        let (own, other) = rest.split_once(" against ").expect("title");
        assert_ne!(own, other);
        match of_part.get(&p.id) {
            Some(s) => {
                assert_eq!(s, own, "{}", p.title);
                assert!(rides(own, other), "{} rides", p.title);
            }
            None => assert!(!rides(own, other), "{} does not ride", p.title),
        }
    }
    // The segment whose tissue each node belongs to: bones by their segment, joint spaces by the
    // segment they ride on; flesh hexes lend a node the segments of the bones they touch.
    let mut bone_of: HashMap<u64, &str> = HashMap::new();
    for e in b
        .model
        .elements
        .iter()
        .filter(|e| kind[&e.part] == PartKind::Bone)
    {
        for n in e.node_ids() {
            bone_of.insert(*n, of_part[&e.part].as_str());
        }
    }
    let mut space_nodes: HashMap<u64, &str> = HashMap::new();
    for e in &b.model.elements {
        if let Some(p) = spaces.iter().find(|p| p.id == e.part) {
            let own = of_part[&p.id].as_str();
            for n in e.node_ids() {
                let prev = space_nodes.entry(*n).or_insert(own);
                assert_eq!(
                    *prev, own,
                    "node {n} is in joint spaces on {prev} and {own}"
                );
                if let Some(s) = bone_of.get(n) {
                    assert_eq!(*s, own, "joint space on {own} uses node {n} of {s}");
                }
            }
        }
    }
    for e in b.model.elements.iter().filter(|e| {
        e.kind == ElementKind::Hex8
            && kind[&e.part] == PartKind::Flesh
            && !spaces.iter().any(|p| p.id == e.part)
    }) {
        let touched: HashSet<&str> = e
            .node_ids()
            .iter()
            .filter_map(|n| bone_of.get(n).copied())
            .collect();
        for n in e.node_ids().iter().filter(|n| !bone_of.contains_key(n)) {
            if let Some(own) = space_nodes.get(n) {
                assert!(
                    touched.iter().all(|s| s == own),
                    "element {} on {touched:?} shares node {n} with a joint space on {own}",
                    e.id
                );
            }
        }
    }
}

/// `repose body -o body.k`: the deck reads back with the same nodes, elements, part kinds (guessed
/// from titles, so a joint space naming its bones must still read as flesh), part sets and contacts.
#[test]
fn the_body_as_a_deck_reads_back_with_its_part_kinds_and_contacts() {
    use repose::io::keyword::{read_deck, write_deck, ReadOptions};
    let b = coarse();
    let bytes = write_deck(&b.model, None).expect("writes");
    let deck = read_deck(
        "body.k",
        bytes,
        &mut |_: &str| None,
        &ReadOptions::default(),
    )
    .expect("reads");
    let m = &deck.model;
    assert_eq!(m.nodes.len(), b.model.nodes.len());
    assert_eq!(m.elements.len(), b.model.elements.len());
    for (a, z) in b.model.parts.iter().zip(&m.parts) {
        assert_eq!((a.id, &a.title), (z.id, &z.title));
        assert_eq!(a.kind, z.kind, "part {} '{}'", a.id, a.title);
    }
    assert_eq!(m.part_sets.len(), b.model.part_sets.len());
    for (a, z) in b.model.part_sets.iter().zip(&m.part_sets) {
        assert_eq!((a.id, &a.parts), (z.id, &z.parts));
    }
    let contacts = |m: &repose::model::FeModel| {
        m.verbatim
            .iter()
            .filter(|v| v.keyword.starts_with("*CONTACT"))
            .count()
    };
    assert_eq!(contacts(m), contacts(&b.model));
    assert!(contacts(m) > 0);
}

#[test]
fn skin_is_closed_and_shares_nodes_with_the_flesh() {
    let b = coarse();
    let skin: HashSet<u64> = b
        .model
        .parts
        .iter()
        .filter(|p| p.kind == PartKind::Skin)
        .map(|p| p.id)
        .collect();
    let mut edges: HashMap<(u64, u64), usize> = HashMap::new();
    let mut skin_nodes = HashSet::new();
    for e in b.model.elements.iter().filter(|e| skin.contains(&e.part)) {
        assert_eq!(e.kind, ElementKind::Quad4);
        let n = e.node_ids();
        for i in 0..4 {
            let (a, c) = (n[i], n[(i + 1) % 4]);
            *edges.entry((a.min(c), a.max(c))).or_default() += 1;
            skin_nodes.insert(a);
        }
    }
    assert!(!edges.is_empty());
    for (e, count) in &edges {
        assert_eq!(*count, 2, "skin edge {e:?} is in {count} skin faces");
    }
    let solid_nodes: HashSet<u64> = b
        .model
        .elements
        .iter()
        .filter(|e| e.kind == ElementKind::Hex8)
        .flat_map(|e| e.node_ids().to_vec())
        .collect();
    assert!(skin_nodes.is_subset(&solid_nodes));
}

/// Every skin quad: not folded (Verdict's quad scaled Jacobian, as `repose quality` reports it,
/// positive) and facing out of the hex it caps. Returns the worst quad scaled Jacobian.
fn check_skin_shells(b: &Body) -> f64 {
    let pos = positions(b);
    let key = |f: [u64; 4]| {
        let mut k = f;
        k.sort_unstable();
        k
    };
    const FACES: [[usize; 4]; 6] = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 4, 7, 3],
        [1, 2, 6, 5],
    ];
    let mut capped: HashMap<[u64; 4], Vec<[f64; 3]>> = HashMap::new();
    for e in b
        .model
        .elements
        .iter()
        .filter(|e| e.kind == ElementKind::Hex8)
    {
        let n = e.node_ids();
        let p = hex_points(&pos, e);
        for f in FACES {
            capped
                .entry(key(f.map(|i| n[i])))
                .or_default()
                .push(centroid(&p));
        }
    }
    let mut worst = f64::INFINITY;
    let mut count = 0;
    for e in b
        .model
        .elements
        .iter()
        .filter(|e| e.kind == ElementKind::Quad4)
    {
        let n = e.node_ids();
        let p: Vec<[f64; 3]> = n.iter().map(|id| pos[id]).collect();
        let q = repose::quality::element_quality(ElementKind::Quad4, &p)
            .expect("quad")
            .scaled_jacobian;
        assert!(q > 0.0, "skin quad {} folded (scaled Jacobian {q})", e.id);
        worst = worst.min(q);
        let hexes = &capped[&key([n[0], n[1], n[2], n[3]])];
        assert_eq!(
            hexes.len(),
            1,
            "skin quad {} caps {} hexes",
            e.id,
            hexes.len()
        );
        let d = |a: [f64; 3], c: [f64; 3]| [a[0] - c[0], a[1] - c[1], a[2] - c[2]];
        let (u, w) = (d(p[2], p[0]), d(p[3], p[1]));
        let normal = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        let out = d(centroid(&p), hexes[0]);
        let along: f64 = (0..3).map(|a| normal[a] * out[a]).sum();
        assert!(along > 0.0, "skin quad {} faces into its hex", e.id);
        count += 1;
    }
    assert!(count > 4_000, "{count} skin quads");
    worst
}

fn centroid(p: &[[f64; 3]]) -> [f64; 3] {
    let mut c = [0.0; 3];
    for q in p {
        for a in 0..3 {
            c[a] += q[a] / p.len() as f64;
        }
    }
    c
}

#[test]
fn skin_shells_are_not_folded_and_face_out() {
    let b = coarse();
    let worst = check_skin_shells(b);
    assert!(worst >= 0.2, "worst skin quad scaled Jacobian {worst}");
    assert_eq!(b.report.skin_inverted, 0);
    assert_eq!(b.report.skin_misoriented, 0);
}

/// The standard level once folded a skin quad at the right thumb (where the mitten capsule meets
/// the skin), invisible to the hex checks.
#[test]
fn standard_skin_shells_are_not_folded_and_face_out() {
    let b = standard();
    let worst = check_skin_shells(b);
    assert!(worst >= 0.2, "worst skin quad scaled Jacobian {worst}");
    assert_eq!(b.report.skin_inverted, 0);
}

/// At the coarse grid the forefoot is under three cells thick; the toes were lost back to 30 mm
/// behind their tips (skin 120 mm from the mesh). Every skin vertex of the front of each foot now
/// has an outer mesh node within two grid sizes.
#[test]
fn the_front_of_the_foot_is_kept_at_the_coarse_level() {
    let b = coarse();
    let (obj, rig) = common::anny_source();
    let source = body::load_source(&obj, &rig).expect("source");
    let pos = positions(b);
    let outer: Vec<[f64; 3]> = b
        .model
        .elements
        .iter()
        .filter(|e| e.kind == ElementKind::Quad4)
        .flat_map(|e| e.node_ids().iter().map(|id| pos[id]))
        .filter(|p| p[2] < 80.0)
        .collect();
    let h = Level::Coarse.grid_mm();
    let front: Vec<&[f64; 3]> = source
        .skin
        .vertices
        .iter()
        .filter(|v| v[2] < 60.0 && v[0] > 100.0)
        .collect();
    assert!(front.len() > 100, "{} forefoot vertices", front.len());
    for v in front {
        let d = outer
            .iter()
            .map(|p| (0..3).map(|a| (p[a] - v[a]).powi(2)).sum::<f64>().sqrt())
            .fold(f64::INFINITY, f64::min);
        assert!(
            d <= 2.0 * h,
            "forefoot skin vertex {v:?} is {d} mm from the mesh"
        );
    }
}

/// The mesh's outer surface (its skin quads, each as two triangles), to tell whether a point is
/// held by the mesh and how far it is from the surface.
struct Outer {
    triangles: Vec<[[f64; 3]; 3]>,
    /// Points on the quads (5 x 5 bilinear samples each): within about a tenth of a cell of
    /// them.
    samples: Vec<[f64; 3]>,
}

impl Outer {
    fn of(b: &Body) -> Outer {
        let pos = positions(b);
        let (mut triangles, mut samples) = (Vec::new(), Vec::new());
        for e in b
            .model
            .elements
            .iter()
            .filter(|e| e.kind == ElementKind::Quad4)
        {
            let q: Vec<[f64; 3]> = e.node_ids().iter().map(|id| pos[id]).collect();
            triangles.push([q[0], q[1], q[2]]);
            triangles.push([q[0], q[2], q[3]]);
            for s in 0..5 {
                for t in 0..5 {
                    let (u, v) = (s as f64 / 4.0, t as f64 / 4.0);
                    let w = [(1.0 - u) * (1.0 - v), u * (1.0 - v), u * v, (1.0 - u) * v];
                    samples.push(std::array::from_fn(|a| {
                        (0..4).map(|k| w[k] * q[k][a]).sum::<f64>()
                    }));
                }
            }
        }
        Outer { triangles, samples }
    }

    /// Whether `p` lies inside the closed surface (crossings of a slightly tilted ray upward).
    fn holds(&self, p: [f64; 3]) -> bool {
        let d = [0.0123, 0.0371, 1.0];
        let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
        let cross = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let dot = |a: [f64; 3], b: [f64; 3]| (0..3).map(|k| a[k] * b[k]).sum::<f64>();
        let crossings = self
            .triangles
            .iter()
            .filter(|t| {
                // Moeller-Trumbore.
                let (e1, e2) = (sub(t[1], t[0]), sub(t[2], t[0]));
                let h = cross(d, e2);
                let det = dot(e1, h);
                if det.abs() < 1e-12 {
                    return false;
                }
                let s = sub(p, t[0]);
                let u = dot(s, h) / det;
                let q = cross(s, e1);
                let v = dot(d, q) / det;
                u >= 0.0 && v >= 0.0 && u + v <= 1.0 && dot(e2, q) / det > 0.0
            })
            .count();
        crossings % 2 == 1
    }

    /// How far `p` is from the mesh: 0 inside, else the distance to the surface.
    fn distance(&self, p: [f64; 3]) -> f64 {
        if self.holds(p) {
            return 0.0;
        }
        self.samples
            .iter()
            .map(|q| (0..3).map(|a| (q[a] - p[a]).powi(2)).sum::<f64>().sqrt())
            .fold(f64::INFINITY, f64::min)
    }
}

/// The skin vertices of the fingers and thumbs (beyond the wrist's plane and more than 60 mm from
/// the rig's wrist) and of the toes (front of the foot, as in the foot test above).
fn finger_and_toe_vertices(source: &body::Source) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let mut fingers = Vec::new();
    for side in ["L", "R"] {
        let wrist = source.heads[&format!("wrist.{side}")];
        let elbow = source.heads[&format!("lowerarm01.{side}")];
        let fore: Vec<f64> = (0..3).map(|a| wrist[a] - elbow[a]).collect();
        fingers.extend(source.skin.vertices.iter().copied().filter(|v| {
            let q: Vec<f64> = (0..3).map(|a| v[a] - wrist[a]).collect();
            let along: f64 = (0..3).map(|a| q[a] * fore[a]).sum();
            let far = q.iter().map(|x| x * x).sum::<f64>() > 60.0 * 60.0;
            along > 0.0 && far && v[1] * wrist[1] > 0.0 && v[2] > 700.0
        }));
    }
    let toes = source
        .skin
        .vertices
        .iter()
        .copied()
        .filter(|v| v[2] < 60.0 && v[0] > 100.0)
        .collect();
    (fingers, toes)
}

/// Issue #4: the thumbs stuck out of the hand's mitten capsule and were lost from the mesh at
/// every level (the thumb tip 35.9 mm from the mesh at coarse, 49.9 mm at standard); the paddle
/// mitten holds the whole hand. Every skin vertex of the distal 30 mm of each thumb lies inside
/// the mesh or within one grid size of its outer surface.
#[test]
fn issue_4_the_thumbs_are_meshed_within_a_grid_size() {
    let b = coarse();
    let (obj, rig) = common::anny_source();
    let source = body::load_source(&obj, &rig).expect("source");
    let outer = Outer::of(b);
    let h = Level::Coarse.grid_mm();
    for tip in [[287.4, 387.3, 1016.7], [287.4, -387.3, 1016.7]] {
        let thumb: Vec<&[f64; 3]> = source
            .skin
            .vertices
            .iter()
            .filter(|v| (0..3).map(|a| (v[a] - tip[a]).powi(2)).sum::<f64>() < 30.0 * 30.0)
            .collect();
        assert!(thumb.len() > 50, "{} thumb vertices", thumb.len());
        let worst = thumb
            .iter()
            .map(|v| outer.distance(**v))
            .fold(0.0, f64::max);
        assert!(
            worst <= h,
            "a thumb skin vertex near {tip:?} is {worst:.1} mm from the mesh"
        );
    }
}

/// Issue #4, behind the thumb: Anny's fingers are spread, so the little, ring and index
/// fingertips stuck out of the hand's capsule (up to 42 mm from the mesh), and at the standard
/// level the toes were lost (41 mm). Every skin vertex of the fingers, the thumbs and the toes
/// lies inside the mesh (the paddle and foot mittens are meshed) or within one grid size of its
/// outer surface, at the coarse and the standard level (the coarse toes: two).
#[test]
fn issue_4_fingertips_and_toes_are_held_by_the_mesh() {
    let (obj, rig) = common::anny_source();
    let source = body::load_source(&obj, &rig).expect("source");
    let (fingers, toes) = finger_and_toe_vertices(&source);
    assert!(fingers.len() > 1000, "{} finger vertices", fingers.len());
    assert!(toes.len() > 100, "{} toe vertices", toes.len());
    for (b, level) in [(coarse(), Level::Coarse), (standard(), Level::Standard)] {
        let outer = Outer::of(b);
        let h = level.grid_mm();
        for (what, points) in [("finger", &fingers), ("toe", &toes)] {
            let (worst, at) = points
                .iter()
                .map(|&v| (outer.distance(v), v))
                .fold((0.0, [0.0; 3]), |a, c| if c.0 > a.0 { c } else { a });
            // At coarse the foot mitten stops 8 mm short of the toe tip (16.9 mm today): two
            // grid sizes there, as in the foot test above.
            let allowed = if what == "toe" && level == Level::Coarse {
                2.0 * h
            } else {
                h
            };
            assert!(
                worst <= allowed,
                "{}: a {what} skin vertex {at:?} is {worst:.1} mm from the mesh",
                level.name()
            );
        }
    }
}

/// The fibula once stopped 130 mm above the ankle at the standard level, so the lateral
/// malleolus sat on the shank (z 224 mm against the medial's 88 mm). It is the lower of the two
/// and the more lateral.
#[test]
fn the_lateral_malleolus_is_at_the_ankle() {
    let b = standard();
    let lm = b.binding.evaluate(&b.model);
    for x in ["_l", "_r"] {
        let lat = lm[&format!("lateral_malleolus{x}")];
        let med = lm[&format!("medial_malleolus{x}")];
        assert!(
            lat[2] < med[2] + 5.0,
            "{x}: lateral {lat:?}, medial {med:?}"
        );
        assert!(
            med[2] - lat[2] < 50.0,
            "{x}: lateral {lat:?}, medial {med:?}"
        );
        assert!(
            lat[1].abs() > med[1].abs(),
            "{x}: lateral {lat:?}, medial {med:?}"
        );
    }
}

#[test]
fn head_hands_and_feet_exist() {
    let b = coarse();
    let (seg, _) = segments(b);
    for s in [
        "head", "hand_l", "hand_r", "foot_l", "foot_r", "talus_l", "talus_r",
    ] {
        let parts: HashSet<u64> = seg[s].iter().copied().collect();
        let n = b
            .model
            .elements
            .iter()
            .filter(|e| parts.contains(&e.part))
            .count();
        assert!(n > 0, "segment {s} has no elements");
    }
    let lm = b.binding.evaluate(&b.model);
    // The body reaches from the soles to the top of the head and out to the hands.
    let (lo, hi) = b.model.bounding_box().expect("nodes");
    assert!(lo[2] < 10.0 && hi[2] > 1600.0, "{lo:?} {hi:?}");
    assert!(lm["middle_finger_tip_l"][1] > 400.0);
}

#[test]
fn parts_have_kinds_and_elastic_materials() {
    let b = coarse();
    for p in &b.model.parts {
        assert_ne!(p.kind, PartKind::Other, "part {}", p.title);
        let m = b.model.material(p.material).expect("material");
        assert_eq!(m.keyword, "*MAT_ELASTIC");
        assert!(m.text.starts_with("*MAT_ELASTIC"));
        assert!(m.density.is_some() && m.youngs_modulus.is_some() && m.poisson_ratio.is_some());
        assert!(b.model.section(p.section).is_some());
    }
}

#[test]
fn deterministic_bytes_and_fegltf_round_trip_with_binding() {
    let (obj, rig) = common::anny_source();
    let again = body::build(&obj, &rig, Level::Coarse).expect("coarse body");
    let b = coarse();
    let json = b.binding.to_json();
    let glb = repose::io::fegltf::write_glb_with(
        &b.model,
        &[("binding".to_string(), json.clone())]
            .into_iter()
            .collect(),
    )
    .expect("glb");
    let glb2 = repose::io::fegltf::write_glb_with(
        &again.model,
        &[("binding".to_string(), again.binding.to_json())]
            .into_iter()
            .collect(),
    )
    .expect("glb");
    assert!(glb == glb2, "two builds gave different bytes");
    let back = repose::io::fegltf::read_glb(&glb).expect("read back");
    assert_eq!(back, b.model);
    let binding = repose::io::fegltf::read_glb_with(&glb)
        .expect("binding")
        .1
        .remove("binding")
        .expect("present");
    assert_eq!(binding, json);
    assert_eq!(binding["version"], 1);
    // The Khronos validator accepts it.
    let path = std::env::temp_dir().join(format!("repose-body-{}.glb", std::process::id()));
    std::fs::write(&path, &glb).expect("write");
    let out = Command::new("node")
        .arg(repo().join("scripts/validate-gltf.mjs"))
        .arg(&path)
        .output()
        .expect("node is needed for the glTF validator");
    let _ = std::fs::remove_file(&path);
    assert!(
        out.status.success(),
        "validator: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The joints of `joints/` evaluated on the standard reference body: every motion moves the body and
/// reads back from its landmarks within 0.1 deg; knee flexion moves exactly the right shank, foot
/// and (coupled) patella; the positioner prepares and poses it with the bones exactly rigid.
mod on_the_reference_body {
    use super::*;
    use repose::anatomy::Binding;
    use repose::kinematics::{apply_rigid, read_back, Catalog, Posture, Skeleton};
    use repose::smoothing::{refine_positions, Blend, Positioner, PrepareOptions};

    fn setup() -> (Catalog, Binding, Skeleton) {
        let b = standard();
        let catalog = Catalog::builtin().expect("joints");
        let binding = Binding::from_value(&b.binding.to_json()).expect("binding");
        let skeleton = Skeleton::on_model(&catalog, &b.model, &binding)
            .expect("the joints evaluate on the body");
        (catalog, binding, skeleton)
    }

    /// The standard body's positioner (default options), prepared once for the tests that pose it.
    fn positioner() -> &'static Positioner {
        static P: OnceLock<Positioner> = OnceLock::new();
        P.get_or_init(|| {
            let (catalog, binding, _) = setup();
            Positioner::prepare(
                &catalog,
                &standard().model,
                &binding,
                &PrepareOptions::default(),
            )
            .expect("prepares")
        })
    }

    #[test]
    fn every_motion_reads_back_within_a_tenth_of_a_degree() {
        let b = standard();
        let (catalog, binding, skeleton) = setup();
        let nodes = binding.segment_nodes(&b.model).expect("segment nodes");
        let on = binding.landmark_segments(&b.model, &nodes);
        let reference = binding.landmarks_on(&b.model).expect("landmarks");
        let before = b.model.positions();
        let free: Vec<String> = catalog
            .motions()
            .filter(|(_, m)| m.coupled.is_none())
            .map(|(_, m)| m.id.clone())
            .collect();
        assert_eq!(free.len(), 30);
        for id in &free {
            let range = catalog.motion(id).and_then(|m| m.range_deg).expect("range");
            for angle in [0.6 * range.positive, -0.6 * range.negative] {
                if angle == 0.0 {
                    continue;
                }
                let posture = Posture::new().with(id, angle);
                let pose = skeleton.forward(&posture).expect("pose");
                let mut posed = b.model.clone();
                for (n, p) in posed
                    .nodes
                    .iter_mut()
                    .zip(apply_rigid(&before, &nodes, &skeleton, &pose))
                {
                    n.pos = p;
                }
                let measured = binding.landmarks_on(&posed).expect("landmarks");
                let got = read_back(&skeleton, &reference, &on, &measured).expect("read back");
                for other in &free {
                    let want = if other == id { angle } else { 0.0 };
                    let have = got.posture.angles_deg[other];
                    assert!(
                        (have - want).abs() < 0.1,
                        "{id} = {angle}: read {other} = {have}"
                    );
                }
            }
        }
    }

    /// The presets count from the anatomical position: each on the A-pose body, turned into angles
    /// from its reference posture (`Skeleton::solve_anatomical_on_model`) and posed rigidly, reads
    /// back from the posed landmarks at the preset's own angles (to 1e-3 deg), every motion it
    /// leaves out at 0: seated, the shoulders, abducted 42.1 deg at rest, come down to the sides.
    /// Only a reading undefined in the posture is not met (hip abduction at 90 deg of flexion).
    /// Taking the reference's angles off instead (`Posture::on_reference`) leaves the seated
    /// shoulders 20 deg short of their flexion.
    #[test]
    fn an_anatomical_preset_poses_the_a_pose_body_as_it_says() {
        let b = standard();
        let (catalog, binding, skeleton) = setup();
        let reference =
            Skeleton::anatomical_angles_on_model(&catalog, &b.model, &binding).expect("reads");
        assert!(reference["shoulder_r.abduction"] > 40.0, "{reference:?}");
        let nodes = binding.segment_nodes(&b.model).expect("segment nodes");
        let read_posed = |posture: &Posture| {
            let pose = skeleton.forward(posture).expect("pose");
            let mut posed = b.model.clone();
            let moved = apply_rigid(&b.model.positions(), &nodes, &skeleton, &pose);
            for (n, p) in posed.nodes.iter_mut().zip(moved) {
                n.pos = p;
            }
            Skeleton::anatomical_angles_on_model(&catalog, &posed, &binding).expect("reads")
        };
        for (file, text) in repose::kinematics::PRESET_FILES {
            let (preset, _) = Posture::from_json(text.as_bytes(), &catalog).expect("preset");
            if !preset.anatomical {
                continue;
            }
            let solved = Skeleton::solve_anatomical_on_model(&catalog, &b.model, &binding, &preset)
                .expect("solves");
            let read = read_posed(&solved.posture);
            let mut off = Vec::new();
            for (id, r) in &reference {
                let want = preset.angles_deg.get(id).copied().unwrap_or(0.0);
                match read.get(id) {
                    Some(a) if (a - want).abs() < 1e-3 => {}
                    None if solved.unmet.iter().any(|(m, got)| m == id && got.is_none()) => {}
                    got => off.push(format!("{id}: {want} wanted, {got:?} read (reference {r})")),
                }
            }
            assert!(off.is_empty(), "{file}: {off:#?}");
            if file == "seated_occupant.json" {
                let unmet: Vec<&str> = solved.unmet.iter().map(|(m, _)| m.as_str()).collect();
                assert_eq!(unmet, ["hip_l.abduction", "hip_r.abduction"]);
                let subtracted = read_posed(&preset.on_reference(&catalog, &reference));
                assert!(subtracted["shoulder_r.flexion"] < 1.0, "{subtracted:?}");
            }
        }
    }

    #[test]
    fn the_positioner_poses_the_body_with_rigid_bones() {
        let b = standard();
        let (_, binding, _) = setup();
        let p = positioner();
        let smoothed: usize = p.prepared.regions.iter().map(|r| r.nodes.len()).sum();
        assert!(smoothed > 1000, "{smoothed} region nodes");
        let posture = Posture::new()
            .with("knee_r.flexion", 30.0)
            .with("elbow_l.flexion", 40.0);
        let posed = p.pose(&posture).expect("poses");
        assert_bones_rigid(&binding, p, &posture, &posed, "");
        let unchanged = p.pose(&Posture::new()).expect("poses");
        assert!(unchanged
            .iter()
            .zip(b.model.nodes.iter())
            .all(|(a, n)| (0..3).all(|k| (a[k] - n.pos[k]).abs() < 1e-9)));
    }

    /// Every bone node of the standard body at `posed` is where forward kinematics of `posture`
    /// puts it (1e-9 mm).
    fn assert_bones_rigid(
        binding: &Binding,
        p: &Positioner,
        posture: &Posture,
        posed: &[[f64; 3]],
        what: &str,
    ) {
        let b = standard();
        let nodes = binding.segment_nodes(&b.model).expect("segment nodes");
        let pose = p.skeleton.forward(posture).expect("pose");
        let rigid = apply_rigid(&b.model.positions(), &nodes, &p.skeleton, &pose);
        for list in nodes.by_segment.values() {
            for &i in list {
                assert!(
                    (0..3).all(|k| (posed[i][k] - rigid[i][k]).abs() < 1e-9),
                    "bone node {i}{what}"
                );
            }
        }
    }

    /// The scaled Jacobian of every hex of the model at positions `x`.
    fn hex_sjs(model: &repose::model::FeModel, x: &[[f64; 3]]) -> Vec<f64> {
        let index = model.node_index();
        model
            .elements
            .iter()
            .filter(|e| e.kind == ElementKind::Hex8)
            .map(|e| {
                let p: Vec<[f64; 3]> = e.node_ids().iter().map(|id| x[index[id]]).collect();
                repose::quality::element_quality(e.kind, &p)
                    .expect("hex")
                    .scaled_jacobian
            })
            .collect()
    }

    /// The least scaled Jacobian of the model's hexes at positions `x`.
    fn worst_hex(model: &repose::model::FeModel, x: &[[f64; 3]]) -> f64 {
        hex_sjs(model, x).into_iter().fold(f64::INFINITY, f64::min)
    }

    /// Inverted hexes of the model at positions `x`.
    fn inverted(model: &repose::model::FeModel, x: &[[f64; 3]]) -> usize {
        hex_sjs(model, x).iter().filter(|&&q| q <= 0.0).count()
    }

    /// The femoral heads are whole: every hex centred in the head's sphere (24 mm about the hip's
    /// centre) is bone of the femur. Before builder revision 7 the pelvis,
    /// placed first, took or kept flesh in the femoral head's sphere under the acetabular roof (the
    /// head's surface 15 mm above the centre there), and the head turned like a cam under its joint
    /// space, pressing it onto the pelvis at 40 deg of flexion.
    #[test]
    fn the_femoral_heads_are_whole() {
        let b = standard();
        let p = positioner();
        let index = b.model.node_index();
        let title: HashMap<u64, &str> = b
            .model
            .parts
            .iter()
            .map(|p| (p.id, p.title.as_str()))
            .collect();
        for (bone, motion, radius) in [
            ("femur_r", "hip_r.flexion", 24.0),
            ("femur_l", "hip_l.flexion", 24.0),
        ] {
            let c = p.skeleton.axis(motion).expect("axis").point;
            let mut inside = 0;
            for e in b
                .model
                .elements
                .iter()
                .filter(|e| e.kind == ElementKind::Hex8)
            {
                let mut m = [0.0; 3];
                for id in e.node_ids() {
                    let q = b.model.nodes[index[id]].pos;
                    for k in 0..3 {
                        m[k] += q[k] / 8.0;
                    }
                }
                let r = ((m[0] - c.x).powi(2) + (m[1] - c.y).powi(2) + (m[2] - c.z).powi(2)).sqrt();
                // A hair inside the sphere: the fitted centre is not exactly the rig's.
                if r <= radius - 1.0 {
                    inside += 1;
                    assert_eq!(
                        title[&e.part], bone,
                        "element {} is {r:.1} mm from the centre",
                        e.id
                    );
                }
            }
            assert!(inside > 20, "{bone}: {inside} hexes in its head");
        }
    }

    /// The humeral heads meet only their scapula (builder revision 8): the acromion landmark lies
    /// over the head's centre (measured: 2.5 mm sideways, 48.3 mm up), no cell of the trunk
    /// skeleton comes within 40 mm of the centre (49.7), and no joint space of the trunk rides on
    /// the humerus. Before, the acromion lay 9.0 mm sideways and 32.3 mm up, its capsule cut 11 mm
    /// into the 22 mm head, and the rib rings wrapped the head as a second socket (a cell 27.3 mm
    /// from its centre).
    #[test]
    fn the_humeral_heads_meet_only_their_scapula() {
        let b = standard();
        let binding = Binding::from_value(&b.binding.to_json()).expect("binding");
        let at = binding.landmarks_on(&b.model).expect("landmarks");
        let pos = positions(b);
        let trunk = b
            .model
            .parts
            .iter()
            .find(|p| p.title == "trunk_skeleton bone")
            .expect("trunk skeleton")
            .id;
        for side in ["_r", "_l"] {
            let c = at[&format!("humeral_head{side}")];
            let a = at[&format!("acromion{side}")];
            let (sideways, up) = ((a[1] - c[1]).abs(), a[2] - c[2]);
            assert!(
                sideways <= 6.0 && (40.0..=60.0).contains(&up),
                "acromion{side} {sideways:.1} mm sideways of the head's centre, {up:.1} mm up"
            );
            let nearest = b
                .model
                .elements
                .iter()
                .filter(|e| e.part == trunk)
                .map(|e| dist(centroid(&hex_points(&pos, e)), c))
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest >= 40.0,
                "a trunk skeleton cell {nearest:.1} mm from the humeral head{side}'s centre"
            );
            let riding = format!("joint space trunk against humerus{side}");
            assert!(!b.model.parts.iter().any(|p| p.title == riding), "{riding}");
        }
    }

    /// Hip adduction to three quarters of its range (22.5 of 30 deg from the anatomical position;
    /// the positioner issue's goal asks 74.1 %), the bones moved rigidly: every femur node off the
    /// head (more than 30 mm from its centre) stays 5 mm or more from the pelvis, room for the
    /// tissue between. In revision 8 the ischium stood straight under the head, 10 mm behind it,
    /// and the neck came within 2.1 mm of it (6.6 mm from the pelvis now, at the socket's rim).
    #[test]
    fn the_femoral_necks_swing_clear_of_the_ischium() {
        let b = standard();
        let (catalog, binding, skeleton) = setup();
        let nodes = binding.segment_nodes(&b.model).expect("segment nodes");
        let reference =
            Skeleton::anatomical_angles_on_model(&catalog, &b.model, &binding).expect("angles");
        let at = binding.landmarks_on(&b.model).expect("landmarks");
        let before = b.model.positions();
        // Bone nodes only (the joint space riding on the femur is the femur's segment too).
        let on_bone = b.model.bone_part_nodes(&b.model.node_index());
        let bone = |s: &str| -> Vec<usize> {
            nodes.by_segment[s]
                .iter()
                .copied()
                .filter(|&i| on_bone[i])
                .collect()
        };
        let pelvis = bone("pelvis");
        for side in ["_r", "_l"] {
            let motion = format!("hip{side}.abduction");
            let posture = Posture::new().with(&motion, -22.5 - reference[&motion]);
            let pose = skeleton.forward(&posture).expect("pose");
            let x = apply_rigid(&before, &nodes, &skeleton, &pose);
            let c = at[&format!("femoral_head{side}")];
            let gap = bone(&format!("femur{side}"))
                .into_iter()
                .filter(|&i| dist(before[i], c) > 30.0)
                .flat_map(|i| pelvis.iter().map(move |&j| (i, j)))
                .map(|(i, j)| dist(x[i], x[j]))
                .fold(f64::INFINITY, f64::min);
            assert!(gap >= 5.0, "femur{side} {gap:.1} mm from the pelvis");
        }
    }

    /// One motion set to `deg`, reached in steps of at most 10 deg (as `--stepped 10`).
    fn stepped_10(p: &Positioner, motion: &str, deg: f64) -> Vec<[f64; 3]> {
        let posture = Posture::new().with(motion, deg);
        let steps = repose::smoothing::steps_for(&posture, 10.0);
        p.pose_stepped(&posture, Blend::Kriging, steps, &PrepareOptions::default())
            .expect("poses")
    }

    /// Elbow flexion 110 deg, stepped: the untangling alone leaves two hexes of the flesh at the
    /// elbow pit inverted and nine below a scaled Jacobian of 0.2 (measured); with the tissue
    /// around them relaxed first (an elastic energy against the rest shape, `smoothing::relax`) the
    /// refinement leaves none, the whole model at 0.2 or more, and no bone node moves. (At 90 deg
    /// both ways now end at 0.2002: a tie that rounding decides.)
    #[test]
    fn relaxing_the_tissue_first_takes_elbow_flexion_to_110_deg() {
        let b = standard();
        let p = positioner();
        let mut x = stepped_10(p, "elbow_r.flexion", 110.0);
        let before = x.clone();
        let q = refine_positions(&b.model, &p.bone, &p.prepared.region_of, &mut x, 0.2);
        assert!(q.relaxed, "{q:?}");
        assert_eq!(
            (q.untangle.inverted_after, q.untangle.below_after),
            (0, 0),
            "{q:?}"
        );
        let worst = worst_hex(&b.model, &x);
        assert!(worst >= 0.2, "min scaled Jacobian {worst}");
        let on_bone = b.model.bone_part_nodes(&b.model.node_index());
        for (i, (a, z)) in before.iter().zip(&x).enumerate() {
            assert!(a == z || !on_bone[i], "bone node {i} moved");
        }
    }

    /// Hip external rotation 45 deg (the end of its range), stepped and refined: the refinement
    /// used to leave a skin quad of the thigh folded (scaled Jacobian -0.24, measured; the pose had
    /// it at -0.57), the hexes all at 0.2 or more; now the untangling raises folded shells too and
    /// folds none, so the skin has no inverted element either.
    #[test]
    fn refining_hip_external_rotation_leaves_no_skin_folded() {
        let b = standard();
        let p = positioner();
        let mut x = stepped_10(p, "hip_r.internal_rotation", -45.0);
        let index = b.model.node_index();
        let folded = |x: &[[f64; 3]]| {
            b.model
                .elements
                .iter()
                .filter(|e| matches!(e.kind, ElementKind::Quad4 | ElementKind::Tri3))
                .filter(|e| {
                    let p: Vec<[f64; 3]> = e.node_ids().iter().map(|id| x[index[id]]).collect();
                    let q = repose::quality::element_quality(e.kind, &p).expect("shell");
                    q.scaled_jacobian.is_nan() || q.scaled_jacobian <= 0.0
                })
                .count()
        };
        assert!(folded(&x) > 0, "the pose itself folds the skin");
        refine_positions(&b.model, &p.bone, &p.prepared.region_of, &mut x, 0.2);
        assert_eq!(folded(&x), 0);
        let worst = worst_hex(&b.model, &x);
        assert!(worst >= 0.2, "min scaled Jacobian {worst}");
    }

    /// Shoulder flexion 90 deg, stepped and refined: the refinement used to slide the humerus's
    /// lining in the tangent plane of the concave glenoid and leave two of its nodes 8.3 mm inside
    /// the scapula (measured); now no move takes a contact's slave node into its master, and every
    /// contact is free of penetration with the whole model at a scaled Jacobian of 0.2 or more.
    #[test]
    fn refining_shoulder_flexion_leaves_no_tissue_inside_a_bone() {
        let b = standard();
        let p = positioner();
        let mut x = stepped_10(p, "shoulder_r.flexion", 90.0);
        let contacts = repose::io::keyword::contact_sides(&b.model);
        let tol = repose::smoothing::PUSH_OUT_TOL;
        let deepest = |x: &[[f64; 3]]| {
            repose::quality::penetrations(&b.model, &contacts, x, tol)
                .iter()
                .map(|c| c.deepest_mm)
                .fold(0.0, f64::max)
        };
        assert!(
            deepest(&x) > 1.0,
            "the pose itself sinks tissue into a bone"
        );
        let q = refine_positions(&b.model, &p.bone, &p.prepared.region_of, &mut x, 0.2);
        assert!(q.pushed_out > 0, "{q:?}");
        assert_eq!(deepest(&x), 0.0);
        let worst = worst_hex(&b.model, &x);
        assert!(worst >= 0.2, "min scaled Jacobian {worst}");
    }

    /// Shoulder external rotation 80 deg (of 90), stepped and refined. Each step solves the regions
    /// again where the tissue lies; it used to find every node's home bone again there too, and
    /// the tissue of the back of the arm, outside every region, changed bones between two steps
    /// and tore from its neighbours: 14 hexes inverted at 68 deg, 9 after the refinement
    /// (measured). Now the tissue outside the regions moves rigidly with the bone it hung on at
    /// rest, and the refinement leaves every hex at 0.2 or more.
    #[test]
    fn stepped_tissue_keeps_its_bone_through_shoulder_external_rotation() {
        let b = standard();
        let p = positioner();
        let motion = "shoulder_r.internal_rotation";
        let mut x = stepped_10(p, motion, -80.0);
        let pose = p
            .skeleton
            .forward(&Posture::new().with(motion, -80.0))
            .expect("pose");
        let mut outside = 0;
        for (i, n) in b.model.nodes.iter().enumerate() {
            if p.prepared.region_of[i].is_some() || p.bone[i].is_some() {
                continue;
            }
            let t = pose.world_from_segment[p.prepared.home[i] as usize];
            let q = t * nalgebra::Point3::from(n.pos);
            assert!(
                (0..3).all(|k| (x[i][k] - q[k]).abs() < 1e-6),
                "node {} ({:?}) is not where its bone took it: {:?}, not {:?}",
                n.id,
                n.pos,
                x[i],
                q
            );
            outside += 1;
        }
        assert!(outside > 10_000, "{outside} nodes outside the regions");
        let q = refine_positions(&b.model, &p.bone, &p.prepared.region_of, &mut x, 0.2);
        assert_eq!(
            (q.untangle.inverted_after, q.untangle.below_after),
            (0, 0),
            "{q:?}"
        );
        let worst = worst_hex(&b.model, &x);
        assert!(worst >= 0.2, "min scaled Jacobian {worst}");
    }

    /// Shoulder abduction 88 deg: reached in 9 steps of at most 10 deg and refined, hexes stay
    /// below a scaled Jacobian of 0.2 (measured; near a limit the stepped kriging is sensitive to
    /// the step count). `pose_refined` then reaches the posture again in 10 steps, which the
    /// refinement leaves clean, and keeps that try: its positions are those of the 10-step pose
    /// refined, bit for bit. (Before the shoulder's region grew from 110 to 130 mm: 96 deg, in 10
    /// and 11 steps; before builder revision 8: 75.5 deg, in 8 and 9 steps.)
    #[test]
    fn a_refined_pose_tries_one_step_more_when_the_first_try_leaves_bad_hexes() {
        let b = standard();
        let p = positioner();
        let options = PrepareOptions::default();
        let posture = Posture::new().with("shoulder_r.abduction", 88.0);
        let refined_in = |steps: usize| {
            let mut x = p
                .pose_stepped(&posture, Blend::Kriging, steps, &options)
                .expect("poses");
            let q = refine_positions(&b.model, &p.bone, &p.prepared.region_of, &mut x, 0.2);
            (x, q.untangle)
        };
        let (_, first) = refined_in(9);
        assert!(first.below_after > 0, "{first:?}");
        let r = p
            .pose_refined(
                &b.model,
                &posture,
                Blend::Kriging,
                &options,
                &repose::smoothing::Refine::stepped(10.0),
            )
            .expect("poses");
        assert_eq!(
            (r.steps, r.tries, r.badness()),
            (10, 2, (0, 0)),
            "{:?}",
            r.refine
        );
        let (ten, _) = refined_in(10);
        assert!(r.positions == ten, "not the 10-step try");
        let worst = worst_hex(&b.model, &r.positions);
        assert!(worst >= 0.2, "min scaled Jacobian {worst}");
    }

    /// Right shoulder abduction 91.1 deg, one try a blend: the kriged try (10 steps, refined)
    /// leaves a hex below 0.2 (measured: one at 0.198, and so do all of the eight and sixteen tries
    /// in more steps), so `pose_refined` makes the try again rotation-aware, which the refinement
    /// leaves clean, and keeps it: its positions are those of the rotation-aware try alone, bit
    /// for bit, with both tries counted. With `other_blend` off the kriged try is the result.
    #[test]
    fn a_refined_pose_tries_the_other_blend_when_its_own_tries_leave_bad_hexes() {
        let b = standard();
        let p = positioner();
        let options = PrepareOptions::default();
        let posture = Posture::new().with("shoulder_r.abduction", 91.1);
        let refine = repose::smoothing::Refine {
            tries: 1,
            ..repose::smoothing::Refine::stepped(10.0)
        };
        let alone = |blend: Blend| {
            p.pose_refined(
                &b.model,
                &posture,
                blend,
                &options,
                &repose::smoothing::Refine {
                    other_blend: false,
                    ..refine
                },
            )
            .expect("poses")
        };
        let kriged = alone(Blend::Kriging);
        assert!(kriged.badness() != (0, 0), "{:?}", kriged.refine);
        assert_eq!((kriged.blend, kriged.tries), (Blend::Kriging, 1));
        let r = p
            .pose_refined(&b.model, &posture, Blend::Kriging, &options, &refine)
            .expect("poses");
        assert_eq!(
            (r.blend, r.steps, r.tries, r.badness()),
            (Blend::RotationAware, 10, 2, (0, 0)),
            "{:?}",
            r.refine
        );
        let aware = alone(Blend::RotationAware);
        assert!(r.positions == aware.positions, "not the rotation-aware try");
        let worst = worst_hex(&b.model, &r.positions);
        assert!(worst >= 0.2, "min scaled Jacobian {worst}");
    }

    /// Elbow flexion 115 deg, stepped and refined: the untangling's moves of the bad hexes' own
    /// nodes leave one skin-layer hex of the elbow pit at a scaled Jacobian of 0.15 (measured);
    /// polishing the nodes around it worst first makes room for it, and every hex ends at 0.2 or
    /// more with no bone node moved.
    #[test]
    fn polishing_takes_elbow_flexion_to_115_deg() {
        let b = standard();
        let p = positioner();
        let mut x = stepped_10(p, "elbow_r.flexion", 115.0);
        let before = x.clone();
        let q = refine_positions(&b.model, &p.bone, &p.prepared.region_of, &mut x, 0.2);
        assert_eq!(
            (q.untangle.inverted_after, q.untangle.below_after),
            (0, 0),
            "{q:?}"
        );
        let worst = worst_hex(&b.model, &x);
        assert!(worst >= 0.2, "min scaled Jacobian {worst}");
        let on_bone = b.model.bone_part_nodes(&b.model.node_index());
        for (i, (a, z)) in before.iter().zip(&x).enumerate() {
            assert!(a == z || !on_bone[i], "bone node {i} moved");
        }
    }

    /// Stepped posing: one step is the blend table; in ten the bones still land exactly where
    /// forward kinematics puts them, and at 100 deg of knee flexion (the issue's goal) the soft
    /// tissue inverts far fewer hexes than in one step; the refinement then moves the lining out of
    /// the femur and the tibia's joint space out of the condyles and leaves no hex below a scaled
    /// Jacobian of 0.2, moving no bone node, the skin in its own plane.
    #[test]
    fn stepped_posing_and_untangling_reach_100_deg_of_knee_flexion() {
        let b = standard();
        let (_, binding, _) = setup();
        let options = PrepareOptions::default();
        let p = positioner();
        let posture = Posture::new().with("knee_r.flexion", 100.0);
        let one = p.pose(&posture).expect("poses");
        assert_eq!(
            p.pose_stepped(&posture, Blend::Kriging, 1, &options)
                .expect("poses"),
            one
        );
        assert_eq!(repose::smoothing::steps_for(&posture, 10.0), 10);
        let mut stepped = p
            .pose_stepped(&posture, Blend::Kriging, 10, &options)
            .expect("poses");
        assert_bones_rigid(&binding, p, &posture, &stepped, " after 10 steps");
        let (n_one, n_stepped) = (inverted(&b.model, &one), inverted(&b.model, &stepped));
        assert!(
            n_stepped * 2 < n_one,
            "inverted: {n_one} in one step, {n_stepped} in ten"
        );
        let before = stepped.clone();
        let q = refine_positions(&b.model, &p.bone, &p.prepared.region_of, &mut stepped, 0.2);
        let r = &q.untangle;
        assert!(q.pushed_out > 0, "{q:?}");
        assert_eq!((r.inverted_after, r.below_after), (0, 0), "{r:?}");
        // No tissue is left inside a bone it slides on (the lining kriged into the femur, the
        // tibia's joint space sunk into the condyles, which are not exactly round).
        let contacts = repose::io::keyword::contact_sides(&b.model);
        for c in repose::quality::penetrations(&b.model, &contacts, &stepped, 2e-3) {
            assert_eq!(c.nodes, 0, "{c:?}");
        }
        let index = b.model.node_index();
        let worst = worst_hex(&b.model, &stepped);
        assert!(worst >= 0.2, "min scaled Jacobian {worst}");
        let mut skin = vec![false; b.model.nodes.len()];
        for e in b.model.elements.iter().filter(|e| e.kind.is_shell()) {
            for id in e.node_ids() {
                skin[index[id]] = true;
            }
        }
        // Bone nodes stay; what moves is the regions' soft tissue and the riding joint space's
        // nodes moved out of the condyles.
        let on_bone = b.model.bone_part_nodes(&index);
        let (mut skin_moved, mut rigid_moved) = (0, 0);
        for (i, (a, z)) in before.iter().zip(&stepped).enumerate() {
            if a != z {
                assert!(!on_bone[i], "bone node {i} moved");
                assert!(
                    p.bone[i].is_some() || p.prepared.region_of[i].is_some(),
                    "node {i} moved"
                );
                skin_moved += usize::from(skin[i]);
                rigid_moved += usize::from(p.bone[i].is_some());
            }
        }
        assert!(skin_moved > 0, "no skin node slid");
        assert!(
            rigid_moved > 0,
            "the joint space was not moved out of the condyles"
        );
    }

    #[test]
    fn knee_flexion_moves_the_shank_foot_and_patella_and_nothing_else() {
        let b = standard();
        let (_, binding, skeleton) = setup();
        let nodes = binding.segment_nodes(&b.model).expect("segment nodes");
        let before = b.model.positions();
        let posture = Posture::new().with("knee_r.flexion", 45.0);
        let after = apply_rigid(
            &before,
            &nodes,
            &skeleton,
            &skeleton.forward(&posture).expect("pose"),
        );
        let moving = ["tibia_r", "fibula_r", "talus_r", "foot_r", "patella_r"];
        for (name, list) in &nodes.by_segment {
            let moved = list.iter().filter(|&&i| before[i] != after[i]).count();
            if moving.contains(&name.as_str()) {
                assert_eq!(moved, list.len(), "every node of {name} moves");
            } else {
                assert_eq!(moved, 0, "{name} stays");
            }
        }
        // The patella turns by 0.66 of the knee angle about the epicondyle axis.
        let pose = skeleton.forward(&posture).expect("pose");
        let angle = |seg: &str| {
            pose.world_from(&skeleton, seg)
                .expect("segment")
                .rotation
                .angle()
                .to_degrees()
        };
        assert!((angle("tibia_r") - 45.0).abs() < 1e-9);
        assert!((angle("patella_r") - 0.66 * 45.0).abs() < 1e-9);
    }
}

/// The skin's mouth (about 100 mm deep behind the lips) and eye pockets are closed before meshing:
/// each is found and capped, the two eyes mirror each other, only face skin is removed, and the
/// mesh follows the closed surface there within a grid size.
#[test]
fn mouth_and_eyes_are_closed_and_followed_within_a_grid_size() {
    let b = coarse();
    let p = &b.pockets;
    let names: Vec<&str> = p.closed.iter().map(|c| c.0.as_str()).collect();
    assert_eq!(names, ["mouth", "eye_l", "eye_r"]);
    for (name, removed, rim) in &p.closed {
        assert!(
            *removed > 50 && *rim >= 8,
            "{name}: {removed} removed, rim {rim}"
        );
    }
    assert_eq!(p.closed[1].1, p.closed[2].1, "the eyes differ");
    assert_eq!(p.removed.len(), p.closed.iter().map(|c| c.1).sum::<usize>());
    for v in &p.removed {
        assert!(
            v[0] > 50.0 && v[2] > 1400.0,
            "removed vertex {v:?} is not in the face"
        );
        let m = [v[0], -v[1], v[2]];
        assert!(p.removed.contains(&m), "{v:?} has no mirror");
    }
    let h = Level::Coarse.grid_mm();
    let d = b.report.closed_pockets_to_mesh_mm;
    assert!(
        d > 0.0 && d <= h,
        "closed mouth and eyes {d} mm from the mesh"
    );
}

/// Contact penetration on the body (standard level: at coarse the knee's joint space touches the
/// femur only at its edges): at rest no joint space lies inside the bone it slides on; with
/// the femur moved 1 mm into the knee's joint space (which rides on the tibia and slides on the
/// femur's condyles), its nodes on the flat faces are found 1 mm deep, and none deeper.
#[test]
fn joint_space_contacts_find_a_bone_pushed_into_them() {
    let b = standard();
    let contacts = repose::io::keyword::contact_sides(&b.model);
    assert_eq!(contacts.len(), b.cavities.parts.len());
    let x = b.model.positions();
    let rest = repose::quality::penetrations(&b.model, &contacts, &x, 1e-6);
    assert!(rest.iter().all(|p| p.nodes == 0), "{rest:?}");
    let knee = contacts
        .iter()
        .position(|c| c.title == "joint space tibia_r against femur_r")
        .expect("knee contact");
    let kind: HashMap<u64, PartKind> = b.model.parts.iter().map(|p| (p.id, p.kind)).collect();
    let (_, of_part) = segments(b);
    let index: HashMap<u64, usize> = b
        .model
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.id, i))
        .collect();
    let mut y = x.clone();
    let mut moved = HashSet::new();
    for e in &b.model.elements {
        if kind[&e.part] == PartKind::Bone && of_part[&e.part] == "femur_r" {
            for n in e.node_ids() {
                if moved.insert(*n) {
                    y[index[n]][2] -= 1.0;
                }
            }
        }
    }
    let pushed = repose::quality::penetrations(&b.model, &contacts[knee..=knee], &y, 1e-6);
    assert!(pushed[0].nodes > 0);
    assert!((pushed[0].deepest_mm - 1.0).abs() < 1e-9, "{:?}", pushed[0]);
}
