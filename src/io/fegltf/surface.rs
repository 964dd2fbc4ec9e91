//! The display surface of a model: per part, the outer surface of its solids and its shells as
//! triangles, plus its beams as line segments, all as indices into `FeModel::nodes`.
//!
//! "Outer" is per part: a solid face is on the surface when no other solid element *of the same part*
//! has the same corner set. Each part is then closed on its own, which is what a viewer that hides
//! parts needs. Faces are oriented outward (counter-clockwise seen from outside) for a positively
//! oriented element; an element of negative volume has its faces reversed, so the display stays
//! outward even for inverted elements. Triangles that repeat a node (degenerate elements) are dropped.

use std::collections::HashMap;

use crate::model::vec3::{cross, dot, sub, V3};
use crate::model::{ElementKind, FeModel};

/// The triangles and line segments of one part, as node indices (into `FeModel::nodes`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct PartSurface {
    /// The part id.
    pub part: u64,
    /// Counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
    /// One segment per beam.
    pub lines: Vec<[u32; 2]>,
}

/// Six times the signed volume enclosed by triangles (divergence theorem), positive for a closed
/// surface oriented outward. Indices beyond `positions` count as the origin.
pub fn six_signed_volume(positions: &[V3], triangles: &[[u32; 3]]) -> f64 {
    six_signed_volume_about(positions, triangles, [0.0; 3])
}

fn six_signed_volume_about(positions: &[V3], triangles: &[[u32; 3]], origin: V3) -> f64 {
    let at = |i: u32| sub(positions.get(i as usize).copied().unwrap_or(origin), origin);
    triangles
        .iter()
        .map(|t| dot(at(t[0]), cross(at(t[1]), at(t[2]))))
        .sum()
}

/// A polygon of up to 4 node indices.
#[derive(Clone, Copy, Default)]
struct Face {
    corners: [u32; 4],
    len: usize,
}

impl Face {
    fn corners(&self) -> &[u32] {
        self.corners.get(..self.len).unwrap_or(&[])
    }

    /// The sorted corner set, which two elements sharing the face agree on.
    fn key(&self) -> (u64, u64) {
        let mut k = [u32::MAX; 4];
        for (k, &c) in k.iter_mut().zip(self.corners()) {
            *k = c;
        }
        k.sort_unstable();
        let pair = |a: u32, b: u32| (u64::from(a) << 32) | u64::from(b);
        (pair(k[0], k[1]), pair(k[2], k[3]))
    }

    fn reverse(&mut self) {
        if let Some(c) = self.corners.get_mut(..self.len) {
            c.reverse();
        }
    }
}

/// A face's corners without repeats of the previous corner (cyclically): the face a degenerate
/// element really has (`a b c c` is the triangle `a b c`, `a a b b` is no face at all).
fn polygon(corners: impl IntoIterator<Item = u32>) -> Face {
    let mut f = Face::default();
    for c in corners {
        if f.corners().last() != Some(&c) && f.len < 4 {
            f.corners[f.len] = c;
            f.len += 1;
        }
    }
    while f.len > 1 && f.corners().first() == f.corners().last() {
        f.len -= 1;
    }
    f
}

/// Node id to index in `FeModel::nodes`: a table when the ids are dense enough (the usual case, and
/// far faster on big models), a hash map otherwise. With duplicate ids the first node wins.
enum NodeIndex {
    Dense(Vec<u32>),
    Map(HashMap<u64, u32>),
}

impl NodeIndex {
    fn new(model: &FeModel) -> Self {
        let n = model.nodes.len().min(u32::MAX as usize - 1);
        let nodes = model.nodes.get(..n).unwrap_or(&[]);
        let max = nodes.iter().map(|x| x.id).max().unwrap_or(0);
        match usize::try_from(max) {
            Ok(max) if max <= 4 * n + 1024 => {
                let mut table = vec![u32::MAX; max + 1];
                for (i, x) in nodes.iter().enumerate().rev() {
                    if let Some(slot) = table.get_mut(x.id as usize) {
                        *slot = i as u32;
                    }
                }
                NodeIndex::Dense(table)
            }
            _ => {
                let mut map = HashMap::new();
                map.reserve(n);
                for (i, x) in nodes.iter().enumerate() {
                    map.entry(x.id).or_insert(i as u32);
                }
                NodeIndex::Map(map)
            }
        }
    }

