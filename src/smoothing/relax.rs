//! Elastic relaxation of the soft tissue around the bad hexes of a pose, before the untangling:
//! the foldover-free maps of Garanzha, Kaporin, Kudryavtseva, Protais, Ray and Sokolov (2021,
//! "Foldover-free maps in 50 lines of code", ACM Trans. Graph. 40(4) 102). Each hex corner's
//! Jacobian `J` is taken against the same corner in the reference model (the tissue's rest shape),
//! and the sum over corners of `(1 - θ) tr(JᵀJ) / χ(det J, ε)^(2/3) + θ (det² J + 1) / χ(det J, ε)`
//! (a compressible neo-Hookean energy: shape kept, volume kept) is minimised by L-BFGS over the
//! movable nodes, `χ(D, ε) = (D + sqrt(ε² + D²)) / 2` regularising det J so that inverted
//! corners have finite energy, with ε lowered after each minimisation as the paper prescribes;
//! when ε is small the energy is a barrier that keeps every corner from inverting. So the tissue
//! squeezed into a bend flows out of it (the skin free to bulge) instead of folding, which the
//! pattern search of the untangling, a node or face at a time, cannot do.
//!
//! Written here, not taken from a crate: the L-BFGS is 40 lines, and the crates that have one
//! (argmin) would add a dependency tree for it to the wasm build.

use nalgebra::{Matrix3, Vector3};

// Verdict's corner edge triples of a hex: each corner, then its three edge neighbours.
use crate::quality::HEX_CORNERS as CORNERS;

/// Weight of the volume term against the shape term.
const THETA: f64 = 0.5;

/// What [`relax`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RelaxReport {
    /// Nodes free to move, and hexes whose energy was summed.
    pub nodes: usize,
    pub hexes: usize,
    /// Corners with det J at most 0 before and after.
    pub inverted_corners_before: usize,
    pub inverted_corners_after: usize,
    /// L-BFGS iterations over all the ε steps.
    pub iterations: usize,
}

/// `χ(d, ε) = (d + sqrt(ε² + d²)) / 2`, without the cancellation for negative d.
fn chi(d: f64, eps: f64) -> f64 {
    let s = (eps * eps + d * d).sqrt();
    if d >= 0.0 {
        0.5 * (d + s)
    } else {
        0.5 * eps * eps / (s - d)
    }
}

/// dχ/dd.
fn chi_d(d: f64, eps: f64) -> f64 {
    let s = (eps * eps + d * d).sqrt();
    if d >= 0.0 {
        0.5 * (1.0 + d / s)
    } else {
        0.5 * eps * eps / (s * (s - d))
    }
}

/// The cube root of `c > 0` by Newton's method from an exponent-based first guess: only IEEE
/// arithmetic, so native and wasm32 builds give the same bits (the platforms' `cbrt` and `powf`
/// need not), and the page's refinement equals the command line's. 0 for `c <= 0`.
fn cbrt(c: f64) -> f64 {
    if c.is_nan() || c <= 0.0 {
        return 0.0;
    }
    if !c.is_normal() || c.is_infinite() {
        return c.cbrt();
    }
    // A third of the exponent: within a few per cent of the root.
    let mut y = f64::from_bits(c.to_bits() / 3 + 0x2a9f_7893_782d_a1ce);
    for _ in 0..6 {
        y -= (y - c / (y * y)) / 3.0;
    }
    y
}

/// `e^x` from only IEEE arithmetic (as [`cbrt`], so native and wasm32 builds give the same bits):
/// `x = k ln 2 + r` with `|r| <= ln 2 / 2`, `e^r` by its Taylor series to the 13th power (within
/// a few ulps), times `2^k` built from its bits. 0 below -708, infinite above 709.
pub(super) fn exp(x: f64) -> f64 {
    if x.is_nan() {
        return x;
    }
    if x < -708.0 {
        return 0.0;
    }
    if x > 709.0 {
        return f64::INFINITY;
    }
    // ln 2 in two parts (fdlibm's), the first with its low bits zero, so that k ln 2 is taken off
    // without loss.
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    let k = (x * std::f64::consts::LOG2_E).round();
    let r = (x - k * LN2_HI) - k * LN2_LO;
    let mut term = 1.0;
    let mut sum = 1.0;
    for n in 1..=13 {
        term *= r / n as f64;
        sum += term;
    }
    // 2^k in two factors, each a normal number for every k in range.
    let k = k as i64;
    let half = k / 2;
    let two = |e: i64| f64::from_bits(((e + 1023) as u64) << 52);
    sum * two(half) * two(k - half)
}

