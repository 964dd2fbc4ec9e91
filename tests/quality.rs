//! Mesh quality and time step against hand-computed answers, VTK's values and invariances.

mod common;

use proptest::prelude::*;
use repose::model::{Element, ElementKind, FeModel, Material, Node, Part, PartKind, Topology};
use repose::quality::{
    element_quality, evaluate, DefaultReason, ElementQuality, MaterialSource, Metric,
    QualityOptions,
};

type V3 = [f64; 3];

const CUBE: [V3; 8] = common::UNIT_HEX;
const SQUARE: [V3; 4] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
];

fn s3() -> f64 {
    3f64.sqrt()
}

/// The right unit wedge (equilateral triangles, unit height) in LS-DYNA penta order.
fn unit_penta() -> [V3; 6] {
    let apex = [0.5, s3() / 2.0, 0.0];
    [
        [1.0, 0.0, 0.0],
        [0.0, 0.0, 0.0],
        [0.0, 0.0, 1.0],
        [1.0, 0.0, 1.0],
        apex,
        [apex[0], apex[1], 1.0],
    ]
}

fn regular_tet() -> [V3; 4] {
    [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.5, s3() / 2.0, 0.0],
        [0.5, s3() / 6.0, (2.0f64 / 3.0).sqrt()],
    ]
}

fn equilateral() -> [V3; 3] {
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, s3() / 2.0, 0.0]]
}

fn q(kind: ElementKind, p: &[V3]) -> ElementQuality {
    element_quality(kind, p).expect("right corner count")
}

#[track_caller]
fn close(a: f64, b: f64, tol: f64) {
    assert!((a - b).abs() <= tol, "{a} != {b} (tol {tol})");
}

/// The metrics that do not depend on size, each with its tolerance under rigid motion and scale.
fn dimensionless() -> Vec<(Metric, f64)> {
    vec![
        (Metric::WarpageDeg, 1e-4),
        (Metric::AspectRatio, 1e-9),
        (Metric::SkewDeg, 1e-6),
        (Metric::JacobianRatio, 1e-9),
        (Metric::ScaledJacobian, 1e-9),
        (Metric::VerdictAspectRatio, 1e-9),
        (Metric::VerdictSkew, 1e-9),
        (Metric::VerdictWarpage, 1e-9),
        (Metric::VerdictFaceWarpage, 1e-9),
        (Metric::VerdictFaceSkew, 1e-9),
    ]
}

#[test]
fn unit_cube_is_ideal() {
    let m = q(ElementKind::Hex8, &CUBE);
    assert_eq!(
        (m.warpage_deg, m.aspect_ratio, m.skew_deg, m.jacobian_ratio),
        (0.0, 1.0, 0.0, 1.0)
    );
    assert_eq!(
        (m.scaled_jacobian, m.jacobian, m.verdict_skew),
        (1.0, 1.0, 0.0)
    );
    assert_eq!((m.verdict_face_warpage, m.verdict_face_skew), (1.0, 0.0));
    close(m.measure, 1.0, 1e-15);
    close(m.characteristic_length, 1.0, 1e-15);
    assert!(!m.degenerate && !m.is_inverted());
    assert!(m.verdict_aspect_ratio.is_nan() && m.verdict_warpage.is_nan());
}

#[test]
fn unit_square_is_ideal() {
    let m = q(ElementKind::Quad4, &SQUARE);
    assert_eq!(
        (m.warpage_deg, m.aspect_ratio, m.skew_deg, m.jacobian_ratio),
        (0.0, 1.0, 0.0, 1.0)
    );
    assert_eq!(
        (m.scaled_jacobian, m.jacobian, m.verdict_aspect_ratio),
        (1.0, 1.0, 1.0)
    );
    assert_eq!((m.verdict_skew, m.verdict_warpage), (0.0, 1.0));
    assert_eq!((m.measure, m.characteristic_length), (1.0, 1.0));
    assert!(m.verdict_face_warpage.is_nan());
}