    fn get(&self, id: u64) -> Option<u32> {
        match self {
            NodeIndex::Dense(t) => usize::try_from(id)
                .ok()
                .and_then(|i| t.get(i))
                .copied()
                .filter(|&i| i != u32::MAX),
            NodeIndex::Map(m) => m.get(&id).copied(),
        }
    }
}

/// Split a polygon (3 or 4 corners) into triangles, dropping those that repeat a node. A quad is
/// split along the diagonal through its lowest node index, so the two elements that share a face
/// split it the same way.
fn triangulate(corners: &[u32], out: &mut Vec<[u32; 3]>) {
    let mut push = |t: [u32; 3]| {
        if t[0] != t[1] && t[1] != t[2] && t[0] != t[2] {
            out.push(t);
        }
    };
    match *corners {
        [a, b, c] => push([a, b, c]),
        [a, b, c, d] => {
            if a.min(c) <= b.min(d) {
                push([a, b, c]);
                push([a, c, d]);
            } else {
                push([b, c, d]);
                push([b, d, a]);
            }
        }
        _ => {}
    }
}

/// Every part's surface, in the order of `model.parts`. Elements whose part is not defined, or that
/// refer to a node that is not defined, are not drawn. With duplicate node ids the first node wins.
pub fn part_surfaces(model: &FeModel) -> Vec<PartSurface> {
    let node_index = NodeIndex::new(model);
    let mut by_part: HashMap<u64, Vec<usize>> = HashMap::new();
    for (i, e) in model.elements.iter().enumerate() {
        by_part.entry(e.part).or_default().push(i);
    }
    let positions: Vec<V3> = model.nodes.iter().map(|n| n.pos).collect();
    model
        .parts
        .iter()
        .map(|p| {
            let elements = by_part.get(&p.id).map_or(&[][..], |v| v.as_slice());
            part_surface(model, p.id, elements, &node_index, &positions)
        })
        .collect()
}

fn part_surface(
    model: &FeModel,
    part: u64,
    elements: &[usize],
    node_index: &NodeIndex,
    positions: &[V3],
) -> PartSurface {
    let mut surface = PartSurface {
        part,
        ..PartSurface::default()
    };
    // Solid faces in element order, and their corner-set keys (sorted later to find the unshared).
    let mut faces: Vec<Face> = Vec::new();
    let mut keys: Vec<((u64, u64), usize)> = Vec::new();
    let mut scratch: Vec<[u32; 3]> = Vec::with_capacity(12);
    for e in elements.iter().filter_map(|&i| model.elements.get(i)) {
        let ids = e.node_ids();
        let mut idx = [0u32; 8];
        let mut resolved = 0;
        for (slot, id) in idx.iter_mut().zip(ids) {
            let Some(i) = node_index.get(*id) else { break };
            *slot = i;
            resolved += 1;
        }
        if resolved < ids.len() {
            continue;
        }
        let idx = idx.get(..resolved).unwrap_or(&[]);
        match e.kind {
            ElementKind::Beam2 => {
                if let [a, b] = *idx {
                    if a != b {
                        surface.lines.push([a, b]);
                    }
                }
            }
            ElementKind::Quad4 | ElementKind::Tri3 => triangulate(idx, &mut surface.triangles),
            ElementKind::Hex8 | ElementKind::Penta6 | ElementKind::Tet4 => {
                let mut own = [Face::default(); 6];
                let mut count = 0;
                for f in e.kind.faces() {
                    let p = polygon(f.iter().filter_map(|&c| idx.get(c).copied()));
                    if let (true, Some(slot)) = (p.len >= 3, own.get_mut(count)) {
                        *slot = p;
                        count += 1;
                    }
                }
                let own = own.get_mut(..count).unwrap_or(&mut []);
                scratch.clear();
                for f in own.iter() {
                    triangulate(f.corners(), &mut scratch);
                }
                // The volume about the element's first node, which keeps round-off small far from 0.
                let origin = idx
                    .first()
                    .and_then(|&i| positions.get(i as usize))
                    .copied()
                    .unwrap_or([0.0; 3]);
                let inverted = six_signed_volume_about(positions, &scratch, origin) < 0.0;
                for f in own.iter_mut() {
                    if inverted {
                        f.reverse();
                    }
                    keys.push((f.key(), faces.len()));
                    faces.push(*f);
                }
            }
        }
    }
    keys.sort_unstable();
    let mut outer = vec![false; faces.len()];
    for group in keys.chunk_by(|a, b| a.0 == b.0) {
        if let [(_, i)] = group {
            if let Some(o) = outer.get_mut(*i) {
                *o = true;
            }
        }
    }
    for (f, _) in faces.iter().zip(&outer).filter(|(_, &o)| o) {
        triangulate(f.corners(), &mut surface.triangles);
    }
    surface
}

