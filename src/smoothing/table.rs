//! The blend table: per node a few `(segment, h)` pairs, so that a posture with segment transforms
//! `T_s` (3x4, `world_from_segment` applied to reference positions) places node `x` at
//! `Σ_s T_s h_s(x)`. Prepared once; every posture is a pass of small matrix-vector products.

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
        out.resize(self.node_count(), [0.0; 3]);
        for (o, w) in out.iter_mut().zip(self.offsets.windows(2)) {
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
            *o = p;
        }
        Ok(())
    }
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
