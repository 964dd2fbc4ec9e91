//! The blend table: per node a few `(segment, h)` pairs, so that a posture with segment transforms
//! `T_s` (3x4, `world_from_segment` applied to reference positions) places node `x` at
//! `Σ_s T_s h_s(x)`. Prepared once; every posture is a pass of small matrix-vector products.

use std::ops::Range;

use serde::{Deserialize, Serialize};

/// A rigid (or any affine) transform as the top three rows of a 4x4 matrix, row-major.
pub type Affine = [[f64; 4]; 3];

/// The identity transform.
pub const IDENTITY: Affine = [
    [1.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0],
    [0.0, 0.0, 1.0, 0.0],
];

/// One term of a node's blend: the segment and its 4-vector `h_s`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Term {
    pub segment: u32,
    pub h: [f64; 4],
}

/// Blend terms of every node in compressed rows: node `i` has `terms[offsets[i]..offsets[i + 1]]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BlendTable {
    pub segments: usize,
    pub offsets: Vec<u32>,
    pub terms: Vec<Term>,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PoseError {
    #[error("{got} segment transforms given for a table of {expected} segments")]
    TransformCount { expected: usize, got: usize },
    #[error("the transform of segment {segment} is not finite")]
    NonFinite { segment: usize },
}

impl BlendTable {
    pub fn node_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// The terms of node `i` (empty for an index out of range).
    pub fn terms_of(&self, i: usize) -> &[Term] {
        match (self.offsets.get(i), self.offsets.get(i + 1)) {
            (Some(&a), Some(&b)) => self.terms.get(a as usize..b as usize).unwrap_or(&[]),
            _ => &[],
        }
    }

    /// Node positions for segment transforms `world_from_segment` (one per segment).
    pub fn pose(&self, transforms: &[Affine]) -> Result<Vec<[f64; 3]>, PoseError> {
        let mut out = vec![[0.0; 3]; self.node_count()];
        self.pose_into(transforms, &mut out)?;
        Ok(out)
    }

    /// As [`BlendTable::pose`], into `out` (resized to the node count).
    pub fn pose_into(
        &self,
        transforms: &[Affine],
        out: &mut Vec<[f64; 3]>,
    ) -> Result<(), PoseError> {
        self.pose_checks(transforms)?;
        out.resize(self.node_count(), [0.0; 3]);
        // Every node on its own, so the positions do not depend on how the nodes are split.
        let chunk = |first: usize, nodes: &mut [[f64; 3]]| self.rows_into(first, nodes, transforms);
        const CHUNK: usize = 8192;
        #[cfg(not(target_arch = "wasm32"))]
        {
            use rayon::prelude::*;
            out.par_chunks_mut(CHUNK)
                .enumerate()
                .for_each(|(k, nodes)| chunk(k * CHUNK, nodes));
        }
        #[cfg(target_arch = "wasm32")]
        out.chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(k, nodes)| chunk(k * CHUNK, nodes));
        Ok(())
    }

    /// As [`BlendTable::pose_into`], where `out` already holds the pose for `previous` (the same
    /// count of transforms): only the nodes with a term on a segment whose transform changed are
    /// computed again (a slider move turns one joint, and the segments above it keep their
    /// transforms bit for bit), found through `rows` (made from this table). The same positions,
    /// bit for bit, as a full pose. Returns the node indices written, as ascending runs (runs at
    /// most `gap` nodes apart joined, the nodes between unchanged; empty: nothing changed); with an
    /// `out` of another length, or `rows` made from another table, it poses in full and returns
    /// every node.
    pub fn pose_changed_into(
        &self,
        transforms: &[Affine],
        previous: &[Affine],
        rows: &SegmentRows,
        out: &mut Vec<[f64; 3]>,
        gap: usize,
    ) -> Result<Vec<Range<usize>>, PoseError> {
        let n = self.node_count();
        if out.len() != n || previous.len() != transforms.len() || !rows.fits(self) {
            self.pose_into(transforms, out)?;
            return Ok(all_runs(n));
        }
        self.pose_checks(transforms)?;
        let mut written: Vec<Range<usize>> = Vec::new();
        for ((t, p), runs) in transforms.iter().zip(previous).zip(&rows.runs) {
            let moved = t
                .iter()
                .flatten()
                .zip(p.iter().flatten())
                .any(|(a, b)| a.to_bits() != b.to_bits());
            if moved {
                written = union_runs(&written, runs, 0);
            }
        }
        for r in &written {
            if let Some(nodes) = out.get_mut(r.clone()) {
                self.rows_into(r.start, nodes, transforms);
            }
        }
        Ok(union_runs(&written, &[], gap))
    }

    /// The transform count and finiteness checks of a pose.
    fn pose_checks(&self, transforms: &[Affine]) -> Result<(), PoseError> {
        if transforms.len() != self.segments {
            return Err(PoseError::TransformCount {
                expected: self.segments,
                got: transforms.len(),
            });
        }
        if let Some(segment) = transforms
            .iter()
            .position(|t| !t.iter().flatten().all(|v| v.is_finite()))
        {
            return Err(PoseError::NonFinite { segment });
        }
        Ok(())
    }

    /// The positions of the nodes from `first` on, into `nodes` (one per node).
    fn rows_into(&self, first: usize, nodes: &mut [[f64; 3]], transforms: &[Affine]) {
        for (i, o) in nodes.iter_mut().enumerate() {
            if let Some(w) = self.offsets.get(first + i..first + i + 2) {
                *o = self.row(w, transforms);
            }
        }
    }

    /// One node's position: the sum of its terms (`w`: its two offsets).
    fn row(&self, w: &[u32], transforms: &[Affine]) -> [f64; 3] {
        let mut p = [0.0; 3];
        for t in self.terms.get(w[0] as usize..w[1] as usize).unwrap_or(&[]) {
            // A term naming no segment (a corrupt cached table) contributes nothing.
            let Some(m) = transforms.get(t.segment as usize) else {
                continue;
            };
            for (r, row) in m.iter().enumerate() {
                p[r] += row[0] * t.h[0] + row[1] * t.h[1] + row[2] * t.h[2] + row[3] * t.h[3];
            }
        }
        p
    }
}

