//! Kinematics on a synthetic stick figure built here: small hex "bones" at plausible adult positions
//! (standing, arms at the sides, palms forward; mm, Z up, X anterior, Y left) for every segment and
//! landmark of `docs/binding.md`, mirror-symmetric, plus a little soft tissue that belongs to no
//! segment.

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use nalgebra::{Isometry3, Matrix3, Vector3};
use repose::anatomy::{Binding, LandmarkDef, NodeSource, SegmentDef};
use repose::kinematics::{
    apply_rigid, mirror_name, read_back, Catalog, Drive, Posture, PostureError, Skeleton,
    SkeletonError, JOINT_FILES, PRESET_FILES,
};
use repose::model::{Element, ElementKind, FeModel, Node, NodeSet, Part, PartKind};

/// How the figure carries a landmark.
#[derive(Clone, Copy)]
enum How {
    Node,
    Centroid,
    SetCentroid,
    Sphere,
}

/// Landmarks for the right side and the midline: name, segment, position (mm), how.
const LANDMARKS: [(&str, &str, [f64; 3], How); 43] = [
    ("asis_r", "pelvis", [60.0, -120.0, 960.0], How::SetCentroid),
    ("pubic_symphysis", "pelvis", [70.0, 0.0, 890.0], How::Node),
    (
        "femoral_head_r",
        "femur_r",
        [20.0, -85.0, 900.0],
        How::Sphere,
    ),
    (
        "femur_medial_epicondyle_r",
        "femur_r",
        [5.0, -45.0, 490.0],
        How::Node,
    ),
    (
        "femur_lateral_epicondyle_r",
        "femur_r",
        [5.0, -135.0, 490.0],
        How::Node,
    ),
    (
        "tibia_eminence_medial_r",
        "tibia_r",
        [10.0, -80.0, 460.0],
        How::Centroid,
    ),
    (
        "medial_malleolus_r",
        "tibia_r",
        [0.0, -60.0, 80.0],
        How::Node,
    ),
    (
        "lateral_malleolus_r",
        "fibula_r",
        [-10.0, -125.0, 70.0],
        How::Node,
    ),
    (
        "patella_centre_r",
        "patella_r",
        [50.0, -90.0, 500.0],
        How::Centroid,
    ),
    ("navicular_r", "foot_r", [60.0, -70.0, 50.0], How::Node),
    (
        "calcaneus_posterior_r",
        "foot_r",
        [-50.0, -100.0, 20.0],
        How::Node,
    ),
    ("toe_tip_r", "foot_r", [190.0, -100.0, 10.0], How::Node),
    (
        "humeral_head_r",
        "humerus_r",
        [-10.0, -175.0, 1420.0],
        How::Sphere,
    ),
    (
        "humerus_medial_epicondyle_r",
        "humerus_r",
        [-25.0, -150.0, 1125.0],
        How::Node,
    ),
    (
        "humerus_lateral_epicondyle_r",
        "humerus_r",
        [-15.0, -215.0, 1125.0],
        How::Node,
    ),
    (
        "radial_head_r",
        "radius_r",
        [-15.0, -205.0, 1100.0],
        How::Centroid,
    ),
    (
        "ulnar_head_r",
        "ulna_r",
        [-10.0, -160.0, 870.0],
        How::Centroid,
    ),
    (
        "radial_styloid_r",
        "radius_r",
        [-5.0, -215.0, 860.0],
        How::Node,
    ),
    ("capitate_r", "hand_r", [-5.0, -190.0, 820.0], How::Centroid),
    ("lunate_r", "hand_r", [-5.0, -190.0, 840.0], How::Centroid),
    (
        "middle_finger_tip_r",
        "hand_r",
        [-5.0, -195.0, 640.0],
        How::Node,
    ),
    (
        "acromion_r",
        "scapula_r",
        [-10.0, -190.0, 1450.0],
        How::Node,
    ),
    ("jugular_notch", "trunk", [60.0, 0.0, 1440.0], How::Node),
    ("xiphoid", "trunk", [100.0, 0.0, 1250.0], How::Node),
    ("t1_body", "trunk", [-30.0, 0.0, 1460.0], How::Centroid),
    ("t8_body", "trunk", [-60.0, 0.0, 1280.0], How::Centroid),
    ("l1_body", "trunk", [-40.0, 0.0, 1120.0], How::Centroid),
    ("l5_body", "trunk", [-10.0, 0.0, 1000.0], How::Centroid),
    ("c7_body", "c7", [-22.0, 0.0, 1478.0], How::Centroid),
    ("c6_body", "c6", [-15.0, 0.0, 1496.0], How::Centroid),
    ("c5_body", "c5", [-10.0, 0.0, 1514.0], How::Centroid),
    ("c4_body", "c4", [-6.0, 0.0, 1532.0], How::Centroid),
    ("c3_body", "c3", [-3.0, 0.0, 1550.0], How::Centroid),
    ("c2_body", "c2", [0.0, 0.0, 1568.0], How::Centroid),
    ("dens_tip", "c2", [4.0, 0.0, 1595.0], How::Node),
    ("c1_centre", "c1", [0.0, 0.0, 1598.0], How::Centroid),
    (
        "occipital_condyle_r",
        "head",
        [5.0, -15.0, 1612.0],
        How::Node,
    ),
    ("vertex", "head", [0.0, 0.0, 1750.0], How::Node),
    ("sellion", "head", [95.0, 0.0, 1680.0], How::Node),
    // Bones without landmarks still get a block each.
    (
        "talus_block_r",
        "talus_r",
        [0.0, -90.0, 55.0],
        How::Centroid,
    ),
    (
        "clavicle_block_r",
        "clavicle_r",
        [40.0, -100.0, 1450.0],
        How::Centroid,
    ),
    (
        "scapula_block_r",
        "scapula_r",
        [-60.0, -130.0, 1380.0],
        How::Centroid,
    ),
    (
        "femur_shaft_r",
        "femur_r",
        [10.0, -90.0, 700.0],
        How::Centroid,
    ),
];

const HEX: f64 = 6.0;

fn add_node(model: &mut FeModel, p: [f64; 3]) -> u64 {
    let id = model.nodes.len() as u64 + 1;
    model.nodes.push(Node { id, pos: p });
    id
}

/// A small hex with its first corner at `o`; returns its node ids.
fn hex(model: &mut FeModel, part: u64, o: [f64; 3]) -> [u64; 8] {
    let corners = common::UNIT_HEX;
    let ids = corners.map(|c| add_node(model, [0, 1, 2].map(|a| o[a] + HEX * c[a])));
    let id = model.elements.len() as u64 + 1;
    model.elements.push(Element {
        id,
        part,
        kind: ElementKind::Hex8,
        nodes: ids,
    });
    ids
}

struct Figure {
    model: FeModel,
    binding: Binding,
    flesh_nodes: Vec<usize>,
}

fn mirrored(p: [f64; 3]) -> [f64; 3] {
    [p[0], -p[1], p[2]]
}

/// Every landmark, both sides: name, segment, position, how.
fn all_landmarks() -> Vec<(String, String, [f64; 3], How)> {
    let mut out = Vec::new();
    for (name, seg, p, how) in LANDMARKS {
        out.push((name.to_owned(), seg.to_owned(), p, how));
        if name.ends_with("_r") {
            out.push((mirror_name(name), mirror_name(seg), mirrored(p), how));
        }
    }
    out
}