/// Unit normals at every node: the area-weighted average of the normals of the surface triangles
/// around it; `[0, 0, 1]` where that is undefined (no triangle, or normals that cancel).
pub fn node_normals(positions: &[V3], surfaces: &[PartSurface]) -> Vec<[f32; 3]> {
    let mut acc = vec![[0.0f64; 3]; positions.len()];
    let at = |i: u32| positions.get(i as usize).copied();
    for t in surfaces.iter().flat_map(|s| &s.triangles) {
        let (Some(a), Some(b), Some(c)) = (at(t[0]), at(t[1]), at(t[2])) else {
            continue;
        };
        // |cross| is twice the area, so summing it weights by area.
        let n = cross(sub(b, a), sub(c, a));
        if !n.iter().all(|x| x.is_finite()) {
            continue;
        }
        for &i in t {
            if let Some(s) = acc.get_mut(i as usize) {
                for k in 0..3 {
                    s[k] += n[k];
                }
            }
        }
    }
    acc.into_iter()
        .map(|n| {
            let len = dot(n, n).sqrt();
            if len.is_finite() && len > 0.0 && (n.iter().all(|x| (x / len).is_finite())) {
                [
                    (n[0] / len) as f32,
                    (n[1] / len) as f32,
                    (n[2] / len) as f32,
                ]
            } else {
                [0.0, 0.0, 1.0]
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Element, Node, Part};

    fn model(kind: ElementKind, pts: &[V3], order: &[u64]) -> FeModel {
        let mut nodes = [0u64; 8];
        nodes[..order.len()].copy_from_slice(order);
        FeModel {
            nodes: pts
                .iter()
                .enumerate()
                .map(|(i, &pos)| Node {
                    id: i as u64 + 1,
                    pos,
                })
                .collect(),
            elements: vec![Element {
                id: 1,
                part: 1,
                kind,
                nodes,
            }],
            parts: vec![Part {
                id: 1,
                ..Part::default()
            }],
            ..FeModel::default()
        }
    }

    const CUBE: [V3; 8] = crate::model::UNIT_HEX;

    #[test]
    fn every_solid_kind_encloses_its_volume_outward() {
        let cases: [(ElementKind, &[u64], f64); 3] = [
            (ElementKind::Hex8, &[1, 2, 3, 4, 5, 6, 7, 8], 1.0),
            (ElementKind::Penta6, &[1, 2, 3, 4, 5, 8], 0.5),
            (ElementKind::Tet4, &[1, 2, 4, 5], 1.0 / 6.0),
        ];
        for (kind, order, volume) in cases {
            let m = model(kind, &CUBE, order);
            let s = part_surfaces(&m);
            let pos = m.positions();
            let v = six_signed_volume(&pos, &s[0].triangles) / 6.0;
            assert!((v - volume).abs() < 1e-14, "{kind:?}: {v}");
        }
    }

    #[test]
    fn an_inverted_hex_is_still_drawn_outward() {
        let m = model(ElementKind::Hex8, &CUBE, &[5, 6, 7, 8, 1, 2, 3, 4]);
        let s = part_surfaces(&m);
        assert!((six_signed_volume(&m.positions(), &s[0].triangles) - 6.0).abs() < 1e-14);
    }

    #[test]
    fn degenerate_hex_drops_repeated_triangles() {
        // A wedge written as a degenerate hex (n5 n5 n6 n6) keeps only non-degenerate triangles.
        let m = model(ElementKind::Hex8, &CUBE, &[1, 2, 3, 4, 5, 5, 8, 8]);
        let s = part_surfaces(&m);
        assert!(s[0]
            .triangles
            .iter()
            .all(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]));
        assert!((six_signed_volume(&m.positions(), &s[0].triangles) / 6.0 - 0.5).abs() < 1e-14);
    }

    #[test]
    fn polygons_collapse_repeated_corners() {
        assert_eq!(polygon([1, 2, 3, 3]).corners(), [1, 2, 3]);
        assert_eq!(polygon([4, 1, 2, 4]).corners(), [4, 1, 2]);
        assert_eq!(polygon([1, 1, 2, 2]).corners(), [1, 2]);
        assert_eq!(polygon([7, 7, 7, 7]).corners(), [7]);
        assert_eq!(polygon([1, 2, 3, 4]).key(), polygon([3, 2, 1, 4]).key());
    }

    #[test]
    fn a_shared_quad_is_split_alike_from_both_sides() {
        // The diagonal: the one edge both triangles have.
        let diagonal = |q: &[u32]| {
            let mut t = Vec::new();
            triangulate(q, &mut t);
            let edges = |t: [u32; 3]| {
                [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]].map(|mut e| {
                    e.sort_unstable();
                    e
                })
            };
            let (a, b) = (edges(t[0]), edges(t[1]));
            a.into_iter().find(|e| b.contains(e))
        };
        // The same face, reversed and starting at another corner, as the neighbour sees it.
        assert_eq!(diagonal(&[5, 9, 2, 7]), Some([2, 5]));
        assert_eq!(diagonal(&[9, 5, 7, 2]), Some([2, 5]));
        assert_eq!(diagonal(&[2, 9, 5, 7]), Some([2, 5]));
        assert_eq!(diagonal(&[7, 2, 9, 5]), Some([2, 5]));
    }

    #[test]
    fn node_index_first_duplicate_wins_dense_and_sparse() {
        for base in [0u64, 1 << 50] {
            let m = FeModel {
                nodes: [1, 2, 1]
                    .iter()
                    .map(|&k| Node {
                        id: base + k,
                        pos: [0.0; 3],
                    })
                    .collect(),
                ..FeModel::default()
            };
            let ix = NodeIndex::new(&m);
            assert_eq!(matches!(ix, NodeIndex::Dense(_)), base == 0);
            assert_eq!(
                (ix.get(base + 1), ix.get(base + 2), ix.get(base + 3)),
                (Some(0), Some(1), None)
            );
        }
    }

    #[test]
    fn normals_are_unit_and_default_to_z() {
        let mut m = model(ElementKind::Quad4, &CUBE, &[1, 2, 3, 4]);
        m.nodes.push(Node {
            id: 99,
            pos: [f64::NAN, 0.0, 0.0],
        });
        let n = node_normals(&m.positions(), &part_surfaces(&m));
        assert_eq!(n[0], [0.0, 0.0, 1.0]);
        assert_eq!(n[8], [0.0, 0.0, 1.0]);
        assert_eq!(n.len(), 9);
    }

    #[test]
    fn dangling_nodes_and_unknown_parts_are_skipped() {
        let mut m = model(ElementKind::Tri3, &CUBE, &[1, 2, 42]);
        m.elements.push(Element {
            id: 2,
            part: 7,
            kind: ElementKind::Tri3,
            nodes: [1, 2, 3, 0, 0, 0, 0, 0],
        });
        let s = part_surfaces(&m);
        assert_eq!(s.len(), 1);
        assert!(s[0].triangles.is_empty());
    }
}
