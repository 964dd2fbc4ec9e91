//! Hexahedra [`LANES`] at a time: corner coordinates laid out by lane (structure of arrays), so that
//! the loop of the straight-line metric code ([`hex_raw`]) over the lanes vectorises, one element
//! per SIMD lane. Every lane computes exactly what [`hex_raw`] computes for one element (the same
//! operations in the same order), so the values are the ones [`super::element_quality`] gives.

use super::geom::V3;
use super::metrics::{deg_from_cos, deg_from_sin, hex_raw, ElementQuality};

/// Elements per batch.
pub(crate) const LANES: usize = 64;

/// The corner positions of up to [`LANES`] hexahedra: `p[corner][axis][lane]`.
pub(crate) struct HexLanes {
    p: [[[f64; LANES]; 3]; 8],
    raw: RawLanes,
}

/// [`super::metrics::HexRaw`] by lane (with whether the element is degenerate), and whether the
/// lane's corners are all finite.
struct RawLanes {
    warp_cos: [f64; LANES],
    skew_sin: [f64; LANES],
    aspect_ratio: [f64; LANES],
    jacobian_ratio: [f64; LANES],
    scaled_jacobian: [f64; LANES],
    jacobian: [f64; LANES],
    verdict_skew: [f64; LANES],
    face_warpage: [f64; LANES],
    face_skew: [f64; LANES],
    measure: [f64; LANES],
    characteristic_length: [f64; LANES],
    degenerate: [bool; LANES],
    finite: [bool; LANES],
}

impl HexLanes {
    pub fn new() -> HexLanes {
        HexLanes {
            p: [[[0.0; LANES]; 3]; 8],
            raw: RawLanes {
                warp_cos: [0.0; LANES],
                skew_sin: [0.0; LANES],
                aspect_ratio: [0.0; LANES],
                jacobian_ratio: [0.0; LANES],
                scaled_jacobian: [0.0; LANES],
                jacobian: [0.0; LANES],
                verdict_skew: [0.0; LANES],
                face_warpage: [0.0; LANES],
                face_skew: [0.0; LANES],
                measure: [0.0; LANES],
                characteristic_length: [0.0; LANES],
                degenerate: [false; LANES],
                finite: [false; LANES],
            },
        }
    }

    /// The corners of the element in lane `lane` (ignored beyond [`LANES`]).
    #[inline(always)]
    pub fn set(&mut self, lane: usize, corners: &[V3; 8]) {
        if lane < LANES {
            for (axes, pos) in self.p.iter_mut().zip(corners) {
                for (axis, &x) in axes.iter_mut().zip(pos) {
                    axis[lane] = x;
                }
            }
        }
    }

    /// The qualities of the elements in lanes `0..out.len()` (at most [`LANES`]); the other lanes are
    /// computed and ignored.
    pub fn qualities(&mut self, out: &mut [ElementQuality]) {
        raw(&self.p, &mut self.raw);
        let raw = &self.raw;
        for (i, q) in out.iter_mut().enumerate().take(LANES) {
            *q = if raw.finite[i] {
                ElementQuality {
                    warpage_deg: deg_from_cos(raw.warp_cos[i]),
                    aspect_ratio: raw.aspect_ratio[i],
                    skew_deg: deg_from_sin(raw.skew_sin[i]),
                    jacobian_ratio: raw.jacobian_ratio[i],
                    scaled_jacobian: raw.scaled_jacobian[i],
                    jacobian: raw.jacobian[i],
                    verdict_aspect_ratio: f64::NAN,
                    verdict_skew: raw.verdict_skew[i],
                    verdict_warpage: f64::NAN,
                    verdict_face_warpage: raw.face_warpage[i],
                    verdict_face_skew: raw.face_skew[i],
                    measure: raw.measure[i],
                    characteristic_length: raw.characteristic_length[i],
                    degenerate: raw.degenerate[i],
                }
            } else {
                ElementQuality::NAN
            };
        }
    }
}