/// For each segment of a table, the ascending runs of nodes with a term on it: what a pose must
/// compute again when that segment's transform changes. Made once per table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SegmentRows {
    runs: Vec<Vec<Range<usize>>>,
    /// The table's node and term counts, so that rows of another table are not used.
    nodes: usize,
    terms: usize,
}

impl SegmentRows {
    pub fn new(table: &BlendTable) -> Self {
        let mut runs: Vec<Vec<Range<usize>>> = vec![Vec::new(); table.segments];
        for i in 0..table.node_count() {
            for t in table.terms_of(i) {
                if let Some(r) = runs.get_mut(t.segment as usize) {
                    join_run(r, i..i + 1, 0);
                }
            }
        }
        SegmentRows {
            runs,
            nodes: table.node_count(),
            terms: table.terms.len(),
        }
    }

    /// Whether these are (as far as counts tell) the rows of `table`.
    pub fn fits(&self, table: &BlendTable) -> bool {
        self.runs.len() == table.segments
            && self.nodes == table.node_count()
            && self.terms == table.terms.len()
    }
}

/// All of `n` nodes as runs: one, or none for no node.
pub(crate) fn all_runs(n: usize) -> Vec<Range<usize>> {
    let mut runs = Vec::new();
    if n > 0 {
        runs.push(0..n);
    }
    runs
}

/// Adds `r` to ascending, disjoint runs whose last ends at or before `r.start`, joining it to the
/// last where they are at most `gap` apart.
pub(crate) fn join_run(runs: &mut Vec<Range<usize>>, r: Range<usize>, gap: usize) {
    match runs.last_mut() {
        Some(last) if r.start <= last.end + gap => last.end = last.end.max(r.end),
        _ => runs.push(r),
    }
}

/// The union of two lists of ascending, disjoint runs, joined where at most `gap` apart.
pub(crate) fn union_runs(a: &[Range<usize>], b: &[Range<usize>], gap: usize) -> Vec<Range<usize>> {
    let mut all: Vec<Range<usize>> = a.iter().chain(b).cloned().collect();
    all.sort_by_key(|r| r.start);
    let mut out = Vec::with_capacity(all.len());
    for r in all {
        join_run(&mut out, r, gap);
    }
    out
}

/// Builds a table row by row.
#[derive(Default)]
pub(crate) struct TableBuilder {
    table: BlendTable,
}

impl TableBuilder {
    pub fn new(segments: usize, nodes: usize) -> Self {
        let mut table = BlendTable {
            segments,
            offsets: Vec::with_capacity(nodes + 1),
            terms: Vec::with_capacity(nodes),
        };
        table.offsets.push(0);
        TableBuilder { table }
    }

    /// Append the next node's terms (segments must be below the table's segment count).
    pub fn push(&mut self, terms: impl IntoIterator<Item = Term>) {
        self.table.terms.extend(terms);
        self.table.offsets.push(self.table.terms.len() as u32);
    }

    pub fn finish(self) -> BlendTable {
        self.table
    }
}

// Lists of runs of node indices, one run long: not ranges meant as their elements.
#[allow(clippy::single_range_in_vec_init)]
#[cfg(test)]
mod tests {
    use super::*;