fn stick_figure() -> Figure {
    let mut model = FeModel {
        title: Some("stick figure".into()),
        ..FeModel::default()
    };
    let mut binding = Binding::new(Some("stick figure of tests/kinematics.rs".into()));
    let mut part_of: BTreeMap<String, u64> = BTreeMap::new();
    for (name, seg, p, how) in all_landmarks() {
        let part = match part_of.get(&seg) {
            Some(&id) => id,
            None => {
                let id = 100 + part_of.len() as u64;
                part_of.insert(seg.clone(), id);
                model.parts.push(Part {
                    id,
                    title: format!("{seg} bone"),
                    kind: PartKind::Bone,
                    ..Part::default()
                });
                binding
                    .segments
                    .insert(seg.clone(), SegmentDef { parts: vec![id] });
                id
            }
        };
        let def = match how {
            How::Node => {
                let ids = hex(&mut model, part, p);
                LandmarkDef::Node(ids[0])
            }
            How::Centroid | How::SetCentroid => {
                let ids = hex(&mut model, part, p.map(|c| c - HEX / 2.0));
                if matches!(how, How::SetCentroid) {
                    let sid = 1 + model.node_sets.len() as u64;
                    model.node_sets.push(NodeSet {
                        id: sid,
                        nodes: ids.to_vec(),
                        ..NodeSet::default()
                    });
                    LandmarkDef::Centroid(NodeSource::Set { node_set: sid })
                } else {
                    LandmarkDef::Centroid(NodeSource::Ids(ids.to_vec()))
                }
            }
            How::Sphere => {
                // Nodes on a 22 mm sphere, joined by beams, and a hex at the centre.
                let mut ids = Vec::new();
                for i in 0..5 {
                    for j in 0..6 {
                        let (t, f) = (0.35 + 0.6 * i as f64, 1.05 * j as f64);
                        ids.push(add_node(
                            &mut model,
                            [
                                p[0] + 22.0 * t.sin() * f.cos(),
                                p[1] + 22.0 * t.sin() * f.sin(),
                                p[2] + 22.0 * t.cos(),
                            ],
                        ));
                    }
                }
                for w in ids.windows(2) {
                    let id = model.elements.len() as u64 + 1;
                    model.elements.push(Element {
                        id,
                        part,
                        kind: ElementKind::Beam2,
                        nodes: [w[0], w[1], 0, 0, 0, 0, 0, 0],
                    });
                }
                LandmarkDef::Sphere(NodeSource::Ids(ids))
            }
        };
        if !name.contains("_block") && !name.contains("_shaft") {
            binding.landmarks.insert(name, def);
        }
    }
    // Soft tissue: a few hexes of a flesh part that no segment names.
    let flesh = 999;
    model.parts.push(Part {
        id: flesh,
        title: "flesh".into(),
        kind: PartKind::Flesh,
        ..Part::default()
    });
    let first_flesh = model.nodes.len();
    for o in [
        [40.0, -90.0, 520.0],
        [40.0, 90.0, 520.0],
        [0.0, -190.0, 1300.0],
        [0.0, 0.0, 1530.0],
    ] {
        hex(&mut model, flesh, o);
    }
    let flesh_nodes = (first_flesh..model.nodes.len()).collect();
    Figure {
        model,
        binding,
        flesh_nodes,
    }
}

struct Rig {
    fig: Figure,
    catalog: Catalog,
    skeleton: Skeleton,
}

fn rig() -> Rig {
    let fig = stick_figure();
    let catalog = Catalog::builtin().expect("joints/ loads");
    let skeleton = Skeleton::on_model(&catalog, &fig.model, &fig.binding).expect("skeleton");
    Rig {
        fig,
        catalog,
        skeleton,
    }
}

/// A preset as posture angles on the stick figure, which stands in the anatomical position (its
/// reference posture's anatomical angles all 0).
fn preset_on_figure(text: &str, catalog: &Catalog) -> Posture {
    let (p, _) = Posture::from_json(text.as_bytes(), catalog).expect("preset");
    p.on_reference(catalog, &BTreeMap::new())
}

impl Rig {
    fn posed_positions(&self, posture: &Posture) -> Vec<[f64; 3]> {
        let pose = self.skeleton.forward(posture).expect("pose");
        let nodes = self
            .fig
            .binding
            .segment_nodes(&self.fig.model)
            .expect("nodes");
        apply_rigid(&self.fig.model.positions(), &nodes, &self.skeleton, &pose)
    }

    fn posed_model(&self, posture: &Posture) -> FeModel {
        let mut m = self.fig.model.clone();
        for (n, p) in m.nodes.iter_mut().zip(self.posed_positions(posture)) {
            n.pos = p;
        }
        m
    }

    fn landmarks(&self, model: &FeModel) -> BTreeMap<String, [f64; 3]> {
        self.fig.binding.landmarks_on(model).expect("landmarks")
    }

    fn read(&self, posture: &Posture) -> repose::kinematics::ReadBack {
        let posed = self.posed_model(posture);
        let nodes = self
            .fig
            .binding
            .segment_nodes(&self.fig.model)
            .expect("nodes");
        let on = self.fig.binding.landmark_segments(&self.fig.model, &nodes);
        read_back(
            &self.skeleton,
            &self.landmarks(&self.fig.model),
            &on,
            &self.landmarks(&posed),
        )
        .expect("read back")
    }

    fn world(&self, posture: &Posture, segment: &str) -> Isometry3<f64> {
        self.skeleton
            .forward(posture)
            .expect("pose")
            .world_from(&self.skeleton, segment)
            .expect("segment")
    }
}

/// The motions DESIGN.md lists, sides expanded.
fn design_motions() -> BTreeSet<String> {
    let sided = [
        "hip_*.flexion",
        "hip_*.abduction",
        "hip_*.internal_rotation",
        "knee_*.flexion",
        "knee_*.internal_rotation",
        "ankle_*.dorsiflexion",
        "ankle_*.inversion",
        "shoulder_*.flexion",
        "shoulder_*.abduction",
        "shoulder_*.internal_rotation",
        "elbow_*.flexion",
        "forearm_*.pronation",
        "wrist_*.flexion",
        "wrist_*.radial_deviation",
    ];
    let mut out: BTreeSet<String> = ["neck.flexion", "neck.axial_rotation"]
        .into_iter()
        .map(String::from)
        .collect();
    for m in sided {
        for side in ["r", "l"] {
            out.insert(m.replace('*', side));
        }
    }
    out
}

fn free_motions(cat: &Catalog) -> Vec<String> {
    cat.motions()
        .filter(|(_, m)| m.coupled.is_none())
        .map(|(_, m)| m.id.clone())
        .collect()
}

