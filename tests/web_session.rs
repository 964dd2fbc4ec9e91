//! The page's session (src/web/session.rs) natively, on the coarse reference body: what the browser
//! shows and exports must equal what the library and the CLI compute.
//!
//! Needs the Anny data (see tests/body.rs); runs scripts/fetch-anny.sh when it is missing.

mod common;

use std::collections::BTreeMap;
use std::sync::OnceLock;

use repose::anatomy::Binding;
use repose::body::{self, Level};
use repose::io::{fegltf, keyword};
use repose::kinematics::{Catalog, Posture};
use repose::smoothing::{Positioner, PrepareOptions};
use repose::web::session::{prepare_model, Session};
use serde_json::Value;

/// The coarse body as FE-glTF bytes (with its binding), built once.
fn glb() -> &'static [u8] {
    static GLB: OnceLock<Vec<u8>> = OnceLock::new();
    GLB.get_or_init(|| {
        let (obj, rig) = common::anny_source();
        let b = body::build(&obj, &rig, Level::Coarse).expect("coarse body");
        let att = [("binding".to_string(), b.binding.to_json())]
            .into_iter()
            .collect();
        fegltf::write_glb_with(&b.model, &att).expect("glb")
    })
}

fn files() -> BTreeMap<String, Vec<u8>> {
    [("coarse.glb".to_string(), glb().to_vec())]
        .into_iter()
        .collect()
}

/// The prepared table, as the worker makes it.
fn prepared() -> &'static [u8] {
    static P: OnceLock<Vec<u8>> = OnceLock::new();
    P.get_or_init(|| {
        let mut calls = Vec::new();
        let bytes = prepare_model("glb", files(), "coarse.glb", None, &mut |d, t| {
            calls.push((d, t))
        })
        .expect("prepare");
        let &(d, t) = calls.last().expect("progress is reported");
        assert_eq!(d, t, "the last progress call reports completion");
        bytes
    })
}

fn session() -> Session {
    let mut s = Session::load("glb", files(), "coarse.glb", None).expect("loads");
    s.adopt_prepared(prepared()).expect("adopts");
    s
}

fn json(s: &str) -> Value {
    serde_json::from_str(s).expect("JSON")
}

#[test]
fn fragment_pose_equals_the_library_positioner() {
    let mut s = session();
    let out =
        json(&s.set_fragment("#pose=knee_r.flexion:30,hip_l.abduction:15,elbow_r.flexion:45"));
    assert_eq!(out["errors"].as_array().map(Vec::len), Some(0), "{out}");
    s.pose().expect("poses");

    // The same through the library, as `repose pose` does it.
    let (model, att) = fegltf::read_glb_with(glb()).expect("reads");
    let binding = Binding::from_value(&att["binding"]).expect("binding");
    let cat = Catalog::builtin().expect("catalog");
    let p = Positioner::prepare(&cat, &model, &binding, &PrepareOptions::default()).expect("prep");
    let posture = Posture::new()
        .with("knee_r.flexion", 30.0)
        .with("hip_l.abduction", 15.0)
        .with("elbow_r.flexion", 45.0);
    let expected = p.pose(&posture).expect("pose");
    assert_eq!(s.positions(), expected.as_slice());
    assert_ne!(expected, model.positions(), "the posture moves nodes");

    // Exports: the *NODE include and the FE-glTF, as the CLI writes them.
    let k = keyword::write_node_include(&model, Some(&expected)).expect("k");
    assert_eq!(s.export_nodes_k().expect("k").as_bytes(), k.as_slice());
    let mut posed = model.clone();
    for (n, q) in posed.nodes.iter_mut().zip(&expected) {
        n.pos = *q;
    }
    let glb = fegltf::write_glb_with(&posed, &att).expect("glb");
    assert_eq!(s.export_glb().expect("glb"), glb);
    assert_eq!(
        s.fragment(),
        "#pose=elbow_r.flexion:45,hip_l.abduction:15,knee_r.flexion:30"
    );
    assert!(s.export_deck().expect("deck").is_none(), "a glb is no deck");
}

