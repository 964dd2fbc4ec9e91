//! LS-DYNA keyword reader and writers: every format variant on synthetic decks, the real VIVA+
//! files, round trips, errors that name file, line and field, and no panic on any input.

use std::collections::HashMap;

use proptest::prelude::*;
use repose::io::keyword::{
    read_deck, read_model, write_deck, write_node_include, Deck, KeywordErrorKind, ReadOptions,
};
use repose::model::{ElementKind, FeModel, PartKind};

const VIVA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/vivaplus");

fn files(list: &[(&str, &str)]) -> HashMap<String, Vec<u8>> {
    list.iter()
        .map(|(n, t)| (n.to_string(), t.as_bytes().to_vec()))
        .collect()
}

fn read_mem(
    main: &str,
    fs: &HashMap<String, Vec<u8>>,
) -> Result<Deck, repose::io::keyword::KeywordError> {
    let bytes = fs.get(main).cloned().expect("main file");
    let mut loader = |p: &str| fs.get(p).cloned();
    read_deck(main, bytes, &mut loader, &ReadOptions::default())
}

fn read_str(text: &str) -> Result<FeModel, repose::io::keyword::KeywordError> {
    read_mem("main.k", &files(&[("main.k", text)])).map(|d| d.model)
}

fn no_includes(_: &str) -> Option<Vec<u8>> {
    None
}

fn read_viva(name: &str) -> Deck {
    let path = format!("{VIVA}/{name}");
    let bytes = std::fs::read(&path).unwrap_or_else(|e| {
        panic!("{path}: {e} (the shared VIVA+ data must be beside the checkout)")
    });
    let mut loader = |p: &str| std::fs::read(p).ok();
    read_deck(&path, bytes, &mut loader, &ReadOptions::default()).expect("reads")
}

/// A deck in standard fixed columns with every modelled keyword.
const STANDARD: &str = "\
*KEYWORD
*TITLE
unit block
$ comment line
*NODE
$#   nid               x               y               z      tc      rc
       1             0.0             0.0             0.0       0       0
       2             1.0             0.0             0.0
       3             1.0             1.0             0.0
       4             0.0             1.0             0.0
       5             0.0             0.0             1.0
       6             1.0             0.0             1.0
       7             1.0             1.0             1.0
       8             0.0             1.0             1.0
       9             2.0             0.0             0.0
      10             2.0             0.0             1.0
*ELEMENT_SOLID
     101       1       1       2       3       4       5       6       7       8
     102       1       2       9       3       3       6      10       7       7
     103       1       1       2       4       5       5       5       5       5
*ELEMENT_SHELL
     201       2       1       2       3       4
     202       2       2       9       3       3
*ELEMENT_BEAM
     301       3       1       9       5
*PART
Cortical bone of the femur
         1         1         1         0         0         0         0         0
*PART
skin
         2         2         2
*PART
ligament ACL
         3         3         1
*SECTION_SOLID
         1         1
*SECTION_SHELL_TITLE
skin shell
         2         2    0.8333         2         0         0         0
       1.5       1.5       1.5       1.5
*SECTION_BEAM
         3         1       1.0         2         1
       1.0       1.0
*MAT_ELASTIC_TITLE
steel-ish
$      MID        RO         E        PR
         1    7.8E-6     210.0       0.3
*MAT_VISCOELASTIC
         2     1.1-6      2.25    0.0004    0.0002      0.02
*SET_NODE_LIST_TITLE
corner nodes
        10       0.0       0.0       0.0       0.0
         1         2         3         4         5         6         7         8
         9        10
*SET_PART_LIST
        20       1.0
         1         2
*CONSTRAINED_JOINT_SPHERICAL_ID
         1
         1         5
*END
this text after *END is ignored
";

