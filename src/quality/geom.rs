//! Vector helpers for the metric code: the shared ones of `model::vec3`, and two of its own.

pub(crate) use crate::model::vec3::{add, cross, dot, norm, norm2, sub, V3};

/// Triple product a . (b x c), the determinant of the columns a, b, c.
#[inline]
pub(crate) fn det(a: V3, b: V3, c: V3) -> f64 {
    dot(a, cross(b, c))
}

/// Cosine of the angle between two vectors, NaN when either has zero length.
#[inline]
pub(crate) fn cos_between(a: V3, b: V3) -> f64 {
    let d = (norm2(a) * norm2(b)).sqrt();
    if d > 0.0 {
        (dot(a, b) / d).clamp(-1.0, 1.0)
    } else {
        f64::NAN
    }
}

/// `acc.min(x)` where `acc` is not NaN (a running minimum started from a number): the same bits
/// (a NaN `x` leaves `acc`, a tie keeps `acc`) as one `minsd`/`minpd`, without `f64::min`'s
/// fix-up for a NaN first operand.
#[inline(always)]
pub(crate) fn min_into(acc: f64, x: f64) -> f64 {
    if x < acc {
        x
    } else {
        acc
    }
}

/// `acc.max(x)` where `acc` is not NaN; see [`min_into`].
#[inline(always)]
pub(crate) fn max_into(acc: f64, x: f64) -> f64 {
    if x > acc {
        x
    } else {
        acc
    }
}
