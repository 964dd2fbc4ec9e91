//! Contact penetration after a pose: how many nodes of a contact's slave side lie inside the
//! solids of its master side, and how deep (the distance to the master side's outer surface).
//! LS-DYNA moves such nodes out at the start of a run (and warns), so a positioned model should have
//! few and shallow ones: a joint space riding on one bone must not be swept into the other.

use std::collections::{HashMap, HashSet};

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use serde::Serialize;

use crate::io::keyword::ContactSides;
use crate::model::vec3::{cross, dot, norm, sub, V3};
use crate::model::{ElementKind, FeModel};

/// What one contact's slave side does inside its master side.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Penetration {
    pub title: String,
    pub contact_id: Option<u64>,
    /// Slave nodes deeper than the tolerance.
    pub nodes: usize,
    /// The deepest, mm, and its node id (0 and `None` when there is none).
    pub deepest_mm: f64,
    pub deepest_node: Option<u64>,
}

/// Hexahedron as six tetrahedra around the diagonal 0-6, and its faces (LS-DYNA order).
const HEX_TETS: [[usize; 4]; 6] = [
    [0, 1, 2, 6],
    [0, 2, 3, 6],
    [0, 3, 7, 6],
    [0, 7, 4, 6],
    [0, 4, 5, 6],
    [0, 5, 1, 6],
];
const HEX_FACES: [&[usize]; 6] = [
    &[0, 3, 2, 1],
    &[4, 5, 6, 7],
    &[0, 1, 5, 4],
    &[2, 3, 7, 6],
    &[0, 4, 7, 3],
    &[1, 2, 6, 5],
];
/// LS-DYNA penta6 (quad n1..n4, n5 above n1-n2, n6 above n3-n4): tetrahedra and faces.
const PENTA_TETS: [[usize; 4]; 3] = [[1, 0, 4, 2], [0, 4, 2, 3], [4, 2, 3, 5]];
const PENTA_FACES: [&[usize]; 5] = [
    &[0, 1, 2, 3],
    &[0, 4, 1],
    &[3, 2, 5],
    &[0, 3, 5, 4],
    &[1, 4, 5, 2],
];
const TET_TETS: [[usize; 4]; 1] = [[0, 1, 2, 3]];
const TET_FACES: [&[usize]; 4] = [&[0, 1, 2], &[0, 1, 3], &[1, 2, 3], &[0, 2, 3]];

/// Penetrations of every contact in `contacts` with the nodes at `x` (aligned with the model's
/// nodes); a slave node counts when it lies deeper than `tol` (mm). Slave nodes that also belong to
/// the master side (tied) are left out, as are contacts whose master side has no solid.
pub fn penetrations(
    model: &FeModel,
    contacts: &[ContactSides],
    x: &[[f64; 3]],
    tol: f64,
) -> Vec<Penetration> {
    let index = model.node_index();
    contacts
        .iter()
        .map(|c| {
            let mut out = Penetration {
                title: c.title.clone(),
                contact_id: c.id,
                nodes: 0,
                deepest_mm: 0.0,
                deepest_node: None,
            };
            for (i, _, depth) in inside(model, &index, c, x) {
                if depth > tol {
                    out.nodes += 1;
                    if depth > out.deepest_mm {
                        out.deepest_mm = depth;
                        out.deepest_node = Some(model.nodes[i].id);
                    }
                }
            }
            out
        })
        .collect()
}

/// Move the slave nodes of each master side of `solids` (built from a model's contacts with
/// [`MasterSolid::new`], and taken as they lie: their own nodes should not be among those that
/// move) that lie inside it (deeper than `tol`) and that `movable` allows to move out onto its outer
/// surface (the nearest point of it), side by side in order. The nodes that moved with the unit
/// direction each moved in (the surface's outward normal there), by node index, each once (the last
/// move).
pub fn push_out(
    solids: &[MasterSolid],
    x: &mut [[f64; 3]],
    movable: &[bool],
    tol: f64,
) -> Vec<(usize, [f64; 3])> {
    let mut moved = HashMap::new();
    for solid in solids {
        solid.push_out(x, movable, tol, &mut moved);
    }
    by_node(moved)
}

