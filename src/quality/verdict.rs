//! Verdict's metrics (Sandia's Verdict library, as VTK's `vtkMeshQuality` runs it), written from its
//! definitions, in VTK node order. Where Verdict returns a sentinel for a degenerate element (0,
//! `DBL_MIN` or `DBL_MAX`, depending on the metric) these functions return NaN, which the caller
//! reports as degenerate.

use super::geom::{add, cross, det, dot, max_into, min_into, norm, norm2, sub, V3};
use super::hex_corners::HexCorners;

/// Verdict's `VERDICT_DBL_MIN`, below which it treats a length or area as zero.
const DBL_MIN: f64 = 1.0e-30;

#[inline(always)]
fn nan_if_tiny(value: f64, scale: f64) -> f64 {
    if scale < DBL_MIN {
        f64::NAN
    } else {
        value
    }
}

/// What a quadrilateral's edges, corner normals and principal axes give; shared by quad elements
/// and the quadrilateral faces of solids.
#[derive(Clone, Copy, Debug)]
pub(crate) struct QuadFace {
    /// Edges L0 = P1 - P0, L1 = P2 - P1, L2 = P3 - P2, L3 = P0 - P3.
    pub edges: [V3; 4],
    /// Squared edge lengths.
    pub edge_len2: [f64; 4],
    /// Corner normals (incoming edge x outgoing edge) at P0..P3.
    pub corner_normals: [V3; 4],
    /// min(n0 . n2, n1 . n3) of the unit corner normals. The triangles of the split along diagonal
    /// 0-2 have normals n1 and n3, those of the split along 1-3 n0 and n2, so this is the cosine of
    /// the pre-processor warpage angle, and its cube is Verdict's warpage. NaN if a corner normal
    /// vanishes.
    pub warp_cos: f64,
    /// Verdict's skew |X1_hat . X2_hat|, X1 = L0 - L2, X2 = L1 - L3; NaN if an axis vanishes.
    pub skew: f64,
    /// (P2 - P0) x (P3 - P1) = n1 + n3: twice the vector area.
    pub twice_area: V3,
}

/// Always inlined: its callers use a few of its fields, and the rest then costs nothing.
#[inline(always)]
pub(crate) fn quad_face(p: &[V3; 4]) -> QuadFace {
    let edges = [
        sub(p[1], p[0]),
        sub(p[2], p[1]),
        sub(p[3], p[2]),
        sub(p[0], p[3]),
    ];
    let edge_len2 = [
        norm2(edges[0]),
        norm2(edges[1]),
        norm2(edges[2]),
        norm2(edges[3]),
    ];
    let corner_normals = [
        cross(edges[3], edges[0]),
        cross(edges[0], edges[1]),
        cross(edges[1], edges[2]),
        cross(edges[2], edges[3]),
    ];
    quad_face_from(edges, edge_len2, corner_normals)
}

/// [`quad_face`] from the edges, their squared lengths and the corner normals (which a solid's
/// faces share with its corners).
#[inline(always)]
pub(crate) fn quad_face_from(edges: [V3; 4], edge_len2: [f64; 4], c: [V3; 4]) -> QuadFace {
    let cl2 = [norm2(c[0]), norm2(c[1]), norm2(c[2]), norm2(c[3])];
    let t = DBL_MIN * DBL_MIN;
    let tiny = (cl2[0] < t) | (cl2[1] < t) | (cl2[2] < t) | (cl2[3] < t);
    let w = (dot(c[0], c[2]) / (cl2[0] * cl2[2]).sqrt())
        .min(dot(c[1], c[3]) / (cl2[1] * cl2[3]).sqrt());
    let x1 = sub(edges[0], edges[2]);
    let x2 = sub(edges[1], edges[3]);
    let (n1, n2) = (norm2(x1), norm2(x2));
    let skew = if n1.min(n2) < DBL_MIN * DBL_MIN {
        f64::NAN
    } else {
        dot(x1, x2).abs() / (n1 * n2).sqrt()
    };
    QuadFace {
        edges,
        edge_len2,
        corner_normals: c,
        warp_cos: if tiny { f64::NAN } else { w },
        skew,
        twice_area: add(c[1], c[3]),
    }
}

