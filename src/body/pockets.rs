//! Closed mouth and eyes: the skin's oral cavity (about 100 mm deep behind the lips) and eye
//! sockets (30 mm behind the lids) are pockets that open through a slit; a grid cannot follow
//! them, and their creases fold the pillow layer. Each pocket is cut out of the skin and its rim
//! capped, so the surface the mesh follows is a closed-lips, closed-lids surface.
//!
//! A pocket is found as the skin a ball cannot touch from outside: on a 1 mm voxel grid around
//! the face, the air voxels at least `BALL_MM` from the body that the outside reaches through
//! such voxels are the free ball centres; a skin vertex farther than the ball radius (plus a voxel
//! tolerance) from every free centre is in a pocket. The pocket is the connected set of such
//! vertices that holds the seed's nearest one (the rig's tongue and eye joints), with its holes
//! filled; its triangles are removed and the single rim loop is fanned from its centroid.

use std::collections::{BTreeSet, HashMap, VecDeque};

use super::geom::{dist, V3};
use super::source::Skin;
use super::surface::Surface;

/// Radius of the ball that decides what is a pocket, mm: the lips' slit is 1-2 mm, the eye
/// opening about 8 mm.
const BALL_MM: f64 = 6.0;
/// Voxel size, mm.
const VOXEL_MM: f64 = 1.0;

/// What closing the pockets did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PocketReport {
    /// Per pocket: its name, the skin vertices removed, and the rim loop's length in vertices;
    /// 0 vertices when it was left open (no pocket found near the seed, or its rim is not one loop).
    pub closed: Vec<(String, usize, usize)>,
    /// The removed skin vertices (the pockets' surfaces), project frame: the skin distance
    /// measure excludes exactly these.
    pub removed: Vec<V3>,
}

/// A pocket seed: a name and a point inside the pocket's air.
pub struct Seed {
    pub name: &'static str,
    pub at: V3,
}

struct Voxels {
    lo: V3,
    n: [usize; 3],
}

impl Voxels {
    fn idx(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.n[1] + j) * self.n[0] + i
    }
    fn centre(&self, i: usize, j: usize, k: usize) -> V3 {
        [
            self.lo[0] + (i as f64 + 0.5) * VOXEL_MM,
            self.lo[1] + (j as f64 + 0.5) * VOXEL_MM,
            self.lo[2] + (k as f64 + 0.5) * VOXEL_MM,
        ]
    }
    fn of(&self, p: V3) -> Option<usize> {
        let mut ijk = [0usize; 3];
        for a in 0..3 {
            let t = ((p[a] - self.lo[a]) / VOXEL_MM).floor();
            if !(t >= 0.0 && t < self.n[a] as f64) {
                return None;
            }
            ijk[a] = t as usize;
        }
        Some(self.idx(ijk[0], ijk[1], ijk[2]))
    }
}

/// Felzenszwalb-Huttenlocher 1-D squared distance transform of `f` (in voxel units), in place.
fn edt_1d(f: &mut [f64], v: &mut Vec<usize>, z: &mut Vec<f64>, out: &mut Vec<f64>) {
    let n = f.len();
    v.clear();
    z.clear();
    out.clear();
    out.resize(n, f64::INFINITY);
    for q in 0..n {
        if !f[q].is_finite() {
            continue;
        }
        loop {
            let Some(&p) = v.last() else {
                v.push(q);
                z.push(f64::NEG_INFINITY);
                break;
            };
            let s = ((f[q] + (q * q) as f64) - (f[p] + (p * p) as f64)) / (2.0 * (q - p) as f64);
            if z.last().is_some_and(|&zl| s <= zl) {
                v.pop();
                z.pop();
            } else {
                v.push(q);
                z.push(s);
                break;
            }
        }
    }
    if v.is_empty() {
        return;
    }
    let mut k = 0;
    for (q, o) in out.iter_mut().enumerate() {
        while k + 1 < v.len() && z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let d = q as f64 - p as f64;
        *o = d * d + f[p];
    }
    f.copy_from_slice(out);
}