fn by_node(moved: HashMap<usize, [f64; 3]>) -> Vec<(usize, [f64; 3])> {
    let mut out: Vec<(usize, [f64; 3])> = moved.into_iter().collect();
    out.sort_unstable_by_key(|m| m.0);
    out
}

/// The slave nodes of contact `c` inside its master side's solids at `x`: (node index, the nearest
/// point of the master side's outer surface, the distance to it), by node index.
fn inside(
    model: &FeModel,
    index: &HashMap<u64, usize>,
    c: &ContactSides,
    x: &[[f64; 3]],
) -> Vec<(usize, V3, f64)> {
    let Some(solid) = MasterSolid::new(model, index, c, x) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for &i in &solid.slave_nodes {
        // Positions shorter than the model (not the model's): the node is not checked.
        let Some(&p) = x.get(i) else { continue };
        if let Some((q, depth)) = solid.depth(p) {
            out.push((i, q, depth));
        }
    }
    out
}

/// The master side of one contact as it lies at the positions it was built from: its solids split
/// into tetrahedra and its outer surface into triangles, each found by a k-d tree, and the slave
/// side's nodes that are not also master nodes.
pub struct MasterSolid {
    tets: Vec<[V3; 4]>,
    tet_tree: ImmutableKdTree<f64, 3>,
    /// The largest distance from a tetrahedron's centre to its corners.
    reach: f64,
    triangles: Vec<[V3; 3]>,
    tri_tree: ImmutableKdTree<f64, 3>,
    tri_reach: f64,
    /// Node indices, ascending.
    pub slave_nodes: Vec<usize>,
}

impl MasterSolid {
    /// `None` when the master side has no solid (or none whose nodes resolve).
    pub fn new(
        model: &FeModel,
        index: &HashMap<u64, usize>,
        c: &ContactSides,
        x: &[[f64; 3]],
    ) -> Option<Self> {
        let at = |id: &u64| index.get(id).and_then(|&i| x.get(i).map(|p| (i, *p)));
        let master: HashSet<u64> = c.master.iter().copied().collect();
        let slave: HashSet<u64> = c.slave.iter().copied().collect();
        let mut tets: Vec<[V3; 4]> = Vec::new();
        let mut faces: HashMap<Vec<usize>, Vec<V3>> = HashMap::new();
        let mut master_nodes: HashSet<usize> = HashSet::new();
        for e in model.elements.iter().filter(|e| master.contains(&e.part)) {
            let (split, sides): (&[[usize; 4]], &[&[usize]]) = match e.kind {
                ElementKind::Hex8 => (&HEX_TETS, &HEX_FACES),
                ElementKind::Penta6 => (&PENTA_TETS, &PENTA_FACES),
                ElementKind::Tet4 => (&TET_TETS, &TET_FACES),
                _ => continue,
            };
            let Some(nodes) = e.node_ids().iter().map(at).collect::<Option<Vec<_>>>() else {
                continue;
            };
            master_nodes.extend(nodes.iter().map(|n| n.0));
            for t in split {
                tets.push(t.map(|k| nodes[k].1));
            }
            for f in sides {
                let mut key: Vec<usize> = f.iter().map(|&k| nodes[k].0).collect();
                key.sort_unstable();
                // A face two solids share is inside: seen twice, it goes.
                if faces.remove(&key).is_none() {
                    faces.insert(key, f.iter().map(|&k| nodes[k].1).collect());
                }
            }
        }
        if tets.is_empty() {
            return None;
        }
        let mut slave_nodes: Vec<usize> = model
            .elements
            .iter()
            .filter(|e| slave.contains(&e.part))
            .flat_map(|e| e.node_ids().iter().filter_map(|id| index.get(id).copied()))
            .filter(|i| !master_nodes.contains(i))
            .collect();
        slave_nodes.sort_unstable();
        slave_nodes.dedup();
        let mut triangles: Vec<[V3; 3]> = Vec::new();
        let mut face_list: Vec<(&Vec<usize>, &Vec<V3>)> = faces.iter().collect();
        face_list.sort_unstable_by(|a, b| a.0.cmp(b.0));
        for (_, f) in face_list {
            for k in 1..f.len() - 1 {
                triangles.push([f[0], f[k], f[k + 1]]);
            }
        }
        let centre = |p: &[V3]| -> V3 {
            let s = p
                .iter()
                .fold([0.0; 3], |a, q| [a[0] + q[0], a[1] + q[1], a[2] + q[2]]);
            s.map(|v| v / p.len() as f64)
        };
        let reach_of = |corners: &[V3], c: &V3| {
            corners
                .iter()
                .map(|p| norm(sub(*p, *c)))
                .fold(0.0, f64::max)
        };
        let tet_centres: Vec<V3> = tets.iter().map(|t| centre(t)).collect();
        let reach = tets
            .iter()
            .zip(&tet_centres)
            .map(|(t, c)| reach_of(t, c))
            .fold(0.0, f64::max);
        let tri_centres: Vec<V3> = triangles.iter().map(|t| centre(t)).collect();
        let tri_reach = triangles
            .iter()
            .zip(&tri_centres)
            .map(|(t, c)| reach_of(t, c))
            .fold(0.0, f64::max);
        Some(MasterSolid {
            tet_tree: ImmutableKdTree::new_from_slice(&tet_centres),
            tets,
            reach,
            tri_tree: ImmutableKdTree::new_from_slice(&tri_centres),
            triangles,
            tri_reach,
            slave_nodes,
        })
    }