#[test]
fn every_joint_file_loads_with_exact_counts() {
    assert_eq!(JOINT_FILES.len(), 10);
    let on_disk: BTreeSet<String> =
        std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/joints"))
            .expect("joints/")
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().to_string())
            .filter(|n| n.ends_with(".json"))
            .collect();
    let embedded: BTreeSet<String> = JOINT_FILES.iter().map(|(n, _)| n.to_string()).collect();
    assert_eq!(on_disk, embedded, "every file in joints/ is embedded");
    let cat = Catalog::builtin().expect("loads");
    assert_eq!(cat.joints.len(), 19, "9 sided joints x 2 + the neck");
    assert_eq!(
        cat.motions().count(),
        32,
        "30 settable + 2 coupled patellae"
    );
    let free: BTreeSet<String> = free_motions(&cat).into_iter().collect();
    assert_eq!(free, design_motions());
    for (_, m) in cat.motions() {
        let sentences = m.teaching.matches(". ").count() + 1;
        assert!(
            (2..=4).contains(&sentences),
            "{}: {sentences} sentences",
            m.id
        );
        assert!(!m.range_source.is_empty());
    }
}

#[test]
fn presets_load_and_stay_in_range() {
    let cat = Catalog::builtin().expect("loads");
    assert_eq!(PRESET_FILES.len(), 6);
    let on_disk = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/joints/presets"))
        .expect("presets/")
        .count();
    assert_eq!(on_disk, PRESET_FILES.len());
    for (name, text) in PRESET_FILES {
        let (p, warnings) = Posture::from_json(text.as_bytes(), &cat).expect(name);
        assert!(warnings.is_empty(), "{name}: {warnings:?}");
        assert!(p.description.is_some(), "{name}");
        // Every preset but the model's own reference posture counts from the anatomical position.
        assert_eq!(p.anatomical, name != "reference.json", "{name}");
    }
}