/// One value per variable.
type Field = Vec<Vector3<f64>>;

/// A hex corner: its four node indices (into `x`; the corner, then its three edge neighbours),
/// the variable of each (`u32::MAX`: fixed), its reference frame's inverse and its weight (the
/// reference frame's volume).
struct Corner {
    nodes: [u32; 4],
    vars: [u32; 4],
    rinv: Matrix3<f64>,
    w: f64,
}

/// A corner's share of the energy, its det J and the energy's gradient by its frame's columns.
#[derive(Clone, Copy, Default)]
struct Term {
    e: f64,
    d: f64,
    cols: [Vector3<f64>; 3],
}

/// The problem: the corners of the hexes with a movable node, and the movable nodes as variables.
struct Problem {
    corners: Vec<Corner>,
    /// Room for the corners' terms, reused from one evaluation to the next.
    terms: std::cell::RefCell<Vec<Term>>,
    /// Per variable: its node and, if it slides, the normal of its plane.
    vars: Vec<(usize, Option<Vector3<f64>>)>,
    /// Hexes with a movable node.
    hexes: usize,
}

impl Problem {
    /// The corners of the hexes of `hexes` with a node of `movable` set, against `rest`; a node
    /// slides in its plane where `slide` gives a unit normal, and is held where it gives NaN.
    /// Corners degenerate or inverted at rest are left out.
    fn new(
        rest: &[[f64; 3]],
        hexes: &[[u32; 8]],
        movable: &[bool],
        slide: &[Option<[f64; 3]>],
    ) -> Self {
        let n = rest.len();
        let mut var_of = vec![u32::MAX; n];
        let mut p = Problem {
            corners: Vec::new(),
            terms: std::cell::RefCell::new(Vec::new()),
            vars: Vec::new(),
            hexes: 0,
        };
        for hex in hexes {
            if hex.iter().any(|&v| v as usize >= n)
                || !hex
                    .iter()
                    .any(|&v| movable.get(v as usize).copied().unwrap_or(false))
            {
                continue;
            }
            p.hexes += 1;
            for c in CORNERS {
                let nodes = c.map(|l| hex[l]);
                let r = Self::frame(rest, &nodes);
                let w = r.determinant();
                let Some(rinv) = r.try_inverse().filter(|_| w > 0.0) else {
                    continue;
                };
                let vars = nodes.map(|v| {
                    let v = v as usize;
                    let normal = slide.get(v).copied().flatten();
                    if !movable.get(v).copied().unwrap_or(false)
                        || normal.is_some_and(|m| m[0].is_nan())
                    {
                        return u32::MAX;
                    }
                    if var_of[v] == u32::MAX {
                        var_of[v] = p.vars.len() as u32;
                        p.vars.push((v, normal.map(Vector3::from)));
                    }
                    var_of[v]
                });
                p.corners.push(Corner {
                    nodes,
                    vars,
                    rinv,
                    w,
                });
            }
        }
        p
    }

    fn frame(x: &[[f64; 3]], c: &[u32; 4]) -> Matrix3<f64> {
        let o = Vector3::from(x[c[0] as usize]);
        Matrix3::from_columns(&[
            Vector3::from(x[c[1] as usize]) - o,
            Vector3::from(x[c[2] as usize]) - o,
            Vector3::from(x[c[3] as usize]) - o,
        ])
    }

    /// One corner's share of the energy at `x`, its det J and, with `grad`, the energy's gradient
    /// by the corner's frame columns (x1 - x0, x2 - x0, x3 - x0).
    fn term(x: &[[f64; 3]], corner: &Corner, eps: f64, grad: bool) -> Term {
        let j = Self::frame(x, &corner.nodes) * corner.rinv;
        let d = j.determinant();
        let c = chi(d, eps);
        let c13 = cbrt(c);
        let c23 = c13 * c13;
        let tr = j.norm_squared();
        let f = tr / c23;
        let v = (d * d + 1.0) / c;
        let mut t = Term {
            e: corner.w * ((1.0 - THETA) * f + THETA * v),
            d,
            cols: [Vector3::zeros(); 3],
        };
        if grad {
            let cd = chi_d(d, eps);
            // d det / d J: the cofactor matrix, columns b x c, c x a, a x b.
            let (a, b, cc) = (j.column(0), j.column(1), j.column(2));
            let cof = Matrix3::from_columns(&[b.cross(&cc), cc.cross(&a), a.cross(&b)]);
            let df_dj = j * (2.0 / c23) - cof * ((2.0 / 3.0) * tr * cd / (c23 * c));
            let dv_dj = cof * (2.0 * d / c - (d * d + 1.0) * cd / (c * c));
            let gj = (df_dj * (1.0 - THETA) + dv_dj * THETA) * corner.w;
            // J = D R⁻¹, so dE/dD = dE/dJ R⁻ᵀ.
            let gd = gj * corner.rinv.transpose();
            for k in 0..3 {
                t.cols[k] = gd.column(k).into_owned();
            }
        }
        t
    }

