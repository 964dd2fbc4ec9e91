//! `repose quality` and `repose sweep` end to end.

mod common;

use std::process::{Command, Output};

use repose::io::keyword::write_deck;
use repose::model::{Element, ElementKind, FeModel, Node, Part};

const VIVA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/vivaplus");

fn repose(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_repose"))
        .args(args)
        .output()
        .expect("runs")
}

fn one_cube() -> FeModel {
    let corners = common::UNIT_HEX;
    FeModel {
        nodes: corners
            .iter()
            .enumerate()
            .map(|(i, &pos)| Node {
                id: i as u64 + 1,
                pos,
            })
            .collect(),
        elements: vec![Element {
            id: 7,
            part: 1,
            kind: ElementKind::Hex8,
            nodes: [1, 2, 3, 4, 5, 6, 7, 8],
        }],
        parts: vec![Part {
            id: 1,
            title: "cube".into(),
            ..Part::default()
        }],
        ..FeModel::default()
    }
}

fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("repose-cli-quality-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

#[test]
fn quality_summary_and_csv_of_a_unit_cube() {
    let dir = temp_dir("cube");
    let deck = dir.join("cube.k");
    std::fs::write(&deck, write_deck(&one_cube(), None).expect("deck")).expect("write");
    let csv = dir.join("q.csv");
    let o = repose(&[
        "quality",
        deck.to_str().expect("utf-8"),
        "--csv",
        csv.to_str().expect("utf-8"),
        "--skew-max",
        "45",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("1 elements: 1 hex8"), "{text}");
    assert!(text.contains("scaled_jacobian"), "{text}");
    assert!(
        text.contains("parts using typical material values"),
        "{text}"
    );
    let rows = std::fs::read_to_string(&csv).expect("csv written");
    let mut lines = rows.lines();
    assert!(lines
        .next()
        .is_some_and(|h| h.starts_with("element_id,part_id,kind,")));
    assert!(
        lines
            .next()
            .is_some_and(|r| r.starts_with("7,1,hex8,0,1,0,1,1,1,")),
        "{rows}"
    );
    let o = repose(&[
        "quality",
        deck.to_str().expect("utf-8"),
        "--json",
        "--csv",
        "x.csv",
    ]);
    assert!(!o.status.success(), "--json and --csv conflict");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn quality_json_of_the_viva_shoes_is_finite_with_parts_and_time_step() {
    let o = repose(&[
        "quality",
        &format!("{VIVA}/vivaplus-shoes-standing.k"),
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let text = v.to_string();
    assert!(
        !text.contains("NaN") && !text.contains("null,\"element\""),
        "non-finite values in the report"
    );
    assert_eq!(
        v["parts"].as_array().map(Vec::len),
        Some(10),
        "per-part summaries"
    );
    let dt = v["solver_time_step"]["value"].as_f64();
    let elements = v["elements"].as_array().expect("per-element records");
    assert_eq!(elements.len(), 6022);
    for e in elements {
        assert_eq!(e["degenerate"], false, "{e}");
        for m in [
            "warpage_deg",
            "aspect_ratio",
            "skew_deg",
            "jacobian_ratio",
            "scaled_jacobian",
            "time_step",
        ] {
            assert!(e[m].as_f64().is_some_and(f64::is_finite), "{m} of {e}");
        }
    }
    assert!(
        dt.is_some_and(|t| t > 0.0 && t.is_finite()),
        "time step in {}",
        &text[..text.len().min(400)]
    );
}

#[test]
fn sweep_needs_a_model_with_a_binding() {
    let dir = temp_dir("sweep");
    let deck = dir.join("cube.k");
    std::fs::write(&deck, write_deck(&one_cube(), None).expect("deck")).expect("write");
    let o = repose(&[
        "sweep",
        deck.to_str().expect("utf-8"),
        "--motion",
        "knee_r.flexion",
        "--from",
        "0",
        "--to",
        "40",
        "--step",
        "10",
    ]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no binding") && err.contains("cube.binding.json"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
