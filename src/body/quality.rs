//! Element quality of the body: Verdict's hex scaled Jacobian, edges, aspect ratio, explicit time
//! step and the distance between the mesh's outer surface and the skin.

use serde::Serialize;

use super::geom::{cross, dist, dot, norm, sub, V3};
use super::grid::Domain;
use super::surface::Surface;
use crate::model::{ElementKind, FeModel};

// Verdict's corner edge triples of a hex: each corner, then its three edge neighbours.
use crate::quality::HEX_CORNERS as CORNERS;

pub const HEX_EDGES: [[usize; 2]; 12] = [
    [0, 1],
    [1, 2],
    [2, 3],
    [3, 0],
    [4, 5],
    [5, 6],
    [6, 7],
    [7, 4],
    [0, 4],
    [1, 5],
    [2, 6],
    [3, 7],
];

fn det3(a: V3, b: V3, c: V3) -> f64 {
    dot(a, cross(b, c))
}

/// The normalised Jacobians of a hex's eight corners (in [`CORNERS`] order) and of its centre, as
/// Verdict takes them (-1 where an edge has no length).
pub(crate) fn hex_jacobians(p: &[V3; 8]) -> ([f64; 8], f64) {
    let corners = CORNERS.map(|c| {
        let o = p[c[0]];
        let a = sub(p[c[1]], o);
        let b = sub(p[c[2]], o);
        let e = sub(p[c[3]], o);
        let l = norm(a) * norm(b) * norm(e);
        if l > 0.0 {
            det3(a, b, e) / l
        } else {
            -1.0
        }
    });
    let s = |i: [usize; 4]| {
        let mut v = [0.0; 3];
        for k in i {
            for (a, x) in v.iter_mut().zip(p[k]) {
                *a += x;
            }
        }
        v
    };
    let xi = sub(s([1, 2, 6, 5]), s([0, 3, 7, 4]));
    let et = sub(s([2, 3, 7, 6]), s([0, 1, 5, 4]));
    let ze = sub(s([4, 5, 6, 7]), s([0, 1, 2, 3]));
    let l = norm(xi) * norm(et) * norm(ze);
    let centre = if l > 0.0 { det3(xi, et, ze) / l } else { -1.0 };
    (corners, centre)
}

/// Verdict's hex scaled Jacobian: the least normalised Jacobian over the eight corners and the
/// centre (1 for a cube, <= 0 for an inverted corner).
pub fn hex_scaled_jacobian(p: &[V3; 8]) -> f64 {
    let (corners, centre) = hex_jacobians(p);
    corners
        .iter()
        .fold(f64::INFINITY, |m, &j| m.min(j))
        .min(centre)
}

/// Verdict's quad scaled Jacobian: the least corner area (the corner normal along the unit normal
/// at the centre) over the product of the corner's two edge lengths; negative at a folded (or
/// concave) corner. The same value as `crate::quality::element_quality` (tested), without its
/// other metrics.
pub fn quad_scaled_jacobian(p: &[V3; 4]) -> f64 {
    let e = [
        sub(p[1], p[0]),
        sub(p[2], p[1]),
        sub(p[3], p[2]),
        sub(p[0], p[3]),
    ];
    let l = e.map(norm);
    let centre = cross(sub(e[0], e[2]), sub(e[1], e[3]));
    let cn = norm(centre);
    if cn <= 0.0 || l.iter().any(|&x| x <= 0.0) {
        return -1.0;
    }
    let mut min = f64::INFINITY;
    for i in 0..4 {
        let prev = (i + 3) % 4;
        let corner = cross(e[prev], e[i]);
        min = min.min(dot(centre, corner) / (cn * l[prev] * l[i]));
    }
    min
}

/// Untangling measure: the sum over the eight corners and the centre of min(0, normalised
/// Jacobian - `target`) (0 for a hex whose corners all reach `target`, negative otherwise).
pub fn hex_tangle(p: &[V3; 8], target: f64) -> f64 {
    hex_tangle_and_sj(p, target).0
}