    /// The energy at `x` and, with `grad`, its gradient by variable (projected on the sliding
    /// planes); the least det J as well. The corners' terms are computed side by side natively,
    /// then summed in corner order, so every build gives the same bits.
    fn eval(&self, x: &[[f64; 3]], eps: f64, grad: Option<&mut [Vector3<f64>]>) -> (f64, f64) {
        let want = grad.is_some();
        let mut terms = self.terms.borrow_mut();
        terms.resize(self.corners.len(), Term::default());
        let work = |(t, c): (&mut Term, &Corner)| *t = Self::term(x, c, eps, want);
        #[cfg(not(target_arch = "wasm32"))]
        {
            use rayon::prelude::*;
            terms
                .par_iter_mut()
                .zip(&self.corners)
                .with_min_len(2048)
                .for_each(work);
        }
        #[cfg(target_arch = "wasm32")]
        terms.iter_mut().zip(&self.corners).for_each(work);
        let mut e = 0.0;
        let mut min_det = f64::INFINITY;
        let mut g = grad;
        if let Some(g) = g.as_deref_mut() {
            g.fill(Vector3::zeros());
        }
        for (t, corner) in terms.iter().zip(&self.corners) {
            min_det = min_det.min(t.d);
            e += t.e;
            let Some(g) = g.as_deref_mut() else {
                continue;
            };
            let var = &corner.vars;
            let mut g0 = Vector3::zeros();
            for k in 0..3 {
                g0 -= t.cols[k];
                if var[k + 1] != u32::MAX {
                    g[var[k + 1] as usize] += t.cols[k];
                }
            }
            if var[0] != u32::MAX {
                g[var[0] as usize] += g0;
            }
        }
        if let Some(g) = g {
            for (gv, (_, n)) in g.iter_mut().zip(&self.vars) {
                if let Some(n) = n {
                    *gv -= *n * n.dot(gv);
                }
            }
        }
        (e, min_det)
    }

    fn apply(&self, x: &mut [[f64; 3]], base: &[Vector3<f64>], dir: &[Vector3<f64>], t: f64) {
        for ((&(v, _), b), d) in self.vars.iter().zip(base).zip(dir) {
            x[v] = (b + d * t).into();
        }
    }
}

fn dot(a: &[Vector3<f64>], b: &[Vector3<f64>]) -> f64 {
    a.iter().zip(b).map(|(u, v)| u.dot(v)).sum()
}

