//! A closed triangle surface with bucket grids for closest-point queries and vertical ray casts
//! (inside/outside by ray parity).

use super::geom::{closest_on_triangle, dist, V3};

pub struct Surface {
    pub vertices: Vec<V3>,
    pub triangles: Vec<[u32; 3]>,
    lo: V3,
    bucket: f64,
    dims: [usize; 3],
    /// Triangles per 3-D bucket (x fastest).
    cells: Vec<Vec<u32>>,
    /// Triangles per XY column of buckets.
    columns: Vec<Vec<u32>>,
}

impl Surface {
    pub fn new(vertices: Vec<V3>, triangles: Vec<[u32; 3]>, bucket: f64) -> Surface {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in &vertices {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        if vertices.is_empty() {
            lo = [0.0; 3];
            hi = [0.0; 3];
        }
        let dims = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / bucket).floor() as usize + 1).max(1));
        let mut cells = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
        let mut columns = vec![Vec::new(); dims[0] * dims[1]];
        let mut s = Surface {
            vertices,
            triangles,
            lo,
            bucket,
            dims,
            cells: Vec::new(),
            columns: Vec::new(),
        };
        for (t, tri) in s.triangles.iter().enumerate() {
            let (mut tlo, mut thi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
            for &v in tri {
                let p = s.vertices[v as usize];
                for a in 0..3 {
                    tlo[a] = tlo[a].min(p[a]);
                    thi[a] = thi[a].max(p[a]);
                }
            }
            let a = s.index(tlo);
            let b = s.index(thi);
            for k in a[2]..=b[2] {
                for j in a[1]..=b[1] {
                    for i in a[0]..=b[0] {
                        cells[(k * dims[1] + j) * dims[0] + i].push(t as u32);
                    }
                }
            }
            for j in a[1]..=b[1] {
                for i in a[0]..=b[0] {
                    columns[j * dims[0] + i].push(t as u32);
                }
            }
        }
        s.cells = cells;
        s.columns = columns;
        s
    }

    fn index(&self, p: V3) -> [usize; 3] {
        [0, 1, 2].map(|a| {
            let f = ((p[a] - self.lo[a]) / self.bucket).floor();
            if f <= 0.0 || !f.is_finite() {
                0
            } else {
                (f as usize).min(self.dims[a] - 1)
            }
        })
    }

    fn tri(&self, t: u32) -> [V3; 3] {
        let tri = self.triangles[t as usize];
        tri.map(|v| self.vertices[v as usize])
    }

    /// The closest surface point to `p` and its distance.
    pub fn closest(&self, p: V3) -> (V3, f64) {
        let c = self.index(p);
        let mut best = (p, f64::INFINITY);
        let max_ring = self.dims.iter().copied().max().unwrap_or(1) + 1;
        // A triangle not yet visited after ring k lies at least k buckets away from p.
        for ring in 0..=max_ring {
            let r = ring as isize;
            for dk in -r..=r {
                for dj in -r..=r {
                    for di in -r..=r {
                        if di.abs().max(dj.abs()).max(dk.abs()) != r {
                            continue;
                        }
                        let (i, j, k) =
                            (c[0] as isize + di, c[1] as isize + dj, c[2] as isize + dk);
                        if i < 0
                            || j < 0
                            || k < 0
                            || i >= self.dims[0] as isize
                            || j >= self.dims[1] as isize
                            || k >= self.dims[2] as isize
                        {
                            continue;
                        }
                        let cell = &self.cells
                            [(k as usize * self.dims[1] + j as usize) * self.dims[0] + i as usize];
                        for &t in cell {
                            let [a, b, cc] = self.tri(t);
                            let q = closest_on_triangle(p, a, b, cc);
                            let d = dist(p, q);
                            if d < best.1 {
                                best = (q, d);
                            }
                        }
                    }
                }
            }
            if best.1 <= ring as f64 * self.bucket {
                break;
            }
        }
        best
    }

    /// Heights at which the vertical line through (x, y) crosses the surface, sorted. The line is
    /// nudged off the midplane and away from exact edges by a tiny sign-symmetric offset, so that
    /// mirror-image queries give mirror-image answers.
    pub fn z_crossings(&self, x: f64, y: f64) -> Vec<f64> {
        let x = x + 1.3e-7;
        let y = if y >= 0.0 { y + 2.9e-7 } else { y - 2.9e-7 };
        let c = self.index([x, y, self.lo[2]]);
        let mut zs = Vec::new();
        for &t in &self.columns[c[1] * self.dims[0] + c[0]] {
            let [a, b, cc] = self.tri(t);
            let e = |p: V3, q: V3| (q[0] - p[0]) * (y - p[1]) - (q[1] - p[1]) * (x - p[0]);
            let w0 = e(b, cc);
            let w1 = e(cc, a);
            let w2 = e(a, b);
            let pos = w0 > 0.0 && w1 > 0.0 && w2 > 0.0;
            let neg = w0 < 0.0 && w1 < 0.0 && w2 < 0.0;
            if pos || neg {
                let s = w0 + w1 + w2;
                zs.push((w0 * a[2] + w1 * b[2] + w2 * cc[2]) / s);
            }
        }
        zs.sort_by(f64::total_cmp);
        zs
    }

    /// Whether `p` is inside the closed surface (ray parity along +Z).
    pub fn inside(&self, p: V3) -> bool {
        self.z_crossings(p[0], p[1])
            .iter()
            .filter(|&&z| z > p[2])
            .count()
            % 2
            == 1
    }

    /// The first crossing of the ray `o + t d` (t > 0) with the surface: brute force, for the few
    /// rays that place bones.
    pub fn ray(&self, o: V3, d: V3) -> Option<f64> {
        use super::geom::{cross, dot, sub};
        let mut best: Option<f64> = None;
        for t in 0..self.triangles.len() {
            let [a, b, c] = self.tri(t as u32);
            let e1 = sub(b, a);
            let e2 = sub(c, a);
            let pv = cross(d, e2);
            let det = dot(e1, pv);
            if det.abs() < 1e-12 {
                continue;
            }
            let inv = 1.0 / det;
            let tv = sub(o, a);
            let u = dot(tv, pv) * inv;
            if !(0.0..=1.0).contains(&u) {
                continue;
            }
            let qv = cross(tv, e1);
            let v = dot(d, qv) * inv;
            if v < 0.0 || u + v > 1.0 {
                continue;
            }
            let tt = dot(e2, qv) * inv;
            if tt > 1e-9 && best.is_none_or(|b| tt < b) {
                best = Some(tt);
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed box [0,10]^3 made of 12 triangles, outward normals.
    fn cube() -> Surface {
        let (v, t) = crate::body::geom::box_triangles([0.0; 3], [10.0; 3]);
        Surface::new(v, t, 3.0)
    }

    #[test]
    fn closest_and_inside_on_a_box() {
        let s = cube();
        let (q, d) = s.closest([5.0, 5.0, 4.0]);
        assert!((d - 4.0).abs() < 1e-12, "{d} {q:?}");
        let (_, d) = s.closest([5.0, 5.0, 25.0]);
        assert!((d - 15.0).abs() < 1e-12);
        let (_, d) = s.closest([-30.0, 5.0, 5.0]);
        assert!((d - 30.0).abs() < 1e-12);
        assert!(s.inside([5.0, 5.0, 5.0]));
        assert!(s.inside([0.5, 9.5, 0.5]));
        assert!(!s.inside([5.0, 5.0, 11.0]));
        assert!(!s.inside([5.0, 15.0, 5.0]));
        assert_eq!(s.z_crossings(3.0, 4.0).len(), 2);
    }
}
