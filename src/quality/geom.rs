//! Small vector helpers on `[f64; 3]` for the metric code.

pub(crate) type V3 = [f64; 3];

#[inline]
pub(crate) fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
pub(crate) fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline]
pub(crate) fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline]
pub(crate) fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub(crate) fn norm2(a: V3) -> f64 {
    dot(a, a)
}

#[inline]
pub(crate) fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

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