/// Verdict metrics of a quadrilateral, plus its signed corner areas (the corner Jacobians).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Quad {
    pub face: QuadFace,
    pub scaled_jacobian: f64,
    pub jacobian: f64,
    pub aspect_ratio: f64,
    /// Verdict's warpage as its code (and VTK) computes it: min(n0 . n2, n1 . n3)^3, 1 for a flat
    /// quad, falling towards -1 as it folds. (Verdict's documentation states 1 - min(...)^3; the
    /// code returns this.)
    pub warpage: f64,
    pub corner_min: f64,
    pub corner_max_abs: f64,
}

pub(crate) fn quad(p: &[V3; 4]) -> Quad {
    let face = quad_face(p);
    let (e, c) = (&face.edges, &face.corner_normals);
    let l = face.edge_len2.map(f64::sqrt);
    // Unit normal at the centre, from the principal axes.
    let centre = cross(sub(e[0], e[2]), sub(e[1], e[3]));
    let cn = norm(centre);
    let unit = [centre[0] / cn, centre[1] / cn, centre[2] / cn];
    let areas = [
        dot(unit, c[0]),
        dot(unit, c[1]),
        dot(unit, c[2]),
        dot(unit, c[3]),
    ];
    let jacobian = nan_if_tiny(areas.iter().copied().fold(f64::INFINITY, f64::min), cn);
    let corner_max_abs = areas.iter().fold(0.0_f64, |m, a| m.max(a.abs()));

    let lmin = l.iter().copied().fold(f64::INFINITY, f64::min);
    let scaled = (areas[0] / (l[0] * l[3]))
        .min(areas[1] / (l[1] * l[0]))
        .min(areas[2] / (l[2] * l[1]))
        .min(areas[3] / (l[3] * l[2]));
    let scaled_jacobian = nan_if_tiny(scaled, lmin);

    // VTK 9.7's Verdict: L_max (L0 + L1 + L2 + L3) / (sum of the signed corner areas); older Verdict
    // divided by 2 (|L0 x L1| + |L2 x L3|) instead, which differs only for warped quads.
    let lmax = l.iter().copied().fold(0.0_f64, f64::max);
    let area_sum = areas[0] + areas[1] + areas[2] + areas[3];
    let aspect_ratio = nan_if_tiny(
        lmax * (l[0] + l[1] + l[2] + l[3]) / area_sum,
        area_sum.abs(),
    );

    Quad {
        face,
        scaled_jacobian,
        jacobian,
        aspect_ratio,
        warpage: face.warp_cos.powi(3),
        corner_min: jacobian,
        corner_max_abs,
    }
}

/// Verdict metrics of a triangle (Verdict as VTK runs it has no triangle Jacobian).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Tri {
    pub scaled_jacobian: f64,
    pub aspect_ratio: f64,
    /// Twice the area.
    pub double_area: f64,
}

pub(crate) fn tri(p: &[V3; 3]) -> Tri {
    let a = sub(p[1], p[0]);
    let b = sub(p[2], p[1]);
    let c = sub(p[0], p[2]);
    let (la, lb, lc) = (norm(a), norm(b), norm(c));
    let double_area = norm(cross(a, b));
    let max_product = (la * lc).max(lb * lc).max(la * lb);
    let scaled_jacobian = nan_if_tiny(2.0 / 3f64.sqrt() * double_area / max_product, max_product);
    let lmax = la.max(lb).max(lc);
    let aspect_ratio = nan_if_tiny(
        3f64.sqrt() / 6.0 * lmax * (la + lb + lc) / double_area,
        double_area,
    );
    Tri {
        scaled_jacobian,
        aspect_ratio,
        double_area,
    }
}

/// Verdict metrics of a tetrahedron; `jacobian` is six times the signed volume.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Tet {
    pub scaled_jacobian: f64,
    pub jacobian: f64,
    pub aspect_ratio: f64,
}

