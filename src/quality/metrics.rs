//! Per-element geometric quality metrics in both conventions, from corner positions.

use serde::Serialize;

use super::geom::{cos_between, cross, dot, max_into, min_into, norm, norm2, sub, V3};
use super::hex_corners::{HexCorners, HEX_QUADS};
use super::verdict::{self, QuadFace};
use super::QualityError;
use crate::model::ElementKind;

/// The quality of one element. Every field is NaN where the metric does not apply to the element's
/// kind (see [`Metric::applies_to`]) or where the element is too degenerate to have a value.
///
/// Pre-processor convention (LS-PrePost / HyperMesh, the positioning paper's Table I):
/// - `warpage_deg`: quad: the larger of the angles between the normals of the two triangles of each
///   diagonal split; triangle: 0; solid: the largest over its quadrilateral faces (tet: 0).
/// - `aspect_ratio`: longest edge / shortest edge of the element: Verdict's edge ratio (VTK 9.7.2's
///   hex edge ratio differs: it leaves out the four edges n1-n5 .. n4-n8).
/// - `skew_deg`: quad: 90 - the smaller angle between the lines joining opposite edge midpoints;
///   triangle: 90 - the smallest angle between a median and the line joining the midpoints of the
///   two edges beside it; solid: the largest over all its faces.
/// - `jacobian_ratio`: min det(J) / max |det(J)| over the element's **corner nodes** (not Gauss
///   points); 1 for an ideal element, negative when a corner is inverted. Shells use the corner areas
///   signed by the normal at the centre; tets and triangles have constant J (1, or -1 inverted).
///
/// Verdict convention (as VTK 9.7's vtkMeshQuality computes it, in VTK node order; penta6 via
/// [`PENTA6_TO_VTK_WEDGE`]):
/// - `scaled_jacobian`, `jacobian`: all kinds except beams (triangles have no Verdict Jacobian);
/// - `verdict_aspect_ratio`: triangle, quad and tet only (Verdict has none for hex and wedge);
/// - `verdict_skew`: quad and hex only; `verdict_warpage`: quad only, the variant Verdict's code and
///   VTK compute, min(n0 . n2, n1 . n3)^3 of the unit corner normals (1 = flat), not the
///   documentation's 1 - min(...)^3;
/// - `verdict_face_warpage`, `verdict_face_skew`: hex and penta, the worst Verdict warpage (lowest)
///   and skew (highest) over their quadrilateral faces.
///
/// Size: `measure` is the length, area or signed volume; `characteristic_length` is LS-DYNA's
/// time-step length (see [`super::timestep`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ElementQuality {
    pub warpage_deg: f64,
    pub aspect_ratio: f64,
    pub skew_deg: f64,
    pub jacobian_ratio: f64,
    pub scaled_jacobian: f64,
    pub jacobian: f64,
    pub verdict_aspect_ratio: f64,
    pub verdict_skew: f64,
    pub verdict_warpage: f64,
    pub verdict_face_warpage: f64,
    pub verdict_face_skew: f64,
    pub measure: f64,
    pub characteristic_length: f64,
    /// Non-finite coordinates, a zero-length edge, (near) zero length, area or volume, or a metric
    /// that applies to the kind without a finite value.
    pub degenerate: bool,
}

impl ElementQuality {
    pub(crate) const NAN: ElementQuality = ElementQuality {
        warpage_deg: f64::NAN,
        aspect_ratio: f64::NAN,
        skew_deg: f64::NAN,
        jacobian_ratio: f64::NAN,
        scaled_jacobian: f64::NAN,
        jacobian: f64::NAN,
        verdict_aspect_ratio: f64::NAN,
        verdict_skew: f64::NAN,
        verdict_warpage: f64::NAN,
        verdict_face_warpage: f64::NAN,
        verdict_face_skew: f64::NAN,
        measure: f64::NAN,
        characteristic_length: f64::NAN,
        degenerate: true,
    };

    /// An element is inverted when a corner Jacobian is negative (and it is not degenerate).
    pub fn is_inverted(&self) -> bool {
        !self.degenerate && self.jacobian_ratio < 0.0
    }
}

