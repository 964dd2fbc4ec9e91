//! The domain (skin, thickened where the grid cannot resolve it) and the grid core: cells whose
//! nodes all lie at least a third of a grid size inside, made manifold with one-cell-thin parts
//! opened away.

use super::bones::Joints;
use super::geom::{add, dist_segment, normalize, scale, sub, V3};
use super::paddle::Paddle;
use super::source::Source;
use super::surface::Surface;
use super::BodyError;

/// A capsule: segment `a`-`b`, radius `r` (mm).
#[derive(Clone, Copy, Debug)]
pub struct Capsule {
    pub a: V3,
    pub b: V3,
    pub r: f64,
}

impl Capsule {
    pub fn sd(&self, p: V3) -> f64 {
        self.r - dist_segment(p, self.a, self.b)
    }
    /// The closest point on the capsule's surface.
    pub fn surface_point(&self, p: V3) -> V3 {
        let ab = sub(self.b, self.a);
        let l2 = super::geom::dot(ab, ab);
        let t = if l2 > 0.0 {
            (super::geom::dot(sub(p, self.a), ab) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let c = add(self.a, scale(ab, t));
        let mut d = normalize(sub(p, c));
        if d == [0.0; 3] {
            d = [1.0, 0.0, 0.0];
        }
        add(c, scale(d, self.r))
    }
}

/// An axis-aligned ellipsoid: centre and semi-axes (mm).
#[derive(Clone, Copy, Debug)]
pub struct Ellipsoid {
    pub c: V3,
    pub a: V3,
}

impl Ellipsoid {
    fn k(&self, p: V3) -> f64 {
        let q = sub(p, self.c);
        super::geom::norm([q[0] / self.a[0], q[1] / self.a[1], q[2] / self.a[2]])
    }
    /// Approximate signed distance, positive inside.
    pub fn sd(&self, p: V3) -> f64 {
        (1.0 - self.k(p)) * self.a[0].min(self.a[1]).min(self.a[2])
    }
    pub fn surface_point(&self, p: V3) -> V3 {
        let k = self.k(p);
        if k > 0.0 {
            add(self.c, scale(sub(p, self.c), 1.0 / k))
        } else {
            add(self.c, [self.a[0], 0.0, 0.0])
        }
    }
}

/// A mitten: a capsule (forearms, shanks, feet) or the hand's paddle.
#[derive(Clone, Debug)]
pub enum Mitten {
    Capsule(Capsule),
    Paddle(Paddle),
}

impl Mitten {
    /// Signed distance, positive inside (far from a paddle an upper bound, still negative).
    pub fn sd(&self, p: V3) -> f64 {
        match self {
            Mitten::Capsule(c) => c.sd(p),
            Mitten::Paddle(m) => m.sd(p),
        }
    }
    pub fn surface_point(&self, p: V3) -> V3 {
        match self {
            Mitten::Capsule(c) => c.surface_point(p),
            Mitten::Paddle(m) => m.surface_point(p),
        }
    }
    /// Whether the mitten may reach within `margin` of the vertical line through `(x, y)`.
    fn near_column(&self, x: f64, y: f64, margin: f64) -> bool {
        match self {
            Mitten::Capsule(c) => {
                dist_segment([x, y, 0.0], [c.a[0], c.a[1], 0.0], [c.b[0], c.b[1], 0.0])
                    <= c.r + margin
            }
            Mitten::Paddle(m) => {
                let (lo, hi) = m.bounds();
                (0..2).all(|a| [x, y][a] >= lo[a] - margin && [x, y][a] <= hi[a] + margin)
            }
        }
    }
    /// The mitten's bounding box.
    fn bounds(&self) -> (V3, V3) {
        match self {
            Mitten::Capsule(c) => (
                std::array::from_fn(|a| c.a[a].min(c.b[a]) - c.r),
                std::array::from_fn(|a| c.a[a].max(c.b[a]) + c.r),
            ),
            Mitten::Paddle(m) => m.bounds(),
        }
    }
}

/// What the mesh fills: the inside of the skin united with the mittens (around the hands,
/// forearms, shanks and feet, that keep them at least a few cells thick), and the grid.
pub struct Domain {
    /// The skin with its mouth and eye pockets closed (`pockets`).
    pub skin: Surface,
    /// The closed pockets and the skin vertices they removed.
    pub pockets: super::pockets::PocketReport,
    pub mittens: Vec<Mitten>,
    /// The head's inner fill: the skin's mouth and eye pockets reach deep into the head.
    pub fills: Vec<Ellipsoid>,
    pub h: f64,
    /// Position of grid node (0, 0, 0).
    pub origin: V3,
    /// Cells along x, y, z.
    pub n: [usize; 3],
}

/// The grid core: occupied cells.
pub struct Core {
    pub occupied: Vec<bool>,
}

/// Most cells a grid may hold (about 4 GB of working memory beyond this).
const MAX_CELLS: usize = 60_000_000;

impl Domain {
    pub fn new(source: &Source, joints: &Joints, h: f64) -> Domain {
        let seeds = [
            super::pockets::Seed {
                name: "mouth",
                at: joints.mouth,
            },
            super::pockets::Seed {
                name: "eye_l",
                at: joints.eye_l,
            },
            super::pockets::Seed {
                name: "eye_r",
                at: super::geom::mirror_y(joints.eye_l),
            },
        ];
        let (closed, pockets) = super::pockets::close(&source.skin, &seeds);
        let skin = Surface::new(closed.vertices, closed.triangles, (2.0 * h).max(10.0));
        let r = (2.4 * h).max(11.0);
        // The left hand's paddle, mirrored exactly for the right; the capsule it replaces if the
        // hand spans no volume.
        let paddle = hand_paddle(&skin.vertices, &joints.left, r - FINGER_HALF_THICKNESS_MM);
        let mut mittens = Vec::new();
        for side in [super::bones::Side::L, super::bones::Side::R] {
            let s = joints.side(side);
            mittens.push(match (&paddle, side) {
                (Some(p), super::bones::Side::L) => Mitten::Paddle(p.clone()),
                (Some(p), super::bones::Side::R) => Mitten::Paddle(p.mirrored()),
                (None, _) => Mitten::Capsule(Capsule {
                    a: s.wrist,
                    b: s.hand_end_inner,
                    r,
                }),
            });
            mittens.push(Mitten::Capsule(Capsule {
                a: s.elbow,
                b: s.wrist,
                r,
            }));
            mittens.push(Mitten::Capsule(Capsule {
                a: s.knee,
                b: s.ankle,
                r,
            }));
            // At grids of 6 mm and more the forefoot and the toes are under three cells thick
            // and would be lost: capsules resting on the floor (Z = 0) from the midfoot to the
            // big toe's tip and to the little toe's (the fifth MTP joint plus the big toe's
            // length beyond its MTP joint), and between the two tips, keep the front of the foot
            // (a foot mitten).
            if h >= FOOT_MITTEN_MIN_GRID_MM {
                let rf = (1.9 * h).max(FOOT_MITTEN_MIN_RADIUS_MM);
                // Below 10 mm grids the ends reach the skin's toe tip (`toe_tip` lies
                // `TOE_TIP_BACK_MM` behind it); at coarse they stop there, as before: reaching
                // the tip lost the forefoot there (skin 35-54 mm from the mesh).
                let reach = if h >= 10.0 {
                    0.0
                } else {
                    super::bones::TOE_TIP_BACK_MM
                };
                let floor = |p: V3| [p[0], p[1], rf];
                let a = floor(add(s.ankle, [10.0, 0.0, 0.0]));
                let toe = sub(s.toe_tip, s.mtp1);
                let inward = |tip: V3| {
                    let ahead = normalize(sub(tip, a));
                    add(tip, scale(ahead, reach - rf))
                };
                let big = inward(floor(s.toe_tip));
                let little = inward(floor(add(s.mtp5, toe)));
                for (p, q) in [(a, big), (a, little), (big, little)] {
                    mittens.push(Mitten::Capsule(Capsule { a: p, b: q, r: rf }));
                }
            }
        }
        // Reserved for inner fills (ellipsoids united with the skin); none at present: filling
        // the skin's mouth pocket this way left creases that inverted pillow hexes.
        let fills = Vec::new();
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in &skin.vertices {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        for m in &mittens {
            let (mlo, mhi) = m.bounds();
            for a in 0..3 {
                lo[a] = lo[a].min(mlo[a]);
                hi[a] = hi[a].max(mhi[a]);
            }
        }
        // Y: an odd number of cells centred on the midplane, so that a cell column lies on it.
        let half = (hi[1].max(-lo[1]) / h).ceil() + 1.0;
        let ny = 2 * half as usize + 1;
        let oy = -(ny as f64) / 2.0 * h;
        let ox = (lo[0] / h).floor() * h - h;
        let oz = (lo[2] / h).floor() * h - h;
        let nx = ((hi[0] - ox) / h).ceil() as usize + 2;
        let nz = ((hi[2] - oz) / h).ceil() as usize + 2;
        Domain {
            skin,
            pockets,
            mittens,
            fills,
            h,
            origin: [ox, oy, oz],
            n: [nx, ny, nz],
        }
    }

    pub fn node_pos(&self, i: usize, j: usize, k: usize) -> V3 {
        [
            self.origin[0] + i as f64 * self.h,
            self.origin[1] + j as f64 * self.h,
            self.origin[2] + k as f64 * self.h,
        ]
    }

    pub fn cell_centre(&self, c: usize) -> V3 {
        let [i, j, k] = self.cell_ijk(c);
        [
            self.origin[0] + (i as f64 + 0.5) * self.h,
            self.origin[1] + (j as f64 + 0.5) * self.h,
            self.origin[2] + (k as f64 + 0.5) * self.h,
        ]
    }

    /// The cell holding point `p`, `None` outside the grid.
    pub fn cell_containing(&self, p: V3) -> Option<usize> {
        let mut ijk = [0usize; 3];
        for a in 0..3 {
            let t = ((p[a] - self.origin[a]) / self.h).floor();
            if !(t >= 0.0 && t < self.n[a] as f64) {
                return None;
            }
            ijk[a] = t as usize;
        }
        Some(self.cell(ijk[0], ijk[1], ijk[2]))
    }

    pub fn cell_count(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    pub fn cell(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.n[1] + j) * self.n[0] + i
    }

    pub fn cell_ijk(&self, c: usize) -> [usize; 3] {
        let i = c % self.n[0];
        let j = (c / self.n[0]) % self.n[1];
        let k = c / (self.n[0] * self.n[1]);
        [i, j, k]
    }

    /// The neighbour of cell `c` by offset, `None` outside the grid.
    /// The mirror image of cell `c` across the midplane (Y = 0).
    pub fn mirror_cell(&self, c: usize) -> usize {
        let [i, j, k] = self.cell_ijk(c);
        self.cell(i, self.n[1] - 1 - j, k)
    }

    pub fn neighbour(&self, c: usize, d: [isize; 3]) -> Option<usize> {
        let ijk = self.cell_ijk(c);
        let mut out = [0usize; 3];
        for a in 0..3 {
            let v = ijk[a] as isize + d[a];
            if v < 0 || v >= self.n[a] as isize {
                return None;
            }
            out[a] = v as usize;
        }
        Some(self.cell(out[0], out[1], out[2]))
    }

    pub fn mitten_sd(&self, p: V3) -> f64 {
        self.mittens
            .iter()
            .map(|c| c.sd(p))
            .chain(self.fills.iter().map(|e| e.sd(p)))
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// Signed distance to the domain's surface, positive inside.
    pub fn sd(&self, p: V3) -> f64 {
        let m = self.mitten_sd(p);
        let (_, d) = self.skin.closest(p);
        let s = if self.skin.inside(p) { d } else { -d };
        s.max(m)
    }

    pub fn inside(&self, p: V3) -> bool {
        self.mitten_sd(p) > 0.0 || self.skin.inside(p)
    }

    /// Where the ray from `p` along the unit vector `n` first leaves the domain, within `tmax`:
    /// marched in tenths of a grid size, then bisected, then put onto the surface.
    pub fn ray_exit(&self, p: V3, n: V3, tmax: f64) -> Option<V3> {
        let step = 0.1 * self.h;
        let mut t0 = 0.0;
        let mut t = step;
        while t <= tmax {
            if !self.inside(add(p, scale(n, t))) {
                let (mut lo, mut hi) = (t0, t);
                for _ in 0..10 {
                    let mid = 0.5 * (lo + hi);
                    if self.inside(add(p, scale(n, mid))) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                return Some(self.project(add(p, scale(n, 0.5 * (lo + hi)))));
            }
            t0 = t;
            t += step;
        }
        None
    }

    /// The closest point of the domain's surface (skin outside the mittens, mitten surface outside
    /// the skin).
    pub fn project(&self, p: V3) -> V3 {
        let (qs, ds) = self.skin.closest(p);
        let skin_ok = self.mitten_sd(qs) <= 1e-9;
        let mut best = if skin_ok { Some((ds, qs)) } else { None };
        for c in &self.mittens {
            // A mitten far beyond the skin's closest point belongs to another limb (the foot
            // mitten for a point at the elbow): not a candidate (its distance bound says so
            // before its surface point is sought).
            if -c.sd(p) > ds + 10.0 * self.h {
                continue;
            }
            let q = c.surface_point(p);
            let d = super::geom::dist(p, q);
            let others = self
                .mittens
                .iter()
                .filter(|o| !std::ptr::eq(*o, c))
                .all(|o| o.sd(q) <= 1e-9);
            let near = d <= ds + 10.0 * self.h;
            if near && others && !self.skin.inside(q) && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, q));
            }
        }
        for (i, e) in self.fills.iter().enumerate() {
            let q = e.surface_point(p);
            let d = super::geom::dist(p, q);
            if self.mittens.iter().all(|o| o.sd(q) <= 1e-9)
                && self
                    .fills
                    .iter()
                    .enumerate()
                    .all(|(k, o)| k == i || o.sd(q) <= 1e-9)
                && !self.skin.inside(q)
                && best.is_none_or(|(bd, _)| d < bd)
            {
                best = Some((d, q));
            }
        }
        best.map_or(qs, |(_, q)| q)
    }
}

/// About half a finger's thickness (Anny's fingers are 16-20 mm across): the paddle grows the
/// hand's hull by the mitten radius less this, so that it is as thick at the fingertips as the
/// capsule it replaces, and it holds that capsule (wrist to `hand_end_inner`).
const FINGER_HALF_THICKNESS_MM: f64 = 9.0;

/// Skin vertices this far beyond the wrist's plane (along the hand) make the paddle's hull.
const PADDLE_FROM_WRIST_MM: f64 = 10.0;

/// Foot mittens at grids this coarse and coarser (coarse, standard): below, at 3.9 mm, the toes
/// are kept without (their tips within 5.2 mm of the mesh).
const FOOT_MITTEN_MIN_GRID_MM: f64 = 6.0;

/// The foot mittens' least radius: at 8 mm, 1.9 h (15 mm) kept the toes only in part and folded
/// skin shells where the mitten meets the foot's side; 21 mm (2.6 h) keeps every floor.
const FOOT_MITTEN_MIN_RADIUS_MM: f64 = 21.0;

/// The left hand's paddle mitten: the convex hull of the hand's skin (the vertices more than
/// `PADDLE_FROM_WRIST_MM` beyond the wrist's plane, within about the hand's length of the wrist) and of the axis of the capsule it
/// replaces (balls of `FINGER_HALF_THICKNESS_MM` at the wrist and at `hand_end_inner`), grown
/// by `r`. `None` if that spans no volume.
fn hand_paddle(skin: &[V3], s: &super::bones::SideJoints, r: f64) -> Option<Paddle> {
    let along = normalize(sub(s.hand_end, s.wrist));
    let reach = 1.1 * super::geom::dist(s.hand_end, s.wrist) + 10.0;
    let mut points: Vec<V3> = skin
        .iter()
        .copied()
        .filter(|&v| {
            let q = sub(v, s.wrist);
            super::geom::dot(q, along) > PADDLE_FROM_WRIST_MM && super::geom::norm(q) < reach
        })
        .collect();
    for c in [s.wrist, s.hand_end_inner] {
        points.extend(
            super::paddle::sphere_directions(50)
                .map(|d| add(c, scale(d, FINGER_HALF_THICKNESS_MM))),
        );
    }
    Paddle::around(&points, r)
}

const FACE_DIRS: [[isize; 3]; 6] = [
    [-1, 0, 0],
    [1, 0, 0],
    [0, -1, 0],
    [0, 1, 0],
    [0, 0, -1],
    [0, 0, 1],
];

/// The core cells: every node at least `0.35 h` inside the domain, largest face-connected component,
/// one-cell-thin parts removed and non-manifold edges and vertices filled.
pub fn core(d: &Domain) -> Result<Core, BodyError> {
    let cells = d.cell_count();
    if cells > MAX_CELLS {
        return Err(BodyError::TooLarge {
            cells,
            limit: MAX_CELLS,
        });
    }
    let [nx, ny, nz] = d.n;
    let delta = 0.35 * d.h;
    // Node depth test: inside by column parity, then the distance.
    let nid = |i: usize, j: usize, k: usize| (k * (ny + 1) + j) * (nx + 1) + i;
    let mut deep = vec![false; (nx + 1) * (ny + 1) * (nz + 1)];
    for j in 0..=ny {
        for i in 0..=nx {
            let p0 = d.node_pos(i, j, 0);
            let zs = d.skin.z_crossings(p0[0], p0[1]);
            let mitten_possible = d.mittens.iter().any(|m| m.near_column(p0[0], p0[1], d.h))
                || d.fills.iter().any(|e| {
                    (p0[0] - e.c[0]).abs() <= e.a[0] + d.h && (p0[1] - e.c[1]).abs() <= e.a[1] + d.h
                });
            if zs.is_empty() && !mitten_possible {
                continue;
            }
            for k in 0..=nz {
                let p = d.node_pos(i, j, k);
                if d.mitten_sd(p) >= delta {
                    deep[nid(i, j, k)] = true;
                    continue;
                }
                let above = zs.iter().filter(|&&z| z > p[2]).count();
                if above % 2 == 0 {
                    if mitten_possible && d.mitten_sd(p) > -d.h {
                        deep[nid(i, j, k)] = d.sd(p) >= delta;
                    }
                    continue;
                }
                let column = zs
                    .iter()
                    .map(|z| (z - p[2]).abs())
                    .fold(f64::INFINITY, f64::min);
                if column < delta {
                    if mitten_possible && d.mitten_sd(p) > -d.h {
                        deep[nid(i, j, k)] = d.sd(p) >= delta;
                    }
                    continue;
                }
                let (_, dd) = d.skin.closest(p);
                deep[nid(i, j, k)] = dd.max(d.mitten_sd(p)) >= delta;
            }
        }
    }
    let mut occ = vec![false; cells];
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let all =
                    (0..8).all(|c| deep[nid(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1))]);
                occ[d.cell(i, j, k)] = all;
            }
        }
    }

    fill_cavities(d, &mut occ);
    largest_component(d, &mut occ);
    for _round in 0..30 {
        let removed = remove_thin(d, &mut occ);
        let mut filled = fill_non_manifold(d, &mut occ);
        // Keep the core exactly symmetric (the skin is): fill the mirror image of every cell.
        for c in 0..occ.len() {
            let m = d.mirror_cell(c);
            if occ[c] && !occ[m] {
                occ[m] = true;
                filled += 1;
            }
        }
        if removed == 0 && filled == 0 {
            break;
        }
    }
    largest_component(d, &mut occ);
    if !occ.iter().any(|&o| o) {
        return Err(BodyError::EmptyCore);
    }
    Ok(Core { occupied: occ })
}