#[test]
fn standard_columns_every_keyword() {
    let m = read_str(STANDARD).expect("reads");
    assert_eq!(m.title.as_deref(), Some("unit block"));
    assert_eq!(m.nodes.len(), 10);
    assert_eq!(m.nodes[1].pos, [1.0, 0.0, 0.0]);
    assert_eq!(m.count(ElementKind::Hex8), 1);
    assert_eq!(m.count(ElementKind::Penta6), 1);
    assert_eq!(m.count(ElementKind::Tet4), 1);
    assert_eq!(m.count(ElementKind::Quad4), 1);
    assert_eq!(m.count(ElementKind::Tri3), 1);
    assert_eq!(m.count(ElementKind::Beam2), 1);
    let wedge = m.elements.iter().find(|e| e.id == 102).expect("wedge");
    // Card 2 9 3 3 6 10 7 7: the collapsed face is on n3=n4 / n7=n8; classified as a wedge whose
    // six nodes are the distinct ones, and positively oriented like the card.
    let mut six = wedge.node_ids().to_vec();
    six.sort();
    assert_eq!(six, vec![2, 3, 6, 7, 9, 10]);
    let pos: HashMap<u64, [f64; 3]> = m.nodes.iter().map(|n| (n.id, n.pos)).collect();
    let pts: Vec<[f64; 3]> = wedge.node_ids().iter().map(|n| pos[n]).collect();
    let v = repose::model::measure(ElementKind::Penta6, &pts);
    assert!((v - 0.5).abs() < 1e-12, "wedge volume {v}");
    let tet = m.elements.iter().find(|e| e.id == 103).expect("tet");
    assert_eq!(tet.node_ids(), &[1, 2, 4, 5]);
    let tri = m.elements.iter().find(|e| e.id == 202).expect("tri");
    assert_eq!(tri.node_ids(), &[2, 9, 3]);
    let beam = m.elements.iter().find(|e| e.id == 301).expect("beam");
    assert_eq!(beam.nodes[..3], [1, 9, 5]);

    assert_eq!(m.parts.len(), 3);
    assert_eq!(m.parts[0].kind, PartKind::Bone);
    assert_eq!(m.parts[1].kind, PartKind::Skin);
    assert_eq!(m.parts[2].kind, PartKind::Ligament);
    assert_eq!((m.parts[0].section, m.parts[0].material), (1, 1));
    assert_eq!(m.sections.len(), 3);
    let shell = m.section(2).expect("shell section");
    assert_eq!(shell.title.as_deref(), Some("skin shell"));
    assert_eq!(shell.thickness, Some(1.5));
    assert_eq!(shell.elform, Some(2));
    let steel = m.material(1).expect("mat 1");
    assert_eq!(
        (steel.density, steel.youngs_modulus, steel.poisson_ratio),
        (Some(7.8e-6), Some(210.0), Some(0.3))
    );
    assert_eq!(steel.title.as_deref(), Some("steel-ish"));
    assert!(steel
        .text
        .starts_with("*MAT_ELASTIC_TITLE\nsteel-ish\n$      MID"));
    // Viscoelastic: E and nu from the bulk and short-time shear moduli; `1.1-6` is 1.1e-6.
    let visco = m.material(2).expect("mat 2");
    assert_eq!(visco.density, Some(1.1e-6));
    let (k, g) = (2.25, 0.0004);
    assert!((visco.youngs_modulus.expect("E") - 9.0 * k * g / (3.0 * k + g)).abs() < 1e-15);
    assert_eq!(m.node_sets.len(), 1);
    assert_eq!(m.node_sets[0].nodes, (1..=10).collect::<Vec<u64>>());
    assert_eq!(m.node_sets[0].title.as_deref(), Some("corner nodes"));
    assert_eq!(m.part_sets[0].parts, vec![1, 2]);
    assert_eq!(m.part_sets[0].attributes, [1.0, 0.0, 0.0, 0.0]);
    assert_eq!(m.verbatim.len(), 1);
    assert_eq!(m.verbatim[0].keyword, "*CONSTRAINED_JOINT_SPHERICAL_ID");
    assert!(m.validate().is_clean(), "{:?}", m.validate());
}

#[test]
fn free_format_gives_the_same_model() {
    let free = "*KEYWORD\n*NODE\n1,0,0,0\n2,1.,0,0\n3,1,1,0\n4, 0.0, 1.0, 0.0\n*ELEMENT_SHELL\n1,7,1,2,3,4\n*PART\nshell\n7,1,1\n*END\n";
    let fixed = "*KEYWORD\n*NODE\n       1             0.0             0.0             0.0\n       2             1.0             0.0             0.0\n       3             1.0             1.0             0.0\n       4             0.0             1.0             0.0\n*ELEMENT_SHELL\n       1       7       1       2       3       4\n*PART\nshell\n         7         1         1\n*END\n";
    assert_eq!(
        read_str(free).expect("free").nodes,
        read_str(fixed).expect("fixed").nodes
    );
    assert_eq!(
        read_str(free).expect("free").elements,
        read_str(fixed).expect("fixed").elements
    );
    assert_eq!(
        read_str(free).expect("free").parts,
        read_str(fixed).expect("fixed").parts
    );
}