/// [`hex_tangle`] and [`hex_scaled_jacobian`] of one hex, its Jacobians taken once.
pub fn hex_tangle_and_sj(p: &[V3; 8], target: f64) -> (f64, f64) {
    let (corners, centre) = hex_jacobians(p);
    let sj = corners
        .iter()
        .fold(f64::INFINITY, |m, &j| m.min(j))
        .min(centre);
    let tangle =
        corners.iter().fold(0.0, |t, &j| t + (j - target).min(0.0)) + (sj - target).min(0.0);
    (tangle, sj)
}

pub fn hex_min_edge(p: &[V3; 8]) -> f64 {
    HEX_EDGES
        .iter()
        .map(|e| dist(p[e[0]], p[e[1]]))
        .fold(f64::INFINITY, f64::min)
}

fn hex_edge_ratio(p: &[V3; 8]) -> f64 {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for e in HEX_EDGES {
        let l = dist(p[e[0]], p[e[1]]);
        lo = lo.min(l);
        hi = hi.max(l);
    }
    if lo > 0.0 {
        hi / lo
    } else {
        f64::INFINITY
    }
}

/// Volume (8 tetrahedra about the centroid) over the largest face area: LS-DYNA's solid length.
fn hex_char_length(p: &[V3; 8]) -> f64 {
    const FACES: [[usize; 4]; 6] = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 4, 7, 3],
        [1, 2, 6, 5],
    ];
    let mut c = [0.0; 3];
    for q in p {
        for a in 0..3 {
            c[a] += q[a] / 8.0;
        }
    }
    let mut vol = 0.0;
    let mut amax = 0.0f64;
    for f in FACES {
        let [a, b, cc, d] = f.map(|i| p[i]);
        let area = 0.5 * norm(cross(sub(cc, a), sub(d, b)));
        amax = amax.max(area);
        vol += det3(sub(a, c), sub(b, c), sub(cc, c)) / 6.0;
        vol += det3(sub(a, c), sub(cc, c), sub(d, c)) / 6.0;
    }
    if amax > 0.0 {
        vol / amax
    } else {
        0.0
    }
}

/// Measured quality of a built body.
#[derive(Clone, Debug, Default, Serialize)]
pub struct BodyReport {
    pub grid_mm: f64,
    pub nodes: usize,
    pub hex8: usize,
    pub quad4: usize,
    pub penta6: usize,
    pub tet4: usize,
    pub inverted: usize,
    pub min_scaled_jacobian: f64,
    pub p05_scaled_jacobian: f64,
    pub median_scaled_jacobian: f64,
    /// Skin quads with a corner folded (Verdict scaled Jacobian <= 0), and the least skin scaled
    /// Jacobian.
    pub skin_inverted: usize,
    pub min_skin_scaled_jacobian: f64,
    /// Skin quads whose normal points into their hex instead of out of it (or that share no hex
    /// face).
    pub skin_misoriented: usize,
    /// Solids below 0.2 and below 0.3.
    pub below_0_2: usize,
    pub below_0_3: usize,
    pub min_edge_mm: f64,
    pub max_edge_ratio: f64,
    /// Smallest explicit time step (LS-DYNA solid length over the part's wave speed), ms.
    pub min_time_step_ms: f64,
    /// Largest distance from a skin vertex outside the mittens to the mesh's outer surface, mm.
    pub skin_to_mesh_mm: f64,
    /// Largest distance from an outer mesh node outside the mittens to the skin, mm.
    pub mesh_to_skin_mm: f64,
    /// Where the worst solid lies (its centroid).
    pub worst_at: [f64; 3],
    /// The skin vertex farthest from the mesh (outside the mittens).
    pub skin_worst_at: [f64; 3],
    /// Largest distance to the mesh's outer surface from a vertex of the closed mouth and eyes
    /// (the caps and the skin within 20 mm of a removed pocket vertex), mm.
    pub closed_pockets_to_mesh_mm: f64,
}

/// Wave speed of a linear elastic material (mm/ms) from E (GPa), nu and rho (kg/mm^3).
fn wave_speed(e: f64, nu: f64, rho: f64) -> f64 {
    (e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu) * rho)).sqrt()
}