/// Fill every empty region that the outside of the grid cannot reach (face connectivity).
fn fill_cavities(d: &Domain, occ: &mut [bool]) {
    let mut outside = vec![false; occ.len()];
    let mut stack = Vec::new();
    let [nx, ny, nz] = d.n;
    for c in 0..occ.len() {
        let [i, j, k] = d.cell_ijk(c);
        let border = i == 0 || j == 0 || k == 0 || i + 1 == nx || j + 1 == ny || k + 1 == nz;
        if border && !occ[c] {
            outside[c] = true;
            stack.push(c);
        }
    }
    while let Some(c) = stack.pop() {
        for dir in FACE_DIRS {
            if let Some(nb) = d.neighbour(c, dir) {
                if !occ[nb] && !outside[nb] {
                    outside[nb] = true;
                    stack.push(nb);
                }
            }
        }
    }
    for (o, out) in occ.iter_mut().zip(outside) {
        *o = *o || !out;
    }
}

fn largest_component(d: &Domain, occ: &mut [bool]) {
    let mut label = vec![u32::MAX; occ.len()];
    let mut best = (0usize, u32::MAX);
    let mut next = 0u32;
    let mut stack = Vec::new();
    for s in 0..occ.len() {
        if !occ[s] || label[s] != u32::MAX {
            continue;
        }
        label[s] = next;
        stack.push(s);
        let mut size = 0;
        while let Some(c) = stack.pop() {
            size += 1;
            for dir in FACE_DIRS {
                if let Some(nb) = d.neighbour(c, dir) {
                    if occ[nb] && label[nb] == u32::MAX {
                        label[nb] = next;
                        stack.push(nb);
                    }
                }
            }
        }
        if size > best.0 {
            best = (size, next);
        }
        next += 1;
    }
    for (o, l) in occ.iter_mut().zip(&label) {
        *o = *o && *l == best.1;
    }
}