fn long_line(fields: &[&str]) -> String {
    fields.iter().map(|f| format!("{f:>20}")).collect()
}

#[test]
fn long_format_by_keyword_option_and_by_plus_suffix() {
    let nodes = [
        long_line(&["1234567890", "1.25", "-2.5", "3.125"]),
        long_line(&["1234567891", "0.0", "0.0", "0.0"]),
        long_line(&["1234567892", "1.0", "0.0", "0.0"]),
    ];
    let beam = long_line(&["9876543210", "1", "1234567890", "1234567891"]);
    let part = long_line(&["1", "0", "0"]);
    let deck = format!(
        "*KEYWORD LONG=Y\n*NODE\n{}\n{}\n{}\n*ELEMENT_BEAM\n{beam}\n*PART\nbeam\n{part}\n*END\n",
        nodes[0], nodes[1], nodes[2]
    );
    let m = read_str(&deck).expect("long=y");
    assert_eq!(m.nodes[0].id, 1_234_567_890);
    assert_eq!(m.nodes[0].pos, [1.25, -2.5, 3.125]);
    assert_eq!(m.elements[0].id, 9_876_543_210);
    assert_eq!(m.elements[0].nodes[..2], [1_234_567_890, 1_234_567_891]);
    // The same cards in a standard deck, marked long per keyword with `+`.
    let plus = format!(
        "*KEYWORD\n*NODE +\n{}\n{}\n{}\n*ELEMENT_BEAM +\n{beam}\n*PART +\nbeam\n{part}\n*END\n",
        nodes[0], nodes[1], nodes[2]
    );
    assert_eq!(read_str(&plus).expect("plus"), m);
}

#[test]
fn i10_format_and_two_card_solids() {
    let i10 =
        "*KEYWORD\n*NODE %\n         1             0.0             0.0             0.0\n*END\n";
    assert_eq!(read_str(i10).expect("i10").nodes[0].id, 1);
    // EID PID on one card, the nodes on the next.
    let mut deck = String::from("*KEYWORD\n*NODE\n");
    for (i, p) in [
        [0, 0, 0],
        [1, 0, 0],
        [1, 1, 0],
        [0, 1, 0],
        [0, 0, 1],
        [1, 0, 1],
        [1, 1, 1],
        [0, 1, 1],
    ]
    .iter()
    .enumerate()
    {
        deck.push_str(&format!(
            "{:>8}{:>16}{:>16}{:>16}\n",
            i + 1,
            p[0],
            p[1],
            p[2]
        ));
    }
    deck.push_str("*ELEMENT_SOLID\n      11       1\n       1       2       3       4       5       6       7       8       0       0\n*END\n");
    let m = read_str(&deck).expect("two cards");
    assert_eq!(m.elements[0].id, 11);
    assert_eq!(m.elements[0].kind, ElementKind::Hex8);
    assert_eq!(m.elements[0].nodes, [1, 2, 3, 4, 5, 6, 7, 8]);
}

#[test]
fn includes_paths_nesting_and_order() {
    let fs = files(&[
        ("model/main.k", "*KEYWORD\n*INCLUDE_PATH\nlib\n*INCLUDE\nnodes.k\n*INCLUDE\nsub/elements.k\n*END\n"),
        ("model/lib/nodes.k", "*KEYWORD\n*NODE\n       1             0.0             0.0             0.0\n*INCLUDE\nmore_nodes.k\n*END\n"),
        ("model/lib/more_nodes.k", "*NODE\n       2             1.0             0.0             0.0\n"),
        ("model/sub/elements.k", "*ELEMENT_BEAM\n       1       1       1       2\n*PART\nb\n         1\n"),
    ]);
    let deck = read_mem("model/main.k", &fs).expect("reads");
    assert_eq!(
        deck.model.nodes.iter().map(|n| n.id).collect::<Vec<_>>(),
        vec![1, 2]
    );
    assert_eq!(deck.model.elements.len(), 1);
    let names: Vec<&str> = deck.files.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(
        names,
        vec!["main.k", "nodes.k", "more_nodes.k", "sub/elements.k"]
    );
    assert_eq!(deck.files[1].path, "model/lib/nodes.k");
    assert!(deck.model.validate().is_clean());
}