/// The metrics a report covers, in report and CSV column order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Metric {
    WarpageDeg,
    AspectRatio,
    SkewDeg,
    JacobianRatio,
    ScaledJacobian,
    Jacobian,
    VerdictAspectRatio,
    VerdictSkew,
    VerdictWarpage,
    VerdictFaceWarpage,
    VerdictFaceSkew,
    Measure,
    CharacteristicLength,
    TimeStep,
}

impl Metric {
    pub const ALL: [Metric; 14] = [
        Metric::WarpageDeg,
        Metric::AspectRatio,
        Metric::SkewDeg,
        Metric::JacobianRatio,
        Metric::ScaledJacobian,
        Metric::Jacobian,
        Metric::VerdictAspectRatio,
        Metric::VerdictSkew,
        Metric::VerdictWarpage,
        Metric::VerdictFaceWarpage,
        Metric::VerdictFaceSkew,
        Metric::Measure,
        Metric::CharacteristicLength,
        Metric::TimeStep,
    ];

    /// The column name (also the JSON name).
    pub fn name(self) -> &'static str {
        match self {
            Metric::WarpageDeg => "warpage_deg",
            Metric::AspectRatio => "aspect_ratio",
            Metric::SkewDeg => "skew_deg",
            Metric::JacobianRatio => "jacobian_ratio",
            Metric::ScaledJacobian => "scaled_jacobian",
            Metric::Jacobian => "jacobian",
            Metric::VerdictAspectRatio => "verdict_aspect_ratio",
            Metric::VerdictSkew => "verdict_skew",
            Metric::VerdictWarpage => "verdict_warpage",
            Metric::VerdictFaceWarpage => "verdict_face_warpage",
            Metric::VerdictFaceSkew => "verdict_face_skew",
            Metric::Measure => "measure",
            Metric::CharacteristicLength => "characteristic_length",
            Metric::TimeStep => "time_step",
        }
    }

    /// Whether the metric has a value for elements of this kind.
    pub fn applies_to(self, kind: ElementKind) -> bool {
        use ElementKind::*;
        match self {
            Metric::Measure | Metric::CharacteristicLength | Metric::TimeStep => true,
            Metric::WarpageDeg | Metric::AspectRatio | Metric::SkewDeg | Metric::JacobianRatio => {
                kind != Beam2
            }
            Metric::ScaledJacobian => kind != Beam2,
            Metric::Jacobian => !matches!(kind, Beam2 | Tri3),
            Metric::VerdictAspectRatio => matches!(kind, Tri3 | Quad4 | Tet4),
            Metric::VerdictSkew => matches!(kind, Quad4 | Hex8),
            Metric::VerdictWarpage => kind == Quad4,
            Metric::VerdictFaceWarpage | Metric::VerdictFaceSkew => matches!(kind, Hex8 | Penta6),
        }
    }

    /// The metric's value in an element's quality; NaN for the time step, which needs a material.
    pub fn of(self, q: &ElementQuality) -> f64 {
        match self {
            Metric::WarpageDeg => q.warpage_deg,
            Metric::AspectRatio => q.aspect_ratio,
            Metric::SkewDeg => q.skew_deg,
            Metric::JacobianRatio => q.jacobian_ratio,
            Metric::ScaledJacobian => q.scaled_jacobian,
            Metric::Jacobian => q.jacobian,
            Metric::VerdictAspectRatio => q.verdict_aspect_ratio,
            Metric::VerdictSkew => q.verdict_skew,
            Metric::VerdictWarpage => q.verdict_warpage,
            Metric::VerdictFaceWarpage => q.verdict_face_warpage,
            Metric::VerdictFaceSkew => q.verdict_face_skew,
            Metric::Measure => q.measure,
            Metric::CharacteristicLength => q.characteristic_length,
            Metric::TimeStep => f64::NAN,
        }
    }
}

/// LS-DYNA penta6 (quad n1..n4, n5 above edge n1-n2, n6 above edge n3-n4) to VTK wedge order
/// (triangle 0 1 2, triangle 3 4 5 with 3 above 0, positive when 3 4 5 lies on the side the
/// right-hand normal of 0 1 2 points to): n2 n1 n5 / n3 n4 n6.
pub const PENTA6_TO_VTK_WEDGE: [usize; 6] = [1, 0, 4, 2, 3, 5];