#[test]
fn every_kind_has_its_ideal_values() {
    let t = q(ElementKind::Tri3, &equilateral());
    close(t.scaled_jacobian, 1.0, 1e-12);
    close(t.verdict_aspect_ratio, 1.0, 1e-12);
    close(t.aspect_ratio, 1.0, 1e-12);
    close(t.skew_deg, 0.0, 1e-6);
    assert_eq!((t.warpage_deg, t.jacobian_ratio), (0.0, 1.0));
    assert!(t.jacobian.is_nan());
    // ISDO = 0, triangle: 2 A / L_max = sqrt(3) / 2.
    close(t.characteristic_length, s3() / 2.0, 1e-12);

    let tet = q(ElementKind::Tet4, &regular_tet());
    close(tet.scaled_jacobian, 1.0, 1e-12);
    close(tet.verdict_aspect_ratio, 1.0, 1e-12);
    close(tet.aspect_ratio, 1.0, 1e-12);
    close(tet.skew_deg, 0.0, 1e-6);
    close(tet.jacobian, 2f64.sqrt() / 2.0, 1e-12); // 6 V, V = a^3 / (6 sqrt 2)
    assert_eq!(tet.jacobian_ratio, 1.0);
    // Smallest altitude of a regular tet: a sqrt(2/3).
    close(tet.characteristic_length, (2.0f64 / 3.0).sqrt(), 1e-12);

    let w = q(ElementKind::Penta6, &unit_penta());
    close(w.scaled_jacobian, 1.0, 1e-12);
    close(w.jacobian, s3() / 2.0, 1e-12);
    close(w.jacobian_ratio, 1.0, 1e-12);
    close(w.aspect_ratio, 1.0, 1e-12);
    close(w.skew_deg, 0.0, 1e-6);
    close(w.warpage_deg, 0.0, 1e-6);
    close(w.verdict_face_warpage, 1.0, 1e-12);
    close(w.verdict_face_skew, 0.0, 1e-12);
    close(w.measure, s3() / 4.0, 1e-12);
    close(w.characteristic_length, s3() / 4.0, 1e-12); // V / A_max, A_max = 1

    let b = q(ElementKind::Beam2, &[[0.0, 0.0, 0.0], [3.0, 4.0, 0.0]]);
    assert_eq!((b.measure, b.characteristic_length), (5.0, 5.0));
    assert!(b.scaled_jacobian.is_nan() && !b.degenerate);
}

#[test]
fn sheared_quad_has_its_angle() {
    // A rhombus with 60 degree corners.
    let (c, s) = (0.5, s3() / 2.0);
    let p = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0 + c, s, 0.0],
        [c, s, 0.0],
    ];
    let m = q(ElementKind::Quad4, &p);
    close(m.scaled_jacobian, s, 1e-12);
    close(m.jacobian, s, 1e-12);
    close(m.verdict_skew, 0.5, 1e-12);
    close(m.skew_deg, 30.0, 1e-9);
    close(m.jacobian_ratio, 1.0, 1e-12);
    close(m.verdict_aspect_ratio, 1.0 / s, 1e-12);
    close(m.aspect_ratio, 1.0, 1e-12);
    close(m.warpage_deg, 0.0, 1e-9);
}

#[test]
fn sheared_hex_has_its_angle() {
    // Shear the unit cube by 30 degrees in x along z.
    let t = (30f64).to_radians().tan();
    let p = CUBE.map(|[x, y, z]| [x + t * z, y, z]);
    let m = q(ElementKind::Hex8, &p);
    let cos60 = 30f64.to_radians().cos(); // sin of the 60 degree corner angle
    close(m.scaled_jacobian, cos60, 1e-12);
    close(m.jacobian, 1.0, 1e-12);
    close(m.verdict_skew, 0.5, 1e-12); // |cos 60| between the x and z axes
    close(m.skew_deg, 30.0, 1e-9); // the sheared side faces
    close(m.jacobian_ratio, 1.0, 1e-12);
    close(m.measure, 1.0, 1e-12);
}