/// Minimise the energy at fixed ε by L-BFGS (7 pairs, backtracking line search on the Armijo
/// condition); returns the iterations taken.
fn lbfgs(p: &Problem, x: &mut [[f64; 3]], eps: f64, max_iter: usize) -> usize {
    const M: usize = 7;
    let n = p.vars.len();
    let mut g = vec![Vector3::zeros(); n];
    let (mut e, _) = p.eval(x, eps, Some(&mut g));
    let mut hist: Vec<(Field, Field, f64)> = Vec::new();
    let mut base: Field = p.vars.iter().map(|&(v, _)| Vector3::from(x[v])).collect();
    let mut g_new = vec![Vector3::zeros(); n];
    for it in 0..max_iter {
        // Two-loop recursion: dir = -H g.
        let mut q = g.clone();
        let mut alpha = Vec::with_capacity(hist.len());
        for (s, y, rho) in hist.iter().rev() {
            let a = rho * dot(s, &q);
            for (qi, yi) in q.iter_mut().zip(y) {
                *qi -= yi * a;
            }
            alpha.push(a);
        }
        if let Some((s, y, _)) = hist.last() {
            let gamma = dot(s, y) / dot(y, y);
            for qi in &mut q {
                *qi *= gamma;
            }
        }
        for ((s, y, rho), a) in hist.iter().zip(alpha.iter().rev()) {
            let b = rho * dot(y, &q);
            for (qi, si) in q.iter_mut().zip(s) {
                *qi += si * (a - b);
            }
        }
        let dir: Field = q.iter().map(|v| -v).collect();
        let mut slope = dot(&g, &dir);
        let dir = if slope < 0.0 {
            dir
        } else {
            hist.clear();
            slope = -dot(&g, &g);
            g.iter().map(|v| -v).collect()
        };
        if slope.abs() < 1e-20 {
            return it;
        }
        // The first step of a fresh history: at most a tenth of a millimetre per node.
        let mut t = if hist.is_empty() {
            let longest = dir.iter().map(|v| v.norm()).fold(0.0, f64::max);
            (0.1 / longest).min(1.0)
        } else {
            1.0
        };
        let mut accepted = None;
        for _ in 0..30 {
            p.apply(x, &base, &dir, t);
            let (en, _) = p.eval(x, eps, Some(&mut g_new));
            if en.is_finite() && en <= e + 1e-4 * t * slope {
                accepted = Some(en);
                break;
            }
            t *= 0.5;
        }
        let Some(en) = accepted else {
            p.apply(x, &base, &dir, 0.0);
            return it;
        };
        let s: Field = dir.iter().map(|d| d * t).collect();
        let y: Field = g_new.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &y);
        if sy > 1e-16 {
            if hist.len() == M {
                hist.remove(0);
            }
            hist.push((s, y, 1.0 / sy));
        }
        let done = (e - en).abs() <= 1e-9 * e.abs().max(1.0);
        e = en;
        std::mem::swap(&mut g, &mut g_new);
        for (b, &(v, _)) in base.iter_mut().zip(&p.vars) {
            *b = Vector3::from(x[v]);
        }
        if done {
            return it + 1;
        }
    }
    max_iter
}