#[test]
fn missing_include_and_cycles_are_errors_naming_file_and_line() {
    let fs = files(&[("main.k", "*KEYWORD\n$ c\n*INCLUDE\nnope.k\n*END\n")]);
    let e = read_mem("main.k", &fs).expect_err("missing include");
    assert_eq!((e.file.as_str(), e.line), ("main.k", 4));
    assert!(
        matches!(e.kind, KeywordErrorKind::IncludeNotFound { ref name, .. } if name == "nope.k")
    );
    assert!(e.to_string().contains("nope.k"), "{e}");
    let fs = files(&[("a.k", "*INCLUDE\nb.k\n"), ("b.k", "*INCLUDE\na.k\n")]);
    let e = read_mem("a.k", &fs).expect_err("cycle");
    assert!(
        matches!(e.kind, KeywordErrorKind::IncludeCycle { .. }),
        "{e}"
    );
    // Without following includes the include cards are kept and nothing is loaded.
    let bytes = b"*KEYWORD\n*INCLUDE\nnope.k\n*END\n".to_vec();
    let d = read_deck(
        "main.k",
        bytes,
        &mut no_includes,
        &ReadOptions {
            follow_includes: false,
        },
    )
    .expect("reads");
    assert_eq!(d.model.verbatim[0].keyword, "*INCLUDE");
}

#[test]
fn parameters_and_expressions_resolve() {
    let deck = "*KEYWORD\n*PARAMETER\nR SEX             1.\n*PARAMETER_EXPRESSION\nR TX_DENS 1.0e-6+SEX*0.1e-6\n*MAT_ELASTIC\n         1&TX_DENS       1.0       0.3\n*MAT_ELASTIC\n         2&UNKNOWN       1.0       0.3\n*END\n";
    let d = read_mem("main.k", &files(&[("main.k", deck)])).expect("reads");
    assert!(
        (d.model
            .material(1)
            .and_then(|m| m.density)
            .expect("density")
            - 1.1e-6)
            .abs()
            < 1e-20
    );
    assert_eq!(d.model.material(2).and_then(|m| m.density), None);
    assert!(
        d.warnings
            .iter()
            .any(|w| w.message.contains("&UNKNOWN") && w.line == 9),
        "{:?}",
        d.warnings
    );
    // A parameter in a required field that is not defined is an error.
    let e = read_str("*NODE\n&NID                 0.0\n").expect_err("unknown param");
    assert!(
        matches!(e.kind, KeywordErrorKind::UnknownParameter { .. }),
        "{e}"
    );
}

#[test]
fn bad_fields_name_file_line_field_and_columns() {
    let e = read_str("*KEYWORD\n*NODE\n       1             0.0            1.x0             0.0\n")
        .expect_err("bad y");
    assert_eq!(e.line, 3);
    let msg = e.to_string();
    assert!(
        msg.starts_with("main.k:3: *NODE Y (field 3, columns 25-40): '1.x0' is not a number"),
        "{msg}"
    );
    let e = read_str("*ELEMENT_SHELL\n       1       1       1       2       3\n       2       1       1       2     abc       4\n").expect_err("bad n3");
    assert_eq!(e.line, 3);
    assert!(e.to_string().contains("N3"), "{e}");
    let e = read_str("*ELEMENT_SOLID\n       1       1       1       2       3\n")
        .expect_err("short solid");
    assert!(e.to_string().contains("N4"), "{e}");
    let e = read_str("*ELEMENT_SHELL\n       1       1       1       2       3       4       5       6       7       8\n").expect_err("8-node shell");
    assert!(
        matches!(e.kind, KeywordErrorKind::Unsupported { .. }),
        "{e}"
    );
    let e = read_str("*PART\nonly a title\n").expect_err("part without card");
    assert!(matches!(e.kind, KeywordErrorKind::Truncated { .. }), "{e}");
    let e = read_str("*NODE\n      -5             0.0\n").expect_err("negative id");
    assert!(e.to_string().contains("NID"), "{e}");
}