#[test]
fn tapered_quad() {
    let p = [
        [0.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [1.5, 1.0, 0.0],
        [0.5, 1.0, 0.0],
    ];
    let m = q(ElementKind::Quad4, &p);
    // Corner areas 2, 2, 1, 1.
    close(m.jacobian_ratio, 0.5, 1e-12);
    close(m.jacobian, 1.0, 1e-12);
    close(m.skew_deg, 0.0, 1e-9);
    close(m.aspect_ratio, 2.0, 1e-12);
    close(m.measure, 1.5, 1e-12);
    close(m.characteristic_length, 0.75, 1e-12); // A / L_max
}

#[test]
fn warped_quad() {
    let h: f64 = 1.0;
    let p = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, h],
        [0.0, 1.0, 0.0],
    ];
    let m = q(ElementKind::Quad4, &p);
    // Split along 0-2: normals (0,-h,1) and (-h,0,1): cos = 1 / (1 + h^2) = 1/2.
    close(m.warpage_deg, 60.0, 1e-9);
    // Unit corner normals (0,0,1), (0,-1,1)/sqrt2, (-1,-1,1)/sqrt3, (-1,0,1)/sqrt2: min(1/sqrt3, 1/2)^3.
    close(m.verdict_warpage, 0.125, 1e-12);
    // A hex whose top face is this quad reports it as its worst face.
    let mut hex = CUBE;
    hex[6][2] += 1.0;
    let mh = q(ElementKind::Hex8, &hex);
    close(mh.warpage_deg, 60.0, 1e-9);
    close(mh.verdict_face_warpage, 0.125, 1e-12);
}

