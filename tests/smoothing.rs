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

mod limb {
    //! A synthetic leg: two bone cylinders (thigh above, shank below a knee at the origin) inside a
    //! soft-tissue cylinder, one transitional region at the knee.

    use repose::smoothing::{
        prepare, Affine, Kriging, PrepareError, PrepareOptions, Region, IDENTITY,
    };

    pub struct Limb {
        pub positions: Vec<[f64; 3]>,
        pub bone: Vec<Option<u32>>,
    }

    pub fn limb() -> Limb {
        let mut positions = Vec::new();
        let mut bone = Vec::new();
        for k in -30..=30 {
            let z = k as f64 * 10.0;
            for ring in 0..=5 {
                let r = ring as f64 * 10.0;
                let count = if ring == 0 { 1 } else { 6 * ring };
                for a in 0..count {
                    let t = a as f64 / count as f64 * std::f64::consts::TAU + k as f64 * 0.01;
                    positions.push([r * t.cos(), r * t.sin(), z]);
                    let is_bone = ring <= 1 && z.abs() >= 20.0;
                    bone.push(is_bone.then_some(u32::from(z < 0.0)));
                }
            }
        }
        Limb { positions, bone }
    }

    pub fn knee(angle_deg: f64) -> Affine {
        let (s, c) = angle_deg.to_radians().sin_cos();
        // Flexion about the y axis through the knee centre (the origin).
        [[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0]]
    }

    pub fn apply(t: &Affine, x: &[f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|r| t[r][0] * x[0] + t[r][1] * x[1] + t[r][2] * x[2] + t[r][3])
    }

    pub fn region() -> Vec<Region> {
        vec![Region {
            name: "knee".into(),
            centre: [0.0, 0.0, 0.0],
            radius: 80.0,
        }]
    }

    fn close(a: &[f64; 3], b: &[f64; 3], tol: f64) -> bool {
        (0..3).all(|k| (a[k] - b[k]).abs() <= tol)
    }

    #[test]
    fn identity_and_rigid_postures_are_reproduced_exactly() {
        let l = limb();
        let p = prepare(
            &l.positions,
            &l.bone,
            2,
            &region(),
            &PrepareOptions::default(),
        )
        .expect("prepares");
        assert!(!p.regions[0].nodes.is_empty());
        let same = p.table.pose(&[IDENTITY, IDENTITY]).expect("poses");
        assert!(same
            .iter()
            .zip(&l.positions)
            .all(|(a, b)| close(a, b, 1e-9)));
        let mut t = knee(30.0);
        t[0][3] = 12.0;
        t[2][3] = -5.0;
        let moved = p.table.pose(&[t, t]).expect("poses");
        assert!(moved
            .iter()
            .zip(&l.positions)
            .all(|(a, b)| close(a, &apply(&t, b), 1e-9)));
    }

    #[test]
    fn bones_rigid_outside_rigid_region_equals_direct_kriging() {
        let l = limb();
        let p = prepare(
            &l.positions,
            &l.bone,
            2,
            &region(),
            &PrepareOptions::default(),
        )
        .expect("prepares");
        let t = [IDENTITY, knee(40.0)];
        let posed = p.table.pose(&t).expect("poses");
        for (i, x) in l.positions.iter().enumerate() {
            let want = apply(&t[p.home[i] as usize], x);
            if l.bone[i].is_some() || p.region_of[i].is_none() {
                assert!(
                    close(&posed[i], &want, 1e-9),
                    "node {i} should move rigidly"
                );
            }
        }
        // The region's nodes are exactly what a direct solve with the posed control points gives.
        let r = &p.regions[0];
        let k = Kriging::new(&r.control_points, Default::default(), 0.0).expect("factors");
        let disp: Vec<f64> = r
            .control_points
            .iter()
            .zip(&r.control_segments)
            .flat_map(|(x, &s)| {
                let y = apply(&t[s as usize], x);
                [y[0] - x[0], y[1] - x[1], y[2] - x[2]]
            })
            .collect();
        let fit = k.fit(&disp, 3).expect("fits");
        for &i in &r.nodes {
            let x = l.positions[i];
            let u = k.eval(&fit, &x);
            assert!(
                close(&posed[i], &[x[0] + u[0], x[1] + u[1], x[2] + u[2]], 1e-8),
                "node {i}"
            );
        }
    }