#[test]
fn validation_collects_every_finding() {
    let deck = "*NODE\n       1             0.0             0.0             0.0\n       1             1.0             0.0             0.0\n       2             1.0             0.0             0.0\n       3             0.5             0.0             0.0\n*ELEMENT_SHELL\n       1       9       1       2       3       7\n       1       9       1       2       3       3\n*PART\np\n         5         4         4\n*SET_NODE_LIST\n         1\n        99\n";
    let m = read_str(deck).expect("reads");
    let r = m.validate();
    use repose::model::FindingKind as K;
    assert_eq!(r.count(K::DuplicateNodeId), 1);
    assert_eq!(r.count(K::DuplicateElementId), 1);
    assert_eq!(r.count(K::DanglingNode), 1);
    assert_eq!(r.count(K::DanglingPart), 2);
    assert_eq!(r.count(K::DanglingMaterial), 1);
    assert_eq!(r.count(K::DanglingSection), 1);
    assert_eq!(r.count(K::DanglingSetMember), 1);
    assert_eq!(r.count(K::ZeroVolume), 1, "{r:?}");
    let nan = read_str("*NODE\n1,nan,0,0\n").expect_err("nan is not a number");
    assert!(nan.to_string().contains("'nan'"));
}

#[test]
fn node_include_reads_back_within_a_micrometre_fraction() {
    let mut m = read_str(STANDARD).expect("reads");
    let odd = [
        123.456789012345,
        -1999.999999999,
        1.0e-7,
        0.1 + 0.2,
        -0.0,
        98765.4321,
    ];
    for (i, n) in m.nodes.iter_mut().enumerate() {
        n.pos = [
            odd[i % odd.len()],
            odd[(i + 1) % odd.len()] * 0.5,
            odd[(i + 2) % odd.len()] / 3.0,
        ];
    }
    let bytes = write_node_include(&m, None).expect("writes");
    let text = String::from_utf8(bytes.clone()).expect("ascii");
    for line in text.lines().filter(|l| !l.starts_with(['*', '$'])) {
        assert_eq!(line.len(), 8 + 3 * 16, "standard columns: {line:?}");
    }
    let back = read_model("n.k", bytes, &mut no_includes).expect("reads back");
    assert_eq!(back.nodes.len(), m.nodes.len());
    for (a, b) in m.nodes.iter().zip(&back.nodes) {
        assert_eq!(a.id, b.id);
        for k in 0..3 {
            assert!(
                (a.pos[k] - b.pos[k]).abs() < 1e-6,
                "{:?} vs {:?}",
                a.pos,
                b.pos
            );
        }
    }
}

#[test]
fn whole_model_deck_round_trips() {
    let m = read_str(STANDARD).expect("reads");
    let bytes = write_deck(&m, None).expect("writes");
    let back = read_model("deck.k", bytes.clone(), &mut no_includes).expect("reads back");
    assert_eq!(back, m);
    assert_eq!(
        write_deck(&back, None).expect("writes"),
        bytes,
        "deterministic and a fixed point"
    );
}