// Faces of the other solids, outward for a positive element (as the hexahedron's `HEX_QUADS`), so
// that their vector areas also give the volume. Together they hold every edge.
const PENTA_QUADS: [[usize; 4]; 3] = [[0, 3, 2, 1], [1, 2, 5, 4], [3, 0, 4, 5]];
const PENTA_TRIS: [[usize; 3]; 2] = [[0, 1, 4], [2, 3, 5]];
const TET_TRIS: [[usize; 3]; 4] = [[0, 2, 1], [0, 1, 3], [1, 2, 3], [2, 0, 3]];

/// The quality of one element from its corner positions, in the model's (LS-DYNA) node order.
/// `corners` must hold exactly `kind.node_count()` positions.
pub fn element_quality(kind: ElementKind, corners: &[V3]) -> Result<ElementQuality, QualityError> {
    let expected = kind.node_count();
    if corners.len() != expected {
        return Err(QualityError::WrongCornerCount {
            kind,
            expected,
            got: corners.len(),
        });
    }
    if !corners.iter().all(|p| p.iter().all(|c| c.is_finite())) {
        return Ok(ElementQuality::NAN);
    }
    let mut q = match kind {
        ElementKind::Hex8 => corners.try_into().map(hex),
        ElementKind::Penta6 => corners.try_into().map(penta),
        ElementKind::Tet4 => corners.try_into().map(tet),
        ElementKind::Quad4 => corners.try_into().map(quad),
        ElementKind::Tri3 => corners.try_into().map(tri),
        ElementKind::Beam2 => corners.try_into().map(beam),
    }
    .map_err(|_| QualityError::WrongCornerCount {
        kind,
        expected,
        got: corners.len(),
    })?;
    q.degenerate = q.degenerate || !applicable_are_finite(kind, &q);
    Ok(q)
}

/// Whether every metric that applies to `kind` (the time step aside) has a finite value.
fn applicable_are_finite(kind: ElementKind, q: &ElementQuality) -> bool {
    Metric::ALL
        .iter()
        .filter(|m| **m != Metric::TimeStep && m.applies_to(kind))
        .all(|m| m.of(q).is_finite())
}

/// Degenerate by size: a zero-length edge or a (near) zero measure relative to the longest edge.
#[inline(always)]
fn tiny(lmax: f64, lmin: f64, measure: f64, dim: i32) -> bool {
    (lmax <= 0.0) | (lmin <= 1e-12 * lmax) | (measure.abs() <= 1e-12 * lmax.powi(dim))
}

#[inline(always)]
fn ratio(min: f64, max_abs: f64) -> f64 {
    if max_abs > 0.0 {
        min / max_abs
    } else {
        f64::NAN
    }
}

pub(crate) fn deg_from_cos(c: f64) -> f64 {
    c.clamp(-1.0, 1.0).acos().to_degrees()
}

pub(crate) fn deg_from_sin(s: f64) -> f64 {
    s.clamp(-1.0, 1.0).asin().to_degrees()
}

/// Sine of the pre-processor skew of a triangle: the largest |cos| between a median and the
/// opposite edge (which is parallel to the line joining the two adjacent edge midpoints).
fn tri_skew_sin(p: &[V3; 3]) -> f64 {
    let mut worst: f64 = 0.0;
    for i in 0..3 {
        let (a, b, c) = (p[i], p[(i + 1) % 3], p[(i + 2) % 3]);
        let mid = [
            (b[0] + c[0]) / 2.0,
            (b[1] + c[1]) / 2.0,
            (b[2] + c[2]) / 2.0,
        ];
        worst = nan_max(worst, cos_between(sub(mid, a), sub(c, b)).abs());
    }
    worst
}

/// min and max that propagate NaN (a NaN face makes the element's value NaN, hence degenerate).
#[inline(always)]
fn nan_min(a: f64, b: f64) -> f64 {
    if a.is_nan() | b.is_nan() {
        f64::NAN
    } else {
        min_into(a, b)
    }
}

#[inline(always)]
fn nan_max(a: f64, b: f64) -> f64 {
    if a.is_nan() | b.is_nan() {
        f64::NAN
    } else {
        max_into(a, b)
    }
}