pub(crate) fn tet(p: &[V3; 4]) -> Tet {
    let ab = sub(p[1], p[0]);
    let ac = sub(p[2], p[0]);
    let ad = sub(p[3], p[0]);
    let bc = sub(p[2], p[1]);
    let bd = sub(p[3], p[1]);
    let cd = sub(p[3], p[2]);
    let jacobian = det(ad, ab, ac);
    let (ab2, ac2, ad2, bc2, bd2, cd2) = (
        norm2(ab),
        norm2(ac),
        norm2(ad),
        norm2(bc),
        norm2(bd),
        norm2(cd),
    );
    // Product of the squared lengths of the three edges at each vertex.
    let at_vertex = (ab2 * ac2 * ad2)
        .max(ab2 * bc2 * bd2)
        .max(ac2 * bc2 * cd2)
        .max(ad2 * bd2 * cd2);
    let length_product = at_vertex.sqrt().max(jacobian.abs());
    let scaled_jacobian = nan_if_tiny(2f64.sqrt() * jacobian / length_product, length_product);
    let hm = ab2.max(ac2).max(ad2).max(bc2).max(bd2).max(cd2).sqrt();
    let twice_faces =
        norm(cross(ab, bc)) + norm(cross(ab, ad)) + norm(cross(ac, ad)) + norm(cross(bc, cd));
    let aspect_ratio = nan_if_tiny(
        6f64.sqrt() / 12.0 * hm * twice_faces / jacobian.abs(),
        jacobian.abs(),
    );
    Tet {
        scaled_jacobian,
        jacobian,
        aspect_ratio,
    }
}

/// Verdict metrics of a hexahedron, plus the extremes of its eight corner Jacobians.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Hex {
    pub scaled_jacobian: f64,
    pub jacobian: f64,
    pub skew: f64,
    pub corner_min: f64,
    pub corner_max_abs: f64,
}

/// The three principal axes of a hexahedron (Verdict's `calc_hex_efg`).
#[inline(always)]
fn hex_axes(p: &[V3; 8]) -> [V3; 3] {
    let quad_sum = |a: usize, b: usize, c: usize, d: usize| add(add(p[a], p[b]), add(p[c], p[d]));
    let (bottom, top) = (quad_sum(0, 1, 2, 3), quad_sum(4, 5, 6, 7));
    let (front, back) = (quad_sum(0, 1, 4, 5), quad_sum(2, 3, 6, 7));
    let (left, right) = (quad_sum(0, 3, 4, 7), quad_sum(1, 2, 5, 6));
    [sub(right, left), sub(back, front), sub(top, bottom)]
}

/// `corners` are `p`'s (see [`HexCorners`]).
#[inline(always)]
pub(crate) fn hex(p: &[V3; 8], corners: &HexCorners) -> Hex {
    let axes = hex_axes(p);
    let centre_det = det(axes[0], axes[1], axes[2]);
    let centre_len2 = [norm2(axes[0]), norm2(axes[1]), norm2(axes[2])];
    let mut jacobian = centre_det / 64.0;
    let mut scaled = centre_det / (centre_len2[0] * centre_len2[1] * centre_len2[2]).sqrt();
    // Only compared with DBL_MIN: the corners' extreme gives the same outcome as a running
    // minimum over their 24 lengths.
    let min_len2 = centre_len2[0]
        .min(centre_len2[1])
        .min(centre_len2[2])
        .min(corners.len2_min);
    let mut corner_min = f64::INFINITY;
    let mut corner_max_abs: f64 = 0.0;
    // Unrolled by hand: a loop here would keep the batch loop over elements from vectorising.
    let mut at_corner = |c: usize| {
        let j = corners.jacobian(c);
        let [lx, ly, lz] = corners.len2[c];
        jacobian = jacobian.min(j);
        scaled = scaled.min(j / (lx * ly * lz).sqrt());
        // From numbers: the same bits as f64::min and f64::max.
        corner_min = min_into(corner_min, j);
        corner_max_abs = max_into(corner_max_abs, j.abs());
    };
    at_corner(0);
    at_corner(1);
    at_corner(2);
    at_corner(3);
    at_corner(4);
    at_corner(5);
    at_corner(6);
    at_corner(7);
    let l2 = centre_len2;
    let skew = (dot(axes[0], axes[1]).abs() / (l2[0] * l2[1]).sqrt())
        .max(dot(axes[0], axes[2]).abs() / (l2[0] * l2[2]).sqrt())
        .max(dot(axes[1], axes[2]).abs() / (l2[1] * l2[2]).sqrt());
    let axes_min = l2[0].min(l2[1]).min(l2[2]).sqrt();
    Hex {
        scaled_jacobian: nan_if_tiny(scaled, min_len2),
        jacobian,
        skew: nan_if_tiny(skew, axes_min),
        corner_min,
        corner_max_abs,
    }
}