    /// Move the slave nodes deeper inside than `tol` that `movable` allows onto the nearest point
    /// of the outer surface, recording in `moved` the unit direction each moved in.
    fn push_out(
        &self,
        x: &mut [[f64; 3]],
        movable: &[bool],
        tol: f64,
        moved: &mut HashMap<usize, [f64; 3]>,
    ) {
        for &i in &self.slave_nodes {
            if !movable.get(i).copied().unwrap_or(false) {
                continue;
            }
            let Some(&p) = x.get(i) else { continue };
            if let Some((q, depth)) = self.depth(p).filter(|&(_, d)| d > tol) {
                x[i] = q;
                moved.insert(i, sub(q, p).map(|v| v / depth));
            }
        }
    }

    /// Whether `p` lies in a solid of the master side (boundary included).
    pub fn contains(&self, p: V3) -> bool {
        self.tet_tree
            .within_unsorted::<SquaredEuclidean>(&p, self.reach * self.reach)
            .iter()
            .any(|n| in_tet(&self.tets[n.item as usize], p))
    }

    /// For `p` inside the master side: the nearest point of its outer surface and the distance to
    /// it; `None` outside.
    pub fn depth(&self, p: V3) -> Option<(V3, f64)> {
        if !self.contains(p) || self.triangles.is_empty() {
            return None;
        }
        // The nearest outer face: among the triangles whose centres lie within the nearest
        // centre's distance plus the largest triangle's reach.
        let near = self.tri_tree.nearest_one::<SquaredEuclidean>(&p);
        let r = near.distance.sqrt() + 2.0 * self.tri_reach;
        let mut found = self.tri_tree.within_unsorted::<SquaredEuclidean>(&p, r * r);
        found.sort_unstable_by_key(|n| n.item);
        let best = found
            .iter()
            .map(|n| {
                let q = closest_on_triangle(p, &self.triangles[n.item as usize]);
                (norm(sub(p, q)), q)
            })
            .fold((f64::INFINITY, p), |a, b| if b.0 < a.0 { b } else { a });
        Some((best.1, best.0))
    }
}

fn det(a: V3, b: V3, c: V3, d: V3) -> f64 {
    dot(sub(b, a), cross(sub(c, a), sub(d, a)))
}