/// What a solid's faces give: the worst warpage cosine (1 without quadrilateral faces), the worst
/// pre-processor skew sine, the worst Verdict quad skew (NaN without quadrilateral faces), the
/// largest squared doubled face area, six times the volume (divergence theorem over the faces, each
/// about its centroid) and the extreme squared edge lengths.
struct Faces {
    warp_cos: f64,
    skew_sin: f64,
    verdict_skew: f64,
    twice_area2_max: f64,
    six_volume: f64,
    len2_min: f64,
    len2_max: f64,
}

impl Faces {
    #[inline(always)]
    fn area_max(&self) -> f64 {
        0.5 * self.twice_area2_max.sqrt()
    }

    #[inline(always)]
    fn edge_ratio(&self) -> f64 {
        (self.len2_max / self.len2_min).sqrt()
    }
}

/// `(p - origin) / n`: a point's share of the centroid of `n` points, relative to `origin`.
#[inline(always)]
fn share(origin: V3, p: V3, n: usize) -> V3 {
    let n = n as f64;
    [
        (p[0] - origin[0]) / n,
        (p[1] - origin[1]) / n,
        (p[2] - origin[2]) / n,
    ]
}

/// The centroid (relative to the origin of the shares) of points from their [`share`]s.
#[inline(always)]
fn centroid<const N: usize>(shares: [V3; N]) -> V3 {
    let mut c = [0.0; 3];
    for s in shares {
        for a in 0..3 {
            c[a] += s[a];
        }
    }
    c
}

#[inline(always)]
fn centroid_from<const N: usize>(origin: V3, pts: &[V3; N]) -> V3 {
    centroid(pts.map(|p| share(origin, p, N)))
}

impl Faces {
    const NONE: Faces = Faces {
        warp_cos: 1.0,
        skew_sin: 0.0,
        verdict_skew: 0.0,
        twice_area2_max: 0.0,
        six_volume: 0.0,
        len2_min: f64::INFINITY,
        len2_max: 0.0,
    };

    // The running extremes start from numbers, so `min_into` / `max_into` give `f64::min`'s and
    // `f64::max`'s bits.

    /// Take in a quadrilateral face with the given centroid (relative to the solid's origin).
    #[inline(always)]
    fn add_quad(&mut self, centroid: V3, face: &QuadFace) {
        self.add_quad_but_edges(centroid, face);
        for l2 in face.edge_len2 {
            self.len2_min = min_into(self.len2_min, l2);
            self.len2_max = max_into(self.len2_max, l2);
        }
    }

    /// [`Faces::add_quad`] but for the edge lengths (the hexahedron takes them from its corners).
    #[inline(always)]
    fn add_quad_but_edges(&mut self, centroid: V3, face: &QuadFace) {
        self.warp_cos = nan_min(self.warp_cos, face.warp_cos);
        self.skew_sin = nan_max(self.skew_sin, face.skew);
        self.verdict_skew = nan_max(self.verdict_skew, face.skew);
        self.twice_area2_max = max_into(self.twice_area2_max, norm2(face.twice_area));
        self.six_volume += dot(centroid, face.twice_area);
    }

    fn add_tri(&mut self, origin: V3, t: &[V3; 3]) {
        let twice_area = cross(sub(t[1], t[0]), sub(t[2], t[0]));
        self.skew_sin = nan_max(self.skew_sin, tri_skew_sin(t));
        self.twice_area2_max = max_into(self.twice_area2_max, norm2(twice_area));
        self.six_volume += dot(centroid_from(origin, t), twice_area);
        for (a, b) in [(0, 1), (1, 2), (2, 0)] {
            let l2 = norm2(sub(t[b], t[a]));
            self.len2_min = min_into(self.len2_min, l2);
            self.len2_max = max_into(self.len2_max, l2);
        }
    }
}

/// The faces of a penta or tet (the hexahedron shares its corners' values with its faces instead).
fn faces<const N: usize>(p: &[V3; N], quads: &[[usize; 4]], tris: &[[usize; 3]]) -> Faces {
    let mut f = Faces {
        verdict_skew: if quads.is_empty() { f64::NAN } else { 0.0 },
        ..Faces::NONE
    };
    for quad in quads {
        let q = quad.map(|i| p[i]);
        f.add_quad(centroid_from(p[0], &q), &verdict::quad_face(&q));
    }
    for tri in tris {
        f.add_tri(p[0], &tri.map(|i| p[i]));
    }
    f
}

