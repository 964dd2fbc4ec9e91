//! The hexahedron's node topology (faces, corner neighbours) and the quantities its metrics share,
//! each computed once: the three edge vectors at every corner and their cross products, which are
//! at once the corner normals of the three faces meeting there and the corner Jacobians' factors.

use super::geom::{cross, dot, max_into, min_into, norm2, sub, V3};
use super::verdict::{quad_face_from, QuadFace};

/// Faces of the hexahedron, outward for a positive element (the same as the model's validation
/// uses), so that their vector areas also give the volume. Together they hold every edge.
pub(crate) const HEX_QUADS: [[usize; 4]; 6] = [
    [0, 3, 2, 1],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [1, 2, 6, 5],
    [2, 3, 7, 6],
    [3, 0, 4, 7],
];

/// At each corner: the corner and its three neighbours in the order that gives a positive determinant
/// for a right-handed element.
pub(crate) const HEX_CORNERS: [[usize; 4]; 8] = [
    [0, 1, 3, 4],
    [1, 2, 0, 5],
    [2, 3, 1, 6],
    [3, 0, 2, 7],
    [4, 7, 5, 0],
    [5, 4, 6, 1],
    [6, 5, 7, 2],
    [7, 6, 4, 3],
];

/// What a hexahedron's corners give. At corner `c` (`HEX_CORNERS[c] = [c, a, b, d]`):
/// - `edges[c]`: `P_a - P_c`, `P_b - P_c`, `P_d - P_c`, and `len2[c]` their squared lengths;
/// - `normals[c][k]`: `edges[c][k + 2] x edges[c][k + 1]` (indices mod 3), the outward corner normal
///   of the face through `c` that leaves out edge `k` (for a positive element). Its negation with
///   `k = 0` is `edges[c][1] x edges[c][2]`, so the corner Jacobian is `-edges[c][0] . normals[c][0]`.
///
/// Negating a difference or swapping a cross product's factors is exact in floating point, so every
/// value is the one a face or corner would compute from the positions on its own.
pub(crate) struct HexCorners {
    pub edges: [[V3; 3]; 8],
    pub len2: [[f64; 3]; 8],
    pub normals: [[V3; 3]; 8],
    /// The extremes of `len2` (each edge's squared length, twice).
    pub len2_min: f64,
    pub len2_max: f64,
}

/// For slot `i` of face `f` (node `n = HEX_QUADS[f][i]`): which of `n`'s neighbours is the face's
/// next node (its edge `P_next - P_n`), and which normal of `n` is the face's corner normal
/// `(P_next - P_n) x (P_prev - P_n)`. Checked when compiled: every face normal is outward.
const FACE_SLOTS: [[(usize, usize); 4]; 6] = face_slots();

const fn neighbour(n: usize, m: usize) -> usize {
    let mut k = 0;
    while k < 3 {
        if HEX_CORNERS[n][k + 1] == m {
            return k;
        }
        k += 1;
    }
    panic!("not a neighbour")
}

const fn face_slots() -> [[(usize, usize); 4]; 6] {
    let mut out = [[(0, 0); 4]; 6];
    let mut f = 0;
    while f < 6 {
        let q = HEX_QUADS[f];
        let mut i = 0;
        while i < 4 {
            let n = q[i];
            assert!(HEX_CORNERS[n][0] == n);
            let next = neighbour(n, q[(i + 1) % 4]);
            let prev = neighbour(n, q[(i + 3) % 4]);
            let k = 3 - next - prev;
            assert!(next == (k + 2) % 3 && prev == (k + 1) % 3, "inward face");
            out[f][i] = (next, k);
            i += 1;
        }
        f += 1;
    }
    out
}

/// The edge vectors at corner `C`.
#[inline(always)]
fn corner_edges<const C: usize>(p: &[V3; 8]) -> [V3; 3] {
    let [n, a, b, d] = HEX_CORNERS[C];
    [sub(p[a], p[n]), sub(p[b], p[n]), sub(p[d], p[n])]
}

impl HexCorners {
    #[inline(always)]
    pub fn new(p: &[V3; 8]) -> HexCorners {
        // Built from whole arrays (no zeroed scratch to overwrite).
        let edges = [
            corner_edges::<0>(p),
            corner_edges::<1>(p),
            corner_edges::<2>(p),
            corner_edges::<3>(p),
            corner_edges::<4>(p),
            corner_edges::<5>(p),
            corner_edges::<6>(p),
            corner_edges::<7>(p),
        ];
        let len2 = |[x, y, z]: [V3; 3]| [norm2(x), norm2(y), norm2(z)];
        let normals = |[x, y, z]: [V3; 3]| [cross(z, y), cross(x, z), cross(y, x)];
        let len2 = [
            len2(edges[0]),
            len2(edges[1]),
            len2(edges[2]),
            len2(edges[3]),
            len2(edges[4]),
            len2(edges[5]),
            len2(edges[6]),
            len2(edges[7]),
        ];
        // Running extremes from numbers (`min_into` is then `f64::min`); no loop, so that a batch
        // loop over elements vectorises.
        let (mut len2_min, mut len2_max) = (f64::INFINITY, 0.0);
        let mut take = |[x, y, z]: [f64; 3]| {
            len2_min = min_into(min_into(min_into(len2_min, x), y), z);
            len2_max = max_into(max_into(max_into(len2_max, x), y), z);
        };
        take(len2[0]);
        take(len2[1]);
        take(len2[2]);
        take(len2[3]);
        take(len2[4]);
        take(len2[5]);
        take(len2[6]);
        take(len2[7]);
        HexCorners {
            edges,
            len2,
            len2_min,
            len2_max,
            normals: [
                normals(edges[0]),
                normals(edges[1]),
                normals(edges[2]),
                normals(edges[3]),
                normals(edges[4]),
                normals(edges[5]),
                normals(edges[6]),
                normals(edges[7]),
            ],
        }
    }

    /// The Jacobian determinant at corner `c`: `edges[c][0] . (edges[c][1] x edges[c][2])`.
    #[inline(always)]
    pub fn jacobian(&self, c: usize) -> f64 {
        -dot(self.edges[c][0], self.normals[c][0])
    }

    /// Face `F` of [`HEX_QUADS`], as [`super::verdict::quad_face`] gives it from its corners.
    #[inline(always)]
    pub fn face<const F: usize>(&self) -> QuadFace {
        let slot = |i: usize| {
            let (n, (e, k)) = (HEX_QUADS[F][i], FACE_SLOTS[F][i]);
            (self.edges[n][e], self.len2[n][e], self.normals[n][k])
        };
        let (s0, s1, s2, s3) = (slot(0), slot(1), slot(2), slot(3));
        quad_face_from(
            [s0.0, s1.0, s2.0, s3.0],
            [s0.1, s1.1, s2.1, s3.1],
            [s0.2, s1.2, s2.2, s3.2],
        )
    }
}
