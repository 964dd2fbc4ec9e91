//! Joint node pairs: nodes of two different bones that a joint ties together (the node pairs of
//! `*CONSTRAINED_JOINT_*` cards, and nodes two bone segments share a position at). They stay
//! together only if they lie on the axis of the motion that separates their bones, so every pose is
//! checked with PRIMER's tolerances, and drifting pairs can be merged again.

use std::collections::BTreeMap;

use serde::Serialize;

use crate::model::FeModel;

/// A pair of node indices that must stay coincident (or at their reference separation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct NodePair {
    pub a: usize,
    pub b: usize,
}

/// A pair whose separation changed by more than the tolerance.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Drift {
    /// Node ids.
    pub nodes: (u64, u64),
    /// Separation in the reference and in the pose, mm.
    pub before: f64,
    pub after: f64,
}

/// The pairs of a model: `declared` node-id pairs (joint cards; ids the model lacks are skipped)
/// and every pair of bone nodes of different segments at the same position (`bone[i]` the segment
/// of node `i`). Sorted, no repeats.
pub fn joint_pairs(
    model: &FeModel,
    bone: &[Option<u32>],
    declared: &[(u64, u64)],
) -> Vec<NodePair> {
    let index = model.node_index();
    let mut pairs: Vec<NodePair> = declared
        .iter()
        .filter_map(|(x, y)| Some((*index.get(x)?, *index.get(y)?)))
        .map(|(a, b)| NodePair {
            a: a.min(b),
            b: a.max(b),
        })
        .collect();
    // Only nodes of bone parts: a segment may also carry rigid soft tissue (a joint space riding
    // on its bone) whose nodes lie on the other bone without being tied to it.
    let on_bone = model.bone_part_nodes(&index);
    let mut at: BTreeMap<[u64; 3], Vec<usize>> = BTreeMap::new();
    for (i, n) in model.nodes.iter().enumerate() {
        if on_bone[i] && bone.get(i).copied().flatten().is_some() {
            at.entry(n.pos.map(f64::to_bits)).or_default().push(i);
        }
    }
    for group in at.values().filter(|g| g.len() > 1) {
        for (k, &a) in group.iter().enumerate() {
            for &b in &group[k + 1..] {
                if bone[a] != bone[b] {
                    pairs.push(NodePair { a, b });
                }
            }
        }
    }
    pairs.sort_by_key(|p| (p.a, p.b));
    pairs.dedup();
    pairs
}

/// PRIMER's coincidence tolerance for a model: the larger of 1e-3 mm and 1e-6 x its diagonal.
pub fn tolerance(model: &FeModel) -> f64 {
    1e-3f64.max(1e-6 * model.diagonal())
}

fn dist(p: &[[f64; 3]], a: usize, b: usize) -> f64 {
    match (p.get(a), p.get(b)) {
        (Some(x), Some(y)) => {
            ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt()
        }
        _ => 0.0,
    }
}

/// The pairs whose separation in `posed` differs from the reference by more than `tol`.
pub fn drifting(model: &FeModel, pairs: &[NodePair], posed: &[[f64; 3]], tol: f64) -> Vec<Drift> {
    let reference = model.positions();
    pairs
        .iter()
        .filter_map(|p| {
            let (before, after) = (dist(&reference, p.a, p.b), dist(posed, p.a, p.b));
            ((after - before).abs() > tol).then(|| Drift {
                nodes: (model.nodes[p.a].id, model.nodes[p.b].id),
                before,
                after,
            })
        })
        .collect()
}

/// Merge the nodes that were coincident in the reference back together: each group of nodes
/// joined by such pairs moves to its mean position. Returns the number of nodes moved.
pub fn merge(model: &FeModel, pairs: &[NodePair], posed: &mut [[f64; 3]]) -> usize {
    let n = posed.len().min(model.nodes.len());
    let mut parent: Vec<usize> = (0..n).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for p in pairs
        .iter()
        .filter(|p| p.a < n && p.b < n && model.nodes[p.a].pos == model.nodes[p.b].pos)
    {
        let (ra, rb) = (root(&mut parent, p.a), root(&mut parent, p.b));
        parent[ra.max(rb)] = ra.min(rb);
    }
    let mut groups: BTreeMap<usize, Vec<usize>> = BTreeMap::new();
    for i in 0..n {
        let r = root(&mut parent, i);
        if r != i {
            groups.entry(r).or_insert_with(|| vec![r]).push(i);
        }
    }
    let mut moved = 0;
    for members in groups.values() {
        let k = members.len() as f64;
        let mean = [0, 1, 2].map(|c| members.iter().map(|&i| posed[i][c]).sum::<f64>() / k);
        for &i in members {
            if posed[i] != mean {
                posed[i] = mean;
                moved += 1;
            }
        }
    }
    moved
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Element, ElementKind, Node, Part, PartKind};

    #[test]
    fn coincident_bone_nodes_of_two_segments_pair_and_are_checked() {
        let model = FeModel {
            nodes: vec![
                Node {
                    id: 10,
                    pos: [0.0, 0.0, 0.0],
                },
                Node {
                    id: 11,
                    pos: [0.0, 0.0, 0.0],
                },
                Node {
                    id: 12,
                    pos: [0.0, 0.0, 0.0],
                },
                Node {
                    id: 13,
                    pos: [5.0, 0.0, 0.0],
                },
                Node {
                    id: 14,
                    pos: [0.0, 0.0, 0.0],
                },
            ],
            parts: vec![
                Part {
                    id: 1,
                    kind: PartKind::Bone,
                    ..Part::default()
                },
                Part {
                    id: 2,
                    kind: PartKind::Bone,
                    ..Part::default()
                },
                Part {
                    id: 3,
                    kind: PartKind::Flesh,
                    ..Part::default()
                },
            ],
            elements: [(1, [10, 12, 13]), (2, [11, 13, 12]), (3, [14, 13, 12])]
                .into_iter()
                .enumerate()
                .map(|(k, (part, n))| Element {
                    id: k as u64 + 1,
                    part,
                    kind: ElementKind::Tri3,
                    nodes: [n[0], n[1], n[2], 0, 0, 0, 0, 0],
                })
                .collect(),
            ..FeModel::default()
        };
        // 10 and 12 are on the same segment: not a pair; 11 is on another; 13 is soft tissue; 14
        // moves with segment 1 but is no bone node (a joint space riding on that bone): not a pair.
        let bone = [Some(0), Some(1), Some(0), None, Some(1)];
        let pairs = joint_pairs(&model, &bone, &[(13, 10), (99, 10)]);
        assert_eq!(
            pairs,
            vec![
                NodePair { a: 0, b: 1 },
                NodePair { a: 0, b: 3 },
                NodePair { a: 1, b: 2 }
            ]
        );
        let mut posed = model.positions();
        posed[1] = [0.0, 0.01, 0.0];
        let d = drifting(&model, &pairs, &posed, 1e-3);
        assert_eq!(d.len(), 2);
        assert_eq!(d[0].nodes, (10, 11));
        assert!((d[0].after - 0.01).abs() < 1e-15);
        assert_eq!(
            merge(&model, &pairs, &mut posed),
            3,
            "all three coincident nodes meet"
        );
        assert!(drifting(&model, &pairs, &posed, 1e-3)
            .iter()
            .all(|d| d.nodes == (10, 13)));
    }
}