/// A hexahedron's metrics short of its two angles (`acos` and `asin` are library calls): straight-
/// line code without branches or calls, so that a loop of it over lanes vectorises
/// ([`super::hex_batch`]). [`hex_from_raw`] finishes it.
#[derive(Clone, Copy)]
pub(crate) struct HexRaw {
    pub warp_cos: f64,
    pub skew_sin: f64,
    pub aspect_ratio: f64,
    pub jacobian_ratio: f64,
    pub scaled_jacobian: f64,
    pub jacobian: f64,
    pub verdict_skew: f64,
    pub face_warpage: f64,
    pub face_skew: f64,
    pub measure: f64,
    pub characteristic_length: f64,
    pub tiny: bool,
}

#[inline(always)]
pub(crate) fn hex_raw(p: &[V3; 8]) -> HexRaw {
    let corners = HexCorners::new(p);
    let v = verdict::hex(p, &corners);
    let mut f = Faces::NONE;
    // Each node's share of a face centroid, once for the three faces through it.
    let s = |i: usize| share(p[0], p[i], 4);
    let shares = [s(0), s(1), s(2), s(3), s(4), s(5), s(6), s(7)];
    let at = |[a, b, c, d]: [usize; 4]| {
        let (a, b, c, d) = (shares[a], shares[b], shares[c], shares[d]);
        let sum = |i: usize| 0.0 + a[i] + b[i] + c[i] + d[i];
        [sum(0), sum(1), sum(2)]
    };
    f.add_quad_but_edges(at(HEX_QUADS[0]), &corners.face::<0>());
    f.add_quad_but_edges(at(HEX_QUADS[1]), &corners.face::<1>());
    f.add_quad_but_edges(at(HEX_QUADS[2]), &corners.face::<2>());
    f.add_quad_but_edges(at(HEX_QUADS[3]), &corners.face::<3>());
    f.add_quad_but_edges(at(HEX_QUADS[4]), &corners.face::<4>());
    f.add_quad_but_edges(at(HEX_QUADS[5]), &corners.face::<5>());
    // The faces hold each edge twice, the corners too: the same extremes (squared lengths are
    // never -0, so ties have the same bits).
    (f.len2_min, f.len2_max) = (corners.len2_min, corners.len2_max);
    let volume = f.six_volume / 6.0;
    HexRaw {
        warp_cos: f.warp_cos,
        skew_sin: f.skew_sin,
        aspect_ratio: f.edge_ratio(),
        jacobian_ratio: ratio(v.corner_min, v.corner_max_abs),
        scaled_jacobian: v.scaled_jacobian,
        jacobian: v.jacobian,
        verdict_skew: v.skew,
        face_warpage: f.warp_cos.powi(3),
        face_skew: f.verdict_skew,
        measure: volume,
        characteristic_length: volume.abs() / f.area_max(),
        tiny: tiny(f.len2_max.sqrt(), f.len2_min.sqrt(), volume, 3),
    }
}

#[inline(always)]
pub(crate) fn hex_from_raw(r: &HexRaw) -> ElementQuality {
    ElementQuality {
        warpage_deg: deg_from_cos(r.warp_cos),
        aspect_ratio: r.aspect_ratio,
        skew_deg: deg_from_sin(r.skew_sin),
        jacobian_ratio: r.jacobian_ratio,
        scaled_jacobian: r.scaled_jacobian,
        jacobian: r.jacobian,
        verdict_skew: r.verdict_skew,
        verdict_face_warpage: r.face_warpage,
        verdict_face_skew: r.face_skew,
        measure: r.measure,
        characteristic_length: r.characteristic_length,
        degenerate: r.tiny,
        ..ElementQuality::NAN
    }
}

fn hex(p: &[V3; 8]) -> ElementQuality {
    hex_from_raw(&hex_raw(p))
}

fn penta(p: &[V3; 6]) -> ElementQuality {
    let v = verdict::wedge(&PENTA6_TO_VTK_WEDGE.map(|i| p[i]));
    let f = faces(p, &PENTA_QUADS, &PENTA_TRIS);
    let volume = f.six_volume / 6.0;
    ElementQuality {
        warpage_deg: deg_from_cos(f.warp_cos),
        aspect_ratio: f.edge_ratio(),
        skew_deg: deg_from_sin(f.skew_sin),
        jacobian_ratio: ratio(v.corner_min, v.corner_max_abs),
        scaled_jacobian: v.scaled_jacobian,
        jacobian: v.jacobian,
        verdict_face_warpage: f.warp_cos.powi(3),
        verdict_face_skew: f.verdict_skew,
        measure: volume,
        characteristic_length: volume.abs() / f.area_max(),
        degenerate: tiny(f.len2_max.sqrt(), f.len2_min.sqrt(), volume, 3),
        ..ElementQuality::NAN
    }
}