/// The vectorised loop. The lane index runs through 24 input and 13 output arrays at once, hence
/// the index loop.
#[inline(never)]
#[allow(clippy::needless_range_loop)]
fn raw(p: &[[[f64; LANES]; 3]; 8], out: &mut RawLanes) {
    for i in 0..LANES {
        let at = |c: usize| [p[c][0][i], p[c][1][i], p[c][2][i]];
        let corners = [at(0), at(1), at(2), at(3), at(4), at(5), at(6), at(7)];
        let mut finite = true;
        for c in &corners {
            for x in c {
                finite &= x.is_finite();
            }
        }
        let r = hex_raw(&corners);
        out.warp_cos[i] = r.warp_cos;
        out.skew_sin[i] = r.skew_sin;
        out.aspect_ratio[i] = r.aspect_ratio;
        out.jacobian_ratio[i] = r.jacobian_ratio;
        out.scaled_jacobian[i] = r.scaled_jacobian;
        out.jacobian[i] = r.jacobian;
        out.verdict_skew[i] = r.verdict_skew;
        out.face_warpage[i] = r.face_warpage;
        out.face_skew[i] = r.face_skew;
        out.measure[i] = r.measure;
        out.characteristic_length[i] = r.characteristic_length;
        // What `element_quality` adds: degenerate also when a metric that applies to the
        // hexahedron is not finite (the two angles are finite unless their cosine or sine is NaN).
        out.degenerate[i] = r.tiny
            | r.warp_cos.is_nan()
            | r.skew_sin.is_nan()
            | !(r.aspect_ratio.is_finite()
                & r.jacobian_ratio.is_finite()
                & r.scaled_jacobian.is_finite()
                & r.jacobian.is_finite()
                & r.verdict_skew.is_finite()
                & r.face_warpage.is_finite()
                & r.face_skew.is_finite()
                & r.measure.is_finite()
                & r.characteristic_length.is_finite());
        out.finite[i] = finite;
    }
}

/// The quality of hexahedra from their corner positions (LS-DYNA node order), appended to `out` in
/// order: what [`super::element_quality`] gives each, bit for bit, computed [`LANES`] elements at a
/// time, one element per SIMD lane.
pub fn hex_qualities(corners: impl IntoIterator<Item = [V3; 8]>, out: &mut Vec<ElementQuality>) {
    let mut lanes = HexLanes::new();
    let mut n = 0;
    let mut flush = |lanes: &mut HexLanes, n: usize| {
        let start = out.len();
        out.resize(start + n, ElementQuality::NAN);
        lanes.qualities(&mut out[start..]);
    };
    for hex in corners {
        lanes.set(n, &hex);
        n += 1;
        if n == LANES {
            flush(&mut lanes, n);
            n = 0;
        }
    }
    if n > 0 {
        flush(&mut lanes, n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ElementKind;
    use crate::quality::element_quality;

    fn same(a: f64, b: f64) -> bool {
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
    }

    #[test]
    fn batches_give_the_single_element_bits() {
        // Jittered, inverted, collapsed, flat and non-finite hexahedra; a count that leaves a
        // partial last batch.
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut rnd = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let unit: [V3; 8] = crate::model::UNIT_HEX;
        let hexes: Vec<[V3; 8]> = (0..3 * LANES + 5)
            .map(|i| {
                let jitter = [0.1, 0.6, 1.5][i % 3];
                let mut p = unit.map(|c| c.map(|x| 3.0 * x + jitter * rnd()));
                match i % 11 {
                    3 => p.swap(0, 4),
                    5 => p[1] = p[0],
                    7 => {
                        let bottom = [p[0], p[1], p[2], p[3]];
                        p[4..].copy_from_slice(&bottom);
                    }
                    9 => p[2][1] = f64::NAN,
                    10 => p[6][0] = f64::INFINITY,
                    _ => {}
                }
                p
            })
            .collect();
        let mut batched = Vec::new();
        hex_qualities(hexes.iter().copied(), &mut batched);
        assert_eq!(batched.len(), hexes.len());
        for (p, b) in hexes.iter().zip(&batched) {
            let q = element_quality(ElementKind::Hex8, p).expect("eight corners");
            let (qs, bs) = (format!("{q:?}"), format!("{b:?}"));
            assert_eq!(qs, bs);
            for (x, y) in [
                (q.warpage_deg, b.warpage_deg),
                (q.aspect_ratio, b.aspect_ratio),
                (q.skew_deg, b.skew_deg),
                (q.jacobian_ratio, b.jacobian_ratio),
                (q.scaled_jacobian, b.scaled_jacobian),
                (q.jacobian, b.jacobian),
                (q.verdict_skew, b.verdict_skew),
                (q.verdict_face_warpage, b.verdict_face_warpage),
                (q.verdict_face_skew, b.verdict_face_skew),
                (q.measure, b.measure),
                (q.characteristic_length, b.characteristic_length),
            ] {
                assert!(same(x, y), "{qs}");
            }
        }
        assert!(batched.iter().any(|q| q.degenerate) && batched.iter().any(|q| q.is_inverted()));
    }
}