/// Whether `p` lies in the tetrahedron (either orientation, boundary included).
fn in_tet(t: &[V3; 4], p: V3) -> bool {
    let v = det(t[0], t[1], t[2], t[3]);
    if v == 0.0 {
        return false;
    }
    let eps = -1e-12 * v.abs();
    [
        det(p, t[1], t[2], t[3]),
        det(t[0], p, t[2], t[3]),
        det(t[0], t[1], p, t[3]),
        det(t[0], t[1], t[2], p),
    ]
    .iter()
    .all(|&s| s * v.signum() >= eps)
}

/// The point of a triangle nearest to `p` (Ericson, Real-Time Collision Detection, 5.1.5).
fn closest_on_triangle(p: V3, t: &[V3; 3]) -> V3 {
    let (a, b, c) = (t[0], t[1], t[2]);
    let (ab, ac, ap) = (sub(b, a), sub(c, a), sub(p, a));
    let (d1, d2) = (dot(ab, ap), dot(ac, ap));
    let lerp2 = |u: f64, v: f64| {
        [
            a[0] + u * ab[0] + v * ac[0],
            a[1] + u * ab[1] + v * ac[1],
            a[2] + u * ab[2] + v * ac[2],
        ]
    };
    if d1 <= 0.0 && d2 <= 0.0 {
        a
    } else {
        let bp = sub(p, b);
        let (d3, d4) = (dot(ab, bp), dot(ac, bp));
        let cp = sub(p, c);
        let (d5, d6) = (dot(ab, cp), dot(ac, cp));
        let (vc, vb, va) = (d1 * d4 - d3 * d2, d5 * d2 - d1 * d6, d3 * d6 - d5 * d4);
        if d3 >= 0.0 && d4 <= d3 {
            b
        } else if d6 >= 0.0 && d5 <= d6 {
            c
        } else if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            lerp2(d1 / (d1 - d3), 0.0)
        } else if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            lerp2(0.0, d2 / (d2 - d6))
        } else if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            [
                b[0] + w * (c[0] - b[0]),
                b[1] + w * (c[1] - b[1]),
                b[2] + w * (c[2] - b[2]),
            ]
        } else {
            let denom = 1.0 / (va + vb + vc);
            lerp2(vb * denom, vc * denom)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Element, Node, Part, PartKind};

    /// A unit-10 cube (master, part 1) and a slave hex (part 2) on top of it sharing no nodes.
    #[test]
    fn nodes_inside_move_out_to_the_nearest_face_and_held_ones_stay() {
        let mut m = cubes(0.0);
        m.nodes[8].pos = [5.0, 5.0, 7.5]; // 2.5 under the top face
        m.nodes[9].pos = [9.0, 5.0, 6.0]; // 1.0 inside the side face x = 10
        m.nodes[10].pos = [5.0, 5.0, 9.0];
        let mut x = m.positions();
        let mut movable = vec![true; x.len()];
        movable[10] = false;
        let index = m.node_index();
        let solids: Vec<MasterSolid> = sides()
            .iter()
            .filter_map(|c| MasterSolid::new(&m, &index, c, &x))
            .collect();
        let moved = push_out(&solids, &mut x, &movable, 1e-6);
        assert_eq!(moved.len(), 2);
        assert_eq!(moved[0].0, 8);
        assert!((0..3).all(|c| (moved[0].1[c] - [0.0, 0.0, 1.0][c]).abs() < 1e-12));
        assert!(
            (0..3).all(|c| (x[8][c] - [5.0, 5.0, 10.0][c]).abs() < 1e-12),
            "{:?}",
            x[8]
        );
        assert!(
            (0..3).all(|c| (x[9][c] - [10.0, 5.0, 6.0][c]).abs() < 1e-12),
            "{:?}",
            x[9]
        );
        assert!((0..3).all(|c| (moved[1].1[c] - [1.0, 0.0, 0.0][c]).abs() < 1e-12));
        assert_eq!(x[10], [5.0, 5.0, 9.0]);
        let left = &penetrations(&m, &sides(), &x, 1e-6)[0];
        assert_eq!((left.nodes, left.deepest_node), (1, Some(11)));
    }

    fn cubes(sink: f64) -> FeModel {
        let mut m = FeModel::default();
        let corners = |z0: f64| {
            [
                [0.0, 0.0, z0],
                [10.0, 0.0, z0],
                [10.0, 10.0, z0],
                [0.0, 10.0, z0],
                [0.0, 0.0, z0 + 10.0],
                [10.0, 0.0, z0 + 10.0],
                [10.0, 10.0, z0 + 10.0],
                [0.0, 10.0, z0 + 10.0],
            ]
        };
        for (k, p) in corners(0.0)
            .into_iter()
            .chain(corners(10.0 - sink))
            .enumerate()
        {
            m.nodes.push(Node {
                id: k as u64 + 1,
                pos: p,
            });
        }
        for (id, part, first) in [(1u64, 1u64, 1u64), (2, 2, 9)] {
            m.elements.push(Element {
                id,
                part,
                kind: ElementKind::Hex8,
                nodes: std::array::from_fn(|k| first + k as u64),
            });
            m.parts.push(Part {
                id: part,
                kind: PartKind::Flesh,
                ..Part::default()
            });
        }
        m
    }

    fn sides() -> Vec<ContactSides> {
        vec![ContactSides {
            keyword: "*CONTACT_AUTOMATIC_SURFACE_TO_SURFACE".into(),
            id: None,
            title: "test".into(),
            slave: vec![2],
            master: vec![1],
        }]
    }

    #[test]
    fn nodes_pushed_into_a_cube_are_found_at_their_depth() {
        // Touching cubes: the slave's bottom face lies on the master's top face.
        let m = cubes(0.0);
        assert_eq!(penetrations(&m, &sides(), &m.positions(), 1e-6)[0].nodes, 0);
        // Pushed 4 mm in: its bottom corners lie on the master's side faces, depth 0.
        let m = cubes(4.0);
        assert_eq!(penetrations(&m, &sides(), &m.positions(), 1e-6)[0].nodes, 0);
        // A bottom node moved into the middle of the cube's top face and down by 2.5.
        let mut m = cubes(0.0);
        m.nodes[8].pos = [5.0, 5.0, 7.5];
        let r = &penetrations(&m, &sides(), &m.positions(), 1e-6)[0];
        assert_eq!(r.nodes, 1);
        assert!((r.deepest_mm - 2.5).abs() < 1e-12, "{}", r.deepest_mm);
        assert_eq!(r.deepest_node, Some(9));
        // Nearer a side face than the top: the depth is the distance to that side.
        m.nodes[8].pos = [1.0, 5.0, 6.0];
        let r = &penetrations(&m, &sides(), &m.positions(), 1e-6)[0];
        assert!((r.deepest_mm - 1.0).abs() < 1e-12, "{}", r.deepest_mm);
        // Outside: none.
        m.nodes[8].pos = [5.0, 5.0, 10.5];
        let r = &penetrations(&m, &sides(), &m.positions(), 1e-6)[0];
        assert_eq!((r.nodes, r.deepest_node), (0, None));
    }

    #[test]
    fn too_few_positions_check_what_they_cover_and_never_panic() {
        let mut m = cubes(0.0);
        m.nodes[8].pos = [5.0, 5.0, 7.5];
        let x = m.positions();
        // The master cube's nodes only: its solids are there, no slave node is.
        let r = &penetrations(&m, &sides(), &x[..8], 1e-6)[0];
        assert_eq!(r.nodes, 0);
        assert_eq!(penetrations(&m, &sides(), &[], 1e-6)[0].nodes, 0);
    }

    #[test]
    fn a_tied_node_is_left_out() {
        let mut m = cubes(0.0);
        // The slave hex uses the cube's node 5 (inside? on its surface) and node 1 moved in.
        m.elements[1].nodes[0] = 5;
        m.nodes[8].pos = [5.0, 5.0, 5.0];
        let r = &penetrations(&m, &sides(), &m.positions(), 1e-6)[0];
        // Node 9 is no longer used; node 5 belongs to the master: nothing counts.
        assert_eq!(r.nodes, 0);
    }
}
