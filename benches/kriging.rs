//! Kriging prepare cost (factor + blend vectors for a region) and, when python3 with scipy is
//! available, the same problem in scipy's RBFInterpolator: time ratio and largest difference.
//! Run: `cargo bench --bench kriging`.

use std::time::Instant;

use repose::smoothing::{segment_blend, voxel_decimate, Kernel, Kriging};

fn cloud(n: usize, seed: u64, lo: [f64; 3], hi: [f64; 3]) -> Vec<[f64; 3]> {
    let mut s = seed;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s % 1_000_003) as f64 / 1_000_003.0
    };
    (0..n)
        .map(|_| [0, 1, 2].map(|a| lo[a] + next() * (hi[a] - lo[a])))
        .collect()
}

fn main() {
    // A knee-sized region: two bones' control points (thigh above, shank below), 20k tissue nodes.
    let thigh = cloud(20_000, 1, [-50.0, -50.0, 20.0], [50.0, 50.0, 130.0]);
    let shank = cloud(20_000, 2, [-50.0, -50.0, -130.0], [50.0, 50.0, -20.0]);
    let nodes = cloud(20_000, 3, [-60.0, -60.0, -40.0], [60.0, 60.0, 40.0]);
    for budget in [500usize, 1000, 2000] {
        let t0 = Instant::now();
        let keep_t = voxel_decimate(&thigh, budget / 2);
        let keep_s = voxel_decimate(&shank, budget / 2);
        let mut control: Vec<[f64; 3]> = keep_t.iter().map(|&i| thigh[i]).collect();
        let mut segment = vec![0usize; control.len()];
        control.extend(keep_s.iter().map(|&i| shank[i]));
        segment.resize(control.len(), 1);
        let t_dec = t0.elapsed().as_secs_f64() * 1e3;
        let t1 = Instant::now();
        let k = Kriging::new(&control, Kernel::Linear, 0.0).expect("factors");
        let t_fac = t1.elapsed().as_secs_f64() * 1e3;
        let t2 = Instant::now();
        let h = segment_blend(&k, &control, &segment, 2, &nodes).expect("blends");
        let t_blend = t2.elapsed().as_secs_f64() * 1e3;
        println!(
            "{} control points, {} nodes: decimate {t_dec:.1} ms, factor {t_fac:.1} ms, blend vectors {t_blend:.1} ms",
            control.len(),
            nodes.len()
        );
        if budget == 1000 {
            compare_with_scipy(&control, &segment, &nodes, &h, t_fac + t_blend);
        }
    }
}

/// Pose: shank flexed 40 deg about y through the origin, thigh fixed; the same displacement field in
/// scipy, timed and compared.
fn compare_with_scipy(
    control: &[[f64; 3]],
    segment: &[usize],
    nodes: &[[f64; 3]],
    h: &[[f64; 4]],
    ours_ms: f64,
) {
    let (s, c) = 40f64.to_radians().sin_cos();
    let t = [[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0]];
    let apply = |h: &[f64; 4], t: &[[f64; 4]; 3]| {
        [0, 1, 2].map(|r| (0..4).map(|k| t[r][k] * h[k]).sum::<f64>())
    };
    let id = [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, 1.0, 0.0, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ];
    let posed: Vec<[f64; 3]> = (0..nodes.len())
        .map(|q| {
            let a = apply(&h[2 * q], &id);
            let b = apply(&h[2 * q + 1], &t);
            [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
        })
        .collect();
    let disp: Vec<[f64; 3]> = control
        .iter()
        .zip(segment)
        .map(|(x, &sg)| {
            let p = if sg == 1 {
                apply(&[x[0], x[1], x[2], 1.0], &t)
            } else {
                *x
            };
            [p[0] - x[0], p[1] - x[1], p[2] - x[2]]
        })
        .collect();
    let dir = std::env::temp_dir().join("repose-kriging-bench");
    let _ = std::fs::create_dir_all(&dir);
    let path = dir.join("problem.json");
    let json = serde_json::json!({ "control": control, "displacement": disp, "nodes": nodes, "posed": posed, "ours_ms": ours_ms });
    if std::fs::write(&path, json.to_string()).is_err() {
        println!("scipy comparison skipped: cannot write {}", path.display());
        return;
    }
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/kriging_bench.py");
    match std::process::Command::new("python3")
        .arg(script)
        .arg(&path)
        .status()
    {
        Ok(s) if s.success() => {}
        _ => println!(
            "scipy comparison skipped: python3 with scipy is not available (pip install scipy)"
        ),
    }
}
