//! The hand's mitten: the convex hull of the hand's skin grown by a radius (a paddle). Convex, so
//! it has no crease for the pillow layer to fold in (the webs between the thumb and the fingers
//! folded skin shells), and it holds the whole hand, thumb and spread fingers included.

use super::geom::{add, closest_on_triangle, cross, dist, dot, mirror_y, norm, normalize, scale};
use super::geom::{sub, V3};

/// Directions the hull's points are sampled in (the extreme skin vertex along each).
const DIRECTIONS: usize = 200;

/// `n` unit vectors spread evenly over the sphere (a Fibonacci lattice).
pub fn sphere_directions(n: usize) -> impl Iterator<Item = V3> {
    (0..n).map(move |k| {
        let z = 1.0 - (2.0 * k as f64 + 1.0) / n as f64;
        let phi = k as f64 * std::f64::consts::PI * (3.0 - 5f64.sqrt());
        let s = (1.0 - z * z).sqrt();
        [s * phi.cos(), s * phi.sin(), z]
    })
}

/// A convex polyhedron grown by `r` (mm).
#[derive(Clone, Debug)]
pub struct Paddle {
    /// The hull's triangles with their outward unit normals.
    faces: Vec<([V3; 3], V3)>,
    pub r: f64,
    /// A sphere holding the hull (centre, radius).
    centre: V3,
    radius: f64,
    /// The hull's bounding box.
    lo: V3,
    hi: V3,
}

