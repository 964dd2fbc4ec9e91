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

    /// `Qᵀ M Q` of a symmetric `m` (n x n), in place. Each reflector is a rank-two update,
    /// `H M H = M - u wᵀ - w uᵀ` with `p = τ M u` and `w = p - (τ/2)(uᵀp) u`: three sweeps over the
    /// columns per reflector, and the result stays exactly symmetric.
    fn congruence(&self, m: &mut DMatrix<f64>) {
        let n = m.nrows();
        let mut w = vec![0.0; n];
        for j in 0..4 {
            let (u, tau) = (&self.u[j], self.tau[j]);
            w.fill(0.0);
            for (col, &uc) in m.as_slice().chunks_exact(n).zip(u).skip(j) {
                let f = tau * uc;
                w.iter_mut().zip(col).for_each(|(wi, mi)| *wi += f * mi);
            }
            let k = 0.5 * tau * u.iter().zip(&w).map(|(a, b)| a * b).sum::<f64>();
            w.iter_mut().zip(u).for_each(|(wi, ui)| *wi -= k * ui);
            for ((col, &uc), &wc) in m.as_mut_slice().chunks_exact_mut(n).zip(u).zip(&w) {
                for ((mi, ui), wi) in col.iter_mut().zip(u).zip(&w) {
                    *mi -= ui * wc + wi * uc;
                }
            }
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

/// The dual kriging matrix `[K + λI, P; Pᵀ, 0]` of scaled points (the LU fallback's).
fn system_matrix(scaled: &[[f64; 3]], kernel: Kernel, nugget: f64) -> DMatrix<f64> {
    let n = scaled.len();
    let mut m = DMatrix::<f64>::zeros(n + 4, n + 4);
    m.view_mut((0, 0), (n, n))
        .copy_from(&kernel_matrix(scaled, kernel, nugget));
    for (i, x) in scaled.iter().enumerate() {
        for (c, v) in [1.0, x[0], x[1], x[2]].into_iter().enumerate() {
            m[(i, n + c)] = v;
            m[(n + c, i)] = v;
        }
    }
    m
}

/// The kernel block `K + λI` of scaled points (n x n, exactly symmetric), a column at a time.
fn kernel_matrix(scaled: &[[f64; 3]], kernel: Kernel, nugget: f64) -> DMatrix<f64> {
    let n = scaled.len();
    let mut k = DMatrix::<f64>::zeros(n, n);
    for (j, col) in k.as_mut_slice().chunks_exact_mut(n).enumerate() {
        kernel_column(scaled, &scaled[j], kernel, col);
        col[j] += nugget;
    }
    k
}

/// `out[i] = K(|points[i] - x|)`, written so that it vectorises.
fn kernel_column(points: &[[f64; 3]], x: &[f64; 3], kernel: Kernel, out: &mut [f64]) {
    for (o, p) in out.iter_mut().zip(points) {
        *o = ((p[0] - x[0]).powi(2) + (p[1] - x[1]).powi(2) + (p[2] - x[2]).powi(2)).sqrt();
    }
    if kernel == Kernel::Cubic {
        out.iter_mut().for_each(|h| *h = *h * *h * *h);
    }
}

/// Columns per panel of [`cholesky_blocked`].
const PANEL: usize = 64;

/// The rows of a column-major block packed four at a time for [`add_products`]: sliver `s` holds
/// rows `4s..4s+4` for every `k` in turn (`[s][k][row]`), the last one padded with zeros.
struct Slivers {
    data: Vec<f64>,
    kk: usize,
}

impl Slivers {
    /// Rows `0..rows` of the column-major `src` (element `(r, k)` at `src[r + k * ld]`), `kk` columns.
    fn pack(src: &[f64], ld: usize, rows: usize, kk: usize) -> Slivers {
        let mut data = vec![0.0; rows.div_ceil(4) * 4 * kk];
        for (s, sliver) in data.chunks_exact_mut(4 * kk).enumerate() {
            let rs = (rows - 4 * s).min(4);
            for (k, four) in sliver.chunks_exact_mut(4).enumerate() {
                four[..rs].copy_from_slice(&src[k * ld + 4 * s..k * ld + 4 * s + rs]);
            }
        }
        Slivers { data, kk }
    }

    /// Slivers from the one holding row `r` (a multiple of 4) on.
    fn starting_at(&self, r: usize) -> &[f64] {
        &self.data[r / 4 * 4 * self.kk..]
    }
}

/// `C += A Bᵀ`, or `C -= A Bᵀ` with `negate`, for column-major `C` (`rows` x `cols`, leading
/// dimension `ldc`) and `A` (`rows` x `kk`), `B` (`cols` x `kk`) packed in [`Slivers`]. Each
/// product is added to its element of `C` on its own, in the order of `k`, so the result does not
/// depend on the tiling, the target or the CPU: the browser's blend table equals the CLI's bit for
/// bit (a BLAS such as matrixmultiply picks its kernel by CPU feature and sums in its own order).
/// Tiles of 4 x 4 keep `C` in registers, and the loops vectorise (SSE2, wasm SIMD).
fn add_products(
    c: &mut [f64],
    ldc: usize,
    (rows, cols, kk): (usize, usize, usize),
    a: &[f64],
    b: &[f64],
    negate: bool,
) {
    let s = if negate { -1.0 } else { 1.0 };
    for (j, bs) in (0..cols).step_by(4).zip(b.chunks_exact(4 * kk)) {
        let jb = (cols - j).min(4);
        for (i, as_) in (0..rows).step_by(4).zip(a.chunks_exact(4 * kk)) {
            let ib = (rows - i).min(4);
            let mut t = [[0.0f64; 4]; 4];
            for (q, tq) in t.iter_mut().enumerate().take(jb) {
                tq[..ib].copy_from_slice(&c[(j + q) * ldc + i..(j + q) * ldc + i + ib]);
            }
            for (av, bv) in as_.chunks_exact(4).zip(bs.chunks_exact(4)) {
                for (tq, &bq) in t.iter_mut().zip(bv) {
                    let f = s * bq;
                    for (x, &ar) in tq.iter_mut().zip(av) {
                        *x += f * ar;
                    }
                }
            }
            for (q, tq) in t.iter().enumerate().take(jb) {
                c[(j + q) * ldc + i..(j + q) * ldc + i + ib].copy_from_slice(&tq[..ib]);
            }
        }
    }
}

/// The Cholesky factor `A = L Lᵀ` of a symmetric positive definite `a` (only its lower triangle is
/// read), or `None` at a pivot that is not positive. Blocked by panels of [`PANEL`] columns: each
/// panel is factored column by column as nalgebra's `Cholesky::new` does, and the rest of the lower
/// triangle is updated a block column at a time by [`add_products`] from a copy of the panel, which
/// stays in cache: the same operations in the same order as `Cholesky::new`, so the same factor bit
/// for bit, twice as fast at a thousand control points.
fn cholesky_blocked(mut a: DMatrix<f64>) -> Option<Cholesky<f64, nalgebra::Dyn>> {
    let n = a.nrows();
    let mut k0 = 0;
    while k0 < n {
        let k1 = (k0 + PANEL).min(n);
        for j in k0..k1 {
            for k in k0..j {
                let f = -a[(j, k)];
                let (mut cj, ck) = a.columns_range_pair_mut(j, k);
                cj.rows_range_mut(j..).axpy(f, &ck.rows_range(j..), 1.0);
            }
            let d = a[(j, j)];
            if d.is_nan() || d <= 0.0 {
                return None;
            }
            let s = d.sqrt();
            a[(j, j)] = s;
            a.view_range_mut(j + 1.., j).unscale_mut(s);
        }
        // The trailing lower triangle less P Pᵀ, P the panel below its diagonal block, a block
        // column at a time (its diagonal block whole: the strict upper part is not read).
        let data = a.as_mut_slice();
        let panel = Slivers::pack(&data[k0 * n + k1..], n, n - k1, k1 - k0);
        for j0 in (k1..n).step_by(PANEL) {
            let jb = PANEL.min(n - j0);
            let p = panel.starting_at(j0 - k1);
            add_products(
                &mut data[j0 * n + j0..],
                n,
                (n - j0, jb, k1 - k0),
                p,
                p,
                true,
            );
        }
        k0 = k1;
    }
    Some(Cholesky::pack_dirty(a))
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
fn null_space_factor(points: &[[f64; 3]], kernel: Kernel, nugget: f64) -> Option<Factor> {
    let n = points.len();
    let (q, r) = drift_qr(points);
    let rd: Vec<f64> = (0..4).map(|i| r[(i, i)].abs()).collect();
    let rmax = rd.iter().cloned().fold(0.0, f64::max);
    if rd.iter().any(|&d| d.is_nan() || d <= 1e-12 * rmax) {
        return None;
    }
    let mut m = kernel_matrix(points, kernel, nugget);
    q.congruence(&mut m);
    let m22 = m.view((4, 4), (n - 4, n - 4));
    let trace: f64 = (0..n - 4).map(|i| m22[(i, i)]).sum();
    let sign = if trace < 0.0 { -1.0 } else { 1.0 };
    let mut s = m22.into_owned();
    if sign < 0.0 {
        s.neg_mut();
    }
    let chol = cholesky_blocked(s)?;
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
        let factor = match null_space_factor(&scaled, kernel, nugget) {
            Some(f) => f,
            None => {
                let lu = system_matrix(&scaled, kernel, nugget).lu();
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

    /// Evaluate a fit at many points (mm): `queries.len() * fit.columns` values, one row per query.
    /// The weights are applied to the kernel values of a block of queries by [`add_products`]
    /// (which keeps the result the same on every target): the same sums as
    /// [`Kriging::eval_into`] in another order, about three times as fast.
    pub fn eval_many(&self, fit: &Fit, queries: &[[f64; 3]]) -> Vec<f64> {
        const BLOCK: usize = 64;
        let (n, m) = (self.len(), fit.columns);
        // The weights (n x m, row-major) are the m x n column-major B of `add_products`.
        let weights = Slivers::pack(&fit.b, m, m, n);
        // The kernel values of a block, packed as `Slivers` of four queries.
        let mut kern = vec![0.0; BLOCK * n];
        let mut prod = vec![0.0; BLOCK * m];
        let mut out = vec![0.0; queries.len() * m];
        for (chunk, rows) in queries.chunks(BLOCK).zip(out.chunks_mut(BLOCK * m)) {
            let q = chunk.len();
            let xs: Vec<[f64; 3]> = chunk.iter().map(|x| self.to_scaled(x)).collect();
            // The kernel at four queries (the last repeated to fill a sliver) and every point.
            for (four, sliver) in xs.chunks(4).zip(kern.chunks_exact_mut(4 * n)) {
                let x: [[f64; 3]; 4] = std::array::from_fn(|r| four[r.min(four.len() - 1)]);
                for (h, p) in sliver.chunks_exact_mut(4).zip(&self.points) {
                    kernel_column(&x, p, self.kernel, h);
                }
            }
            prod[..q * m].fill(0.0);
            add_products(&mut prod, q, (q, m, n), &kern, &weights.data, false);
            for (i, (row, x)) in rows.chunks_exact_mut(m).zip(&xs).enumerate() {
                let d = [1.0, x[0], x[1], x[2]];
                for (c, o) in row.iter_mut().enumerate() {
                    *o = prod[c * q + i] + (0..4).map(|k| d[k] * fit.a[k * m + c]).sum::<f64>();
                }
            }
        }
        out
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
/// query-major. One solve with 4 right-hand sides per segment but the last: the blends of all
/// segments sum to the fit of `[x_i; 1]` at every control point, a linear field, which the drift
/// reproduces exactly (with a nugget too: `b = 0` solves the system), so the last segment's blend
/// is `[x; 1]` less the others'.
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
    if let Some(&s) = segment_of.iter().find(|&&s| s >= segments) {
        return Err(KrigingError::ValueShape {
            expected: segments,
            got: s + 1,
        });
    }
    let fitted = segments.saturating_sub(1);
    let cols = 4 * fitted;
    // The fitted segments' blends, `fitted` vectors of 4 per query.
    let blends = if fitted == 0 {
        Vec::new()
    } else {
        let mut values = vec![0.0; n * cols];
        for (i, (x, &s)) in control.iter().zip(segment_of).enumerate() {
            if s < fitted {
                values[i * cols + 4 * s..i * cols + 4 * s + 4]
                    .copy_from_slice(&[x[0], x[1], x[2], 1.0]);
            }
        }
        let fit = kriging.fit(&values, cols)?;
        kriging.eval_many(&fit, queries)
    };
    let mut out = Vec::with_capacity(queries.len() * segments);
    for (q, x) in queries.iter().enumerate() {
        let mut last = [x[0], x[1], x[2], 1.0];
        for s in 0..fitted {
            let h = &blends[(q * fitted + s) * 4..(q * fitted + s) * 4 + 4];
            out.push([h[0], h[1], h[2], h[3]]);
            for (l, v) in last.iter_mut().zip(h) {
                *l -= v;
            }
        }
        if segments > 0 {
            out.push(last);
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

    /// A symmetric positive definite n x n matrix: the linear kernel's reduced system, negated.
    fn definite(n: usize) -> DMatrix<f64> {
        let pts = cloud(n + 4, 23);
        let (q, _) = drift_qr(&pts);
        let mut m = kernel_matrix(&pts, Kernel::Linear, 0.0);
        q.congruence(&mut m);
        -m.view((4, 4), (n, n)).into_owned()
    }

    #[test]
    fn blocked_cholesky_equals_nalgebras() {
        // Sizes within one panel, at its edge, and over several (the last one partial).
        for n in [1, 5, PANEL - 1, PANEL, PANEL + 1, 2 * PANEL + 7, 300] {
            let a = definite(n);
            let ours = cholesky_blocked(a.clone()).expect("definite").l();
            let theirs = Cholesky::new(a.clone()).expect("definite").l();
            // The same operations in the same order: the same bits.
            assert_eq!(ours, theirs, "n = {n}");
            assert!((&ours * ours.transpose() - &a).amax() <= 1e-12 * a.amax());
        }
        // A pivot that is not positive, in the second panel, is refused.
        let mut a = definite(100);
        a[(80, 80)] = -1.0;
        assert!(cholesky_blocked(a).is_none());
        let mut a = definite(100);
        a[(90, 90)] = f64::NAN;
        assert!(cholesky_blocked(a).is_none());
    }

    #[test]
    fn congruence_equals_applying_the_reflectors_on_both_sides() {
        let pts = cloud(70, 9);
        let (q, _) = drift_qr(&pts);
        let k = kernel_matrix(&pts, Kernel::Cubic, 0.5);
        let mut ours = k.clone();
        q.congruence(&mut ours);
        // Qᵀ K Q = (Qᵀ (Qᵀ K)ᵀ)ᵀ, the reflectors applied to columns.
        let mut theirs = k.clone();
        q.apply_qt(&mut theirs);
        theirs.transpose_mut();
        q.apply_qt(&mut theirs);
        assert!((&ours - &theirs).amax() <= 1e-12 * k.amax());
        assert_eq!(ours, ours.transpose(), "exactly symmetric");
    }

    #[test]
    fn eval_many_equals_eval_point_by_point() {
        let pts = cloud(120, 31);
        let vals: Vec<f64> = (0..120 * 5)
            .map(|i| ((i * 13) % 29) as f64 - 14.0)
            .collect();
        // More queries than one block, so a partial block follows a full one.
        let queries = cloud(300, 8);
        for kernel in [Kernel::Linear, Kernel::Cubic] {
            let k = Kriging::new(&pts, kernel, 0.0).expect("factors");
            let fit = k.fit(&vals, 5).expect("fit");
            let many = k.eval_many(&fit, &queries);
            assert_eq!(many.len(), 300 * 5);
            for (x, row) in queries.iter().zip(many.chunks_exact(5)) {
                let one = k.eval(&fit, x);
                for (a, b) in row.iter().zip(&one) {
                    assert!(
                        (a - b).abs() <= 1e-10 * (1.0 + b.abs()),
                        "{kernel:?}: {a} vs {b}"
                    );
                }
            }
        }
        let k = Kriging::new(&pts, Kernel::Linear, 0.0).expect("factors");
        assert!(k.eval_many(&k.fit(&vals, 5).expect("fit"), &[]).is_empty());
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
    fn the_last_segments_blend_equals_its_own_fit() {
        // segment_blend fits every segment but the last and takes the last as [x; 1] less the
        // others: compare with all segments fitted and evaluated point by point.
        let pts = cloud(90, 17);
        let seg: Vec<usize> = pts.iter().map(|p| (p[0] / 34.0) as usize).collect();
        let queries = cloud(40, 4);
        for (kernel, nugget) in [
            (Kernel::Linear, 0.0),
            (Kernel::Cubic, 0.0),
            (Kernel::Linear, 2.0),
        ] {
            let k = Kriging::new(&pts, kernel, nugget).expect("factors");
            let h = segment_blend(&k, &pts, &seg, 3, &queries).expect("blends");
            let mut values = vec![0.0; 90 * 12];
            for (i, (x, &s)) in pts.iter().zip(&seg).enumerate() {
                values[i * 12 + 4 * s..i * 12 + 4 * s + 4]
                    .copy_from_slice(&[x[0], x[1], x[2], 1.0]);
            }
            let fit = k.fit(&values, 12).expect("fit");
            let mut all = vec![0.0; 12];
            for (q, x) in queries.iter().enumerate() {
                k.eval_into(&fit, x, &mut all);
                for s in 0..3 {
                    for c in 0..4 {
                        let (ours, full) = (h[3 * q + s][c], all[4 * s + c]);
                        assert!(
                            (ours - full).abs() < 1e-9 * (1.0 + full.abs()),
                            "{kernel:?} nugget {nugget}, segment {s}: {ours} vs {full}"
                        );
                    }
                }
            }
        }
        // One segment: every blend is the point itself.
        let k = Kriging::new(&pts, Kernel::Linear, 0.0).expect("factors");
        let h = segment_blend(&k, &pts, &vec![0; 90], 1, &queries).expect("blends");
        for (x, h) in queries.iter().zip(&h) {
            assert_eq!(*h, [x[0], x[1], x[2], 1.0]);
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