#[test]
fn deck_rewrite_changes_only_moved_node_cards() {
    let fs = files(&[
        ("main.k", "*KEYWORD\r\n*INCLUDE\r\nnodes.k\r\n*END\r\n"),
        ("nodes.k", "*NODE\r\n       1             0.0             0.0             0.0       7       3\r\n       2             1.0             0.0             0.0\r\n3,2.0,0.0,0.0\r\n*END\r\n"),
    ]);
    let deck = read_mem("main.k", &fs).expect("reads");
    let same = deck
        .write_with_positions(&deck.model.positions())
        .expect("writes");
    assert_eq!(same.len(), 2);
    for (name, bytes) in &same {
        assert_eq!(bytes, &fs[name], "{name} byte-identical");
    }
    let mut p = deck.model.positions();
    p[0] = [0.5, -0.25, 1.0 / 3.0];
    p[2] = [9.0, 8.0, 7.0];
    let moved = deck.write_with_positions(&p).expect("writes");
    assert_eq!(moved[0].1, fs["main.k"]);
    let old = String::from_utf8(fs["nodes.k"].clone()).expect("ascii");
    let new = String::from_utf8(moved[1].1.clone()).expect("ascii");
    let (ol, nl): (Vec<&str>, Vec<&str>) = (old.split('\n').collect(), new.split('\n').collect());
    assert_eq!(ol.len(), nl.len());
    let changed: Vec<usize> = (0..ol.len()).filter(|&i| ol[i] != nl[i]).collect();
    assert_eq!(changed, vec![1, 3]);
    assert!(
        nl[1].starts_with("       1") && nl[1].ends_with("       7       3\r"),
        "{:?}",
        nl[1]
    );
    assert!(
        nl[3].starts_with("3,") && nl[3].ends_with('\r'),
        "{:?}",
        nl[3]
    );
    let fs2: HashMap<String, Vec<u8>> = moved.into_iter().collect();
    let back = read_mem("main.k", &fs2).expect("reads back");
    for (a, b) in back.model.positions().iter().zip(&p) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-9);
        }
    }
    assert!(deck.write_with_positions(&p[..1]).is_err());
}

#[test]
fn viva_shoes_deck_counts() {
    let deck = read_viva("vivaplus-shoes-standing.k");
    let m = &deck.model;
    assert_eq!(deck.files.len(), 3);
    assert_eq!(m.nodes.len(), 5298);
    let shells = m.count(ElementKind::Quad4) + m.count(ElementKind::Tri3);
    assert_eq!(shells, 3982);
    assert_eq!(m.count(ElementKind::Hex8), 1884);
    assert_eq!(m.count(ElementKind::Penta6), 156);
    assert_eq!(m.count(ElementKind::Tet4), 0);
    assert_eq!(m.parts.len(), 10);
    assert_eq!(m.materials.len(), 5);
    assert_eq!(m.sections.len(), 10);
    assert_eq!(m.part_sets.len(), 3);
    assert_eq!(
        m.material(1)
            .map(|x| (x.density, x.youngs_modulus, x.poisson_ratio)),
        Some((Some(2.3e-6), Some(0.00249), Some(0.35)))
    );
    assert_eq!(m.section(1).and_then(|s| s.thickness), Some(1.0));
    assert_eq!(
        m.part(2).map(|p| (p.title.as_str(), p.section, p.material)),
        Some(("Sole_mid_left", 2, 2))
    );
    assert!(
        m.validate().is_clean(),
        "{:?}",
        m.validate().findings.first()
    );
    // Every wedge is positively oriented after classification.
    let pos: HashMap<u64, [f64; 3]> = m.nodes.iter().map(|n| (n.id, n.pos)).collect();
    for e in m.elements.iter().filter(|e| e.kind.is_solid()) {
        let pts: Vec<[f64; 3]> = e.node_ids().iter().map(|n| pos[n]).collect();
        assert!(
            repose::model::measure(e.kind, &pts) > 0.0,
            "element {} inverted",
            e.id
        );
    }
    // Unchanged positions: every file byte-identical.
    for (f, (name, bytes)) in deck
        .files
        .iter()
        .zip(deck.write_with_positions(&m.positions()).expect("writes"))
    {
        assert_eq!(f.name, name);
        assert!(bytes == f.bytes, "{name} differs");
    }
}