impl Paddle {
    /// The hull of `points` (their extreme points along `DIRECTIONS` directions spread over the
    /// sphere, an inner approximation within about 1 % of the hull's size) grown by `r`. `None`
    /// when the points span no volume.
    pub fn around(points: &[V3], r: f64) -> Option<Paddle> {
        let mut picked: Vec<usize> = sphere_directions(DIRECTIONS)
            .filter_map(|d| {
                (0..points.len()).max_by(|&a, &b| dot(points[a], d).total_cmp(&dot(points[b], d)))
            })
            .collect();
        picked.sort_unstable();
        picked.dedup();
        let p: Vec<V3> = picked.iter().map(|&i| points[i]).collect();
        let n = p.len() as f64;
        let centroid = p.iter().fold([0.0; 3], |s, &q| add(s, scale(q, 1.0 / n)));
        let radius = p.iter().map(|&q| dist(q, centroid)).fold(0.0, f64::max);
        let eps = 1e-9 * radius.max(1.0);
        // Brute force: a triangle of the points is a face when every point lies on one side.
        let mut faces = Vec::new();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                for k in j + 1..p.len() {
                    let (a, b, c) = (p[i], p[j], p[k]);
                    let m = cross(sub(b, a), sub(c, a));
                    if norm(m) <= eps * radius {
                        continue;
                    }
                    let m = normalize(m);
                    let (mut lo, mut hi) = (0.0f64, 0.0f64);
                    for &q in &p {
                        let s = dot(sub(q, a), m);
                        lo = lo.min(s);
                        hi = hi.max(s);
                    }
                    if hi <= eps {
                        faces.push(([a, b, c], m));
                    } else if lo >= -eps {
                        faces.push(([a, b, c], scale(m, -1.0)));
                    }
                }
            }
        }
        // A flat set has faces facing both ways and no inside: not a paddle.
        if faces.len() < 4
            || faces
                .iter()
                .any(|(t, m)| dot(sub(centroid, t[0]), *m) > -eps)
        {
            return None;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for q in &p {
            for a in 0..3 {
                lo[a] = lo[a].min(q[a]);
                hi[a] = hi[a].max(q[a]);
            }
        }
        Some(Paddle {
            faces,
            r,
            centre: centroid,
            radius,
            lo,
            hi,
        })
    }

    /// The mirror image across the midplane (Y = 0).
    pub fn mirrored(&self) -> Paddle {
        Paddle {
            faces: self
                .faces
                .iter()
                .map(|(t, m)| (t.map(mirror_y), mirror_y(*m)))
                .collect(),
            r: self.r,
            centre: mirror_y(self.centre),
            radius: self.radius,
            lo: [self.lo[0], -self.hi[1], self.lo[2]],
            hi: [self.hi[0], -self.lo[1], self.hi[2]],
        }
    }

    /// The closest point of the hull's surface and the signed distance to it (positive outside),
    /// with the direction out of the hull there.
    fn closest(&self, p: V3) -> (V3, f64, V3) {
        let mut deepest = (f64::NEG_INFINITY, [0.0, 0.0, 1.0]);
        for (t, m) in &self.faces {
            let s = dot(sub(p, t[0]), *m);
            if s > deepest.0 {
                deepest = (s, *m);
            }
        }
        let (s, m) = deepest;
        if s <= 0.0 {
            // Inside: the nearest face plane is the nearest face.
            return (sub(p, scale(m, s)), s, m);
        }
        let mut best = (f64::INFINITY, p);
        for (t, _) in &self.faces {
            let q = closest_on_triangle(p, t[0], t[1], t[2]);
            let d = dist(p, q);
            if d < best.0 {
                best = (d, q);
            }
        }
        let (d, q) = best;
        let out = if d > 0.0 { normalize(sub(p, q)) } else { m };
        (q, d, out)
    }

    /// Signed distance, positive inside. Far outside (beyond the bounding sphere grown by the
    /// radius) an upper bound, still negative.
    pub fn sd(&self, p: V3) -> f64 {
        let far = dist(p, self.centre) - self.radius;
        if far > self.r {
            return self.r - far;
        }
        self.r - self.closest(p).1
    }

    /// The closest point on the paddle's surface.
    pub fn surface_point(&self, p: V3) -> V3 {
        let (q, _, out) = self.closest(p);
        add(q, scale(out, self.r))
    }

    /// The paddle's bounding box.
    pub fn bounds(&self) -> (V3, V3) {
        (
            self.lo.map(|v| v - self.r),
            [
                self.hi[0] + self.r,
                self.hi[1] + self.r,
                self.hi[2] + self.r,
            ],
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube() -> Vec<V3> {
        let mut v = Vec::new();
        for x in [-10.0, 10.0] {
            for y in [-10.0, 10.0] {
                for z in [-10.0, 10.0] {
                    v.push([x, y, z]);
                }
            }
        }
        v.push([0.0, 0.0, 0.0]); // an inner point is no hull point
        v
    }

    #[test]
    fn a_grown_cube_has_exact_distances_inside_and_out() {
        let p = Paddle::around(&cube(), 2.0).expect("a volume");
        assert!((p.sd([0.0, 0.0, 0.0]) - 12.0).abs() < 1e-9);
        assert!((p.sd([0.0, 0.0, 11.0]) - 1.0).abs() < 1e-9);
        assert!((p.sd([0.0, 0.0, 15.0]) + 3.0).abs() < 1e-9);
        // Beyond an edge the rounding is a cylinder.
        let e = 10.0 + 3.0 / 2f64.sqrt();
        assert!((p.sd([e, e, 0.0]) + 1.0).abs() < 1e-9);
        let q = p.surface_point([0.0, 0.0, 15.0]);
        assert!(dist(q, [0.0, 0.0, 12.0]) < 1e-9);
        let q = p.surface_point([0.0, 0.0, 9.0]);
        assert!(dist(q, [0.0, 0.0, 12.0]) < 1e-9);
        // Far away: a bound, negative.
        assert!(p.sd([100.0, 0.0, 0.0]) < -50.0);
    }

    #[test]
    fn mirrored_is_the_exact_mirror_image() {
        let pts: Vec<V3> = cube().iter().map(|q| add(*q, [3.0, 40.0, 1.0])).collect();
        let p = Paddle::around(&pts, 2.0).expect("a volume");
        let m = p.mirrored();
        for q in [[0.0, 45.0, 0.0], [5.0, 52.0, 13.0], [20.0, 30.0, -20.0]] {
            assert_eq!(p.sd(q), m.sd(mirror_y(q)));
            assert_eq!(mirror_y(p.surface_point(q)), m.surface_point(mirror_y(q)));
        }
    }

    #[test]
    fn flat_points_make_no_paddle() {
        let flat = [
            [0.0, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
            [1.0, 1.0, 0.0],
        ];
        assert!(Paddle::around(&flat, 1.0).is_none());
        assert!(Paddle::around(&[], 1.0).is_none());
    }
}
