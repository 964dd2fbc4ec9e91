//! Control-point decimation by voxel sampling: the densest clouds are thinned to one point per
//! voxel, the voxel size chosen so that at most a given number of points remain.

use std::collections::BTreeMap;

/// Indices (ascending) of at most `max_count` of `points`, one per occupied voxel: the point closest
/// to the mean of its voxel. Deterministic. All indices when there are no more than `max_count`.
pub fn voxel_decimate(points: &[[f64; 3]], max_count: usize) -> Vec<usize> {
    let finite: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].iter().all(|c| c.is_finite()))
        .collect();
    if finite.len() <= max_count || max_count == 0 {
        return if max_count == 0 { Vec::new() } else { finite };
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for &i in &finite {
        for a in 0..3 {
            lo[a] = lo[a].min(points[i][a]);
            hi[a] = hi[a].max(points[i][a]);
        }
    }
    let extent = (0..3)
        .map(|a| hi[a] - lo[a])
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    // Bisect on the voxel size: the count of occupied voxels falls as the size grows.
    let (mut small, mut large) = (extent * 1e-6, extent * 2.0);
    let mut best = pick(points, &finite, lo, large);
    for _ in 0..40 {
        let mid = (small * large).sqrt();
        let chosen = pick(points, &finite, lo, mid);
        if chosen.len() <= max_count {
            large = mid;
            best = chosen;
        } else {
            small = mid;
        }
        if large / small < 1.0 + 1e-3 {
            break;
        }
    }
    best
}

fn pick(points: &[[f64; 3]], idx: &[usize], lo: [f64; 3], size: f64) -> Vec<usize> {
    let key = |p: &[f64; 3]| {
        let k = |a: usize| ((p[a] - lo[a]) / size).floor() as i64;
        (k(0), k(1), k(2))
    };
    let mut cells: BTreeMap<(i64, i64, i64), Vec<usize>> = BTreeMap::new();
    for &i in idx {
        cells.entry(key(&points[i])).or_default().push(i);
    }
    let mut out: Vec<usize> = cells
        .values()
        .map(|members| {
            let n = members.len() as f64;
            let mut c = [0.0; 3];
            for &i in members {
                for a in 0..3 {
                    c[a] += points[i][a] / n;
                }
            }
            let d = |i: usize| (0..3).map(|a| (points[i][a] - c[a]).powi(2)).sum::<f64>();
            members
                .iter()
                .copied()
                .fold(members[0], |b, i| if d(i) < d(b) { i } else { b })
        })
        .collect();
    out.sort_unstable();
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keeps_at_most_the_budget_and_spreads_over_the_cloud() {
        let mut pts = Vec::new();
        for i in 0..20 {
            for j in 0..20 {
                for k in 0..20 {
                    pts.push([i as f64, j as f64 * 2.0, k as f64 * 0.5]);
                }
            }
        }
        let keep = voxel_decimate(&pts, 500);
        assert!(keep.len() <= 500 && keep.len() > 250, "{}", keep.len());
        assert!(keep.windows(2).all(|w| w[0] < w[1]));
        // Every corner region keeps a point.
        for corner in [[0.0, 0.0, 0.0], [19.0, 38.0, 9.5], [0.0, 38.0, 0.0]] {
            let near = keep
                .iter()
                .any(|&i| (0..3).all(|a| (pts[i][a] - corner[a]).abs() < 5.0));
            assert!(near, "{corner:?}");
        }
        assert_eq!(voxel_decimate(&pts, 500), keep, "deterministic");
        assert_eq!(voxel_decimate(&pts[..10], 500), (0..10).collect::<Vec<_>>());
        assert!(voxel_decimate(&pts, 0).is_empty());
    }
}
