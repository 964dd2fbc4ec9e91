//! The `quality` and `sweep` command functions (src/cli/quality.rs), compiled here until the CLI's
//! command enum wires them.

#[path = "../src/cli/quality.rs"]
#[allow(dead_code)]
mod quality;

use clap::Parser;
use repose::model::{Element, ElementKind, FeModel, Node, Part};

#[derive(Parser)]
struct QualityCli {
    #[command(flatten)]
    args: quality::QualityArgs,
}

#[derive(Parser)]
struct SweepCli {
    #[command(flatten)]
    args: quality::SweepArgs,
}

fn one_cube() -> FeModel {
    let corners = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        [1.0, 1.0, 1.0],
        [0.0, 1.0, 1.0],
    ];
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

#[test]
fn quality_parses_its_options_and_writes_csv() {
    let dir = std::env::temp_dir().join(format!("repose-cli-quality-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let csv = dir.join("q.csv");
    let cli = QualityCli::try_parse_from([
        "quality",
        "model.k",
        "--csv",
        csv.to_str().expect("utf-8 path"),
        "--skew-max",
        "45",
    ])
    .expect("arguments parse");
    assert_eq!(cli.args.options().thresholds.skew_deg_max, 45.0);
    quality::run_quality(&cli.args, &one_cube()).expect("quality runs");
    let text = std::fs::read_to_string(&csv).expect("csv written");
    let mut lines = text.lines();
    assert!(lines
        .next()
        .is_some_and(|h| h.starts_with("element_id,part_id,kind,")));
    assert!(lines
        .next()
        .is_some_and(|r| r.starts_with("7,1,hex8,0,1,0,1,1,1,")));
    std::fs::remove_dir_all(&dir).ok();
    assert!(QualityCli::try_parse_from(["quality", "m.k", "--json", "--csv", "x.csv"]).is_err());
}

#[test]
fn summary_names_defaults_and_extremes() {
    let model = one_cube();
    let topo = repose::model::Topology::new(&model).expect("topology");
    let report = repose::quality::evaluate(&model, &topo, &model.positions(), &Default::default())
        .expect("report");
    let text = quality::summary(&report);
    assert!(text.contains("1 elements: 1 hex8"), "{text}");
    assert!(text.contains("scaled_jacobian"), "{text}");
    assert!(
        text.contains("parts using typical material values"),
        "{text}"
    );
    assert!(text.contains("no_material_assigned"), "{text}");
}

#[test]
fn sweep_refuses_until_the_positioner_exists() {
    let cli = SweepCli::try_parse_from([
        "sweep",
        "model.k",
        "--motion",
        "knee_r.flexion",
        "--from",
        "0",
        "--to",
        "40",
        "--step",
        "10",
    ])
    .expect("arguments parse");
    let err = quality::run_sweep(&cli.args, &one_cube()).expect_err("refused");
    assert!(
        err.to_string()
            .contains("needs the positioner, not yet implemented"),
        "{err}"
    );
}