#[test]
fn prepared_bytes_from_the_worker_equal_a_prepare_here() {
    let mut here = Session::load("glb", files(), "coarse.glb", None).expect("loads");
    assert!(!here.prepared());
    here.prepare(&mut |_, _| {}).expect("prepares");
    assert_eq!(here.prepared_bytes().as_deref(), Some(prepared()));
    // A table for another model is refused with a message, and the session stays usable.
    let mut other = Session::load("glb", files(), "coarse.glb", None).expect("loads");
    let mut bad = prepared().to_vec();
    bad[8] ^= 1; // the fingerprint
    let e = other.adopt_prepared(&bad).expect_err("refused");
    assert!(e.contains("another model"), "{e}");
    assert!(other.adopt_prepared(&bad[..100]).is_err());
    assert!(!other.prepared());
}

#[test]
fn a_bad_link_applies_the_rest_and_names_each_problem() {
    let mut s = session();
    let out = json(&s.set_fragment("#pose=knee_r.flexion:20,nosuch.motion:5,elbow_l.flexion:abc,knee_l.flexion:1e999,patella_r.flexion:3"));
    let errors: Vec<String> = out["errors"]
        .as_array()
        .expect("errors")
        .iter()
        .map(|e| e.as_str().unwrap_or("").to_string())
        .collect();
    assert_eq!(errors.len(), 4, "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("nosuch.motion")));
    assert!(errors.iter().any(|e| e.contains("elbow_l.flexion")));
    assert!(errors.iter().any(|e| e.contains("knee_l.flexion")));
    assert_eq!(s.fragment(), "#pose=knee_r.flexion:20");
    // Beyond the normal range: applied, and warned about.
    let out = json(&s.set_angle("knee_r.flexion", 170.0).expect("allowed"));
    assert_eq!(out["warnings"].as_array().map(Vec::len), Some(1), "{out}");
    assert!(s.set_angle("knee_r.flexion", f64::NAN).is_err());
    let e = s.set_angle("no.such", 1.0).expect_err("unknown");
    assert!(e.contains("no.such"), "{e}");
    // Posture JSON: the same leniency.
    let out = json(&s.set_posture(
        r#"{"version": 1, "angles": {"hip_r.flexion": 30, "bogus.x": 1, "knee_r.flexion": "x"}}"#,
    ));
    assert_eq!(out["errors"].as_array().map(Vec::len), Some(2), "{out}");
    assert_eq!(s.fragment(), "#pose=hip_r.flexion:30");
    let out = json(&s.set_posture("not json"));
    assert_eq!(out["errors"].as_array().map(Vec::len), Some(1));
    // Anatomical posture JSON: solved for from the model's reference posture as `repose pose`
    // solves it (the library's answer to the bit), bad items still reported, a bad origin refused.
    let text = r#"{"version": 1, "from": "anatomical", "angles": {"knee_r.flexion": 30, "elbow_l.flexion": 45, "bogus.x": 1}}"#;
    let out = json(&s.set_posture(text));
    assert_eq!(out["errors"].as_array().map(Vec::len), Some(1), "{out}");
    let given = Posture {
        anatomical: true,
        ..Posture::new()
            .with("knee_r.flexion", 30.0)
            .with("elbow_l.flexion", 45.0)
    };
    let (model, att, _) = fegltf::read_glb_full(glb()).expect("glb");
    let binding = Binding::from_value(&att["binding"]).expect("binding");
    let cat = Catalog::builtin().expect("catalog");
    let solved =
        repose::kinematics::Skeleton::solve_anatomical_on_model(&cat, &model, &binding, &given)
            .expect("solves");
    assert_eq!(s.posture().angles_deg, solved.posture.angles_deg);
    let reference = json(&s.info_json())["reference"].clone();
    let knee = reference["knee_r.flexion"].as_f64().expect("read back");
    assert!((s.posture().angles_deg["knee_r.flexion"] - (30.0 - knee)).abs() < 1e-3);
    let out = json(&s.set_posture(r#"{"version": 1, "from": "seated", "angles": {}}"#));
    assert!(
        out["errors"][0]
            .as_str()
            .is_some_and(|e| e.contains("from")),
        "{out}"
    );
    assert_eq!(
        s.posture().angles_deg,
        solved.posture.angles_deg,
        "a refused file changes nothing"
    );
    // A fragment round-trips: what the page writes, it reads back to the same posture.
    s.set_fragment("#pose=shoulder_l.abduction:-12.25,neck.axial_rotation:33.5");
    let f = s.fragment();
    let mut t = session();
    t.set_fragment(&f);
    assert_eq!(t.posture(), s.posture());
}

#[test]
fn info_lists_every_motion_preset_and_part() {
    let s = session();
    let info = json(&s.info_json());
    let cat = Catalog::builtin().expect("catalog");
    let listed: usize = info["joints"]
        .as_array()
        .expect("joints")
        .iter()
        .map(|j| j["motions"].as_array().map_or(0, Vec::len))
        .sum();
    assert_eq!(listed, cat.motions().count());
    assert_eq!(info["presets"].as_object().map(|p| p.len()), Some(6));
    assert!(info["presets"]["driver"]["angles"]["knee_r.flexion"].is_number());
    assert_eq!(
        info["parts"].as_array().map(Vec::len),
        Some(s.parts().len())
    );
    assert!(info["prepared"].as_bool().expect("bool"));
    // The A-pose body's reference posture has abducted shoulders.
    let abd = info["reference"]["shoulder_r.abduction"]
        .as_f64()
        .expect("read back");
    assert!(
        abd > 20.0,
        "shoulder abduction in the reference posture: {abd}"
    );
}

#[test]
fn normal_ranges_count_from_the_anatomical_position() {
    let mut s = session();
    let info = json(&s.info_json());
    let abd = info["reference"]["shoulder_r.abduction"]
        .as_f64()
        .expect("read back");
    let motion = info["joints"]
        .as_array()
        .expect("joints")
        .iter()
        .flat_map(|j| j["motions"].as_array().cloned().unwrap_or_default())
        .find(|m| m["id"] == "shoulder_r.abduction")
        .expect("listed");
    // Abduction 0-180 deg from the anatomical position: from this A-pose reference posture,
    // -abd ... 180 - abd as slider angles; the anatomical range itself is listed unchanged.
    assert_eq!(motion["range"]["positive"].as_f64(), Some(180.0));
    let r = &motion["posture_range"];
    assert!(
        (r["positive"].as_f64().expect("hi") - (180.0 - abd)).abs() < 1e-9,
        "{r}"
    );
    assert!(
        (r["negative"].as_f64().expect("lo") - abd).abs() < 1e-9,
        "{r}"
    );
    // The arm lowered towards the side is within the normal range, raised past 180 deg
    // anatomically it is not (both would read the other way round from the reference).
    let warned = |s: &mut Session, deg: f64| {
        let out = json(&s.set_angle("shoulder_r.abduction", deg).expect("allowed"));
        out["warnings"].as_array().cloned().unwrap_or_default()
    };
    assert!(warned(&mut s, 0.5 - abd).is_empty());
    assert!(warned(&mut s, 179.5 - abd).is_empty());
    let w = warned(&mut s, 181.0 - abd);
    assert_eq!(w.len(), 1);
    let text = w[0].as_str().expect("text");
    assert!(
        text.contains("abduction 180 deg from the anatomical position"),
        "{text}"
    );
    assert_eq!(warned(&mut s, -1.0 - abd).len(), 1);
}

#[test]
fn quality_and_heat_map_follow_the_posture() {
    let mut s = session();
    let q0 = json(&s.quality_json());
    assert_eq!(q0["inverted"], 0, "{q0}");
    let sj0 = q0["min_scaled_jacobian"]["value"].as_f64().expect("sj");
    s.set_angle("knee_r.flexion", 60.0).expect("set");
    s.pose().expect("pose");
    let q1 = json(&s.quality_json());
    let sj1 = q1["min_scaled_jacobian"]["value"].as_f64().expect("sj");
    assert!(
        sj1 < sj0,
        "bending the knee lowers the worst scaled Jacobian: {sj0} -> {sj1}"
    );
    let (h, scale) = s.heat_values("scaled_jacobian").expect("heat");
    assert_eq!(h.len(), s.positions().len());
    assert!(h.iter().all(|&v| v == -1.0 || (0.0..=1.0).contains(&v)));
    assert!(h.iter().any(|&v| v > 0.0));
    assert_eq!(json(&scale)["worse"], "low");
    assert!(s.heat_values("nonsense").is_err());
    let (w, c, size) = s.worst().expect("worst");
    assert_eq!(json(&w)["id"], q1["worst"]["id"]);
    assert!(c.iter().all(|v| v.is_finite()) && size > 0.0);
    let csv = s.export_quality_csv();
    assert_eq!(csv.lines().count(), s.model().elements.len() + 1);
}

#[test]
fn teaching_axis_passes_through_its_posed_landmarks() {
    let mut s = session();
    s.set_angle("knee_r.flexion", 40.0).expect("set");
    s.set_angle("hip_r.flexion", 30.0).expect("set");
    s.pose().expect("pose");
    let t = s.teaching("knee_r.flexion").expect("teaching");
    assert!(t.lines.len() > 50 && t.lines.len().is_multiple_of(2));
    assert!(t.labels.len() >= 2, "{:?}", t.labels);
    // The axis is the first line; every labelled landmark of a two-point axis lies on it.
    let (a, b) = (t.lines[0].0, t.lines[1].0);
    let d = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let dn = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    for (name, p) in &t.labels {
        let v = [p[0] - a[0], p[1] - a[1], p[2] - a[2]];
        let c = [
            v[1] * d[2] - v[2] * d[1],
            v[2] * d[0] - v[0] * d[2],
            v[0] * d[1] - v[1] * d[0],
        ];
        let dist = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt() / dn;
        assert!(dist < 0.05, "{name} is {dist} mm off the drawn axis");
    }
    assert!(s.teaching("no.such").is_none());
}

#[test]
fn a_deck_loads_with_its_binding_and_exports_byte_identical_files() {
    let (model, att) = fegltf::read_glb_with(glb()).expect("reads");
    let deck = keyword::write_deck(&model, None).expect("deck");
    let files: BTreeMap<String, Vec<u8>> =
        [("body.k".to_string(), deck.clone())].into_iter().collect();
    let e = Session::load("deck", files.clone(), "body.k", None)
        .err()
        .expect("needs a binding");
    assert!(e.contains("binding"), "{e}");
    let binding = att["binding"].to_string();
    let mut s = Session::load("deck", files, "body.k", Some(&binding)).expect("loads");
    let out = s.export_deck().expect("export").expect("a deck");
    assert_eq!(out.len(), 1);
    assert_eq!(
        out[0].1, deck,
        "unposed, the deck comes back byte-identical"
    );
    assert_eq!(json(&s.info_json())["source"], "deck");
    s.set_angle("elbow_l.flexion", 30.0).expect("set");
    s.pose().expect("pose (rigid: not prepared)");
    let out = s.export_deck().expect("export").expect("a deck");
    assert_ne!(out[0].1, deck);
    // A bad file names its line.
    let bad: BTreeMap<String, Vec<u8>> = [(
        "bad.k".to_string(),
        b"*KEYWORD\n*NODE\n       1     x.5     0.0     0.0\n*END\n".to_vec(),
    )]
    .into_iter()
    .collect();
    let e = Session::load("deck", bad, "bad.k", Some(&binding))
        .err()
        .expect("bad");
    assert!(e.contains("bad.k:3"), "{e}");
    let e = Session::load(
        "glb",
        [("x.glb".to_string(), b"glTF garbage".to_vec())]
            .into_iter()
            .collect(),
        "x.glb",
        None,
    )
    .err()
    .expect("bad glb");
    assert!(e.starts_with("x.glb"), "{e}");
}

#[test]
fn a_glb_with_a_cached_table_opens_prepared() {
    let (model, att) = fegltf::read_glb_with(glb()).expect("reads");
    let mut blobs = fegltf::Blobs::new();
    blobs.insert("prepared".into(), prepared().to_vec());
    let bytes = fegltf::write_glb_full(&model, &att, &blobs).expect("writes");
    let (back, att2, blobs2) = fegltf::read_glb_full(&bytes).expect("reads back");
    assert_eq!(back, model);
    assert_eq!(att2, att);
    assert_eq!(blobs2, blobs);
    let files: BTreeMap<String, Vec<u8>> = [("p.glb".to_string(), bytes)].into_iter().collect();
    let mut s = Session::load("glb", files, "p.glb", None).expect("loads");
    assert!(s.prepared(), "{}", s.info_json());
    s.set_angle("knee_l.flexion", 35.0).expect("set");
    s.pose().expect("pose");
    let mut t = session();
    t.set_angle("knee_l.flexion", 35.0).expect("set");
    t.pose().expect("pose");
    assert_eq!(s.positions(), t.positions());

    // A cached table that does not fit (here: made for other node positions) is set aside with a
    // warning, and the model still opens.
    let mut moved = model.clone();
    moved.nodes[0].pos[0] += 1.0;
    let bytes = fegltf::write_glb_full(&moved, &att, &blobs).expect("writes");
    let files: BTreeMap<String, Vec<u8>> = [("m.glb".to_string(), bytes)].into_iter().collect();
    let s = Session::load("glb", files, "m.glb", None).expect("loads");
    assert!(!s.prepared());
    let info = json(&s.info_json());
    let w = info["warnings"].to_string();
    assert!(w.contains("cached blend table is not used"), "{w}");
}

/// A slider move poses again only the nodes on segments that moved (the view uploads those), and
/// the positions equal the library's full pose bit for bit after every move.
#[test]
#[allow(clippy::single_range_in_vec_init)] // runs of node indices, one run long
fn a_move_poses_only_what_moved_and_equals_a_full_pose() {
    let mut s = session();
    let n = s.positions().len();
    assert_eq!(s.take_changed(), [0..n], "everything, at first");
    assert_eq!(s.take_changed(), []);
    let (model, att) = fegltf::read_glb_with(glb()).expect("reads");
    let binding = Binding::from_value(&att["binding"]).expect("binding");
    let cat = Catalog::builtin().expect("catalog");
    let p = Positioner::from_cache(
        &cat,
        &model,
        &binding,
        &PrepareOptions::default(),
        prepared(),
    )
    .expect("the page's table");
    let mut posture = Posture::new();
    for (m, a) in [
        ("knee_r.flexion", 30.0),
        ("knee_r.flexion", 45.0),
        ("elbow_l.flexion", 60.0),
        ("knee_r.flexion", 50.0),
    ] {
        let before = s.positions().to_vec();
        s.set_angle(m, a).expect("set");
        s.pose().expect("poses");
        posture = posture.with(m, a);
        let full = p.pose(&posture).expect("pose");
        assert!(
            s.positions()
                .iter()
                .zip(&full)
                .all(|(a, b)| a.map(f64::to_bits) == b.map(f64::to_bits)),
            "{m} {a}: the same bits as a full pose"
        );
        let changed = s.take_changed();
        let count: usize = changed.iter().map(|r| r.len()).sum();
        assert!(
            count > 0 && count < n / 2 && changed.len() < 20,
            "{m}: {count} of {n} nodes in {} runs",
            changed.len()
        );
        assert!((0..n)
            .filter(|i| !changed.iter().any(|r| r.contains(i)))
            .all(|i| s.positions()[i] == before[i]));
    }
    s.pose().expect("poses");
    assert_eq!(s.take_changed(), [], "the same posture again: nothing");
    // Rotation-aware poses every node; back to kriging, every node again, as a full pose.
    s.set_rotation_aware(true);
    s.pose().expect("poses");
    assert_eq!(s.take_changed(), [0..n]);
    s.set_rotation_aware(false);
    s.pose().expect("poses");
    assert_eq!(s.take_changed(), [0..n]);
    assert_eq!(s.positions(), p.pose(&posture).expect("pose").as_slice());
    // Positions adopted from elsewhere are all new, and the next pose is a full one.
    let flat: Vec<f64> = s.positions().iter().flatten().map(|c| c + 1.0).collect();
    s.adopt_positions(&flat).expect("adopts");
    assert_eq!(s.take_changed(), [0..n]);
    s.pose().expect("poses");
    assert_eq!(s.take_changed(), [0..n]);
    assert_eq!(s.positions(), p.pose(&posture).expect("pose").as_slice());
}

#[test]
fn before_preparing_tissue_moves_rigidly_with_its_bone() {
    let mut s = Session::load("glb", files(), "coarse.glb", None).expect("loads");
    assert!(!s.prepared());
    let before = s.positions().to_vec();
    s.set_angle("knee_r.flexion", 60.0).expect("set");
    s.pose().expect("pose");
    let after = s.positions();
    // The right foot and lower shank: everything well below the knee on the right side.
    let zmin = before.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
    let low: Vec<usize> = (0..before.len())
        .filter(|&i| {
            before[i][1] < -40.0 && before[i][2] < zmin + 250.0 && before[i][2] > zmin + 120.0
        })
        .collect();
    assert!(low.len() > 100, "{} nodes", low.len());
    let d = |p: &[f64; 3], q: &[f64; 3]| {
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()
    };
    assert!(low.iter().all(|&i| d(&before[i], &after[i]) > 10.0));
    for w in low.windows(2).step_by(7) {
        let (a, b) = (w[0], w[1]);
        assert!((d(&before[a], &before[b]) - d(&after[a], &after[b])).abs() < 1e-9);
    }
}

/// The worker's refinement is the library's stepped pose plus its refinement (out of the bones,
/// untangled), with the page's table or
/// without it; the session takes the positions only with one finite triple per node.
#[test]
fn refine_is_stepped_posing_and_untangling_and_adopting_checks_its_input() {
    use repose::smoothing::{refine_positions, Blend};
    let posture = Posture::new().with("knee_r.flexion", 65.0);
    let text = posture.to_json();
    let (flat, summary) = repose::web::session::refine_model(
        "glb",
        files(),
        "coarse.glb",
        None,
        Some(prepared()),
        &text,
        false,
        10.0,
    )
    .expect("refines");
    let summary = json(&summary);
    assert_eq!(summary["steps"], 7);
    // The first try leaves no hex bad, so it is the only one.
    assert_eq!(summary["tries"], 1);
    assert_eq!(summary["rotation_aware"], false);
    assert_eq!(summary["below_after"], 0);
    let (model, att, _) = fegltf::read_glb_full(glb()).expect("glb");
    let binding = Binding::from_value(&att["binding"]).expect("binding");
    let catalog = Catalog::builtin().expect("joints");
    let options = PrepareOptions::default();
    let p = Positioner::prepare(&catalog, &model, &binding, &options).expect("prepares");
    let mut x = p
        .pose_stepped(&posture, Blend::Kriging, 7, &options)
        .expect("poses");
    let r = refine_positions(&model, &p.bone, &p.prepared.region_of, &mut x, 0.2);
    assert_eq!(summary["inverted_after"], r.untangle.inverted_after);
    assert_eq!(summary["pushed_out"], r.pushed_out);
    assert_eq!(summary["relaxed"], r.relaxed);
    let direct: Vec<f64> = x.iter().flatten().copied().collect();
    assert_eq!(flat, direct);
    // Without the page's table it prepares again, to the same answer.
    let (again, _) = repose::web::session::refine_model(
        "glb",
        files(),
        "coarse.glb",
        None,
        None,
        &text,
        false,
        10.0,
    )
    .expect("refines");
    assert_eq!(again, flat);
    let bad = repose::web::session::refine_model(
        "glb",
        files(),
        "coarse.glb",
        None,
        None,
        &text,
        false,
        0.0,
    );
    assert!(bad.is_err_and(|e| e.contains("step")));
    let mut s = session();
    s.set_angle("knee_r.flexion", 65.0).expect("sets");
    s.pose().expect("poses");
    assert!(s
        .adopt_positions(&flat[3..])
        .is_err_and(|e| e.contains("values for")));
    let mut nan = flat.clone();
    nan[7] = f64::NAN;
    assert!(s.adopt_positions(&nan).is_err_and(|e| e.contains("node 2")));
    s.adopt_positions(&flat).expect("adopts");
    assert_eq!(
        s.positions()
            .iter()
            .flatten()
            .copied()
            .collect::<Vec<f64>>(),
        flat
    );
    let k = s.export_nodes_k().expect("k");
    let posed = keyword::write_node_include(&model, Some(&x)).expect("include");
    assert_eq!(k.as_bytes(), posed.as_slice());
}
