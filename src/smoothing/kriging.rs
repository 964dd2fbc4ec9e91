//! Dual kriging with linear drift.
//!
//! The interpolant of values `v_i` given at control points `x_i` is
//! `u(x) = Σ_i b_i K(|x - x_i|) + a0 + a·x`, with `[K + λI, P; Pᵀ, 0] [b; a] = [v; 0]`,
//! `K(h) = h` (linear, the default) or `K(h) = h³` (cubic), λ the nugget (0: exact interpolation) and
//! `P` the rows `[1 x y z]`. With λ = 0 this is scipy's `RBFInterpolator(kernel="linear" or "cubic",
//! degree=1)`. The system is factored once and solved for any number of value columns: on the null
//! space of the drift (`b = Q2 c` with `Pᵀ Q2 = 0`, four Householder reflectors), where `Q2ᵀ K Q2` is
//! definite for these kernels (negative for `K(h) = h`, positive for `h³`: they are conditionally
//! definite), so a Cholesky factorisation of half the cost of LU does; dense LU with partial pivoting
//! remains the fallback (a nugget can make the reduced matrix indefinite).
//!
//! Coordinates are centred and scaled to unit size inside, which keeps the system well conditioned
//! at any model size and changes nothing: both kernels are homogeneous, the drift spans the same
//! space, and the nugget is scaled with the kernel.

use nalgebra::{Cholesky, DMatrix, LU};
use serde::{Deserialize, Serialize};

/// The covariance `K(h)` of the kriging system.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// `K(h) = h`.
    #[default]
    Linear,
    /// `K(h) = h³`.
    Cubic,
}

impl Kernel {
    #[inline]
    pub fn eval(self, h: f64) -> f64 {
        match self {
            Kernel::Linear => h,
            Kernel::Cubic => h * h * h,
        }
    }

