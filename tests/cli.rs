//! The `repose` binary end to end: convert and info on the real VIVA+ shoe deck, round trips
//! through FE-glTF, and one clear message with a non-zero exit on bad input.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use repose::io::keyword::read_model;

const VIVA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/vivaplus");

fn repose(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .output()
        .expect("runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("repose-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

fn s(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

fn no_includes(_: &str) -> Option<Vec<u8>> {
    None
}

#[test]
fn shoe_deck_to_glb_and_back() {
    let dir = temp_dir("shoe");
    let deck = format!("{VIVA}/vivaplus-shoes-standing.k");
    let glb = dir.join("shoes.glb");
    let o = repose(&["convert", &deck, "-o", s(&glb)]);
    assert!(o.status.success(), "{}", stderr(&o));

    let o = repose(&["info", s(&glb)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("nodes      5298"), "{text}");
    assert!(text.contains("3982 shells"), "{text}");
    assert!(text.contains("hex8 1884"), "{text}");
    assert!(text.contains("penta6 156"), "{text}");
    assert!(text.contains("validation clean"), "{text}");

    let back = dir.join("back.k");
    let o = repose(&["convert", s(&glb), "-o", s(&back)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let original = {
        let mut loader = |p: &str| std::fs::read(p).ok();
        read_model(&deck, std::fs::read(&deck).expect("deck"), &mut loader).expect("reads")
    };
    let again = read_model(
        "back.k",
        std::fs::read(&back).expect("back.k"),
        &mut no_includes,
    )
    .expect("reads back");
    assert_eq!(again.nodes.len(), original.nodes.len());
    for (a, b) in original.nodes.iter().zip(&again.nodes) {
        assert_eq!(a.id, b.id);
        for k in 0..3 {
            assert!(
                (a.pos[k] - b.pos[k]).abs() < 1e-6,
                "node {}: {:?} vs {:?}",
                a.id,
                a.pos,
                b.pos
            );
        }
    }
    // A single deck groups elements by keyword (solids, then shells): compare by id.
    let by_id = |m: &repose::FeModel| {
        let mut e = m.elements.clone();
        e.sort_by_key(|e| e.id);
        e
    };
    assert!(by_id(&again) == by_id(&original), "elements differ");
    assert_eq!(again.parts, original.parts);
    assert_eq!(again.materials, original.materials);
    assert_eq!(again.part_sets, original.part_sets);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn deck_to_deck_is_byte_identical_file_by_file() {
    let dir = temp_dir("k2k");
    let out = dir.join("shoes.k");
    let o = repose(&[
        "convert",
        &format!("{VIVA}/vivaplus-shoes-standing.k"),
        "-o",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in [
        "vivaplus-82-Shoes-50F_standing_nodes.k",
        "vivaplus-80-Shoes.k",
    ] {
        let a = std::fs::read(format!("{VIVA}/{name}")).expect("original");
        let b = std::fs::read(dir.join(name)).expect("written include");
        assert!(a == b, "{name} differs");
    }
    assert_eq!(
        std::fs::read(&out).expect("main"),
        std::fs::read(format!("{VIVA}/vivaplus-shoes-standing.k")).expect("main")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A bad smoothing flag is refused before the model is read (`pose`, `sweep`, `explain`,
/// `prepare`): with no model named and an empty cache, the message is the flag's, not the missing
/// Anny data's (before, `pose --tries 0` first built the default body, 20 s, and then refused the
/// flag).
#[test]
fn smoothing_flags_are_checked_before_the_model_is_loaded() {
    let dir = temp_dir("flags");
    let out = dir.join("x.k");
    let json = dir.join("x.json");
    let glb = dir.join("x.glb");
    let cases: [(Vec<&str>, &str); 6] = [
        (
            vec![
                "pose",
                "--set",
                "knee_r.flexion=30",
                "--untangle",
                "--tries",
                "0",
            ],
            "--tries 0",
        ),
        (
            vec!["pose", "--set", "knee_r.flexion=30", "--stepped", "0"],
            "--stepped 0",
        ),
        (
            vec![
                "pose",
                "--set",
                "knee_r.flexion=30",
                "--control-points",
                "3",
            ],
            "--control-points 3",
        ),
        (
            vec![
                "sweep",
                "--motion",
                "knee_r.flexion",
                "--from",
                "0",
                "--to",
                "40",
                "--step",
                "10",
                "--control-points",
                "3",
            ],
            "--control-points 3",
        ),
        (
            vec!["explain", "--joint", "knee_r", "--control-points", "3"],
            "--control-points 3",
        ),
        (
            vec!["prepare", "--control-points", "3"],
            "--control-points 3",
        ),
    ];
    for (mut args, expect) in cases {
        match args[0] {
            "pose" => args.extend(["-o", s(&out)]),
            "explain" => args.extend(["-o", s(&json)]),
            "prepare" => args.extend(["-o", s(&glb)]),
            _ => {}
        }
        let o = Command::new(env!("CARGO_BIN_EXE_repose"))
            .args(&args)
            .env("REPOSE_CACHE", dir.join("empty-cache"))
            .output()
            .expect("runs");
        let err = stderr(&o);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(expect), "{args:?}: {err}");
        assert_eq!(
            err.trim().lines().count(),
            1,
            "{args:?}: one message: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_gives_one_clear_message_and_a_nonzero_exit() {
    let dir = temp_dir("bad");
    let bad = dir.join("bad.k");
    std::fs::write(
        &bad,
        "*KEYWORD\n*NODE\n       1             0.0             abc\n",
    )
    .expect("write");
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec!["info".into(), s(&bad).into()], "bad.k:3: *NODE Y"),
        (
            vec!["info".into(), dir.join("missing.k").display().to_string()],
            "cannot read",
        ),
        (
            vec!["info".into(), dir.join("model.txt").display().to_string()],
            "unknown model format",
        ),
        (
            vec!["info".into(), s(&bad).replace("bad.k", "bad.glb")],
            "cannot read",
        ),
        (
            vec![
                "convert".into(),
                s(&bad).into(),
                "-o".into(),
                dir.join("x.glb").display().to_string(),
            ],
            "bad.k:3",
        ),
    ];
    let mut cases = cases;
    cases.push((
        vec![
            "pose".into(),
            "--set".into(),
            "knee_r.flexion=30".into(),
            "--stepped".into(),
            "10".into(),
            "--untangle".into(),
            "--tries".into(),
            "0".into(),
            "-o".into(),
            dir.join("x.k").display().to_string(),
        ],
        "--tries 0",
    ));
    let garbage = dir.join("garbage.glb");
    std::fs::write(&garbage, b"glTF\x02\x00\x00\x00garbage").expect("write");
    cases.push((vec!["info".into(), s(&garbage).into()], "garbage.glb"));
    for (args, expect) in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = repose(&args);
        let err = stderr(&o);
        assert!(!o.status.success(), "{args:?} succeeded");
        assert!(err.contains(expect), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(
            err.trim().lines().count(),
            1,
            "{args:?}: one message: {err}"
        );
    }
    // Refuses to overwrite its own input.
    let o = repose(&["convert", s(&bad), "-o", s(&bad)]);
    assert!(!o.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `repose body -o OUT.k` writes the deck and its binding beside it; the binding names the
/// segments and landmarks of docs/binding.md. Needs the Anny data (see tests/body.rs), fetched by
/// scripts/fetch-anny.sh when missing; fails without it.
#[test]
fn body_writes_a_deck_and_its_binding() {
    let cache = common::anny_dir();
    let dir = std::env::temp_dir().join(format!("repose-cli-body-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let deck = dir.join("body.k");
    let out = repose(&[
        "body",
        "--level",
        "coarse",
        "--anny",
        cache.to_str().expect("utf-8 path"),
        "-o",
        deck.to_str().expect("utf-8 path"),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let binding: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("body.binding.json")).expect("binding"))
            .expect("binding JSON");
    assert_eq!(binding["version"], 1);
    assert!(binding["segments"]["femur_l"]["parts"].is_array());
    assert!(binding["landmarks"]["femoral_head_r"]["sphere"].is_array());
    let info = repose(&["info", deck.to_str().expect("utf-8 path")]);
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(text.contains("61 landmarks"), "{text}");

    // `repose prepare` caches the blend table in FE-glTF; posing from it equals preparing anew.
    let prepared = dir.join("prepared.glb");
    let out = repose(&["prepare", s(&deck), "-o", s(&prepared)]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stdout(&out).contains("prepared 15 regions"),
        "{}",
        stdout(&out)
    );
    let (a, b) = (dir.join("a.k"), dir.join("b.k"));
    let set = "knee_r.flexion=30";
    let out_a = repose(&["pose", s(&prepared), "--set", set, "-o", s(&a)]);
    assert!(out_a.status.success(), "{}", stderr(&out_a));
    assert!(!stderr(&out_a).contains("cached"), "{}", stderr(&out_a));
    let out_b = repose(&["pose", s(&deck), "--set", set, "-o", s(&b)]);
    assert!(out_b.status.success(), "{}", stderr(&out_b));
    assert_eq!(std::fs::read(&a).expect("a"), std::fs::read(&b).expect("b"));
    let refused = repose(&["prepare", s(&deck), "-o", s(&dir.join("x.k"))]);
    assert!(!refused.status.success());
    assert!(stderr(&refused).contains(".glb"), "{}", stderr(&refused));

    // Normal ranges count from the anatomical position: the A-pose body's arm lowered 30 deg is
    // within the range, raised 150 deg it is past 180 anatomically.
    let c = dir.join("c.k");
    for (deg, warned) in [(-30, false), (150, true)] {
        let set = format!("shoulder_r.abduction={deg}");
        let out = repose(&["pose", s(&deck), "--rigid-only", "--set", &set, "-o", s(&c)]);
        assert!(out.status.success(), "{}", stderr(&out));
        let text = stderr(&out);
        assert_eq!(
            text.contains("beyond the normal range"),
            warned,
            "{set}: {text}"
        );
        if warned {
            assert!(
                text.contains("abduction 180 deg from the anatomical position; this model's reference posture is at 4"),
                "{text}"
            );
        }
    }
    // The presets count from the anatomical position: seated, the A-pose body's arms come down
    // (a negative abduction from its reference) and the one reading undefined there is named.
    let preset = Path::new(env!("CARGO_MANIFEST_DIR")).join("joints/presets/seated_occupant.json");
    let out = repose(&[
        "pose",
        s(&deck),
        "--rigid-only",
        "--posture",
        s(&preset),
        "-o",
        s(&c),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let said = format!("{}{}", stdout(&out), stderr(&out));
    assert!(said.contains("shoulder_r.abduction:-"), "{said}");
    assert!(
        said.contains(
            "warning: hip_r.abduction: 5 deg from the anatomical position cannot be read"
        ),
        "{said}"
    );
    let out = repose(&["posture", "check", s(&preset)]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stdout(&out).contains("\"from\": \"anatomical\""),
        "{}",
        stdout(&out)
    );

    // Knee flexion 150 deg, past its range, refined in two tries: both kriged tries leave hexes
    // below 0.2 and the first rotation-aware try none (measured), so that one is written; with
    // --one-blend the kriged tries' best is, with hexes left below.
    let refine = |more: &[&str]| {
        let mut args = vec![
            "pose",
            s(&deck),
            "--set",
            "knee_r.flexion=150",
            "--stepped",
            "10",
            "--untangle",
            "--tries",
            "2",
            "-o",
            s(&c),
        ];
        args.extend_from_slice(more);
        let out = repose(&args);
        assert!(out.status.success(), "{}", stderr(&out));
        stdout(&out)
    };
    let both = refine(&[]);
    assert!(
        both.contains(
            "(the best of 3 tries in 15 to 16 steps, in both blends, the one kept rotation-aware)"
        ) && both.contains(" -> 0, inverted ")
            && both.contains("by kriging, rotation-aware, in 15 steps"),
        "{both}"
    );
    let one = refine(&["--one-blend"]);
    assert!(
        one.contains("(the best of 2 tries in 15 to 16 steps)")
            && !one.contains(" -> 0, inverted ")
            && !one.contains("rotation-aware"),
        "{one}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