    #[test]
    fn no_jump_across_the_region_boundary() {
        let l = limb();
        let p = prepare(
            &l.positions,
            &l.bone,
            2,
            &region(),
            &PrepareOptions::default(),
        )
        .expect("prepares");
        let t = [IDENTITY, knee(40.0)];
        let posed = p.table.pose(&t).expect("poses");
        let disp = |i: usize| [0, 1, 2].map(|k| posed[i][k] - l.positions[i][k]);
        // Nodes one layer apart along the limb (same ring position, z 10 mm apart): the largest change
        // of displacement across the boundary is no larger than the largest inside the region.
        let per_layer = l.positions.len() / 61;
        let mut inside: f64 = 0.0;
        let mut across: f64 = 0.0;
        for i in 0..l.positions.len() - per_layer {
            let j = i + per_layer;
            let (a, b) = (disp(i), disp(j));
            let step = (0..3).map(|k| (a[k] - b[k]).powi(2)).sum::<f64>().sqrt();
            match (p.region_of[i].is_some(), p.region_of[j].is_some()) {
                (true, true) => inside = inside.max(step),
                (true, false) | (false, true) if l.bone[i].is_none() && l.bone[j].is_none() => {
                    across = across.max(step)
                }
                _ => {}
            }
        }
        assert!(
            inside > 0.0 && across <= inside * 1.05,
            "across {across:.3} mm vs inside {inside:.3} mm"
        );
    }