#[test]
fn degenerate_elements_are_flagged() {
    let mut collapsed = CUBE;
    collapsed[1] = collapsed[0];
    assert!(q(ElementKind::Hex8, &collapsed).degenerate);
    let flat = CUBE.map(|[x, y, _]| [x, y, 0.0]);
    assert!(q(ElementKind::Hex8, &flat).degenerate);
    let line = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
    assert!(q(ElementKind::Tri3, &line).degenerate);
    let nan = [[f64::NAN, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let m = q(ElementKind::Tri3, &nan);
    assert!(m.degenerate && m.scaled_jacobian.is_nan() && !m.is_inverted());
    assert!(q(ElementKind::Beam2, &[[1.0; 3], [1.0; 3]]).degenerate);
    assert!(element_quality(ElementKind::Hex8, &CUBE[..7]).is_err());
}

#[test]
fn inverted_elements_are_flagged() {
    let mut upside_down = CUBE;
    upside_down.swap(0, 4);
    upside_down.swap(1, 5);
    upside_down.swap(2, 6);
    upside_down.swap(3, 7);
    let m = q(ElementKind::Hex8, &upside_down);
    assert!(m.is_inverted() && !m.degenerate);
    assert_eq!(
        (m.jacobian_ratio, m.scaled_jacobian, m.jacobian),
        (-1.0, -1.0, -1.0)
    );
    close(m.measure, -1.0, 1e-12);
    close(m.characteristic_length, 1.0, 1e-12);

    // One corner pushed through the opposite face: inverted at that corner only.
    let mut dented = CUBE;
    dented[6] = [0.6, 0.6, 0.6];
    let m = q(ElementKind::Hex8, &dented);
    // Corner determinants 1, 1, 0.6, 1, 1, 0.6, -0.2, 0.6.
    assert!(m.is_inverted() && m.measure > 0.0);
    close(m.jacobian_ratio, -0.2, 1e-12);

    let mut tet = regular_tet();
    tet.swap(0, 1);
    let m = q(ElementKind::Tet4, &tet);
    assert!(m.is_inverted() && m.jacobian_ratio == -1.0 && m.scaled_jacobian < 0.0);
    // An arrowhead: the corner at node 3 is reflex.
    let arrow = [
        [0.0, 0.0, 0.0],
        [2.0, 0.0, 0.0],
        [0.5, 0.5, 0.0],
        [0.0, 2.0, 0.0],
    ];
    assert!(q(ElementKind::Quad4, &arrow).is_inverted());
    // A symmetric bowtie has no normal at its centre: degenerate.
    let mut bowtie = SQUARE;
    bowtie.swap(2, 3);
    assert!(q(ElementKind::Quad4, &bowtie).degenerate);
}

/// Every VTK value in the golden file (written by `scripts/verdict_oracle.py`) within 1e-9 relative
/// (1e-12 absolute near zero).
#[test]
fn matches_vtk_golden() {
    #[derive(serde::Deserialize)]
    struct Golden {
        elements: Vec<GoldenElement>,
    }
    #[derive(serde::Deserialize)]
    struct GoldenElement {
        kind: ElementKind,
        corners: Vec<V3>,
        vtk: std::collections::BTreeMap<String, f64>,
    }
    let text = include_str!("data/verdict_golden.json");
    let golden: Golden = serde_json::from_str(text).expect("golden parses");
    assert!(golden.elements.len() >= 100, "golden too small");
    let mut checked = 0;
    for (i, e) in golden.elements.iter().enumerate() {
        let m = q(e.kind, &e.corners);
        for (name, &want) in &e.vtk {
            let metric = Metric::ALL
                .into_iter()
                .find(|m| m.name() == name)
                .expect("known metric");
            let got = metric.of(&m);
            let d = (got - want).abs();
            assert!(
                d <= 1e-9 * want.abs() || d <= 1e-12,
                "element {i} ({:?}) {name}: repose {got}, VTK {want}",
                e.kind
            );
            checked += 1;
        }
    }
    assert!(checked >= 400, "only {checked} values compared");
}

fn elastic(id: u64, density: f64, e: f64, nu: f64) -> Material {
    Material {
        id,
        keyword: "*MAT_ELASTIC".into(),
        title: None,
        density: Some(density),
        youngs_modulus: Some(e),
        poisson_ratio: Some(nu),
        text: String::new(),
    }
}

/// Three cubes (part 1, own material), a degenerate and an inverted cube (part 2, no material,
/// flesh), a square shell (part 3, rigid) and a beam on an undefined part 9.
fn small_model(size: f64) -> FeModel {
    let mut nodes = Vec::new();
    let mut elements = Vec::new();
    let mut cube = |id: u64, part: u64, offset: f64, p: [V3; 8]| {
        let base = nodes.len() as u64 + 1;
        for (k, c) in p.iter().enumerate() {
            nodes.push(Node {
                id: base + k as u64,
                pos: [size * (c[0] + offset), size * c[1], size * c[2]],
            });
        }
        let mut n = [0; 8];
        for (k, slot) in n.iter_mut().enumerate() {
            *slot = base + k as u64;
        }
        elements.push(Element {
            id,
            part,
            kind: ElementKind::Hex8,
            nodes: n,
        });
    };
    let mut stretched = CUBE;
    for i in [1, 2, 5, 6] {
        stretched[i][0] = 6.0;
    }
    cube(10, 1, 0.0, CUBE);
    cube(11, 1, 2.0, stretched);
    let mut flat = CUBE;
    for p in flat.iter_mut().skip(4) {
        p[2] = 0.0;
    }
    cube(20, 2, 10.0, flat);
    let mut inverted = CUBE;
    inverted.swap(0, 4);
    inverted.swap(1, 5);
    inverted.swap(2, 6);
    inverted.swap(3, 7);
    cube(21, 2, 12.0, inverted);
    let base = nodes.len() as u64 + 1;
    for (k, c) in SQUARE.iter().enumerate() {
        nodes.push(Node {
            id: base + k as u64,
            pos: [size * (c[0] + 20.0), size * c[1], 0.0],
        });
    }
    elements.push(Element {
        id: 30,
        part: 3,
        kind: ElementKind::Quad4,
        nodes: [base, base + 1, base + 2, base + 3, 0, 0, 0, 0],
    });
    elements.push(Element {
        id: 40,
        part: 9,
        kind: ElementKind::Beam2,
        nodes: [1, 2, 0, 0, 0, 0, 0, 0],
    });
    let part = |id: u64, material: u64, kind: PartKind| Part {
        id,
        title: format!("part {id}"),
        kind,
        material,
        ..Part::default()
    };
    let mut rigid = elastic(3, 7.8e-6, 210.0, 0.3);
    rigid.keyword = "*MAT_RIGID".into();
    FeModel {
        nodes,
        elements,
        parts: vec![
            part(1, 1, PartKind::Bone),
            part(2, 0, PartKind::Flesh),
            part(3, 3, PartKind::Other),
        ],
        materials: vec![elastic(1, 1.0e-6, 1.0, 0.0), rigid],
        ..FeModel::default()
    }
}

#[test]
fn report_summarises_parts_and_flags() {
    let model = small_model(10.0);
    let topo = Topology::new(&model).expect("topology");
    let report = evaluate(
        &model,
        &topo,
        &model.positions(),
        &QualityOptions::default(),
    )
    .expect("report");
    let o = &report.overall;
    assert_eq!(o.elements, 6);
    assert_eq!(o.degenerate, vec![20]);
    assert_eq!(o.inverted, vec![21]);
    // The degenerate element's NaNs do not reach the extremes.
    let sj = o.stats(Metric::ScaledJacobian).expect("stats");
    assert_eq!(sj.min.map(|m| (m.value, m.element)), Some((-1.0, 21)));
    let ar = o.stats(Metric::AspectRatio).expect("stats");
    assert_eq!(ar.max.map(|m| (m.value, m.element)), Some((6.0, 11)));
    assert_eq!(o.beyond_thresholds.aspect_ratio_above, 1);
    assert!(o.beyond_thresholds.jacobian_ratio_below >= 1);
    // Time step: 10 mm cube, c = sqrt(E / rho) = 1000 mm/ms (nu = 0) gives 0.01 ms.
    let dt = o.stats(Metric::TimeStep).expect("stats");
    let cube_dt = report
        .elements
        .iter()
        .find(|r| r.id == 10)
        .map(|r| r.time_step);
    close(cube_dt.expect("element 10"), 0.01, 1e-12);
    assert!(dt.min.is_some_and(|m| m.value > 0.0));
    let solver = report.solver_time_step.expect("a time step");
    close(solver.value, 0.9 * dt.min.expect("min").value, 1e-15);
    // Part 2 and the undefined part 9 use typical values, part 3 is rigid (no time step).
    assert_eq!(report.parts_with_default_material, vec![2, 9]);
    assert_eq!(report.rigid_parts, vec![3]);
    let p2 = report.parts.iter().find(|p| p.part == 2).expect("part 2");
    assert!(matches!(
        p2.material,
        MaterialSource::Typical {
            kind: PartKind::Flesh,
            reason: DefaultReason::NoMaterialAssigned,
            ..
        }
    ));
    let p9 = report.parts.iter().find(|p| p.part == 9).expect("part 9");
    assert!(matches!(
        p9.material,
        MaterialSource::Typical {
            reason: DefaultReason::PartNotDefined,
            ..
        }
    ));
    assert!(report
        .elements
        .iter()
        .find(|r| r.id == 30)
        .is_some_and(|r| r.time_step.is_nan()));
    assert_eq!(p2.summary.elements, 2);
    // Histograms hold every finite value.
    for s in &o.metrics {
        if let Some(h) = &s.histogram {
            assert_eq!(h.counts.iter().sum::<usize>(), s.count, "{:?}", s.metric);
        }
    }
    // JSON: deterministic and parseable; CSV: a header and one row per element.
    let json = serde_json::to_string(&report).expect("json");
    let again = evaluate(
        &model,
        &topo,
        &model.positions(),
        &QualityOptions::default(),
    )
    .expect("report");
    assert_eq!(json, serde_json::to_string(&again).expect("json"));
    let value: serde_json::Value = serde_json::from_str(&json).expect("valid JSON");
    assert!(value["overall"]["metrics"].is_array());
    let csv = report.to_csv();
    let mut lines = csv.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("element_id,part_id,kind,warpage_deg,"));
    assert!(header.contains(",scaled_jacobian,") && header.contains(",time_step,"));
    assert_eq!(lines.count(), 6);
}

#[test]
fn evaluate_refuses_mismatched_positions() {
    let model = small_model(1.0);
    let topo = Topology::new(&model).expect("topology");
    let short = &model.positions()[1..];
    assert!(evaluate(&model, &topo, short, &QualityOptions::default()).is_err());
}

#[test]
fn time_step_scales_linearly_with_size() {
    let (a, b) = (small_model(1.0), small_model(3.0));
    let options = QualityOptions::default();
    let ra =
        evaluate(&a, &Topology::new(&a).expect("t"), &a.positions(), &options).expect("report");
    let rb =
        evaluate(&b, &Topology::new(&b).expect("t"), &b.positions(), &options).expect("report");
    for (x, y) in ra.elements.iter().zip(&rb.elements) {
        if x.time_step.is_finite() {
            close(y.time_step, 3.0 * x.time_step, 1e-12 * y.time_step);
        }
    }
}

fn rotation(ax: f64, ay: f64, az: f64) -> [[f64; 3]; 3] {
    let (sx, cx, sy, cy, sz, cz) = (ax.sin(), ax.cos(), ay.sin(), ay.cos(), az.sin(), az.cos());
    [
        [cy * cz, sx * sy * cz - cx * sz, cx * sy * cz + sx * sz],
        [cy * sz, sx * sy * sz + cx * cz, cx * sy * sz - sx * cz],
        [-sy, sx * cy, cx * cy],
    ]
}

fn transform(p: &[V3], r: &[[f64; 3]; 3], scale: f64, t: V3) -> Vec<V3> {
    p.iter()
        .map(|v| {
            let mut o = [0.0; 3];
            for (i, oi) in o.iter_mut().enumerate() {
                *oi = scale * (r[i][0] * v[0] + r[i][1] * v[1] + r[i][2] * v[2]) + t[i];
            }
            o
        })
        .collect()
}

fn ideal(kind: ElementKind) -> Vec<V3> {
    match kind {
        ElementKind::Hex8 => CUBE.to_vec(),
        ElementKind::Penta6 => unit_penta().to_vec(),
        ElementKind::Tet4 => regular_tet().to_vec(),
        ElementKind::Quad4 => SQUARE.to_vec(),
        ElementKind::Tri3 => equilateral().to_vec(),
        ElementKind::Beam2 => vec![[0.0; 3], [1.0, 0.0, 0.0]],
    }
}

fn check_invariance(
    kind: ElementKind,
    p: &[V3],
    moved: &[V3],
    scale: f64,
) -> Result<(), TestCaseError> {
    let (a, b) = (q(kind, p), q(kind, moved));
    for (metric, tol) in dimensionless() {
        let (x, y) = (metric.of(&a), metric.of(&b));
        prop_assert!(
            (x.is_nan() && y.is_nan()) || (x - y).abs() <= tol * x.abs().max(1.0),
            "{kind:?} {metric:?}: {x} vs {y}"
        );
    }
    let dim = if kind.is_solid() {
        3
    } else if kind.is_shell() {
        2
    } else {
        1
    };
    let (m, m2) = (a.measure * scale.powi(dim), b.measure);
    prop_assert!(
        (m - m2).abs() <= 1e-9 * m.abs(),
        "{kind:?} measure {m} vs {m2}"
    );
    let (l, l2) = (a.characteristic_length * scale, b.characteristic_length);
    prop_assert!(
        (l - l2).abs() <= 1e-9 * l.abs(),
        "{kind:?} length {l} vs {l2}"
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn metrics_are_invariant_under_rigid_motion_and_scale(
        kind_index in 0usize..6,
        jitter in prop::array::uniform24(-0.2f64..0.2),
        angles in prop::array::uniform3(-3.2f64..3.2),
        scale in 0.1f64..10.0,
        offset in prop::array::uniform3(-100.0f64..100.0),
    ) {
        let kind = ElementKind::ALL[kind_index];
        let mut p = ideal(kind);
        for (k, v) in p.iter_mut().enumerate() {
            for a in 0..3 {
                v[a] += jitter[(3 * k + a) % 24];
            }
        }
        let r = rotation(angles[0], angles[1], angles[2]);
        let moved = transform(&p, &r, scale, offset);
        check_invariance(kind, &p, &moved, scale)?;
    }
}

const VIVA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/vivaplus");

/// The real VIVA+ shoe mesh: every element of every kind gets a finite value for every metric that
/// applies to it, and no element is degenerate or inverted.
#[test]
fn vivaplus_shoes_have_finite_quality() {
    let path = format!("{VIVA}/vivaplus-shoes-standing.k");
    let bytes = std::fs::read(&path).expect("VIVA+ shoe deck");
    let mut loader = |p: &str| std::fs::read(p).ok();
    let model = repose::io::keyword::read_model(&path, bytes, &mut loader).expect("deck reads");
    assert_eq!(model.nodes.len(), 5298);
    assert_eq!(
        model.count(ElementKind::Quad4) + model.count(ElementKind::Tri3),
        3982
    );
    assert_eq!(model.count(ElementKind::Hex8), 1884);
    assert_eq!(model.count(ElementKind::Penta6), 156);
    let topo = Topology::new(&model).expect("topology");
    let report = evaluate(
        &model,
        &topo,
        &model.positions(),
        &QualityOptions::default(),
    )
    .expect("report");
    assert_eq!(report.elements.len(), model.elements.len());
    for r in &report.elements {
        for metric in Metric::ALL {
            if metric.applies_to(r.kind) {
                let v = r.value(metric);
                assert!(
                    v.is_finite(),
                    "element {} ({:?}) {}: {v}",
                    r.id,
                    r.kind,
                    metric.name()
                );
            }
        }
    }
    assert!(
        report.overall.degenerate.is_empty(),
        "{:?}",
        report.overall.degenerate
    );
    // Thirteen sole hexes are twisted in the deck itself: a corner Jacobian is negative although the
    // volume is positive (VTK gives the same negative scaled Jacobians, e.g. -0.2626 for 4240).
    let twisted = [
        4240, 4243, 4297, 4300, 4684, 4687, 4693, 4888, 5182, 5185, 5239, 5242, 5830,
    ];
    assert_eq!(report.overall.inverted, twisted);
    for id in twisted {
        let r = report
            .elements
            .iter()
            .find(|r| r.id == id)
            .expect("element");
        assert!(r.kind == ElementKind::Hex8 && r.quality.measure > 0.0);
    }
    let e4240 = report
        .elements
        .iter()
        .find(|r| r.id == 4240)
        .expect("element 4240");
    close(e4240.quality.scaled_jacobian, -0.26261498555819274, 1e-12);
    assert!(
        report.parts_with_default_material.is_empty(),
        "every shoe part has an elastic material"
    );
    assert!(report.solver_time_step.is_some_and(|dt| dt.value > 0.0));
}