/// Relax the hexes of `hexes` that have a node with `movable` set, against their shape in `rest`:
/// the movable nodes move (in their plane where `slide` gives a unit normal; not at all where it
/// gives NaN), the others stay. Deterministic.
pub fn relax(
    x: &mut [[f64; 3]],
    rest: &[[f64; 3]],
    hexes: &[[u32; 8]],
    movable: &[bool],
    slide: &[Option<[f64; 3]>],
) -> RelaxReport {
    let p = Problem::new(rest, hexes, movable, slide);
    let mut report = RelaxReport {
        nodes: p.vars.len(),
        hexes: p.hexes,
        ..RelaxReport::default()
    };
    if p.vars.is_empty() || x.len() < rest.len() {
        return report;
    }
    let inverted = |x: &[[f64; 3]]| {
        p.corners
            .iter()
            .filter(|c| (Problem::frame(x, &c.nodes) * c.rinv).determinant() <= 0.0)
            .count()
    };
    report.inverted_corners_before = inverted(x);
    let (mut e_prev, min_det) = p.eval(x, 1.0, None);
    // The paper's schedule: start with ε at a fraction of the worst inversion, then lower it by
    // how much the last minimisation gained.
    let mut eps = if min_det < 0.0 {
        (1e-12 + 0.04 * min_det * min_det).sqrt().max(1e-3)
    } else {
        1e-3
    };
    e_prev = e_prev.max(p.eval(x, eps, None).0);
    for _ in 0..20 {
        report.iterations += lbfgs(&p, x, eps, 200);
        let (e, min_det) = p.eval(x, eps, None);
        let sigma = (1.0 - e / e_prev).max(0.1);
        let mu = (1.0 - sigma) * chi(min_det, eps);
        let done = min_det > 0.0 && (e_prev - e).abs() <= 1e-5 * e.abs();
        eps = if min_det < mu {
            2.0 * (mu * (mu - min_det)).sqrt()
        } else {
            1e-10
        };
        e_prev = p.eval(x, eps, None).0;
        if done {
            break;
        }
    }
    report.inverted_corners_after = inverted(x);
    report
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::smoothing::untangle::tests::block;

    #[test]
    fn the_energys_gradient_matches_finite_differences() {
        let (rest, hexes, _) = block();
        let mut x = rest.clone();
        // A sheared, squeezed, partly inverted state.
        for (v, p) in x.iter_mut().enumerate() {
            let t = v as f64;
            p[0] += 0.3 * (0.7 * t).sin();
            p[1] += 0.25 * (1.3 * t).cos();
            p[2] *= 0.6 + 0.05 * (0.4 * t).sin();
        }
        x[21][2] = x[5][2] - 0.2; // the inner node (1, 1, 1) below its neighbour: inverted corners
        let movable: Vec<bool> = (0..x.len()).map(|v| v % 3 != 0).collect();
        let mut slide = vec![None; x.len()];
        slide[22] = Some([0.6, 0.0, 0.8]);
        let p = Problem::new(&rest, &hexes, &movable, &slide);
        assert_eq!(p.corners.len(), 8 * hexes.len());
        for eps in [1e-2, 0.5] {
            let mut g = vec![Vector3::zeros(); p.vars.len()];
            let (_, min_det) = p.eval(&x, eps, Some(&mut g));
            assert!(min_det < 0.0);
            for (k, &(v, normal)) in p.vars.iter().enumerate() {
                for axis in 0..3 {
                    let mut dir = Vector3::zeros();
                    dir[axis] = 1.0;
                    if let Some(n) = normal {
                        dir -= n * n.dot(&dir);
                    }
                    let h = 1e-6;
                    let mut xp = x.clone();
                    let mut xm = x.clone();
                    xp[v] = (Vector3::from(x[v]) + dir * h).into();
                    xm[v] = (Vector3::from(x[v]) - dir * h).into();
                    let fd = (p.eval(&xp, eps, None).0 - p.eval(&xm, eps, None).0) / (2.0 * h);
                    let an = g[k].dot(&dir);
                    assert!(
                        (fd - an).abs() <= 1e-5 * (1.0 + an.abs()),
                        "node {v} axis {axis} eps {eps}: {fd} vs {an}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_cube_root_is_exact_to_rounding() {
        for &c in &[
            1e-300, 1e-20, 1e-10, 0.001, 0.3, 1.0, 2.0, 8.0, 27.0, 1e5, 1e200,
        ] {
            let r = cbrt(c);
            assert!((r - c.cbrt()).abs() <= 4.0 * f64::EPSILON * r, "{c}: {r}");
        }
        assert_eq!(cbrt(0.0), 0.0);
        assert_eq!(cbrt(-1.0), 0.0);
        assert_eq!(cbrt(8.0), 2.0);
    }

    #[test]
    fn the_exponential_is_within_a_few_ulps() {
        for i in -6900..=6900 {
            let x = i as f64 * 0.1013;
            let (r, e) = (exp(x), x.exp());
            assert!(
                (r - e).abs() <= 4.0 * f64::EPSILON * e,
                "exp({x}): {r} against {e}"
            );
        }
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-800.0), 0.0);
    }

    #[test]
    fn a_rigid_motion_of_the_rest_shape_is_left_alone() {
        let (rest, hexes, _) = block();
        let (s, c) = 0.6f64.sin_cos();
        let moved: Vec<[f64; 3]> = rest
            .iter()
            .map(|p| {
                [
                    c * p[0] - s * p[1] + 5.0,
                    s * p[0] + c * p[1] - 2.0,
                    p[2] + 1.0,
                ]
            })
            .collect();
        let mut x = moved.clone();
        let movable = vec![true; x.len()];
        let r = relax(&mut x, &rest, &hexes, &movable, &[]);
        assert_eq!(r.inverted_corners_before, 0);
        for (a, b) in x.iter().zip(&moved) {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-6, "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn an_inverted_inner_node_is_brought_back_and_the_boundary_stays() {
        let (rest, hexes, inner) = block();
        let mut x = rest.clone();
        // The inner node (1, 1, 1) pushed through the face below it, and (2, 2, 2) far off.
        x[21] = [1.2, 0.9, -0.4];
        x[42] = [2.3, 1.6, 3.3];
        let r = relax(&mut x, &rest, &hexes, &inner, &[]);
        assert!(r.inverted_corners_before > 0);
        assert_eq!(r.inverted_corners_after, 0);
        // With the boundary fixed the rest shape is the unique minimum.
        for (v, (a, b)) in x.iter().zip(&rest).enumerate() {
            for k in 0..3 {
                assert!((a[k] - b[k]).abs() < 1e-3, "node {v}: {a:?} vs {b:?}");
            }
        }
    }
}