fn tet(p: &[V3; 4]) -> ElementQuality {
    let v = verdict::tet(p);
    let f = faces(p, &[], &TET_TRIS);
    let volume = v.jacobian / 6.0;
    ElementQuality {
        warpage_deg: 0.0,
        aspect_ratio: f.edge_ratio(),
        skew_deg: deg_from_sin(f.skew_sin),
        jacobian_ratio: ratio(v.jacobian, v.jacobian.abs()),
        scaled_jacobian: v.scaled_jacobian,
        jacobian: v.jacobian,
        verdict_aspect_ratio: v.aspect_ratio,
        measure: volume,
        // The smallest altitude: 3 V / largest face area.
        characteristic_length: 3.0 * volume.abs() / f.area_max(),
        degenerate: tiny(f.len2_max.sqrt(), f.len2_min.sqrt(), volume, 3),
        ..ElementQuality::NAN
    }
}

fn quad(p: &[V3; 4]) -> ElementQuality {
    let v = verdict::quad(p);
    let len2 = v.face.edge_len2;
    let lmax = len2.iter().copied().fold(0.0, f64::max).sqrt();
    let lmin = len2.iter().copied().fold(f64::INFINITY, f64::min).sqrt();
    let area = 0.5 * norm(v.face.twice_area);
    ElementQuality {
        warpage_deg: deg_from_cos(v.face.warp_cos),
        aspect_ratio: lmax / lmin,
        skew_deg: deg_from_sin(v.face.skew),
        jacobian_ratio: ratio(v.corner_min, v.corner_max_abs),
        scaled_jacobian: v.scaled_jacobian,
        jacobian: v.jacobian,
        verdict_aspect_ratio: v.aspect_ratio,
        verdict_skew: v.face.skew,
        verdict_warpage: v.warpage,
        measure: area,
        // LS-DYNA ISDO = 0, beta = 0: A / max(L1..L4).
        characteristic_length: area / lmax,
        degenerate: tiny(lmax, lmin, area, 2),
        ..ElementQuality::NAN
    }
}

fn tri(p: &[V3; 3]) -> ElementQuality {
    let v = verdict::tri(p);
    let len2 = [
        norm2(sub(p[1], p[0])),
        norm2(sub(p[2], p[1])),
        norm2(sub(p[0], p[2])),
    ];
    let lmax = len2.iter().copied().fold(0.0, f64::max).sqrt();
    let lmin = len2.iter().copied().fold(f64::INFINITY, f64::min).sqrt();
    let area = 0.5 * v.double_area;
    ElementQuality {
        warpage_deg: 0.0,
        aspect_ratio: lmax / lmin,
        skew_deg: deg_from_sin(tri_skew_sin(p)),
        jacobian_ratio: if area > 0.0 { 1.0 } else { f64::NAN },
        scaled_jacobian: v.scaled_jacobian,
        verdict_aspect_ratio: v.aspect_ratio,
        measure: area,
        // LS-DYNA ISDO = 0, beta = 1: 2 A / max(L1, L2, L3).
        characteristic_length: 2.0 * area / lmax,
        degenerate: tiny(lmax, lmin, area, 2),
        ..ElementQuality::NAN
    }
}