#[test]
fn viva_materials_joints_and_main_files_parse_without_loss() {
    for name in [
        "vivaplus-materials.k",
        "vivaplus-joints.k",
        "vivaplus-50F-standing_reference_points.k",
    ] {
        let deck = read_viva(name);
        let m = &deck.model;
        // Every keyword block of the file is either modelled or kept verbatim.
        let text = String::from_utf8_lossy(&deck.files[0].bytes).to_string();
        let keywords = text
            .lines()
            .filter(|l| l.starts_with('*') && !l.starts_with("*KEYWORD") && !l.starts_with("*END"))
            .count();
        let nodes_blocks = text
            .lines()
            .filter(|l| l.trim_end().eq_ignore_ascii_case("*NODE"))
            .count();
        assert_eq!(
            m.materials.len() + m.verbatim.len() + nodes_blocks,
            keywords,
            "{name}"
        );
        let again = read_model(
            "again.k",
            write_deck(m, None).expect("writes"),
            &mut no_includes,
        )
        .expect("reads back");
        assert_eq!(&again, m, "{name}: model -> deck -> model");
    }
    let mats = read_viva("vivaplus-materials.k").model;
    assert_eq!(mats.materials.len(), 339);
    let rigid = mats
        .materials
        .iter()
        .find(|m| m.id == 100002)
        .expect("rigid mandible");
    assert_eq!(
        (rigid.density, rigid.youngs_modulus, rigid.poisson_ratio),
        (Some(2.0e-6), Some(17.1), Some(0.3))
    );
    assert_eq!(rigid.title.as_deref(), Some("HE_C_Mandiblel rigid"));
    let null = mats
        .materials
        .iter()
        .find(|m| m.id == 203003)
        .expect("null");
    assert_eq!(
        (null.youngs_modulus, null.poisson_ratio),
        (Some(1.71), Some(0.3))
    );
    let joints = read_viva("vivaplus-joints.k").model;
    assert_eq!(
        joints
            .verbatim
            .iter()
            .filter(|b| b.keyword == "*CONSTRAINED_JOINT_SPHERICAL_ID")
            .count(),
        8
    );
    assert_eq!(
        read_viva("vivaplus-50F-standing_reference_points.k")
            .model
            .nodes
            .len(),
        246
    );

    // The main file names includes that are not shipped here: following them fails clearly,
    // and reading the file alone keeps every card.
    let path = format!("{VIVA}/vivaplus-50F-standing.key");
    let bytes = std::fs::read(&path).expect("main file");
    let mut loader = |p: &str| std::fs::read(p).ok();
    let e = read_deck(&path, bytes.clone(), &mut loader, &ReadOptions::default())
        .expect_err("includes missing");
    assert!(matches!(e.kind, KeywordErrorKind::IncludeNotFound { .. }));
    let d = read_deck(
        &path,
        bytes,
        &mut no_includes,
        &ReadOptions {
            follow_includes: false,
        },
    )
    .expect("reads alone");
    assert_eq!(d.model.title.as_deref(), Some("VIVA+ 50F v0.2.5"));
    assert_eq!(
        d.model
            .verbatim
            .iter()
            .filter(|b| b.keyword == "*INCLUDE")
            .count(),
        20
    );
    assert!(d.warnings.is_empty(), "{:?}", d.warnings);
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..600)) {
        let _ = read_deck("x.k", bytes, &mut no_includes, &ReadOptions::default());
    }

    #[test]
    fn mutated_decks_never_panic(cut in 0usize..STANDARD.len(), flips in proptest::collection::vec((0usize..STANDARD.len(), any::<u8>()), 0..8)) {
        let mut bytes = STANDARD.as_bytes()[..cut].to_vec();
        for (at, b) in flips {
            if at < bytes.len() {
                bytes[at] = b;
            }
        }
        if let Ok(d) = read_deck("x.k", bytes, &mut no_includes, &ReadOptions::default()) {
            let _ = d.model.validate();
            let _ = write_deck(&d.model, None);
            let _ = d.write_with_positions(&d.model.positions());
        }
    }
}

#[test]
fn every_prefix_of_the_shoe_mesh_reads_or_fails_cleanly() {
    let bytes = std::fs::read(format!("{VIVA}/vivaplus-80-Shoes.k")).expect("shoe file");
    let mut step = 0;
    for cut in (0..bytes.len()).step_by(bytes.len() / 97) {
        let _ = read_deck(
            "s.k",
            bytes[..cut].to_vec(),
            &mut no_includes,
            &ReadOptions::default(),
        );
        step += 1;
    }
    assert!(step > 90);
}

#[test]
fn joint_node_pairs_of_the_viva_joint_cards() {
    let m = read_viva("vivaplus-joints.k").model;
    let pairs = repose::io::keyword::joint_node_pairs(&m);
    assert_eq!(pairs.len(), 8, "{pairs:?}");
    assert_eq!(pairs[0].joint_id, Some(1010473));
    assert_eq!(pairs[0].nodes, (1000003, 1000002));
    assert_eq!(pairs[2].nodes, (3152212, 9000010));
    assert!(pairs
        .iter()
        .all(|p| p.keyword == "*CONSTRAINED_JOINT_SPHERICAL_ID"));
}