    /// A turn of `deg` about z through `c`, as an affine.
    fn turn(deg: f64, c: [f64; 2]) -> Affine {
        let (s, k) = deg.to_radians().sin_cos();
        [
            [k, -s, 0.0, c[0] - k * c[0] + s * c[1]],
            [s, k, 0.0, c[1] - s * c[0] - k * c[1]],
            [0.0, 0.0, 1.0, 0.0],
        ]
    }

    /// Nodes 0-1 on segment 0, 2 blending 0 and 1, 3 on segment 1, 4 on segment 2.
    fn table() -> BlendTable {
        let h = |x: f64, w: f64| [w * x, w * 2.0, w * 3.0, w];
        let mut b = TableBuilder::new(3, 5);
        b.push([Term {
            segment: 0,
            h: h(1.0, 1.0),
        }]);
        b.push([Term {
            segment: 0,
            h: h(2.0, 1.0),
        }]);
        b.push([
            Term {
                segment: 0,
                h: h(3.0, 0.25),
            },
            Term {
                segment: 1,
                h: h(3.0, 0.75),
            },
        ]);
        b.push([Term {
            segment: 1,
            h: h(4.0, 1.0),
        }]);
        b.push([Term {
            segment: 2,
            h: h(5.0, 1.0),
        }]);
        b.finish()
    }

    #[test]
    fn runs_join_within_their_gap() {
        let mut runs = Vec::new();
        for r in [0..2, 3..4, 10..12] {
            join_run(&mut runs, r, 1);
        }
        assert_eq!(runs, vec![0..4, 10..12]);
        assert_eq!(
            union_runs(&runs, &[5..6, 20..21], 1),
            vec![0..6, 10..12, 20..21]
        );
        assert_eq!(union_runs(&runs, &[4..9], 1), vec![0..12]);
        assert_eq!(union_runs(&[], &[], 3), vec![]);
    }

    #[test]
    fn a_pose_of_what_changed_equals_a_full_pose_bit_for_bit() {
        let t = table();
        let before = [IDENTITY, turn(10.0, [1.0, 0.0]), turn(-5.0, [0.0, 2.0])];
        let mut out = t.pose(&before).expect("poses");
        // Segment 1 turns further: nodes 2 and 3 are computed again, the others keep theirs.
        let after = [before[0], turn(35.0, [1.0, 0.0]), before[2]];
        out[0] = [f64::NAN; 3]; // a node that must not be written
        let rows = SegmentRows::new(&t);
        let written = t
            .pose_changed_into(&after, &before, &rows, &mut out, 0)
            .expect("poses");
        assert_eq!(written, [2..4]);
        assert!(out[0][0].is_nan());
        let full = t.pose(&after).expect("poses");
        for i in 1..5 {
            assert_eq!(
                out[i].map(f64::to_bits),
                full[i].map(f64::to_bits),
                "node {i}"
            );
        }
        // Nothing changed: nothing written.
        assert!(t
            .pose_changed_into(&after, &after, &rows, &mut out, 0)
            .expect("poses")
            .is_empty());
        // Segments 0 and 2 change: two runs, or one where a gap of one node may be joined.
        let other = [turn(1.0, [0.0, 0.0]), after[1], turn(2.0, [0.0, 0.0])];
        let mut o2 = out.clone();
        let runs = t
            .pose_changed_into(&other, &after, &rows, &mut o2, 0)
            .expect("poses");
        assert_eq!(runs, [0..3, 4..5]);
        let joined = t
            .pose_changed_into(&other, &after, &rows, &mut out, 1)
            .expect("poses");
        assert_eq!((joined.as_slice(), &out), (&[0..5][..], &o2));
        // An output of another length is posed in full.
        let mut short = vec![[0.0; 3]; 2];
        let all = t
            .pose_changed_into(&after, &before, &rows, &mut short, 0)
            .expect("poses");
        assert_eq!((all, short), (all_runs(5), full));
        // A bad transform is refused as by a full pose.
        let bad = [before[0], [[f64::NAN; 4]; 3], before[2]];
        assert_eq!(
            t.pose_changed_into(&bad, &before, &rows, &mut out, 0),
            Err(PoseError::NonFinite { segment: 1 })
        );
        // The rows of each segment; rows of another table pose in full.
        assert_eq!(rows.runs, [vec![0..3], vec![2..4], vec![4..5]]);
        let mut b = TableBuilder::new(3, 1);
        b.push([Term {
            segment: 0,
            h: [0.0, 0.0, 0.0, 1.0],
        }]);
        let foreign = SegmentRows::new(&b.finish());
        assert!(!foreign.fits(&t));
        let all = t
            .pose_changed_into(&other, &after, &foreign, &mut out, 0)
            .expect("poses");
        assert_eq!(all, all_runs(5));
    }
}