pub fn report(model: &FeModel, d: &Domain, h: f64) -> BodyReport {
    let index: std::collections::HashMap<u64, usize> = model
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.id, i))
        .collect();
    let pos = |id: u64| index.get(&id).map(|&i| model.nodes[i].pos);
    let mut sj = Vec::new();
    let mut r = BodyReport {
        grid_mm: h,
        nodes: model.nodes.len(),
        hex8: model.count(ElementKind::Hex8),
        quad4: model.count(ElementKind::Quad4),
        penta6: model.count(ElementKind::Penta6),
        tet4: model.count(ElementKind::Tet4),
        min_edge_mm: f64::INFINITY,
        min_time_step_ms: f64::INFINITY,
        min_scaled_jacobian: f64::INFINITY,
        min_skin_scaled_jacobian: f64::INFINITY,
        ..BodyReport::default()
    };
    let speed: std::collections::HashMap<u64, f64> = model
        .parts
        .iter()
        .filter_map(|p| {
            let m = model.material(p.material)?;
            Some((
                p.id,
                wave_speed(m.youngs_modulus?, m.poisson_ratio?, m.density?),
            ))
        })
        .collect();
    let mut skin_tris = Vec::new();
    for e in &model.elements {
        match e.kind {
            ElementKind::Hex8 => {
                let mut p = [[0.0; 3]; 8];
                for (q, id) in p.iter_mut().zip(e.node_ids()) {
                    *q = pos(*id).unwrap_or([0.0; 3]);
                }
                let q = hex_scaled_jacobian(&p);
                if q <= 0.0 {
                    r.inverted += 1;
                }
                if q < r.min_scaled_jacobian {
                    r.min_scaled_jacobian = q;
                    let mut c = [0.0; 3];
                    for x in &p {
                        for a in 0..3 {
                            c[a] += x[a] / 8.0;
                        }
                    }
                    r.worst_at = c;
                }
                sj.push(q);
                r.min_edge_mm = r.min_edge_mm.min(hex_min_edge(&p));
                r.max_edge_ratio = r.max_edge_ratio.max(hex_edge_ratio(&p));
                if let Some(c) = speed.get(&e.part) {
                    r.min_time_step_ms = r.min_time_step_ms.min(hex_char_length(&p) / c);
                }
            }
            ElementKind::Quad4 => {
                let n = e.node_ids();
                let mut p = [[0.0; 3]; 4];
                for (q, id) in p.iter_mut().zip(n) {
                    *q = pos(*id).unwrap_or([0.0; 3]);
                }
                let q = quad_scaled_jacobian(&p);
                if q <= 0.0 {
                    r.skin_inverted += 1;
                }
                r.min_skin_scaled_jacobian = r.min_skin_scaled_jacobian.min(q);
                skin_tris.push([n[0], n[1], n[2]]);
                skin_tris.push([n[0], n[2], n[3]]);
            }
            _ => {}
        }
    }
    r.skin_misoriented = misoriented_skin(model, &pos);
    sj.sort_by(f64::total_cmp);
    r.below_0_2 = sj.iter().filter(|&&q| q < 0.2).count();
    r.below_0_3 = sj.iter().filter(|&&q| q < 0.3).count();
    r.p05_scaled_jacobian = sj.get(sj.len() / 20).copied().unwrap_or(0.0);
    r.median_scaled_jacobian = sj.get(sj.len() / 2).copied().unwrap_or(0.0);
    // Skin distance, both ways, outside the mittens.
    let in_mitten = |p: V3| d.mittens.iter().any(|c| c.sd(p) > -h);
    let verts: Vec<V3> = model.nodes.iter().map(|n| n.pos).collect();
    let tris: Vec<[u32; 3]> = skin_tris
        .iter()
        .filter_map(|t| {
            Some([
                *index.get(&t[0])? as u32,
                *index.get(&t[1])? as u32,
                *index.get(&t[2])? as u32,
            ])
        })
        .collect();
    let mut outer_nodes: Vec<u32> = tris.iter().flatten().copied().collect();
    outer_nodes.sort_unstable();
    outer_nodes.dedup();
    for &n in &outer_nodes {
        let p = verts[n as usize];
        if !in_mitten(p) {
            r.mesh_to_skin_mm = r.mesh_to_skin_mm.max(d.skin.closest(p).1);
        }
    }
    let mesh_surface = Surface::new(verts, tris, (2.0 * h).max(10.0));
    for &v in &d.skin.vertices {
        if !in_mitten(v) {
            let dd = mesh_surface.closest(v).1;
            if dd > r.skin_to_mesh_mm {
                r.skin_to_mesh_mm = dd;
                r.skin_worst_at = v;
            }
            if d.pockets
                .removed
                .iter()
                .any(|&q| super::geom::dist(q, v) <= 20.0)
            {
                r.closed_pockets_to_mesh_mm = r.closed_pockets_to_mesh_mm.max(dd);
            }
        }
    }
    r
}