#[test]
fn bone_nodes_move_exactly_rigidly_and_soft_tissue_stays() {
    let r = rig();
    let (_, text) = PRESET_FILES[2]; // driver
    let posture = preset_on_figure(text, &r.catalog)
        .with("knee_r.internal_rotation", 20.0)
        .with("neck.axial_rotation", 55.0);
    let before = r.fig.model.positions();
    let after = r.posed_positions(&posture);
    let nodes = r.fig.binding.segment_nodes(&r.fig.model).expect("nodes");
    let mut moved = 0;
    for (seg, list) in &nodes.by_segment {
        for (a, &i) in list.iter().enumerate() {
            for &j in &list[a + 1..] {
                let d0 = dist(before[i], before[j]);
                let d1 = dist(after[i], after[j]);
                assert!((d1 - d0).abs() <= 1e-9 * d0.max(1.0), "{seg}: {d0} -> {d1}");
            }
            if dist(before[i], after[i]) > 1e-6 {
                moved += 1;
            }
        }
    }
    assert!(moved > 100, "the driver posture moves many bone nodes");
    for &i in &r.fig.flesh_nodes {
        assert_eq!(
            before[i], after[i],
            "soft tissue stays in rigid-only posing"
        );
    }
    for s in ["trunk", "pelvis", "scapula_r", "clavicle_l"] {
        assert!(r.world(&posture, s).rotation.angle() < 1e-15, "{s} is held");
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt()
}

#[test]
fn points_on_each_motion_axis_stay_fixed() {
    let r = rig();
    for id in free_motions(&r.catalog) {
        // Below the first level's share, so that a distributed motion turns one level only.
        let angle = if id == "neck.flexion" { 6.0 } else { 40.0 };
        let posture = Posture::new().with(&id, angle);
        let pose = r.skeleton.forward(&posture).expect("pose");
        let mi = r.skeleton.motion_index(&id).expect("motion");
        let (art, axis) = r
            .skeleton
            .articulations
            .iter()
            .enumerate()
            .find_map(|(k, a)| {
                a.axes
                    .iter()
                    .find(|(m, _)| *m == mi)
                    .filter(|_| pose.axis_angles_rad[k].iter().any(|q| q.abs() > 0.0))
                    .map(|(_, ax)| (a, *ax))
            })
            .expect("an articulation turns");
        let t = pose.world_from_segment[art.distal];
        assert!(
            (t.rotation.angle() - angle.to_radians()).abs() < 1e-12,
            "{id}: turned {}",
            t.rotation.angle().to_degrees()
        );
        for s in [-80.0, 0.0, 35.0] {
            let p = axis.point + axis.direction.into_inner() * s;
            assert!((t * p - p).norm() < 1e-9, "{id}: axis point moved");
        }
    }
}

#[test]
fn each_motion_turns_its_first_named_way() {
    let r = rig();
    // (motion, landmark, coordinate, sign of its change for a positive angle)
    let cases = [
        ("hip_r.flexion", "femur_medial_epicondyle_r", 0, 1.0),
        ("hip_r.abduction", "femur_medial_epicondyle_r", 1, -1.0),
        (
            "hip_r.internal_rotation",
            "femur_lateral_epicondyle_r",
            0,
            1.0,
        ),
        ("knee_r.flexion", "medial_malleolus_r", 0, -1.0),
        ("knee_r.internal_rotation", "toe_tip_r", 1, 1.0),
        ("ankle_r.dorsiflexion", "toe_tip_r", 2, 1.0),
        ("ankle_r.inversion", "toe_tip_r", 1, 1.0),
        ("shoulder_r.flexion", "humerus_lateral_epicondyle_r", 0, 1.0),
        (
            "shoulder_r.abduction",
            "humerus_lateral_epicondyle_r",
            1,
            -1.0,
        ),
        (
            "shoulder_r.internal_rotation",
            "humerus_lateral_epicondyle_r",
            0,
            1.0,
        ),
        ("elbow_r.flexion", "ulnar_head_r", 0, 1.0),
        ("forearm_r.pronation", "radial_styloid_r", 0, 1.0),
        ("wrist_r.flexion", "middle_finger_tip_r", 0, 1.0),
        ("wrist_r.radial_deviation", "middle_finger_tip_r", 1, -1.0),
        ("neck.flexion", "sellion", 2, -1.0),
        ("neck.axial_rotation", "sellion", 1, 1.0),
    ];
    let lm0 = r.landmarks(&r.fig.model);
    for (id, lm, axis, sign) in cases {
        for (motion, landmark, s) in [
            (id.to_owned(), lm.to_owned(), sign),
            (
                mirror_name(id),
                mirror_name(lm),
                if axis == 1 { -sign } else { sign },
            ),
        ] {
            if motion == id && s != sign {
                continue;
            }
            let posed = r.posed_model(&Posture::new().with(&motion, 20.0));
            let d = r.landmarks(&posed)[&landmark][axis] - lm0[&landmark][axis];
            assert!(d * s > 0.5, "{motion}: {landmark}[{axis}] changed by {d}");
        }
    }
}

#[test]
fn hip_flexion_carries_the_knee_axis_along() {
    let r = rig();
    let hip = Posture::new().with("hip_r.flexion", 90.0);
    let t_femur = r.world(&hip, "femur_r");
    let knee = r.skeleton.axis("knee_r.flexion").expect("knee axis");
    // The knee axis, carried by the hip flexion.
    let p = t_femur * knee.point;
    let d = t_femur * knee.direction.into_inner();
    assert!(
        (p - knee.point).norm() > 300.0,
        "the knee moved with the femur"
    );
    let both = hip.clone().with("knee_r.flexion", 50.0);
    let t_tibia = r.world(&both, "tibia_r");
    // The tibia = femur transform, then the knee rotation about the original axis.
    let rel = t_femur.inverse() * t_tibia;
    assert!((rel.rotation.angle() - 50f64.to_radians()).abs() < 1e-12);
    let rel_axis = rel.rotation.axis().expect("turns").into_inner();
    assert!((rel_axis - knee.direction.into_inner()).norm() < 1e-12);
    // Points on the carried knee axis are fixed by the knee flexion.
    for s in [-40.0, 40.0] {
        let q = p + d * s;
        assert!((t_tibia * (t_femur.inverse() * q) - q).norm() < 1e-9);
    }
    // The foot comes along too, and the pelvis does not.
    let t_foot = r.world(&both, "foot_r");
    assert!((t_foot.rotation.angle_to(&t_tibia.rotation)).abs() < 1e-12);
    assert!(r.world(&both, "pelvis").rotation.angle() < 1e-15);
    assert!(r.world(&both, "femur_l").rotation.angle() < 1e-15);
}

#[test]
fn patella_follows_knee_flexion_by_0_66() {
    let r = rig();
    let p = Posture::new().with("knee_r.flexion", 45.0);
    let patella = r.world(&p, "patella_r");
    let tibia = r.world(&p, "tibia_r");
    assert!((patella.rotation.angle() - (0.66f64 * 45.0).to_radians()).abs() < 1e-12);
    assert!((tibia.rotation.angle() - 45f64.to_radians()).abs() < 1e-12);
    let knee = r.skeleton.axis("knee_r.flexion").expect("axis");
    let ax = patella.rotation.axis().expect("turns").into_inner();
    assert!(
        (ax - knee.direction.into_inner()).norm() < 1e-12,
        "about the epicondyle axis"
    );
    assert!((patella * knee.point - knee.point).norm() < 1e-9);
    for s in ["patella_l", "femur_r", "fibula_l"] {
        assert!(r.world(&p, s).rotation.angle() < 1e-15, "{s}");
    }
    assert!((r.world(&p, "fibula_r").rotation.angle() - 45f64.to_radians()).abs() < 1e-12);
    let e = r
        .skeleton
        .forward(&Posture::new().with("patella_r.flexion", 10.0))
        .expect_err("coupled");
    assert!(e.to_string().contains("knee_r.flexion"), "{e}");
}

#[test]
fn neck_rotation_is_shared_45_then_equally() {
    let r = rig();
    let pose = r
        .skeleton
        .forward(&Posture::new().with("neck.axial_rotation", 60.0))
        .expect("pose");
    let mut by_level = BTreeMap::new();
    for (a, angles) in r.skeleton.articulations.iter().zip(&pose.axis_angles_rad) {
        for ((mi, _), q) in a.axes.iter().zip(angles) {
            if r.skeleton.motions[*mi].spec.id == "neck.axial_rotation" {
                by_level.insert(a.level.clone(), q.to_degrees());
            }
        }
    }
    assert!((by_level["c1_c2"] - 45.0).abs() < 1e-12);
    for l in ["c3_c4", "c4_c5", "c5_c6", "c6_c7", "c7_t1"] {
        assert!((by_level[l] - 3.0).abs() < 1e-12, "{l}: {}", by_level[l]);
    }
    // The head turns about 60 degrees relative to the trunk (the level axes follow the cervical
    // lordosis, so the composition is not exactly the sum).
    let head = pose.world_from(&r.skeleton, "head").expect("head");
    assert!(
        (head.rotation.angle().to_degrees() - 60.0).abs() < 1.0,
        "{}",
        head.rotation.angle().to_degrees()
    );
    // Flexion: head-C1 first (up to 8), then the lower levels.
    let small = r
        .skeleton
        .forward(&Posture::new().with("neck.flexion", -5.0))
        .expect("pose");
    let c1 = r.skeleton.segment_index("c1").expect("c1");
    assert!(small.world_from_segment[c1].rotation.angle() < 1e-15);
    let big = r
        .skeleton
        .forward(&Posture::new().with("neck.flexion", 38.0))
        .expect("pose");
    let c3 = r.skeleton.segment_index("c3").expect("c3");
    // C3 turns with the five levels below and including it: 5 x (38 - 8) / 5.
    assert!((big.world_from_segment[c3].rotation.angle() - 30f64.to_radians()).abs() < 1e-9);
}

#[test]
fn read_back_recovers_every_motion_within_0_1_deg() {
    let r = rig();
    let free = free_motions(&r.catalog);
    for id in &free {
        let m = r.catalog.motion(id).expect("motion");
        let range = m.range_deg.expect("range");
        for angle in [0.6 * range.positive, -0.6 * range.negative] {
            if angle == 0.0 {
                continue;
            }
            let got = r.read(&Posture::new().with(id, angle));
            for other in &free {
                let want = if other == id { angle } else { 0.0 };
                let have = got.posture.angles_deg[other];
                assert!(
                    (have - want).abs() < 0.1,
                    "{id} = {angle}: read {other} = {have}, rms {}",
                    got.rms_mm
                );
            }
            assert!(got.rms_mm < 1e-6, "{id}: rms {}", got.rms_mm);
        }
    }
    // Whole postures at once: every preset, the driver with more, and one with every motion set.
    let mut postures: Vec<Posture> = PRESET_FILES
        .iter()
        .map(|(_, t)| preset_on_figure(t, &r.catalog))
        .collect();
    let driver = postures[2].clone();
    postures.push(
        driver
            .with("knee_l.internal_rotation", -15.0)
            .with("neck.axial_rotation", 50.0),
    );
    let mut all = Posture::new();
    for (k, id) in free.iter().enumerate() {
        let range = r
            .catalog
            .motion(id)
            .and_then(|m| m.range_deg)
            .expect("range");
        let sign = if k % 2 == 0 || range.negative == 0.0 {
            1.0
        } else {
            -1.0
        };
        let limit = if sign > 0.0 {
            range.positive
        } else {
            range.negative
        };
        all = all.with(id, sign * 0.3 * limit);
    }
    postures.push(all);
    for posture in postures {
        let got = r.read(&posture);
        for id in &free {
            let want = posture.angles_deg.get(id).copied().unwrap_or(0.0);
            let have = got.posture.angles_deg[id];
            assert!(
                (have - want).abs() < 0.1,
                "{:?}: {id} = {want}, read {have}",
                posture.description
            );
        }
        assert!(got.unobserved.is_empty(), "{:?}", got.unobserved);
    }
}

#[test]
fn left_and_right_are_mirror_images() {
    let r = rig();
    let m = Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0));
    for id in free_motions(&r.catalog)
        .iter()
        .filter(|id| id.contains("_r."))
    {
        let right = r.skeleton.axis(id).expect("axis");
        let left = r.skeleton.axis(&mirror_name(id)).expect("axis");
        let expect = -(m * right.direction.into_inner());
        assert!(
            (left.direction.into_inner() - expect).norm() < 1e-12,
            "{id}"
        );
        assert!(
            (left.point.coords - m * right.point.coords).norm() < 1e-9,
            "{id}"
        );
    }
    // Posing wants angles from the reference posture: an anatomical posture is refused until
    // turned into them.
    let (anatomical, _) =
        Posture::from_json(PRESET_FILES[3].1.as_bytes(), &r.catalog).expect("stride");
    assert_eq!(
        r.skeleton.forward(&anatomical).expect_err("anatomical"),
        PostureError::Anatomical
    );
    let p = preset_on_figure(PRESET_FILES[3].1, &r.catalog)
        .with("neck.axial_rotation", 30.0)
        .with("wrist_r.radial_deviation", 12.0);
    let q = p.mirrored(&r.catalog);
    assert_eq!(q.angles_deg["hip_l.flexion"], p.angles_deg["hip_r.flexion"]);
    assert_eq!(q.angles_deg["neck.axial_rotation"], -30.0);
    assert_eq!(q.mirrored(&r.catalog), p);
    // Posing the mirrored posture gives the mirror image of every segment's transform.
    let a = r.skeleton.forward(&p).expect("pose");
    let b = r.skeleton.forward(&q).expect("pose");
    for (i, s) in r.skeleton.segments.iter().enumerate() {
        let j = r
            .skeleton
            .segment_index(&mirror_name(&s.name))
            .expect("other side");
        let (ta, tb) = (
            a.world_from_segment[i].to_homogeneous(),
            b.world_from_segment[j].to_homogeneous(),
        );
        let mm = nalgebra::Matrix4::from_diagonal(&nalgebra::Vector4::new(1.0, -1.0, 1.0, 1.0));
        assert!((mm * ta * mm - tb).norm() < 1e-9, "{}", s.name);
    }
}