fn occupied(d: &Domain, occ: &[bool], c: usize, dir: [isize; 3]) -> bool {
    d.neighbour(c, dir).is_some_and(|n| occ[n])
}

/// Remove cells that have empty face neighbours on both sides along some axis. Returns the count.
fn remove_thin(d: &Domain, occ: &mut [bool]) -> usize {
    let mut removed = 0;
    loop {
        let thin: Vec<usize> = (0..occ.len())
            .filter(|&c| {
                occ[c]
                    && (0..3).any(|a| {
                        let mut m = [0isize; 3];
                        m[a] = -1;
                        let mut p = [0isize; 3];
                        p[a] = 1;
                        !occupied(d, occ, c, m) && !occupied(d, occ, c, p)
                    })
            })
            .collect();
        if thin.is_empty() {
            return removed;
        }
        removed += thin.len();
        for c in thin {
            occ[c] = false;
        }
    }
}

/// Fill cells until every grid edge and vertex of the core's boundary is manifold. Returns the count.
fn fill_non_manifold(d: &Domain, occ: &mut [bool]) -> usize {
    let [nx, ny, nz] = d.n;
    let mut filled = 0;
    // Vertices: the 2x2x2 block around each interior grid node.
    for k in 1..nz {
        for j in 1..ny {
            for i in 1..nx {
                let block: [usize; 8] = std::array::from_fn(|b| {
                    d.cell(
                        i - 1 + (b & 1),
                        j - 1 + ((b >> 1) & 1),
                        k - 1 + ((b >> 2) & 1),
                    )
                });
                let full: u8 = (0..8).fold(0, |m, b| m | (u8::from(occ[block[b]]) << b));
                if full == 0 || full == 0xff {
                    continue;
                }
                if connected(full) && connected(!full) {
                    continue;
                }
                for &c in &block {
                    if !occ[c] {
                        occ[c] = true;
                        filled += 1;
                    }
                }
            }
        }
    }
    filled
}

/// Whether the cells of a 2x2x2 block given by the bit mask are face-connected (bit b: x = b&1,
/// y = b>>1&1, z = b>>2&1; face neighbours differ in one bit).
fn connected(mask: u8) -> bool {
    if mask == 0 {
        return true;
    }
    let start = mask.trailing_zeros() as u8;
    let mut seen = 1u8 << start;
    let mut frontier = seen;
    while frontier != 0 {
        let mut next = 0u8;
        for b in 0..8u8 {
            if frontier & (1 << b) != 0 {
                for bit in [1u8, 2, 4] {
                    let nb = b ^ bit;
                    if mask & (1 << nb) != 0 && seen & (1 << nb) == 0 {
                        next |= 1 << nb;
                    }
                }
            }
        }
        seen |= next;
        frontier = next;
    }
    seen == mask
}

#[cfg(test)]
mod tests {
    use super::connected;

    #[test]
    fn block_connectivity() {
        assert!(connected(0b0000_0011));
        assert!(!connected(0b1000_0001)); // opposite corners
        assert!(!connected(0b0000_1001)); // diagonal in one layer: an edge-only contact
        assert!(connected(0b0000_1011));
        assert!(connected(0xff));
    }
}