/// Euclidean distance (mm) from every voxel to the nearest `source` voxel.
fn edt(g: &Voxels, source: &[bool]) -> Vec<f64> {
    let [nx, ny, nz] = g.n;
    let mut d: Vec<f64> = source
        .iter()
        .map(|&s| if s { 0.0 } else { f64::INFINITY })
        .collect();
    let (mut v, mut z, mut out) = (Vec::new(), Vec::new(), Vec::new());
    let mut line = Vec::new();
    for axis in 0..3 {
        let len = g.n[axis];
        let (n1, n2) = match axis {
            0 => (ny, nz),
            1 => (nx, nz),
            _ => (nx, ny),
        };
        for b in 0..n2 {
            for a in 0..n1 {
                let at = |t: usize| match axis {
                    0 => g.idx(t, a, b),
                    1 => g.idx(a, t, b),
                    _ => g.idx(a, b, t),
                };
                line.clear();
                line.extend((0..len).map(|t| d[at(t)]));
                edt_1d(&mut line, &mut v, &mut z, &mut out);
                for (t, &x) in line.iter().enumerate() {
                    d[at(t)] = x;
                }
            }
        }
    }
    d.iter().map(|x| x.sqrt() * VOXEL_MM).collect()
}

/// Close the pockets around `seeds`. Returns the closed skin (unreferenced vertices dropped, one
/// cap vertex per closed pocket added) and the report. A pocket that cannot be closed cleanly is
/// left open and reported with 0 vertices.
pub fn close(skin: &Skin, seeds: &[Seed]) -> (Skin, PocketReport) {
    let mut report = PocketReport::default();
    if seeds.is_empty() || skin.vertices.is_empty() {
        return (skin.clone(), report);
    }
    let surface = Surface::new(skin.vertices.clone(), skin.triangles.clone(), 10.0);
    // The voxel box: 60 mm around the seeds, forward to beyond the skin, symmetric in Y (an odd
    // count of voxels centred on the midplane) so that mirror pockets are found identically.
    let margin = 60.0;
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for s in seeds {
        for a in 0..3 {
            lo[a] = lo[a].min(s.at[a] - margin);
            hi[a] = hi[a].max(s.at[a] + margin);
        }
    }
    let front = skin
        .vertices
        .iter()
        .filter(|p| (lo[2]..=hi[2]).contains(&p[2]) && (lo[1]..=hi[1]).contains(&p[1]))
        .map(|p| p[0])
        .fold(f64::NEG_INFINITY, f64::max);
    hi[0] = hi[0].max(front + 2.0 * BALL_MM + 2.0);
    let half_y = (lo[1].abs().max(hi[1].abs()) / VOXEL_MM).ceil();
    let ny = 2 * half_y as usize + 1;
    lo[1] = -(ny as f64) / 2.0 * VOXEL_MM;
    let n = [
        ((hi[0] - lo[0]) / VOXEL_MM).ceil() as usize,
        ny,
        ((hi[2] - lo[2]) / VOXEL_MM).ceil() as usize,
    ];
    let g = Voxels { lo, n };
    let count = n[0] * n[1] * n[2];
    let mut body = vec![false; count];
    for j in 0..n[1] {
        for i in 0..n[0] {
            let c = g.centre(i, j, 0);
            let zs = surface.z_crossings(c[0], c[1]);
            if zs.is_empty() {
                continue;
            }
            for k in 0..n[2] {
                let z = g.centre(i, j, k)[2];
                let above = zs.iter().filter(|&&t| t > z).count();
                body[g.idx(i, j, k)] = above % 2 == 1;
            }
        }
    }
    // Free ball centres reached from the box's faces.
    let to_body = edt(&g, &body);
    let free: Vec<bool> = to_body.iter().map(|&d| d >= BALL_MM).collect();
    let mut reached = vec![false; count];
    let mut queue = VecDeque::new();
    for k in 0..n[2] {
        for j in 0..n[1] {
            for i in 0..n[0] {
                let border =
                    i == 0 || j == 0 || k == 0 || i + 1 == n[0] || j + 1 == n[1] || k + 1 == n[2];
                let c = g.idx(i, j, k);
                if border && free[c] {
                    reached[c] = true;
                    queue.push_back([i, j, k]);
                }
            }
        }
    }
    while let Some([i, j, k]) = queue.pop_front() {
        for (a, s) in [(0, -1isize), (0, 1), (1, -1), (1, 1), (2, -1), (2, 1)] {
            let mut q = [i as isize, j as isize, k as isize];
            q[a] += s;
            if (0..3).any(|b| q[b] < 0 || q[b] >= n[b] as isize) {
                continue;
            }
            let [qi, qj, qk] = q.map(|t| t as usize);
            let c = g.idx(qi, qj, qk);
            if free[c] && !reached[c] {
                reached[c] = true;
                queue.push_back([qi, qj, qk]);
            }
        }
    }
    let to_free = edt(&g, &reached);
    let tol = 1.5 * VOXEL_MM;
    let deep: Vec<bool> = skin
        .vertices
        .iter()
        .map(|&p| g.of(p).is_some_and(|c| to_free[c] > BALL_MM + tol))
        .collect();
    let nv = skin.vertices.len();
    // The skin's vertices are exact mirror images (`source`), but its quads are split along
    // diagonals that do not mirror, so the voxels differ by a hair between the sides: a right
    // vertex takes its left partner's classification.
    let key = |p: V3| [p[0].to_bits(), p[1].abs().to_bits(), p[2].to_bits()];
    let left: HashMap<[u64; 3], usize> = skin
        .vertices
        .iter()
        .enumerate()
        .filter(|(_, p)| p[1] >= 0.0)
        .map(|(i, &p)| (key(p), i))
        .collect();
    let deep: Vec<bool> = (0..nv)
        .map(|v| {
            let p = skin.vertices[v];
            if p[1] < 0.0 {
                left.get(&key(p)).map_or(deep[v], |&l| deep[l])
            } else {
                deep[v]
            }
        })
        .collect();
    let mut adj: Vec<BTreeSet<u32>> = vec![BTreeSet::new(); nv];
    for t in &skin.triangles {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            adj[a as usize].insert(b);
            adj[b as usize].insert(a);
        }
    }
    let component = |start: usize, member: &dyn Fn(usize) -> bool| -> Vec<bool> {
        let mut seen = vec![false; nv];
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(v) = stack.pop() {
            for &w in &adj[v] {
                let w = w as usize;
                if !seen[w] && member(w) {
                    seen[w] = true;
                    stack.push(w);
                }
            }
        }
        seen
    };
    let mut removed_v = vec![false; nv];
    let mut triangles = skin.triangles.clone();
    let mut vertices = skin.vertices.clone();
    for seed in seeds {
        let start = (0..nv)
            .filter(|&v| deep[v] && !removed_v[v] && dist(skin.vertices[v], seed.at) < 40.0)
            .min_by(|&a, &b| {
                dist(skin.vertices[a], seed.at)
                    .total_cmp(&dist(skin.vertices[b], seed.at))
                    .then(a.cmp(&b))
            });
        let Some(start) = start else {
            report.closed.push((seed.name.to_owned(), 0, 0));
            continue;
        };
        let mut pocket = component(start, &|w| deep[w]);
        // Holes: every other region the rest of the skin cannot reach joins the pocket.
        let outside_start = (0..nv).find(|&v| !pocket[v] && !removed_v[v]);
        if let Some(o) = outside_start {
            let outer = component(o, &|w| !pocket[w]);
            let big = outer.iter().filter(|&&x| x).count();
            if big * 2 > nv {
                for v in 0..nv {
                    pocket[v] = pocket[v] || (!outer[v] && !removed_v[v]);
                }
            }
        }
        match cap(&triangles, &vertices, &pocket) {
            Some((kept, fan_rim, centre)) => {
                let c = vertices.len() as u32;
                vertices.push(centre);
                triangles = kept;
                let rim = fan_rim.len();
                for (a, b) in fan_rim {
                    triangles.push([a, b, c]);
                }
                // Removed: the pocket's vertices that no kept triangle uses (the rim stays).
                let mut on_rim = vec![false; nv];
                for t in &triangles {
                    for &v in t {
                        if let Some(r) = on_rim.get_mut(v as usize) {
                            *r = true;
                        }
                    }
                }
                let mut count = 0;
                for v in 0..nv {
                    if pocket[v] && !on_rim[v] {
                        removed_v[v] = true;
                        report.removed.push(skin.vertices[v]);
                        count += 1;
                    }
                }
                report.closed.push((seed.name.to_owned(), count, rim));
            }
            None => report.closed.push((seed.name.to_owned(), 0, 0)),
        }
    }
    // Drop unreferenced vertices (keeping order).
    let mut used = vec![false; vertices.len()];
    for t in &triangles {
        for &v in t {
            used[v as usize] = true;
        }
    }
    let mut map = vec![u32::MAX; vertices.len()];
    let mut out_v = Vec::new();
    for (i, &p) in vertices.iter().enumerate() {
        if used[i] {
            map[i] = out_v.len() as u32;
            out_v.push(p);
        }
    }
    let out_t = triangles
        .iter()
        .map(|t| t.map(|v| map[v as usize]))
        .collect();
    (
        Skin {
            vertices: out_v,
            triangles: out_t,
        },
        report,
    )
}