    /// A region with more control points than one dense solve takes is covered by overlapping boxes
    /// blended by a partition of unity: still exact for rigid motions and at the bones, smooth, and
    /// close to the single dense solve.
    #[test]
    fn partition_of_unity_boxes_keep_the_exactness_properties() {
        let l = limb();
        let dense = PrepareOptions::default();
        let boxed = PrepareOptions {
            dense_limit: 200,
            ..PrepareOptions::default()
        };
        let pd = prepare(&l.positions, &l.bone, 2, &region(), &dense).expect("dense");
        let pb = prepare(&l.positions, &l.bone, 2, &region(), &boxed).expect("boxes");
        let controls = pb.regions[0].control_points.len();
        assert!(
            controls > 2 * boxed.dense_limit,
            "{controls} control points"
        );
        // Identity and a common rigid motion: exact.
        let same = pb.table.pose(&[IDENTITY, IDENTITY]).expect("poses");
        assert!(same
            .iter()
            .zip(&l.positions)
            .all(|(a, b)| close(a, b, 1e-9)));
        let mut t = knee(25.0);
        t[1][3] = 7.0;
        let moved = pb.table.pose(&[t, t]).expect("poses");
        assert!(moved
            .iter()
            .zip(&l.positions)
            .all(|(a, b)| close(a, &apply(&t, b), 1e-9)));
        // Bent: bones rigid; the region near the dense solve and as smooth as it.
        let t = [IDENTITY, knee(40.0)];
        let (a, b) = (
            pd.table.pose(&t).expect("dense"),
            pb.table.pose(&t).expect("boxes"),
        );
        let dist =
            |p: &[f64; 3], q: &[f64; 3]| (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt();
        let (mut worst, mut moved): (f64, f64) = (0.0, 0.0);
        for (i, x) in l.positions.iter().enumerate() {
            if l.bone[i].is_some() {
                assert!(close(&b[i], &apply(&t[pb.home[i] as usize], x), 1e-9));
            }
            worst = worst.max(dist(&a[i], &b[i]));
            moved = moved.max(dist(&a[i], x));
        }
        // Local solves see fewer control points than the global one, so they differ most in the
        // middle of the region, far from every control point; a sixth of the largest motion here.
        assert!(
            worst < moved / 6.0,
            "boxes differ from the dense solve by {worst:.2} mm (nodes move up to {moved:.1} mm)"
        );
        let per_layer = l.positions.len() / 61;
        let roughness = |p: &[[f64; 3]]| {
            let mut m: f64 = 0.0;
            for i in 0..l.positions.len() - per_layer {
                let j = i + per_layer;
                if l.bone[i].is_none() && l.bone[j].is_none() {
                    let di = [0, 1, 2].map(|k| p[i][k] - l.positions[i][k]);
                    let dj = [0, 1, 2].map(|k| p[j][k] - l.positions[j][k]);
                    m = m.max(dist(&di, &dj));
                }
            }
            m
        };
        let (rd, rb) = (roughness(&a), roughness(&b));
        assert!(
            rb <= rd * 1.25,
            "largest displacement change between layers: boxes {rb:.2} mm, dense {rd:.2} mm"
        );
    }

    #[test]
    fn coincident_nodes_stay_coincident() {
        let mut l = limb();
        let twin = l
            .positions
            .iter()
            .position(|x| x[2] == 10.0 && x[0] > 35.0)
            .expect("a region node");
        l.positions.push(l.positions[twin]);
        l.bone.push(None);
        let p = prepare(
            &l.positions,
            &l.bone,
            2,
            &region(),
            &PrepareOptions::default(),
        )
        .expect("prepares");
        let posed = p.table.pose(&[IDENTITY, knee(50.0)]).expect("poses");
        assert_eq!(posed[twin], posed[posed.len() - 1]);
    }

    /// Two bone nodes of different segments that coincide up to rounding (as after a posing step)
    /// are one control point, not a singular system; 1 mm apart, both are kept.
    #[test]
    fn control_points_coinciding_up_to_rounding_are_one() {
        let mut l = limb();
        let b = l
            .positions
            .iter()
            .zip(&l.bone)
            .position(|(x, s)| s.is_some() && x[2] == 20.0)
            .expect("a bone node");
        let count = |l: &Limb| {
            prepare(
                &l.positions,
                &l.bone,
                2,
                &region(),
                &PrepareOptions::default(),
            )
            .expect("prepares")
            .regions[0]
                .control_points
                .len()
        };
        let base = count(&l);
        let mut near = l.positions[b];
        near[0] += 1e-9;
        l.positions.push(near);
        l.bone.push(Some(1));
        assert_eq!(count(&l), base);
        let last = l.positions.len() - 1;
        l.positions[last][0] += 1.0;
        assert_eq!(count(&l), base + 1);
    }

    #[test]
    fn bad_inputs_are_refused() {
        let l = limb();
        let opts = PrepareOptions::default();
        let soft = vec![None; l.positions.len()];
        assert_eq!(
            prepare(&l.positions, &soft, 2, &region(), &opts).err(),
            Some(PrepareError::NoBone)
        );
        let mut bad = l.bone.clone();
        bad[0] = Some(7);
        assert!(matches!(
            prepare(&l.positions, &bad, 2, &region(), &opts),
            Err(PrepareError::BadSegment { node: 0, .. })
        ));
        let mut pos = l.positions.clone();
        pos[3][1] = f64::NAN;
        assert!(matches!(
            prepare(&pos, &l.bone, 2, &region(), &opts),
            Err(PrepareError::NonFinite { node: 3 })
        ));
        let r = vec![Region {
            name: "knee".into(),
            centre: [0.0; 3],
            radius: -1.0,
        }];
        assert!(matches!(
            prepare(&l.positions, &l.bone, 2, &r, &opts),
            Err(PrepareError::BadRegion { .. })
        ));
        let p = prepare(&l.positions, &l.bone, 2, &region(), &opts).expect("prepares");
        assert!(p.table.pose(&[IDENTITY]).is_err());
        let mut nan = IDENTITY;
        nan[1][1] = f64::NAN;
        assert!(p.table.pose(&[IDENTITY, nan]).is_err());
    }

    /// Given the homes `prepare` finds, `prepare_with_homes` builds the same table; given others,
    /// the soft nodes outside the region move rigidly with the home they are given, the region's
    /// nodes do not change, and bad homes are refused.
    #[test]
    fn homes_given_are_kept() {
        use repose::smoothing::{home_segments, prepare_with_homes};
        let l = limb();
        let opts = PrepareOptions::default();
        let own = home_segments(&l.positions, &l.bone);
        let p = prepare(&l.positions, &l.bone, 2, &region(), &opts).expect("prepares");
        let q =
            prepare_with_homes(&l.positions, &l.bone, &own, 2, &region(), &opts).expect("prepares");
        let t = [IDENTITY, knee(40.0)];
        assert_eq!(
            p.table.pose(&t).expect("poses"),
            q.table.pose(&t).expect("poses")
        );
        assert_eq!(p.home, q.home);
        // Every soft node handed to the other segment: outside the region it follows that one;
        // bone nodes keep their own.
        let swapped: Vec<u32> = own.iter().map(|&s| 1 - s).collect();
        let r = prepare_with_homes(&l.positions, &l.bone, &swapped, 2, &region(), &opts)
            .expect("prepares");
        let (a, b) = (
            p.table.pose(&t).expect("poses"),
            r.table.pose(&t).expect("poses"),
        );
        let mut outside = 0;
        for (i, x) in l.positions.iter().enumerate() {
            match (l.bone[i], r.region_of[i]) {
                (Some(s), _) => assert_eq!(r.home[i], s),
                (None, None) => {
                    outside += 1;
                    assert_eq!(r.home[i], swapped[i]);
                    let want = apply(&t[swapped[i] as usize], x);
                    assert!(
                        close(&b[i], &want, 1e-9),
                        "node {i}: {:?} not {want:?}",
                        b[i]
                    );
                    assert!(!close(&a[i], &want, 1e-3), "node {i} moved the same");
                }
                (None, Some(_)) => {}
            }
        }
        assert!(outside > 100, "{outside}");
        assert!(matches!(
            prepare_with_homes(&l.positions, &l.bone, &own[1..], 2, &region(), &opts),
            Err(PrepareError::Length { .. })
        ));
        let mut bad = own.clone();
        bad[5] = 9;
        assert!(matches!(
            prepare_with_homes(&l.positions, &l.bone, &bad, 2, &region(), &opts),
            Err(PrepareError::BadSegment { node: 5, .. })
        ));
    }

    #[test]
    fn rotation_aware_blend_is_exact_at_bones_and_for_rigid_motions() {
        use repose::smoothing::{pose_rotation_aware, RegionFrame};
        let l = limb();
        let p = prepare(
            &l.positions,
            &l.bone,
            2,
            &region(),
            &PrepareOptions::default(),
        )
        .expect("prepares");
        let frames = [RegionFrame {
            centre: [0.0, 0.0, 0.0],
            proximal: 0,
        }];
        let same = pose_rotation_aware(&p.table, &p.region_of, &frames, &[IDENTITY, IDENTITY])
            .expect("poses");
        assert!(same
            .iter()
            .zip(&l.positions)
            .all(|(a, b)| close(a, b, 1e-9)));
        let mut t = knee(30.0);
        t[1][3] = 4.0;
        let rigid = pose_rotation_aware(&p.table, &p.region_of, &frames, &[t, t]).expect("poses");
        assert!(rigid
            .iter()
            .zip(&l.positions)
            .all(|(a, b)| close(a, &apply(&t, b), 1e-9)));
        let tr = [IDENTITY, knee(60.0)];
        let posed = pose_rotation_aware(&p.table, &p.region_of, &frames, &tr).expect("poses");
        for (i, x) in l.positions.iter().enumerate() {
            if l.bone[i].is_some() || p.region_of[i].is_none() {
                assert!(
                    close(&posed[i], &apply(&tr[p.home[i] as usize], x), 1e-9),
                    "node {i} moves rigidly"
                );
            }
        }
        // On the knee axis' plane of symmetry, the tissue turns: every region node keeps its distance
        // from the axis (the y axis through the centre), which a linear blend does not.
        for &i in &p.regions[0].nodes {
            let (x, y) = (l.positions[i], posed[i]);
            let r0 = (x[0] * x[0] + x[2] * x[2]).sqrt();
            let r1 = (y[0] * y[0] + y[2] * y[2]).sqrt();
            assert!(
                (r0 - r1).abs() < 1e-9 && (x[1] - y[1]).abs() < 1e-9,
                "node {i}: {r0} -> {r1}"
            );
        }
    }
}