    /// The power `p` in `K(h) = h^p`.
    fn power(self) -> i32 {
        match self {
            Kernel::Linear => 1,
            Kernel::Cubic => 3,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Kernel::Linear => "linear",
            Kernel::Cubic => "cubic",
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KrigingError {
    #[error("kriging with linear drift needs at least 4 control points, got {count}")]
    TooFewPoints { count: usize },
    #[error("control point {index} has a non-finite coordinate")]
    NonFinite { index: usize },
    #[error("control points {a} and {b} coincide")]
    Coincident { a: usize, b: usize },
    #[error("the control points are coplanar (or collinear): the linear drift is undetermined")]
    Coplanar,
    #[error("the kriging system is singular (pivot ratio {ratio:.1e})")]
    Singular { ratio: f64 },
    #[error("{got} value rows given for {expected} control points")]
    ValueShape { expected: usize, got: usize },
    #[error("the nugget must be finite and not negative, got {nugget}")]
    BadNugget { nugget: f64 },
}

/// A factored kriging system over a set of control points.
pub struct Kriging {
    /// Control points in the scaled frame.
    points: Vec<[f64; 3]>,
    centre: [f64; 3],
    scale: f64,
    kernel: Kernel,
    factor: Factor,
}

/// Four Householder reflectors `H_j = I - tau_j u_j u_jᵀ` (u_j zero above row j) with
/// `H_3 H_2 H_1 H_0 P = [R; 0]`.
struct Reflectors {
    u: [Vec<f64>; 4],
    tau: [f64; 4],
}

impl Reflectors {
    /// Apply `Qᵀ = H_3 H_2 H_1 H_0` to the columns of `m` (n x c, column-major in nalgebra).
    fn apply_qt(&self, m: &mut DMatrix<f64>) {
        for j in 0..4 {
            self.apply(j, m);
        }
    }

    /// Apply `Q = H_0 H_1 H_2 H_3`.
    fn apply_q(&self, m: &mut DMatrix<f64>) {
        for j in (0..4).rev() {
            self.apply(j, m);
        }
    }

    fn apply(&self, j: usize, m: &mut DMatrix<f64>) {
        let (u, tau) = (&self.u[j], self.tau[j]);
        for mut col in m.column_iter_mut() {
            let d: f64 = (j..u.len()).map(|i| u[i] * col[i]).sum();
            let f = tau * d;
            for i in j..u.len() {
                col[i] -= f * u[i];
            }
        }
    }
}

// One factor per region, never in bulk: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
enum Factor {
    /// The reduced system on the drift's null space: `sign * Q2ᵀ K Q2 = L Lᵀ`, with `M12 = Q1ᵀ K Q2`
    /// and `R` for the drift coefficients.
    Null {
        q: Reflectors,
        chol: Cholesky<f64, nalgebra::Dyn>,
        sign: f64,
        m12: DMatrix<f64>,
        r: nalgebra::Matrix4<f64>,
    },
    Lu(LU<f64, nalgebra::Dyn, nalgebra::Dyn>),
}

/// The dual kriging matrix `[K + λI, P; Pᵀ, 0]` of scaled points.
fn system_matrix(scaled: &[[f64; 3]], kernel: Kernel, nugget: f64) -> DMatrix<f64> {
    let n = scaled.len();
    let mut m = DMatrix::<f64>::zeros(n + 4, n + 4);
    for i in 0..n {
        for j in i..n {
            let k = kernel.eval(dist(&scaled[i], &scaled[j]));
            m[(i, j)] = k;
            m[(j, i)] = k;
        }
        m[(i, i)] += nugget;
        let p = [1.0, scaled[i][0], scaled[i][1], scaled[i][2]];
        for (c, v) in p.into_iter().enumerate() {
            m[(i, n + c)] = v;
            m[(n + c, i)] = v;
        }
    }
    m
}

/// Householder QR of the n x 4 drift matrix `P` (rows `[1 x y z]`): the reflectors and `R`.
fn drift_qr(points: &[[f64; 3]]) -> (Reflectors, nalgebra::Matrix4<f64>) {
    let n = points.len();
    let mut p = DMatrix::<f64>::from_fn(n, 4, |i, c| if c == 0 { 1.0 } else { points[i][c - 1] });
    let mut u: [Vec<f64>; 4] = Default::default();
    let mut tau = [0.0; 4];
    for j in 0..4 {
        let norm = (j..n).map(|i| p[(i, j)] * p[(i, j)]).sum::<f64>().sqrt();
        let mut v = vec![0.0; n];
        for i in j..n {
            v[i] = p[(i, j)];
        }
        let alpha = if v[j] >= 0.0 { -norm } else { norm };
        v[j] -= alpha;
        let vv: f64 = v.iter().map(|x| x * x).sum();
        tau[j] = if vv > 0.0 { 2.0 / vv } else { 0.0 };
        u[j] = v;
        let h = Reflectors { u: u.clone(), tau };
        h.apply(j, &mut p);
    }
    let r = nalgebra::Matrix4::from_fn(|i, c| if i <= c { p[(i, c)] } else { 0.0 });
    (Reflectors { u, tau }, r)
}

/// Factor `[K P; Pᵀ 0]` on the null space of `Pᵀ` (see the module notes), or `None` when the reduced
/// matrix is not definite or is badly conditioned (the caller falls back to LU).
fn null_space_factor(k: &DMatrix<f64>, points: &[[f64; 3]]) -> Option<Factor> {
    let n = points.len();
    let (q, r) = drift_qr(points);
    let rd: Vec<f64> = (0..4).map(|i| r[(i, i)].abs()).collect();
    let rmax = rd.iter().cloned().fold(0.0, f64::max);
    if rd.iter().any(|&d| d.is_nan() || d <= 1e-12 * rmax) {
        return None;
    }
    // M = Qᵀ K Q (K symmetric: apply Qᵀ to the columns, transpose, again).
    let mut m = k.clone();
    q.apply_qt(&mut m);
    m.transpose_mut();
    q.apply_qt(&mut m);
    let m22 = m.view((4, 4), (n - 4, n - 4));
    let trace: f64 = (0..n - 4).map(|i| m22[(i, i)]).sum();
    let sign = if trace < 0.0 { -1.0 } else { 1.0 };
    let s = m22 * sign;
    let chol = Cholesky::new(s)?;
    let l = chol.l_dirty();
    let d: Vec<f64> = (0..n - 4).map(|i| l[(i, i)] * l[(i, i)]).collect();
    let max = d.iter().cloned().fold(0.0, f64::max);
    let min = d.iter().cloned().fold(f64::INFINITY, f64::min);
    if min.is_nan() || min <= 0.0 || max / min > 1e13 {
        return None;
    }
    let m12 = m.view((0, 4), (4, n - 4)).into_owned();
    Some(Factor::Null {
        q,
        chol,
        sign,
        m12,
        r,
    })
}

/// The weights of one fit: `b` (n x m, row-major) and the drift `a` (4 x m, row-major) for `m`
/// value columns, in the scaled frame of its [`Kriging`].
#[derive(Clone, Debug)]
pub struct Fit {
    pub columns: usize,
    b: Vec<f64>,
    a: Vec<f64>,
}

fn dist(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

impl Kriging {
    /// Factor the system for `points` (mm). Coincident points (closer than 1e-9 of the point cloud's
    /// size) and coplanar sets are refused.
    pub fn new(points: &[[f64; 3]], kernel: Kernel, nugget: f64) -> Result<Self, KrigingError> {
        let n = points.len();
        if n < 4 {
            return Err(KrigingError::TooFewPoints { count: n });
        }
        if !nugget.is_finite() || nugget < 0.0 {
            return Err(KrigingError::BadNugget { nugget });
        }
        if let Some(index) = points.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(KrigingError::NonFinite { index });
        }
        let mut lo = points[0];
        let mut hi = points[0];
        for p in points {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let centre = [
            (lo[0] + hi[0]) / 2.0,
            (lo[1] + hi[1]) / 2.0,
            (lo[2] + hi[2]) / 2.0,
        ];
        let scale = dist(&lo, &hi) / 2.0;
        if scale == 0.0 {
            return Err(KrigingError::Coincident { a: 0, b: 1 });
        }
        let scaled: Vec<[f64; 3]> = points
            .iter()
            .map(|p| {
                [
                    (p[0] - centre[0]) / scale,
                    (p[1] - centre[1]) / scale,
                    (p[2] - centre[2]) / scale,
                ]
            })
            .collect();
        check_coincident(&scaled)?;
        check_coplanar(&scaled)?;
        let nugget = nugget / scale.powi(kernel.power());
        let size = n + 4;
        let m = system_matrix(&scaled, kernel, nugget);
        let factor = match null_space_factor(&m.view((0, 0), (n, n)).into_owned(), &scaled) {
            Some(f) => f,
            None => {
                let lu = m.lu();
                let u = lu.u();
                let diag: Vec<f64> = (0..size).map(|i| u[(i, i)].abs()).collect();
                let max = diag.iter().cloned().fold(0.0, f64::max);
                let min = diag.iter().cloned().fold(f64::INFINITY, f64::min);
                if min.is_nan() || min <= 0.0 || max / min > 1e13 {
                    return Err(KrigingError::Singular {
                        ratio: if min > 0.0 { max / min } else { f64::INFINITY },
                    });
                }
                Factor::Lu(lu)
            }
        };
        Ok(Kriging {
            points: scaled,
            centre,
            scale,
            kernel,
            factor,
        })
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    fn to_scaled(&self, x: &[f64; 3]) -> [f64; 3] {
        [
            (x[0] - self.centre[0]) / self.scale,
            (x[1] - self.centre[1]) / self.scale,
            (x[2] - self.centre[2]) / self.scale,
        ]
    }

    /// Fit `columns` value columns: `values` holds one row of `columns` values per control point
    /// (row-major, `len() * columns` entries).
    pub fn fit(&self, values: &[f64], columns: usize) -> Result<Fit, KrigingError> {
        let n = self.len();
        if columns == 0 || values.len() != n * columns {
            return Err(KrigingError::ValueShape {
                expected: n,
                got: values.len() / columns.max(1),
            });
        }
        let sol = match &self.factor {
            Factor::Lu(lu) => {
                let mut rhs = DMatrix::<f64>::zeros(n + 4, columns);
                for i in 0..n {
                    for c in 0..columns {
                        rhs[(i, c)] = values[i * columns + c];
                    }
                }
                lu.solve(&rhs).ok_or(KrigingError::Singular {
                    ratio: f64::INFINITY,
                })?
            }
            Factor::Null {
                q,
                chol,
                sign,
                m12,
                r,
            } => {
                // W = Qᵀ V; c = (Q2ᵀ K Q2)⁻¹ W2; b = Q [0; c]; a = R⁻¹ (W1 - M12 c).
                let mut w = DMatrix::<f64>::from_fn(n, columns, |i, c| values[i * columns + c]);
                q.apply_qt(&mut w);
                let w2 = w.view((4, 0), (n - 4, columns)).into_owned();
                let c = chol.solve(&w2) * *sign;
                let w1 = w.view((0, 0), (4, columns)) - m12 * &c;
                let a = r
                    .solve_upper_triangular(&w1)
                    .ok_or(KrigingError::Singular {
                        ratio: f64::INFINITY,
                    })?;
                let mut b = DMatrix::<f64>::zeros(n, columns);
                b.view_mut((4, 0), (n - 4, columns)).copy_from(&c);
                q.apply_q(&mut b);
                let mut sol = DMatrix::<f64>::zeros(n + 4, columns);
                sol.view_mut((0, 0), (n, columns)).copy_from(&b);
                sol.view_mut((n, 0), (4, columns)).copy_from(&a);
                sol
            }
        };
        let mut b = vec![0.0; n * columns];
        let mut a = vec![0.0; 4 * columns];
        for c in 0..columns {
            for i in 0..n {
                b[i * columns + c] = sol[(i, c)];
            }
            for k in 0..4 {
                a[k * columns + c] = sol[(n + k, c)];
            }
        }
        Ok(Fit { columns, b, a })
    }

    /// Evaluate a fit at `x` (mm) into `out` (`fit.columns` values).
    pub fn eval_into(&self, fit: &Fit, x: &[f64; 3], out: &mut [f64]) {
        let m = fit.columns;
        let xs = self.to_scaled(x);
        let out = &mut out[..m];
        let p = [1.0, xs[0], xs[1], xs[2]];
        for (c, o) in out.iter_mut().enumerate() {
            *o = (0..4).map(|k| p[k] * fit.a[k * m + c]).sum();
        }
        for (pt, row) in self.points.iter().zip(fit.b.chunks_exact(m)) {
            let k = self.kernel.eval(dist(&xs, pt));
            for (o, &w) in out.iter_mut().zip(row) {
                *o += k * w;
            }
        }
    }

    /// Evaluate a fit at `x` (mm).
    pub fn eval(&self, fit: &Fit, x: &[f64; 3]) -> Vec<f64> {
        let mut out = vec![0.0; fit.columns];
        self.eval_into(fit, x, &mut out);
        out
    }
}

fn check_coincident(p: &[[f64; 3]]) -> Result<(), KrigingError> {
    // Sort by x, then compare neighbours within the tolerance window.
    let tol = 1e-9;
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by(|&a, &b| p[a][0].total_cmp(&p[b][0]));
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if p[j][0] - p[i][0] > tol {
                break;
            }
            if dist(&p[i], &p[j]) <= tol {
                return Err(KrigingError::Coincident {
                    a: i.min(j),
                    b: i.max(j),
                });
            }
        }
    }
    Ok(())
}

fn check_coplanar(p: &[[f64; 3]]) -> Result<(), KrigingError> {
    let n = p.len() as f64;
    let mut mean = [0.0; 3];
    for q in p {
        for a in 0..3 {
            mean[a] += q[a] / n;
        }
    }
    let mut cov = nalgebra::Matrix3::<f64>::zeros();
    for q in p {
        let d = nalgebra::Vector3::new(q[0] - mean[0], q[1] - mean[1], q[2] - mean[2]);
        cov += d * d.transpose();
    }
    let eig = cov.symmetric_eigenvalues();
    let max = eig.iter().cloned().fold(0.0, f64::max);
    let min = eig.iter().cloned().fold(f64::INFINITY, f64::min);
    if max <= 0.0 || min <= 1e-12 * max {
        return Err(KrigingError::Coplanar);
    }
    Ok(())
}

/// The posture-independent blend vectors of DESIGN.md: for control points tagged with segments,
/// `h_s(x) = Σ_{i in s} w_i(x) [x_i; 1]` at each query point, so that a posture with segment
/// transforms `T_s` places the point at `Σ_s T_s h_s(x)`. Returns `queries.len() * segments` vectors,
/// query-major. One solve with 4 right-hand sides per segment.
pub fn segment_blend(
    kriging: &Kriging,
    control: &[[f64; 3]],
    segment_of: &[usize],
    segments: usize,
    queries: &[[f64; 3]],
) -> Result<Vec<[f64; 4]>, KrigingError> {
    let n = kriging.len();
    if control.len() != n || segment_of.len() != n {
        return Err(KrigingError::ValueShape {
            expected: n,
            got: control.len().min(segment_of.len()),
        });
    }
    let cols = 4 * segments;
    let mut values = vec![0.0; n * cols];
    for (i, (x, &s)) in control.iter().zip(segment_of).enumerate() {
        if s >= segments {
            return Err(KrigingError::ValueShape {
                expected: segments,
                got: s + 1,
            });
        }
        let row = &mut values[i * cols + 4 * s..i * cols + 4 * s + 4];
        row.copy_from_slice(&[x[0], x[1], x[2], 1.0]);
    }
    let fit = kriging.fit(&values, cols)?;
    let mut out = vec![[0.0; 4]; queries.len() * segments];
    let mut buf = vec![0.0; cols];
    for (q, x) in queries.iter().enumerate() {
        kriging.eval_into(&fit, x, &mut buf);
        for s in 0..segments {
            out[q * segments + s].copy_from_slice(&buf[4 * s..4 * s + 4]);
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small deterministic generator (xorshift) for test clouds.
    fn cloud(n: usize, seed: u64) -> Vec<[f64; 3]> {
        let mut s = seed;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s % 1_000_000) as f64 / 1_000_000.0
        };
        (0..n)
            .map(|_| [next() * 100.0, next() * 80.0 - 40.0, next() * 60.0 + 500.0])
            .collect()
    }

    #[test]
    fn null_space_cholesky_equals_the_full_lu_solve() {
        let pts = cloud(300, 11);
        let vals: Vec<f64> = (0..300 * 3)
            .map(|i| ((i * 37) % 101) as f64 / 10.0 - 5.0)
            .collect();
        for kernel in [Kernel::Linear, Kernel::Cubic] {
            let k = Kriging::new(&pts, kernel, 0.0).expect("factors");
            assert!(matches!(k.factor, Factor::Null { .. }), "{kernel:?}");
            let lu = Kriging {
                factor: Factor::Lu(system_matrix(&k.points, kernel, 0.0).lu()),
                points: k.points.clone(),
                ..k
            };
            let k = Kriging::new(&pts, kernel, 0.0).expect("factors");
            let (f1, f2) = (
                k.fit(&vals, 3).expect("fit"),
                lu.fit(&vals, 3).expect("fit"),
            );
            for x in cloud(50, 5) {
                let (a, b) = (k.eval(&f1, &x), lu.eval(&f2, &x));
                for (p, q) in a.iter().zip(&b) {
                    assert!(
                        (p - q).abs() < 1e-8 * (1.0 + q.abs()),
                        "{kernel:?}: {p} vs {q}"
                    );
                }
            }
        }
        // A nugget that makes the reduced matrix indefinite falls back to LU and still solves.
        let k = Kriging::new(&pts, Kernel::Linear, 1e3).expect("factors");
        assert!(k.fit(&vals, 3).is_ok());
    }

    #[test]
    fn reproduces_control_values_and_linear_fields() {
        let pts = cloud(40, 7);
        for kernel in [Kernel::Linear, Kernel::Cubic] {
            let k = Kriging::new(&pts, kernel, 0.0).expect("factors");
            // A quadratic field is interpolated at the control points...
            let vals: Vec<f64> = pts.iter().map(|p| p[0] * p[1] * 0.01 + p[2]).collect();
            let fit = k.fit(&vals, 1).expect("fits");
            for (p, v) in pts.iter().zip(&vals) {
                assert!((k.eval(&fit, p)[0] - v).abs() < 1e-8, "{kernel:?}");
            }
            // ...and a linear field is reproduced everywhere.
            let lin = |p: &[f64; 3]| 3.0 * p[0] - 2.0 * p[1] + 0.5 * p[2] + 7.0;
            let vals: Vec<f64> = pts.iter().map(lin).collect();
            let fit = k.fit(&vals, 1).expect("fits");
            for q in cloud(25, 99) {
                assert!((k.eval(&fit, &q)[0] - lin(&q)).abs() < 1e-8, "{kernel:?}");
            }
        }
    }

    #[test]
    fn blend_weights_sum_to_the_point_itself() {
        let pts = cloud(50, 3);
        let seg: Vec<usize> = pts.iter().map(|p| usize::from(p[0] > 50.0)).collect();
        let k = Kriging::new(&pts, Kernel::Linear, 0.0).expect("factors");
        let queries = cloud(30, 11);
        let h = segment_blend(&k, &pts, &seg, 2, &queries).expect("blends");
        for (q, x) in queries.iter().enumerate() {
            for c in 0..4 {
                let sum = h[2 * q][c] + h[2 * q + 1][c];
                let want = if c < 3 { x[c] } else { 1.0 };
                assert!((sum - want).abs() < 1e-8, "{sum} vs {want}");
            }
        }
        // At a control point the blend is that point, all in its own segment.
        let h = segment_blend(&k, &pts, &seg, 2, &pts[..5]).expect("blends");
        for (i, p) in pts[..5].iter().enumerate() {
            let own = h[2 * i + seg[i]];
            let other = h[2 * i + 1 - seg[i]];
            for c in 0..3 {
                assert!((own[c] - p[c]).abs() < 1e-8 && other[c].abs() < 1e-8);
            }
            assert!((own[3] - 1.0).abs() < 1e-10 && other[3].abs() < 1e-10);
        }
    }

    #[test]
    fn nugget_smooths_instead_of_interpolating() {
        let pts = cloud(30, 5);
        let vals: Vec<f64> = pts.iter().map(|p| (p[0] * 0.1).sin()).collect();
        let exact = Kriging::new(&pts, Kernel::Linear, 0.0).expect("factors");
        let smooth = Kriging::new(&pts, Kernel::Linear, 50.0).expect("factors");
        let (fe, fs) = (
            exact.fit(&vals, 1).expect("fit"),
            smooth.fit(&vals, 1).expect("fit"),
        );
        let err = |k: &Kriging, f: &Fit| {
            pts.iter()
                .zip(&vals)
                .map(|(p, v)| (k.eval(f, p)[0] - v).abs())
                .fold(0.0, f64::max)
        };
        assert!(err(&exact, &fe) < 1e-9);
        assert!(err(&smooth, &fs) > 1e-3);
    }

    #[test]
    fn invariant_under_translation_and_scale() {
        let pts = cloud(20, 21);
        let vals: Vec<f64> = pts.iter().map(|p| p[0].sqrt() + p[2] * 0.1).collect();
        let q = [40.0, 3.0, 530.0];
        let k = Kriging::new(&pts, Kernel::Cubic, 0.0).expect("factors");
        let v = k.eval(&k.fit(&vals, 1).expect("fit"), &q)[0];
        let moved: Vec<[f64; 3]> = pts
            .iter()
            .map(|p| [p[0] * 3.0 + 1e4, p[1] * 3.0, p[2] * 3.0 - 7.0])
            .collect();
        let k2 = Kriging::new(&moved, Kernel::Cubic, 0.0).expect("factors");
        let v2 = k2.eval(
            &k2.fit(&vals, 1).expect("fit"),
            &[q[0] * 3.0 + 1e4, q[1] * 3.0, q[2] * 3.0 - 7.0],
        )[0];
        assert!((v - v2).abs() < 1e-8 * v.abs().max(1.0), "{v} vs {v2}");
    }

    #[test]
    fn bad_control_sets_are_refused() {
        let mut pts = cloud(10, 1);
        assert_eq!(
            Kriging::new(&pts[..3], Kernel::Linear, 0.0).err(),
            Some(KrigingError::TooFewPoints { count: 3 })
        );
        pts[7] = pts[2];
        assert_eq!(
            Kriging::new(&pts, Kernel::Linear, 0.0).err(),
            Some(KrigingError::Coincident { a: 2, b: 7 })
        );
        let flat: Vec<[f64; 3]> = cloud(10, 2)
            .into_iter()
            .map(|p| [p[0], p[1], 3.0])
            .collect();
        assert_eq!(
            Kriging::new(&flat, Kernel::Linear, 0.0).err(),
            Some(KrigingError::Coplanar)
        );
        let mut nan = cloud(10, 4);
        nan[5][1] = f64::NAN;
        assert_eq!(
            Kriging::new(&nan, Kernel::Linear, 0.0).err(),
            Some(KrigingError::NonFinite { index: 5 })
        );
        assert!(matches!(
            Kriging::new(&cloud(10, 4), Kernel::Linear, -1.0),
            Err(KrigingError::BadNugget { .. })
        ));
        let k = Kriging::new(&cloud(10, 4), Kernel::Linear, 0.0).expect("factors");
        assert!(matches!(
            k.fit(&[1.0; 9], 1),
            Err(KrigingError::ValueShape { .. })
        ));
    }
}