/// Remove the triangles whose three vertices are in `pocket` and return the kept triangles, the
/// rim's directed edges (oriented as the removed triangles had them) and the cap centre; `None`
/// when nothing is removed or the rim is not a single simple loop.
#[allow(clippy::type_complexity)]
fn cap(
    triangles: &[[u32; 3]],
    vertices: &[V3],
    pocket: &[bool],
) -> Option<(Vec<[u32; 3]>, Vec<(u32, u32)>, V3)> {
    let inside = |t: &[u32; 3]| t.iter().all(|&v| pocket.get(v as usize) == Some(&true));
    let mut kept = Vec::new();
    let mut edges: HashMap<(u32, u32), usize> = HashMap::new();
    let mut removed = 0;
    for t in triangles {
        if inside(t) {
            removed += 1;
            for e in 0..3 {
                *edges.entry((t[e], t[(e + 1) % 3])).or_insert(0) += 1;
            }
        } else {
            kept.push(*t);
        }
    }
    if removed == 0 {
        return None;
    }
    let mut rim: Vec<(u32, u32)> = edges
        .keys()
        .filter(|&&(a, b)| !edges.contains_key(&(b, a)))
        .copied()
        .collect();
    rim.sort_unstable();
    if rim.len() < 3 {
        return None;
    }
    // One simple loop: every rim vertex starts exactly one rim edge and the walk visits all.
    let mut next: HashMap<u32, u32> = HashMap::new();
    for &(a, b) in &rim {
        if next.insert(a, b).is_some() {
            return None;
        }
    }
    let first = rim[0].0;
    let mut v = first;
    let mut steps = 0;
    loop {
        v = *next.get(&v)?;
        steps += 1;
        if v == first || steps > rim.len() {
            break;
        }
    }
    if v != first || steps != rim.len() {
        return None;
    }
    // The centroid, summed in an order that mirror-image loops share (sorted coordinates, the
    // positive and negative Y apart), so that mirror pockets get mirror caps.
    let mut xs: Vec<f64> = rim.iter().map(|&(a, _)| vertices[a as usize][0]).collect();
    let mut zs: Vec<f64> = rim.iter().map(|&(a, _)| vertices[a as usize][2]).collect();
    let mut yp: Vec<f64> = rim
        .iter()
        .map(|&(a, _)| vertices[a as usize][1])
        .filter(|&y| y > 0.0)
        .collect();
    let mut yn: Vec<f64> = rim
        .iter()
        .map(|&(a, _)| -vertices[a as usize][1])
        .filter(|&y| y > 0.0)
        .collect();
    for s in [&mut xs, &mut zs, &mut yp, &mut yn] {
        s.sort_by(f64::total_cmp);
    }
    let m = rim.len() as f64;
    let sum = |s: &[f64]| s.iter().sum::<f64>();
    let centre = [sum(&xs) / m, (sum(&yp) - sum(&yn)) / m, sum(&zs) / m];
    Some((kept, rim, centre))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_transform_matches_brute_force() {
        let g = Voxels {
            lo: [0.0; 3],
            n: [7, 5, 6],
        };
        let count = 7 * 5 * 6;
        let src: Vec<bool> = (0..count).map(|c| c % 23 == 4 || c == 101).collect();
        let d = edt(&g, &src);
        for k in 0..6 {
            for j in 0..5 {
                for i in 0..7 {
                    let p = g.centre(i, j, k);
                    let mut best = f64::INFINITY;
                    for kk in 0..6 {
                        for jj in 0..5 {
                            for ii in 0..7 {
                                if src[g.idx(ii, jj, kk)] {
                                    best = best.min(dist(p, g.centre(ii, jj, kk)));
                                }
                            }
                        }
                    }
                    assert!((d[g.idx(i, j, k)] - best).abs() < 1e-12, "{i} {j} {k}");
                }
            }
        }
    }

    /// A closed box has no pocket: the skin comes back unchanged and the seed is reported open.
    #[test]
    fn a_box_has_no_pocket() {
        let (v, t) = crate::body::geom::box_triangles([0.0, -20.0, 0.0], [40.0, 20.0, 40.0]);
        let skin = Skin {
            vertices: v,
            triangles: t,
        };
        let (closed, report) = close(
            &skin,
            &[Seed {
                name: "box",
                at: [20.0, 0.0, 20.0],
            }],
        );
        assert_eq!(closed.triangles, skin.triangles);
        assert_eq!(report.closed, vec![("box".to_owned(), 0, 0)]);
        assert!(report.removed.is_empty());
    }
}