#[test]
fn sweeping_angles_past_180_keeps_transforms_orthonormal() {
    let r = rig();
    for id in [
        "knee_r.flexion",
        "shoulder_l.abduction",
        "neck.axial_rotation",
        "ankle_r.inversion",
    ] {
        for k in -40..=40 {
            let deg = k as f64 * 4.5 + 0.25; // -179.75 .. 180.25, and past 180
            let pose = r
                .skeleton
                .forward(&Posture::new().with(id, deg))
                .expect("pose");
            for t in &pose.world_from_segment {
                let m = t.rotation.to_rotation_matrix().into_inner();
                assert!(
                    m.iter().all(|x| x.is_finite())
                        && t.translation.vector.iter().all(|x| x.is_finite())
                );
                assert!((m.transpose() * m - Matrix3::identity()).norm() < 1e-12);
                assert!((m.determinant() - 1.0).abs() < 1e-12);
            }
        }
    }
}

#[test]
fn postures_round_trip_through_json_and_url_fragment() {
    let cat = Catalog::builtin().expect("loads");
    let p = Posture::new()
        .with("knee_r.flexion", 30.0)
        .with("hip_l.abduction", 15.0)
        .with("neck.axial_rotation", -12.345)
        .with("elbow_l.flexion", 0.0);
    let frag = p.to_fragment();
    assert_eq!(
        frag,
        "#pose=elbow_l.flexion:0,hip_l.abduction:15,knee_r.flexion:30,neck.axial_rotation:-12.35"
            .replace("elbow_l.flexion:0,", "")
    );
    let (back, w) = Posture::from_fragment(&frag, &cat).expect("parses");
    assert!(w.is_empty());
    assert_eq!(back.angles_deg.len(), 3);
    assert_eq!(back.angles_deg["neck.axial_rotation"], -12.35);
    assert_eq!(back.to_fragment(), frag);
    let (again, _) = Posture::from_json(p.to_json().as_bytes(), &cat).expect("json");
    assert_eq!(again, p);
    assert_eq!(
        Posture::from_fragment("pose=", &cat).expect("empty").0,
        Posture::new()
    );

    // Refusals name the motion; beyond the range is allowed and flagged.
    let e = Posture::from_fragment("#pose=knee_x.flexion:3", &cat).expect_err("unknown");
    assert_eq!(
        e,
        PostureError::UnknownMotion {
            motion: "knee_x.flexion".into()
        }
    );
    let e = Posture::from_fragment("#pose=knee_r.flexion:NaN", &cat).expect_err("nan");
    assert_eq!(
        e,
        PostureError::NonFinite {
            motion: "knee_r.flexion".into()
        }
    );
    let e = Posture::from_fragment("#pose=knee_r.flexion:inf", &cat).expect_err("inf");
    assert!(e.to_string().contains("knee_r.flexion"));
    let e = Posture::from_json(
        br#"{"version": 1, "angles": {"hip_r.flexion": "NaN"}}"#,
        &cat,
    )
    .expect_err("nan");
    assert_eq!(
        e,
        PostureError::NonFinite {
            motion: "hip_r.flexion".into()
        }
    );
    let e = Posture::from_json(br#"{"version": 1, "angles": {"hip_r.flex": 3}}"#, &cat)
        .expect_err("unknown");
    assert!(e.to_string().contains("hip_r.flex"));
    let e = Posture::from_json(br#"{"version": 2, "angles": {}}"#, &cat).expect_err("version");
    assert!(e.to_string().contains("version 2"));
    let (_, w) = Posture::from_fragment("#pose=knee_r.flexion:150,elbow_l.flexion:-5", &cat)
        .expect("allowed");
    assert_eq!(w.len(), 2);
    assert!(w[0].to_string().contains("elbow_l.flexion"), "{}", w[0]);
    assert!(
        w[1].to_string().contains("knee_r.flexion = 150"),
        "{}",
        w[1]
    );
}

#[test]
fn missing_landmarks_and_segments_are_named_with_their_joint() {
    let mut fig = stick_figure();
    fig.binding.landmarks.remove("femur_lateral_epicondyle_l");
    let cat = Catalog::builtin().expect("loads");
    let e = Skeleton::on_model(&cat, &fig.model, &fig.binding).expect_err("missing");
    let s = e.to_string();
    assert!(
        s.contains("femur_lateral_epicondyle_l") && s.contains("hip_l"),
        "{s}"
    );
    let mut fig = stick_figure();
    fig.binding.segments.remove("talus_r");
    let e = Skeleton::on_model(&cat, &fig.model, &fig.binding).expect_err("missing");
    assert!(
        matches!(
            e,
            repose::kinematics::ModelSkeletonError::Skeleton(SkeletonError::MissingSegment { ref segment, ref joint })
                if segment == "talus_r" && joint == "ankle_r"
        ),
        "{e}"
    );
    let mut fig = stick_figure();
    fig.binding
        .landmarks
        .insert("dens_tip".into(), LandmarkDef::Node(987654));
    let e = Skeleton::on_model(&cat, &fig.model, &fig.binding).expect_err("missing node");
    assert!(
        e.to_string().contains("dens_tip") && e.to_string().contains("987654"),
        "{e}"
    );
    let mut fig = stick_figure();
    fig.binding.landmarks.insert(
        "humeral_head_r".into(),
        LandmarkDef::Sphere(NodeSource::Ids(vec![1, 2, 3])),
    );
    let e = Skeleton::on_model(&cat, &fig.model, &fig.binding).expect_err("few");
    assert!(e.to_string().contains("at least 4"), "{e}");
}

#[test]
fn coupled_and_free_drives_are_wired() {
    let r = rig();
    let i = r
        .skeleton
        .motion_index("patella_l.flexion")
        .expect("patella");
    match r.skeleton.motions[i].drive {
        Drive::Coupled { driver, ratio } => {
            assert_eq!(r.skeleton.motions[driver].spec.id, "knee_l.flexion");
            assert_eq!(ratio, 0.66);
        }
        Drive::Free => panic!("patella is coupled"),
    }
}

// ---------------------------------------------------------------- CLI

fn repose(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .output()
        .expect("runs")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("repose-kin-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn cli_joints_lists_every_motion() {
    let o = repose(&["joints"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for id in design_motions() {
        assert!(text.contains(&id), "{id} missing:\n{text}");
    }
    assert!(text.contains("femur_lateral_epicondyle_r") && text.contains("Norkin & White"));
    assert!(text.contains("0.66"));
}

#[test]
fn cli_posture_check() {
    let dir = temp_dir("posture");
    let good = dir.join("good.json");
    std::fs::write(
        &good,
        r#"{"version": 1, "angles": {"knee_r.flexion": 150}}"#,
    )
    .expect("write");
    let o = repose(&["posture", "check", s(&good)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout).to_string() + &String::from_utf8_lossy(&o.stderr);
    assert!(
        out.contains("#pose=knee_r.flexion:150") && out.contains("beyond the normal range"),
        "{out}"
    );
    let bad = dir.join("bad.json");
    std::fs::write(&bad, r#"{"version": 1, "angles": {"knee_r.flexon": 10}}"#).expect("write");
    let o = repose(&["posture", "check", s(&bad)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("knee_r.flexon"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_pose_moves_only_the_bones_below_the_knee() {
    let dir = temp_dir("pose");
    let fig = stick_figure();
    let glb = dir.join("figure.glb");
    let bytes = repose::io::fegltf::write_glb_with(
        &fig.model,
        &[("binding".to_string(), fig.binding.to_value())]
            .into_iter()
            .collect(),
    )
    .expect("glb");
    std::fs::write(&glb, bytes).expect("write");
    let out = dir.join("knee45.glb");
    let o = repose(&[
        "pose",
        s(&glb),
        "--set",
        "knee_r.flexion=45",
        "--rigid-only",
        "-o",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (posed, attachments) =
        repose::io::fegltf::read_glb_with(&std::fs::read(&out).expect("read")).expect("glb");
    assert_eq!(
        attachments.get("binding"),
        Some(&fig.binding.to_value()),
        "the binding travels with the model"
    );
    let nodes = fig.binding.segment_nodes(&fig.model).expect("nodes");
    let of = nodes.segment_of();
    let moving = ["tibia_r", "fibula_r", "talus_r", "foot_r", "patella_r"];
    for (i, (a, b)) in fig.model.nodes.iter().zip(&posed.nodes).enumerate() {
        let moved = dist(a.pos, b.pos) > 1e-9;
        let should = of.get(&i).is_some_and(|s| moving.contains(s));
        assert_eq!(moved, should, "node {} of {:?}", a.id, of.get(&i));
    }

    // A deck finds its binding beside it; the written deck changes only node lines.
    let deck = dir.join("figure.k");
    std::fs::write(
        &deck,
        repose::io::keyword::write_deck(&fig.model, None).expect("deck"),
    )
    .expect("write");
    std::fs::write(
        dir.join("figure.binding.json"),
        fig.binding.to_json_pretty(),
    )
    .expect("write");
    let out_k = dir.join("posed.k");
    let o = repose(&[
        "pose",
        s(&deck),
        "--set",
        "elbow_l.flexion=30",
        "--set",
        "neck.axial_rotation=20",
        "--rigid-only",
        "--deck",
        "-o",
        s(&out_k),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Without --deck a .k output is the *NODE include with the original ids.
    let nodes_k = dir.join("posed_nodes.k");
    let o = repose(&[
        "pose",
        s(&deck),
        "--set",
        "elbow_l.flexion=30",
        "--rigid-only",
        "-o",
        s(&nodes_k),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let include = std::fs::read_to_string(&nodes_k).expect("read");
    assert!(
        include.starts_with("*KEYWORD\n*NODE\n"),
        "{}",
        &include[..include.len().min(80)]
    );
    let cards = include
        .lines()
        .filter(|l| !l.starts_with(['*', '$']))
        .count();
    assert_eq!(cards, fig.model.nodes.len());
    let before = std::fs::read_to_string(&deck).expect("read");
    let after = std::fs::read_to_string(&out_k).expect("read");
    assert_eq!(before.lines().count(), after.lines().count());
    // Only lines of the *NODE block differ.
    let mut keyword = "";
    let mut changed = 0;
    for (a, b) in before.lines().zip(after.lines()) {
        if a.starts_with('*') {
            keyword = a;
        }
        if a != b {
            assert_eq!(keyword, "*NODE", "{a} -> {b}");
            changed += 1;
        }
    }
    assert!(changed > 20, "node lines changed");

    // Read back: the posed model relative to the input gives the posture again.
    let o = repose(&["posture", "read", s(&out), "--reference", s(&glb)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("#pose=knee_r.flexion:45\n"), "{text}");
    assert!(text.contains("knee_r.flexion"), "{text}");

    // The posed deck has no binding beside it: the reference's serves (same node ids).
    let o = repose(&["posture", "read", s(&out_k), "--reference", s(&deck)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("#pose=elbow_l.flexion:30,neck.axial_rotation:20\n"),
        "{text}"
    );

    // Without --rigid-only the soft tissue of the joint regions follows by kriging, and the bones
    // land exactly where the rigid-only pose puts them.
    let rigid = dir.join("rigid45.glb");
    let o = repose(&[
        "pose",
        s(&glb),
        "--set",
        "knee_r.flexion=45",
        "--rigid-only",
        "-o",
        s(&rigid),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = repose(&["pose", s(&glb), "--set", "knee_r.flexion=45", "-o", s(&out)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("by kriging"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let smooth = repose::io::fegltf::read_glb(&std::fs::read(&out).expect("read")).expect("glb");
    let rigid = repose::io::fegltf::read_glb(&std::fs::read(&rigid).expect("read")).expect("glb");
    let nodes = fig.binding.segment_nodes(&fig.model).expect("nodes");
    let of = nodes.segment_of();
    let mut soft_moved = 0;
    for (i, (a, b)) in smooth.nodes.iter().zip(&rigid.nodes).enumerate() {
        if of.contains_key(&i) {
            assert!(
                dist(a.pos, b.pos) < 1e-9,
                "bone node {} differs from the rigid pose",
                a.id
            );
        } else if dist(a.pos, fig.model.nodes[i].pos) > 1e-6 {
            soft_moved += 1;
        }
    }
    assert!(soft_moved > 0, "no soft-tissue node followed the knee");
    let o = repose(&[
        "pose",
        s(&glb),
        "--set",
        "knee_r.flexon=45",
        "--rigid-only",
        "-o",
        s(&out),
    ]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("knee_r.flexon"));
    // Without a model the default is the standard reference body, built from the cached Anny data:
    // with an empty cache that fails with the way to fetch it.
    let empty = dir.join("empty-cache");
    let o = Command::new(env!("CARGO_BIN_EXE_repose"))
        .args([
            "pose",
            "--set",
            "knee_r.flexion=45",
            "--rigid-only",
            "-o",
            s(&out),
        ])
        .env("REPOSE_CACHE", &empty)
        .output()
        .expect("runs");
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("scripts/fetch-anny.sh") && err.contains("reference body"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn anatomical_angles_read_the_reference_posture() {
    let r = rig();
    let segments: BTreeSet<String> = r.fig.binding.segments.keys().cloned().collect();
    let at = |m: &FeModel| {
        Skeleton::anatomical_angles_deg(&r.catalog, &r.landmarks(m), &segments).expect("angles")
    };
    let standing = at(&r.fig.model);
    assert_eq!(
        standing.len(),
        26,
        "all but knee and subtalar rotation: {:?}",
        standing.keys()
    );
    for (id, deg) in &standing {
        // The forearm's zero is the mid-position, as AAOS measures it; the figure's palms face
        // forwards, as in the anatomical position: about 90 deg of supination.
        let anatomical = if id.starts_with("forearm_") {
            -90.0
        } else {
            0.0
        };
        assert!(
            (deg - anatomical).abs() < 15.0,
            "the figure stands roughly anatomically: {id} = {deg}"
        );
    }
    // An A-pose model (shoulders abducted 45 deg) reads 45 deg more abduction, and so on for every
    // measured motion.
    for (id, before) in &standing {
        let posed = r.posed_model(&Posture::new().with(id, 20.0));
        let after = at(&posed)[id];
        // Within 0.01 deg: a rotation axis taken from landmarks moves slightly when the femur's
        // (or humerus's) long axis is not quite perpendicular to the flexion axis.
        assert!(
            (after - before - 20.0).abs() < 0.01,
            "{id}: {before} -> {after}"
        );
    }
    // A neutral direction along the motion's axis reads no angle: the motion is left out (the
    // radial styloid moved onto the line from the ulnar head to the radial head).
    let mut lm = r.landmarks(&r.fig.model);
    let (u, h) = (lm["ulnar_head_r"], lm["radial_head_r"]);
    lm.insert(
        "radial_styloid_r".into(),
        [0, 1, 2].map(|k| u[k] + 0.5 * (h[k] - u[k])),
    );
    let read = Skeleton::anatomical_angles_deg(&r.catalog, &lm, &segments).expect("angles");
    assert!(!read.contains_key("forearm_r.pronation"));
    assert!(read.contains_key("forearm_l.pronation"));
    let a_pose = r.posed_model(
        &Posture::new()
            .with("shoulder_r.abduction", 45.0)
            .with("shoulder_l.abduction", 45.0),
    );
    let got = at(&a_pose);
    for side in ["r", "l"] {
        let id = format!("shoulder_{side}.abduction");
        assert!((got[&id] - standing[&id] - 45.0).abs() < 1e-6);
    }
}

#[test]
fn user_joint_files_override_and_are_checked() {
    let knee = JOINT_FILES[1].1.replace(
        r#""range_deg": {"positive": 135, "negative": 10}"#,
        r#""range_deg": {"positive": 160, "negative": 5}"#,
    );
    assert_ne!(knee, JOINT_FILES[1].1, "the replacement applies");
    let cat = Catalog::with_overrides(&[("my_knee.json", knee.as_bytes())]).expect("override");
    assert_eq!(cat.joints.len(), 19);
    assert_eq!(
        cat.motion("knee_l.flexion")
            .and_then(|m| m.range_deg)
            .map(|r| r.positive),
        Some(160.0)
    );
    let e = Catalog::with_overrides(&[("broken.json", b"{\"version\": 1}")]).expect_err("bad");
    assert!(e.to_string().starts_with("broken.json: "), "{e}");

    // A joint hanging from a segment that is not in the tree is refused by name, not a panic.
    let tail = r#"{"version": 1, "joint": "tail", "title": "tail", "sides": "none",
      "proximal": "sacrum", "distal": "coccyx", "rotation_order": ["tail.flexion"], "isb": "none",
      "motions": [{"id": "tail.flexion", "positive": "flexion", "negative": "extension",
        "plane": "sagittal", "axis": {"through": ["asis_r", "asis_l"]},
        "range_deg": {"positive": 10, "negative": 10}, "range_source": "made up",
        "teaching": "A made-up joint for a test. It has an axis through the two iliac spines and no limits worth teaching."}]}"#;
    let cat = Catalog::with_overrides(&[("tail.json", tail.as_bytes())]).expect("loads");
    let fig = stick_figure();
    let landmarks = fig.binding.landmarks_on(&fig.model).expect("landmarks");
    let mut segments: BTreeSet<String> = fig.binding.segments.keys().cloned().collect();
    segments.insert("sacrum".into());
    segments.insert("coccyx".into());
    let e = Skeleton::build(&cat, &landmarks, &segments).expect_err("unrooted");
    assert!(
        e.to_string().contains("coccyx") && e.to_string().contains("not connected"),
        "{e}"
    );
}

#[test]
fn fe_gltf_carries_the_binding_and_old_calls_are_unchanged() {
    let fig = stick_figure();
    let plain = repose::io::fegltf::write_glb(&fig.model).expect("glb");
    let none = repose::io::fegltf::write_glb_with(&fig.model, &Default::default()).expect("glb");
    assert_eq!(plain, none, "write_glb is write_glb_with(no attachments)");
    let (m, b) = repose::io::fegltf::read_glb_with(&plain)
        .map(|(m, a)| (m, a.get("binding").cloned()))
        .expect("read");
    assert_eq!(m, fig.model);
    assert_eq!(b, None);
    let with = repose::io::fegltf::write_glb_with(
        &fig.model,
        &[("binding".to_string(), fig.binding.to_value())]
            .into_iter()
            .collect(),
    )
    .expect("glb");
    assert_eq!(
        repose::io::fegltf::read_glb(&with).expect("read"),
        fig.model
    );
    let (_, b) = repose::io::fegltf::read_glb_with(&with)
        .map(|(m, a)| (m, a.get("binding").cloned()))
        .expect("read");
    let b = Binding::from_value(&b.expect("binding")).expect("parses");
    assert_eq!(b, fig.binding);
}

#[test]
fn a_flat_sphere_is_refused_by_name() {
    let mut fig = stick_figure();
    // Four corners of one hex face: coplanar.
    let face: Vec<u64> = fig.model.elements[0].nodes[..4].to_vec();
    fig.binding.landmarks.insert(
        "femoral_head_r".into(),
        LandmarkDef::Sphere(NodeSource::Ids(face)),
    );
    let e = fig
        .binding
        .landmarks_on(&fig.model)
        .expect_err("degenerate");
    assert!(
        e.to_string().contains("femoral_head_r") && e.to_string().contains("degenerate"),
        "{e}"
    );
}

#[test]
fn cli_sweep_prints_the_paper_table_for_a_motion() {
    let dir = temp_dir("sweep");
    let fig = stick_figure();
    let glb = dir.join("figure.glb");
    let bytes = repose::io::fegltf::write_glb_with(
        &fig.model,
        &[("binding".to_string(), fig.binding.to_value())]
            .into_iter()
            .collect(),
    )
    .expect("glb");
    std::fs::write(&glb, bytes).expect("write");
    let args = [
        "sweep",
        s(&glb),
        "--motion",
        "knee_r.flexion",
        "--from",
        "0",
        "--to",
        "150",
        "--step",
        "50",
    ];
    let o = repose(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    let rows: Vec<&str> = text
        .lines()
        .filter(|l| l.trim_start().starts_with(|c: char| c.is_ascii_digit()))
        .collect();
    assert_eq!(rows.len(), 4, "{text}");
    assert!(rows[0].trim_start().starts_with("0.00 "), "{text}");
    assert!(
        rows[3].contains("150.00*"),
        "150 deg is beyond the normal range: {text}"
    );
    for row in &rows {
        assert_eq!(row.split_whitespace().count(), 8, "{row}");
    }
    let mut rigid = args.to_vec();
    rigid.push("--rigid-only");
    assert!(repose(&rigid).status.success());
    for bad in [["--step", "0"], ["--to", "-10"]] {
        let mut a = args.to_vec();
        let at = a.iter().position(|x| *x == bad[0]).expect("flag");
        a[at + 1] = bad[1];
        let o = repose(&a);
        assert!(
            !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--step"),
            "{a:?}"
        );
    }
    let mut unknown = args.to_vec();
    unknown[3] = "knee_r.flexon";
    let o = repose(&unknown);
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown motion 'knee_r.flexon'"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_explain_agrees_with_scipy() {
    let dir = temp_dir("explain");
    let fig = stick_figure();
    let glb = dir.join("figure.glb");
    let bytes = repose::io::fegltf::write_glb_with(
        &fig.model,
        &[("binding".to_string(), fig.binding.to_value())]
            .into_iter()
            .collect(),
    )
    .expect("glb");
    std::fs::write(&glb, bytes).expect("write");
    let out = dir.join("knee.json");
    let o = repose(&[
        "explain",
        s(&glb),
        "--joint",
        "knee_r",
        "--set",
        "knee_r.flexion=40",
        "-o",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&out).expect("json")).expect("parses");
    for key in [
        "joint",
        "kernel",
        "nugget",
        "control_points",
        "control_points_posed",
        "control_segments",
        "node_ids",
        "node_positions",
        "node_positions_posed",
    ] {
        assert!(v.get(key).is_some(), "{key} missing");
    }
    assert!(
        v["node_ids"].as_array().is_some_and(|a| !a.is_empty()),
        "the knee region smooths nodes"
    );
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/explain_check.py");
    let check = Command::new("python3")
        .arg(script)
        .arg(&out)
        .output()
        .expect("python3 runs");
    assert!(
        check.status.success(),
        "scipy check failed (needs `pip install scipy`, which scripts/test.sh does): {}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    let o = repose(&["explain", s(&glb), "--joint", "knee_x", "-o", s(&out)]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("no region for joint 'knee_x'"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cli_pose_reports_and_merges_drifting_joint_pairs() {
    let dir = temp_dir("pairs");
    let mut fig = stick_figure();
    let nodes = fig.binding.segment_nodes(&fig.model).expect("nodes");
    // Make a femur node coincide with a tibia node, away from the knee axis: a joint pair that
    // knee flexion pulls apart.
    let femur = nodes.by_segment["femur_r"][0];
    let tibia = *nodes.by_segment["tibia_r"].last().expect("tibia node");
    fig.model.nodes[femur].pos = fig.model.nodes[tibia].pos;
    let (fid, tid) = (fig.model.nodes[femur].id, fig.model.nodes[tibia].id);
    let glb = dir.join("figure.glb");
    let bytes = repose::io::fegltf::write_glb_with(
        &fig.model,
        &[("binding".to_string(), fig.binding.to_value())]
            .into_iter()
            .collect(),
    )
    .expect("glb");
    std::fs::write(&glb, bytes).expect("write");
    let out = dir.join("knee45.glb");
    let o = repose(&[
        "pose",
        s(&glb),
        "--set",
        "knee_r.flexion=45",
        "--rigid-only",
        "-o",
        s(&out),
    ]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(err.contains("joint node pairs drift"), "{err}");
    assert!(
        err.contains(&format!("nodes {} and {}", fid.min(tid), fid.max(tid))),
        "{err}"
    );
    let o = repose(&[
        "pose",
        s(&glb),
        "--set",
        "knee_r.flexion=45",
        "--rigid-only",
        "--merge-joints",
        "-o",
        s(&out),
    ]);
    assert!(o.status.success());
    let posed = repose::io::fegltf::read_glb(&std::fs::read(&out).expect("read")).expect("glb");
    assert_eq!(
        posed.nodes[femur].pos, posed.nodes[tibia].pos,
        "merged again"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn normal_ranges_count_from_the_reference_posture() {
    let cat = Catalog::builtin().expect("catalog");
    // A model posed with the right arm abducted 40 deg and the right knee bent 90.
    let reference: BTreeMap<String, f64> = [
        ("shoulder_r.abduction".to_string(), 40.0),
        ("knee_r.flexion".to_string(), 90.0),
    ]
    .into();
    let within = Posture::new()
        .with("shoulder_r.abduction", -40.0)
        .with("knee_r.flexion", 45.0);
    // Taken from the anatomical position, the arm would pass adduction's 0 deg end.
    let w = within.validate(&cat).expect("valid");
    assert_eq!(w.len(), 1, "{w:?}");
    assert_eq!(w[0].motion, "shoulder_r.abduction");
    assert_eq!((w[0].limit_deg, w[0].reference_deg), (0.0, 0.0));
    // From this model's posture: the arm lowered to the side, the knee at 135 deg, both ends.
    assert_eq!(within.validate_on(&cat, &reference).expect("valid"), vec![]);
    let beyond = Posture::new()
        .with("shoulder_r.abduction", 141.0)
        .with("knee_r.flexion", 46.0)
        .with("hip_r.flexion", 121.0);
    let w = beyond.validate_on(&cat, &reference).expect("valid");
    let got: Vec<(&str, f64, f64)> = w
        .iter()
        .map(|w| (w.motion.as_str(), w.limit_deg, w.reference_deg))
        .collect();
    assert_eq!(
        got,
        vec![
            ("hip_r.flexion", 120.0, 0.0),
            ("knee_r.flexion", 45.0, 90.0),
            ("shoulder_r.abduction", 140.0, 40.0),
        ]
    );
    let knee = w[1].to_string();
    assert_eq!(
        knee,
        "knee_r.flexion = 46 deg is beyond the normal range (flexion 135 deg from the anatomical \
         position; this model's reference posture is at 90.0, so the range ends at 45.0 deg from it)"
    );
    assert_eq!(
        w[0].to_string(),
        "hip_r.flexion = 121 deg is beyond the normal range (flexion 120 deg)"
    );
    let adducted = Posture::new().with("shoulder_r.abduction", -41.0);
    let w = adducted.validate_on(&cat, &reference).expect("valid");
    assert_eq!((w.len(), w[0].limit_deg), (1, -40.0));
    assert!(
        w[0].to_string().contains("(adduction 0 deg from"),
        "{}",
        w[0]
    );
}