fn beam(p: &[V3; 2]) -> ElementQuality {
    let length = norm(sub(p[1], p[0]));
    ElementQuality {
        measure: length,
        characteristic_length: length,
        degenerate: length <= 0.0,
        ..ElementQuality::NAN
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn angle_between_deg(a: V3, b: V3) -> f64 {
        (dot(a, b) / (norm(a) * norm(b)))
            .clamp(-1.0, 1.0)
            .acos()
            .to_degrees()
    }

    #[test]
    fn right_isosceles_triangle_skew() {
        // At the 45 degree corners the median meets the opposite edge at atan(2) = 63.43 degrees.
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        let want = 90.0 - 2f64.atan().to_degrees();
        assert!((deg_from_sin(tri_skew_sin(&p)) - want).abs() < 1e-12);
    }

    #[test]
    fn corner_normals_give_the_split_warpage() {
        // The warpage from corner normals equals the larger angle between the triangle normals of
        // the two diagonal splits, computed directly.
        let quads = [
            [
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.2],
                [1.1, 0.9, -0.3],
                [0.1, 1.2, 0.4],
            ],
            [
                [0.0, 0.0, 0.0],
                [2.0, 0.1, 0.0],
                [1.7, 1.0, 1.0],
                [-0.2, 0.8, -0.5],
            ],
        ];
        for p in quads {
            let split = |a: usize, b: usize, c: usize, d: usize| {
                let n1 = cross(sub(p[b], p[a]), sub(p[c], p[a]));
                let n2 = cross(sub(p[c], p[a]), sub(p[d], p[a]));
                angle_between_deg(n1, n2)
            };
            let want = split(0, 1, 2, 3).max(split(1, 2, 3, 0));
            let got = deg_from_cos(verdict::quad_face(&p).warp_cos);
            assert!((got - want).abs() < 1e-9, "{got} vs {want}");
        }
    }

    #[test]
    fn face_divergence_gives_the_volume() {
        // A parallelepiped: volume = det of its edge vectors.
        let (a, b, c) = ([2.0, 0.1, 0.0], [0.3, 1.5, 0.2], [0.1, -0.4, 1.2]);
        let o = [5.0, -3.0, 7.0];
        let at = |i: f64, j: f64, k: f64| -> V3 {
            [0, 1, 2].map(|x| o[x] + i * a[x] + j * b[x] + k * c[x])
        };
        let p = [
            at(0.0, 0.0, 0.0),
            at(1.0, 0.0, 0.0),
            at(1.0, 1.0, 0.0),
            at(0.0, 1.0, 0.0),
            at(0.0, 0.0, 1.0),
            at(1.0, 0.0, 1.0),
            at(1.0, 1.0, 1.0),
            at(0.0, 1.0, 1.0),
        ];
        let want = dot(a, cross(b, c));
        let q = hex(&p);
        assert!(
            (q.measure - want).abs() < 1e-12 * want,
            "{} vs {want}",
            q.measure
        );
        // Its corner Jacobians are all equal.
        assert!((q.jacobian_ratio - 1.0).abs() < 1e-12);
        // The wedge that is half of it (LS-DYNA order: quad 0 1 2 3, n5 above 0-1, n6 above 2-3).
        let w = penta(&[p[0], p[1], p[2], p[3], p[4], p[7]]);
        assert!(w.measure > 0.0 && w.scaled_jacobian > 0.0 && w.jacobian_ratio > 0.0);
    }

    #[test]
    fn wedge_order_map_keeps_a_positive_penta_positive() {
        let p = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [0.0, 1.0, 0.0],
            [0.5, 0.0, 1.0],
            [0.5, 1.0, 1.0],
        ];
        let v = verdict::wedge(&PENTA6_TO_VTK_WEDGE.map(|i| p[i]));
        assert!(v.jacobian > 0.0 && v.scaled_jacobian > 0.0);
        assert!(penta(&p).measure > 0.0);
    }

    #[test]
    fn applicability_matches_the_values() {
        let cube: [V3; 8] = crate::model::UNIT_HEX;
        let cases: [(ElementKind, &[V3]); 6] = [
            (ElementKind::Hex8, &cube),
            (
                ElementKind::Penta6,
                &[cube[0], cube[1], cube[2], cube[3], cube[4], cube[7]],
            ),
            (ElementKind::Tet4, &[cube[0], cube[1], cube[3], cube[4]]),
            (ElementKind::Quad4, &cube[..4]),
            (ElementKind::Tri3, &cube[..3]),
            (ElementKind::Beam2, &cube[..2]),
        ];
        for (kind, p) in cases {
            let q = element_quality(kind, p).expect("corner count");
            for m in Metric::ALL {
                if m != Metric::TimeStep {
                    assert_eq!(m.applies_to(kind), m.of(&q).is_finite(), "{kind:?} {m:?}");
                }
            }
        }
    }
}