/// Skin quads whose normal does not point out of the hex they cap: the quad's centre normal
/// (diagonals' cross product) against the direction from the hex's centroid to the quad's.
/// A quad that caps no hex counts too.
fn misoriented_skin(model: &FeModel, pos: &dyn Fn(u64) -> Option<V3>) -> usize {
    use std::collections::{HashMap, HashSet};
    let quads: Vec<[u64; 4]> = model
        .elements
        .iter()
        .filter(|e| e.kind == ElementKind::Quad4)
        .map(|e| {
            let n = e.node_ids();
            [n[0], n[1], n[2], n[3]]
        })
        .collect();
    let skin_nodes: HashSet<u64> = quads.iter().flatten().copied().collect();
    let key = |f: [u64; 4]| {
        let mut k = f;
        k.sort_unstable();
        k
    };
    let mut capped: HashMap<[u64; 4], u64> = HashMap::new();
    for e in model
        .elements
        .iter()
        .filter(|e| e.kind == ElementKind::Hex8)
    {
        let n = e.node_ids();
        for f in ElementKind::Hex8.faces() {
            let face = [n[f[0]], n[f[1]], n[f[2]], n[f[3]]];
            if face.iter().all(|id| skin_nodes.contains(id)) {
                capped.insert(key(face), e.id);
            }
        }
    }
    let elements: HashMap<u64, &crate::model::Element> =
        model.elements.iter().map(|e| (e.id, e)).collect();
    let centroid = |ids: &[u64]| -> Option<V3> {
        let mut c = [0.0; 3];
        for &id in ids {
            let p = pos(id)?;
            for a in 0..3 {
                c[a] += p[a] / ids.len() as f64;
            }
        }
        Some(c)
    };
    quads
        .iter()
        .filter(|q| {
            let ok = (|| {
                let hex = elements.get(capped.get(&key(**q))?)?;
                let p = q.map(|id| pos(id).unwrap_or([0.0; 3]));
                let n = cross(sub(p[2], p[0]), sub(p[3], p[1]));
                let out = sub(centroid(&q[..])?, centroid(hex.node_ids())?);
                Some(dot(n, out) > 0.0)
            })();
            ok != Some(true)
        })
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> [V3; 8] {
        crate::model::UNIT_HEX
    }

    #[test]
    fn cube_is_perfect_and_inverted_is_negative() {
        assert!((hex_scaled_jacobian(&cube()) - 1.0).abs() < 1e-12);
        let mut p = cube();
        p.swap(4, 0);
        assert!(hex_scaled_jacobian(&p) < 0.0);
        assert!((hex_char_length(&cube()) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn quad_scaled_jacobian_is_verdicts() {
        let square = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ];
        let folded = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.2, 0.2, 0.1],
            [0.0, 1.0, 0.0],
        ];
        let warped = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.3],
            [1.2, 0.9, -0.2],
            [0.1, 1.0, 0.4],
        ];
        assert!((quad_scaled_jacobian(&square) - 1.0).abs() < 1e-12);
        assert!(quad_scaled_jacobian(&folded) < 0.0);
        for p in [square, folded, warped] {
            let v = crate::quality::element_quality(ElementKind::Quad4, &p)
                .expect("quad")
                .scaled_jacobian;
            assert!((quad_scaled_jacobian(&p) - v).abs() < 1e-12, "{p:?}: {v}");
        }
    }

    #[test]
    fn sheared_cube() {
        let mut p = cube();
        for q in p.iter_mut().skip(4) {
            q[0] += 1.0;
        }
        let s = hex_scaled_jacobian(&p);
        assert!((s - 1.0 / 2f64.sqrt()).abs() < 1e-9, "{s}");
    }
}