/// Verdict metrics of a wedge (VTK order: triangle 0 1 2, triangle 3 4 5 with 3 above 0), plus the
/// extremes of its six corner Jacobians.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Wedge {
    pub scaled_jacobian: f64,
    pub jacobian: f64,
    pub corner_min: f64,
    pub corner_max_abs: f64,
}

/// At each corner c: the nodes a, b, d of Verdict's vectors vec1 = Pa - Pc, vec2 = Pb - Pc,
/// vec3 = Pd - Pc; the corner determinant is vec2 . (vec1 x vec3).
const WEDGE_CORNERS: [[usize; 4]; 6] = [
    [0, 1, 3, 2],
    [1, 2, 4, 0],
    [2, 0, 5, 1],
    [3, 0, 4, 5],
    [4, 1, 5, 3],
    [5, 3, 4, 2],
];

pub(crate) fn wedge(p: &[V3; 6]) -> Wedge {
    let mut jacobian = f64::INFINITY;
    let mut scaled = f64::INFINITY;
    let mut corner_max_abs: f64 = 0.0;
    for [c, a, b, d] in WEDGE_CORNERS {
        let (v1, v2, v3) = (sub(p[a], p[c]), sub(p[b], p[c]), sub(p[d], p[c]));
        let j = det(v2, v1, v3);
        let lengths = (norm2(v1) * norm2(v2) * norm2(v3)).sqrt();
        jacobian = jacobian.min(j);
        scaled = scaled.min(j / lengths);
        corner_max_abs = corner_max_abs.max(j.abs());
    }
    Wedge {
        scaled_jacobian: scaled * 2.0 / 3f64.sqrt(),
        jacobian,
        corner_min: jacobian,
        corner_max_abs,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rectangle_quad() {
        // 2 x 1: scaled Jacobian 1, aspect ratio L_max (sum L) / (4 A) = 2 * 6 / 8, skew 0, flat.
        let q = quad(&[
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [2.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
        ]);
        assert_eq!(
            (q.scaled_jacobian, q.jacobian, q.aspect_ratio),
            (1.0, 2.0, 1.5)
        );
        assert_eq!((q.face.skew, q.warpage), (0.0, 1.0));
    }

    #[test]
    fn brick_hex() {
        // 3 x 2 x 1 brick: Jacobian 6 at every corner and at the centre (X1 X2 X3 / 64).
        let (a, b, c) = (3.0, 2.0, 1.0);
        let p = [
            [0.0, 0.0, 0.0],
            [a, 0.0, 0.0],
            [a, b, 0.0],
            [0.0, b, 0.0],
            [0.0, 0.0, c],
            [a, 0.0, c],
            [a, b, c],
            [0.0, b, c],
        ];
        let h = hex(&p, &HexCorners::new(&p));
        assert_eq!((h.jacobian, h.scaled_jacobian, h.skew), (6.0, 1.0, 0.0));
        assert_eq!((h.corner_min, h.corner_max_abs), (6.0, 6.0));
    }

    #[test]
    fn degenerate_sentinels_become_nan() {
        let t = tri(&[[0.0; 3], [0.0; 3], [0.0; 3]]);
        assert!(t.scaled_jacobian.is_nan() && t.aspect_ratio.is_nan());
        let flat = tet(&[
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ]);
        assert!(flat.aspect_ratio.is_nan() && flat.jacobian == 0.0);
    }
}
