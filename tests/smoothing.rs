//! Dual kriging against an independent implementation (scipy's RBFInterpolator, golden values in
//! tests/data/kriging_golden.json, made by scripts/kriging_oracle.py), and the key observation of
//! DESIGN.md: blending the posture-independent vectors h_s equals a direct solve with the posed
//! control displacements.

use repose::smoothing::{segment_blend, Kernel, Kriging};
use serde::Deserialize;

#[derive(Deserialize)]
struct Golden {
    control_points: Vec<[f64; 3]>,
    control_segments: Vec<usize>,
    transforms: Vec<[[f64; 4]; 3]>,
    queries: Vec<[f64; 3]>,
    posed_linear: Vec<[f64; 3]>,
    posed_cubic: Vec<[f64; 3]>,
}

fn golden() -> Golden {
    serde_json::from_str(include_str!("data/kriging_golden.json")).expect("golden JSON")
}

fn apply(t: &[[f64; 4]; 3], h: &[f64; 4]) -> [f64; 3] {
    let mut out = [0.0; 3];
    for (r, row) in t.iter().enumerate() {
        out[r] = (0..4).map(|c| row[c] * h[c]).sum();
    }
    out
}

#[test]
fn blended_pose_equals_scipy_direct_solve() {
    let g = golden();
    assert_eq!(g.control_points.len(), 120);
    assert_eq!(g.queries.len(), 40);
    for (kernel, want) in [
        (Kernel::Linear, &g.posed_linear),
        (Kernel::Cubic, &g.posed_cubic),
    ] {
        let k = Kriging::new(&g.control_points, kernel, 0.0).expect("factors");
        let h = segment_blend(&k, &g.control_points, &g.control_segments, 2, &g.queries)
            .expect("blends");
        let mut worst: f64 = 0.0;
        for (q, w) in want.iter().enumerate() {
            let a = apply(&g.transforms[0], &h[2 * q]);
            let b = apply(&g.transforms[1], &h[2 * q + 1]);
            for c in 0..3 {
                worst = worst.max((a[c] + b[c] - w[c]).abs());
            }
        }
        eprintln!("{kernel:?}: largest difference from scipy {worst:.2e} mm");
        assert!(
            worst < 1e-6,
            "{kernel:?}: largest difference from scipy {worst:.2e} mm"
        );
    }
}

#[test]
fn blend_equals_direct_solve_of_the_posed_displacements() {
    let g = golden();
    let k = Kriging::new(&g.control_points, Kernel::Linear, 0.0).expect("factors");
    let posed: Vec<[f64; 3]> = g
        .control_points
        .iter()
        .zip(&g.control_segments)
        .map(|(x, &s)| apply(&g.transforms[s], &[x[0], x[1], x[2], 1.0]))
        .collect();
    let disp: Vec<f64> = posed
        .iter()
        .zip(&g.control_points)
        .flat_map(|(p, x)| [p[0] - x[0], p[1] - x[1], p[2] - x[2]])
        .collect();
    let fit = k.fit(&disp, 3).expect("fits");
    let h =
        segment_blend(&k, &g.control_points, &g.control_segments, 2, &g.queries).expect("blends");
    for (q, x) in g.queries.iter().enumerate() {
        let u = k.eval(&fit, x);
        let a = apply(&g.transforms[0], &h[2 * q]);
        let b = apply(&g.transforms[1], &h[2 * q + 1]);
        for c in 0..3 {
            assert!((x[c] + u[c] - (a[c] + b[c])).abs() < 1e-9);
        }
    }
    // A rigid motion of everything moves every query point rigidly.
    for (q, x) in g.queries.iter().enumerate() {
        let t = &g.transforms[1];
        let a = apply(t, &h[2 * q]);
        let b = apply(t, &h[2 * q + 1]);
        let want = apply(t, &[x[0], x[1], x[2], 1.0]);
        for c in 0..3 {
            assert!((a[c] + b[c] - want[c]).abs() < 1e-9);
        }
    }
}
