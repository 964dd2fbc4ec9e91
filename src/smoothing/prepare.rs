//! Preparing the blend table: home segments, transitional regions, control points, one kriging solve
//! per region. Plain data in (positions, the segment of every bone node, region spheres), so the
//! smoothing knows nothing of file formats or joint files.

use std::collections::HashMap;

use kiddo::{ImmutableKdTree, SquaredEuclidean};

use super::decimate::voxel_decimate;
use super::kriging::{segment_blend, Kernel, Kriging, KrigingError};
use super::table::{BlendTable, TableBuilder, Term};

/// A transitional region: the soft tissue within `radius` (mm) of `centre` follows by kriging.
#[derive(Clone, Debug, PartialEq)]
pub struct Region {
    pub name: String,
    pub centre: [f64; 3],
    pub radius: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PrepareOptions {
    pub kernel: Kernel,
    /// The nugget λ (0: exact interpolation, as in the paper).
    pub nugget: f64,
    /// At most this many control points per region after decimation.
    pub max_control_points: usize,
    /// At most this many control points in one dense solve. A region with more is covered by
    /// overlapping boxes, each solved on its own, blended by a partition of unity (see
    /// [`pu_blend`]).
    pub dense_limit: usize,
    /// Soft-tissue control points are taken from a shell this thick outside each region, as a
    /// fraction of its radius.
    pub shell: f64,
    /// Bone control points are taken within `radius * (1 + bone_reach)` of the centre.
    pub bone_reach: f64,
}

impl Default for PrepareOptions {
    fn default() -> Self {
        PrepareOptions {
            kernel: Kernel::Linear,
            nugget: 0.0,
            max_control_points: 1000,
            dense_limit: 1000,
            shell: 0.25,
            bone_reach: 0.25,
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PrepareError {
    #[error("{what}: {got} entries for {expected} nodes")]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("node index {node} has a non-finite position")]
    NonFinite { node: usize },
    #[error("node index {node} names segment {segment}, but there are {segments} segments")]
    BadSegment {
        node: usize,
        segment: u32,
        segments: usize,
    },
    #[error("the model has no bone nodes: soft tissue has nothing to follow")]
    NoBone,
    #[error("region {name}: {why}")]
    BadRegion { name: String, why: String },
    #[error("region {name}: {source}")]
    Kriging { name: String, source: KrigingError },
}

/// What was prepared for one region.
#[derive(Clone, Debug, PartialEq)]
pub struct RegionSetup {
    pub name: String,
    /// Indices of the soft-tissue nodes the region smooths.
    pub nodes: Vec<usize>,
    /// Control points (reference positions) and their segments, after decimation.
    pub control_points: Vec<[f64; 3]>,
    pub control_segments: Vec<u32>,
    /// Control candidates before decimation.
    pub candidates: usize,
}

/// The table and what it was made of.
#[derive(Clone, Debug)]
pub struct Prepared {
    pub table: BlendTable,
    /// Every node's home segment: its own for bone nodes, the nearest bone node's otherwise.
    pub home: Vec<u32>,
    /// The region (index into the regions given) that smooths each node, if any.
    pub region_of: Vec<Option<u32>>,
    pub regions: Vec<RegionSetup>,
}

fn d2(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// Every node's home segment: its own for a bone node, the nearest bone node's for soft tissue (0
/// when there is no bone node at all). `bone_segment` must be as long as `positions`.
pub fn home_segments(positions: &[[f64; 3]], bone_segment: &[Option<u32>]) -> Vec<u32> {
    let bones: Vec<usize> = (0..positions.len().min(bone_segment.len()))
        .filter(|&i| bone_segment[i].is_some())
        .collect();
    if bones.is_empty() {
        return vec![0; positions.len()];
    }
    let bone_points: Vec<[f64; 3]> = bones.iter().map(|&i| positions[i]).collect();
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&bone_points);
    let home = |i: usize| {
        bone_segment.get(i).copied().flatten().unwrap_or_else(|| {
            let nn = tree.nearest_one::<SquaredEuclidean>(&positions[i]);
            bones
                .get(nn.item as usize)
                .and_then(|&b| bone_segment[b])
                .unwrap_or(0)
        })
    };
    #[cfg(not(target_arch = "wasm32"))]
    {
        use rayon::prelude::*;
        (0..positions.len()).into_par_iter().map(home).collect()
    }
    #[cfg(target_arch = "wasm32")]
    (0..positions.len()).map(home).collect()
}

/// The table that moves every node rigidly with its home segment (no smoothing): what a model
/// poses with before its blend table is prepared.
pub fn rigid_table(positions: &[[f64; 3]], home: &[u32], segments: usize) -> BlendTable {
    let mut builder = TableBuilder::new(segments, positions.len());
    for (x, &s) in positions.iter().zip(home) {
        builder.push([Term {
            segment: s,
            h: [x[0], x[1], x[2], 1.0],
        }]);
    }
    builder.finish()
}

/// Prepare the blend table of a model: `positions` of every node, `bone_segment` the segment of each
/// bone node (`None` for soft tissue), `segments` the number of segments.
pub fn prepare(
    positions: &[[f64; 3]],
    bone_segment: &[Option<u32>],
    segments: usize,
    regions: &[Region],
    options: &PrepareOptions,
) -> Result<Prepared, PrepareError> {
    prepare_with_progress(
        positions,
        bone_segment,
        segments,
        regions,
        options,
        &mut |_, _| {},
    )
}

/// As [`prepare`], calling `progress(done, total)` as the region solves finish (natively they run in
/// parallel and report once at the end; in wasm after each region).
pub fn prepare_with_progress(
    positions: &[[f64; 3]],
    bone_segment: &[Option<u32>],
    segments: usize,
    regions: &[Region],
    options: &PrepareOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Prepared, PrepareError> {
    prepare_homed(
        positions,
        bone_segment,
        None,
        segments,
        regions,
        options,
        progress,
    )
}

/// As [`prepare`], every node keeping the home segment `home` gives it (a posture's tissue hangs
/// on the bones it hung on at rest: found again where the bones have moved, a node near two bones
/// outside every region could change bones between two steps of a stepped pose and tear from its
/// neighbours).
pub fn prepare_with_homes(
    positions: &[[f64; 3]],
    bone_segment: &[Option<u32>],
    home: &[u32],
    segments: usize,
    regions: &[Region],
    options: &PrepareOptions,
) -> Result<Prepared, PrepareError> {
    prepare_homed(
        positions,
        bone_segment,
        Some(home),
        segments,
        regions,
        options,
        &mut |_, _| {},
    )
}

fn prepare_homed(
    positions: &[[f64; 3]],
    bone_segment: &[Option<u32>],
    home: Option<&[u32]>,
    segments: usize,
    regions: &[Region],
    options: &PrepareOptions,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<Prepared, PrepareError> {
    let n = positions.len();
    if let Some(home) = home {
        if home.len() != n {
            return Err(PrepareError::Length {
                what: "home segments",
                expected: n,
                got: home.len(),
            });
        }
        if let Some((node, &segment)) = home
            .iter()
            .enumerate()
            .find(|(_, &s)| s as usize >= segments)
        {
            return Err(PrepareError::BadSegment {
                node,
                segment,
                segments,
            });
        }
    }
    if bone_segment.len() != n {
        return Err(PrepareError::Length {
            what: "bone segments",
            expected: n,
            got: bone_segment.len(),
        });
    }
    if let Some(node) = positions
        .iter()
        .position(|p| !p.iter().all(|c| c.is_finite()))
    {
        return Err(PrepareError::NonFinite { node });
    }
    for (node, s) in bone_segment.iter().enumerate() {
        if let Some(segment) = *s {
            if segment as usize >= segments {
                return Err(PrepareError::BadSegment {
                    node,
                    segment,
                    segments,
                });
            }
        }
    }
    for r in regions {
        if !(r.radius.is_finite() && r.radius > 0.0 && r.centre.iter().all(|c| c.is_finite())) {
            return Err(PrepareError::BadRegion {
                name: r.name.clone(),
                why: format!(
                    "centre {:?} and radius {} must be finite, the radius positive",
                    r.centre, r.radius
                ),
            });
        }
    }
    if bone_segment.iter().all(Option::is_none) {
        return Err(PrepareError::NoBone);
    }
    let home = match home {
        // A bone node's home is its own segment.
        Some(h) => (0..n).map(|i| bone_segment[i].unwrap_or(h[i])).collect(),
        None => home_segments(positions, bone_segment),
    };

    // Each soft node belongs to the region it is deepest in (smallest distance / radius).
    let region_of: Vec<Option<u32>> = (0..n)
        .map(|i| {
            if bone_segment[i].is_some() {
                return None;
            }
            let mut best: Option<(f64, u32)> = None;
            for (k, r) in regions.iter().enumerate() {
                let depth = d2(&positions[i], &r.centre).sqrt() / r.radius;
                if depth < 1.0 && best.is_none_or(|(b, _)| depth < b) {
                    best = Some((depth, k as u32));
                }
            }
            best.map(|(_, k)| k)
        })
        .collect();

    // Rigid nodes at exactly the position of a soft node lie on a slit (a joint space riding on
    // one bone, cut from the tissue of the other): as control points they would pin the soft node
    // on the other side to their motion.
    let slit: Vec<bool> = {
        let mut soft: Vec<[u64; 3]> = (0..n)
            .filter(|&i| bone_segment[i].is_none())
            .map(|i| positions[i].map(f64::to_bits))
            .collect();
        soft.sort_unstable();
        (0..n)
            .map(|i| {
                bone_segment[i].is_some()
                    && soft.binary_search(&positions[i].map(f64::to_bits)).is_ok()
            })
            .collect()
    };
    let ctx = RegionContext {
        positions,
        bone_segment,
        slit: &slit,
        home: &home,
        region_of: &region_of,
        options,
    };
    let solve = |(k, r): (usize, &Region)| ctx.solve(k, r);
    // Regions are independent dense solves: natively they run in parallel.
    #[cfg(not(target_arch = "wasm32"))]
    let solved: Vec<RegionSolution> = {
        use rayon::prelude::*;
        let solved = regions
            .par_iter()
            .enumerate()
            .map(solve)
            .collect::<Result<_, _>>()?;
        progress(regions.len(), regions.len());
        solved
    };
    #[cfg(target_arch = "wasm32")]
    let solved: Vec<RegionSolution> = regions
        .iter()
        .enumerate()
        .map(|kr| {
            let s = solve(kr);
            progress(kr.0 + 1, regions.len());
            s
        })
        .collect::<Result<_, _>>()?;
    let mut blends: Vec<Vec<Term>> = vec![Vec::new(); n];
    let mut setups = Vec::with_capacity(regions.len());
    for (setup, terms) in solved {
        for (&i, t) in setup.nodes.iter().zip(terms) {
            blends[i] = t;
        }
        setups.push(setup);
    }

    let mut builder = TableBuilder::new(segments, n);
    for i in 0..n {
        let x = positions[i];
        if blends[i].is_empty() {
            builder.push([Term {
                segment: home[i],
                h: [x[0], x[1], x[2], 1.0],
            }]);
        } else {
            builder.push(std::mem::take(&mut blends[i]));
        }
    }
    Ok(Prepared {
        table: builder.finish(),
        home,
        region_of,
        regions: setups,
    })
}

/// The blend terms of `queries` from one dense kriging solve over `points` (tagged with segments).
fn solve_terms(
    points: &[[f64; 3]],
    segments: &[u32],
    queries: &[[f64; 3]],
    options: &PrepareOptions,
) -> Result<Vec<Vec<Term>>, KrigingError> {
    let kriging = Kriging::new(points, options.kernel, options.nugget)?;
    // Compact the segments to 0..m for the solve.
    let mut used: Vec<u32> = segments.to_vec();
    used.sort_unstable();
    used.dedup();
    let local: Vec<usize> = segments
        .iter()
        .map(|s| used.binary_search(s).unwrap_or(0))
        .collect();
    let h = segment_blend(&kriging, points, &local, used.len(), queries)?;
    Ok((0..queries.len())
        .map(|q| {
            used.iter()
                .enumerate()
                .map(|(s, &segment)| Term {
                    segment,
                    h: h[q * used.len() + s],
                })
                .collect()
        })
        .collect())
}

/// An axis-aligned box.
#[derive(Clone, Copy, Debug)]
struct Aabb {
    lo: [f64; 3],
    hi: [f64; 3],
}

impl Aabb {
    fn of(points: impl Iterator<Item = [f64; 3]>) -> Aabb {
        let mut b = Aabb {
            lo: [f64::INFINITY; 3],
            hi: [f64::NEG_INFINITY; 3],
        };
        for p in points {
            for (a, &c) in p.iter().enumerate() {
                b.lo[a] = b.lo[a].min(c);
                b.hi[a] = b.hi[a].max(c);
            }
        }
        b
    }
    fn grown(&self, f: f64) -> Aabb {
        let mut b = *self;
        for a in 0..3 {
            let m = (self.hi[a] - self.lo[a]) * f;
            b.lo[a] -= m;
            b.hi[a] += m;
        }
        b
    }
    fn contains(&self, p: &[f64; 3]) -> bool {
        (0..3).all(|a| p[a] > self.lo[a] && p[a] < self.hi[a])
    }
    /// A smooth bump: 1 at the centre, falling to 0 (with zero slope) at the faces.
    fn weight(&self, p: &[f64; 3]) -> f64 {
        (0..3)
            .map(|a| {
                let half = (self.hi[a] - self.lo[a]) / 2.0;
                let t = (p[a] - (self.lo[a] + half)) / half;
                if t.abs() < 1.0 {
                    (1.0 - t * t).powi(2)
                } else {
                    0.0
                }
            })
            .product()
    }
}

/// Split `points` (indices into `all`) within `bx` at the median along the box's longest axis
/// until each leaf holds at most `limit`; the leaves partition `bx`.
fn split_boxes(all: &[[f64; 3]], idx: Vec<usize>, bx: Aabb, limit: usize, out: &mut Vec<Aabb>) {
    if idx.len() <= limit {
        out.push(bx);
        return;
    }
    let axis = (0..3)
        .max_by(|&a, &b| (bx.hi[a] - bx.lo[a]).total_cmp(&(bx.hi[b] - bx.lo[b])))
        .unwrap_or(0);
    let mut idx = idx;
    idx.sort_by(|&a, &b| all[a][axis].total_cmp(&all[b][axis]));
    let cut = all[idx[idx.len() / 2]][axis];
    let (mut lo_box, mut hi_box) = (bx, bx);
    lo_box.hi[axis] = cut;
    hi_box.lo[axis] = cut;
    let right = idx.split_off(idx.len() / 2);
    split_boxes(all, idx, lo_box, limit, out);
    split_boxes(all, right, hi_box, limit, out);
}

/// Overlapping boxes with partition-of-unity blending, for a region with more control points than
/// one dense solve should take. The region's box is split at medians until each leaf holds at most
/// half of `options.dense_limit` control points; each leaf, grown by a quarter of its size on every
/// side, is solved on the control points inside it, and a node's terms are the leaves' terms
/// weighted by smooth bumps normalised to sum to one. Every leaf reproduces rigid motions and its
/// control values exactly, so the blend does too; neighbouring leaves overlap, so it is smooth.
pub(crate) fn pu_blend(
    points: &[[f64; 3]],
    segments: &[u32],
    queries: &[[f64; 3]],
    options: &PrepareOptions,
) -> Result<Vec<Vec<Term>>, KrigingError> {
    let root = Aabb::of(points.iter().chain(queries).copied()).grown(1e-6);
    let mut leaves = Vec::new();
    split_boxes(
        points,
        (0..points.len()).collect(),
        root,
        (options.dense_limit / 2).max(8),
        &mut leaves,
    );
    let mut sum: Vec<Vec<Term>> = vec![Vec::new(); queries.len()];
    let mut total = vec![0.0f64; queries.len()];
    let within = |b: &Aabb| -> Vec<usize> {
        (0..points.len())
            .filter(|&i| b.contains(&points[i]))
            .collect()
    };
    for leaf in leaves {
        // Grow the support until its control points surround the leaf (no extrapolation), within
        // the dense limit.
        let mut support = leaf.grown(0.25);
        let mut inside = within(&support);
        for _ in 0..8 {
            let reach = Aabb::of(inside.iter().map(|&i| points[i]));
            let surrounds = (0..3).all(|a| reach.lo[a] <= leaf.lo[a] && reach.hi[a] >= leaf.hi[a]);
            if surrounds {
                break;
            }
            let bigger = support.grown(0.25);
            let more = within(&bigger);
            if more.len() > options.dense_limit {
                break;
            }
            support = bigger;
            inside = more;
        }
        let mine: Vec<usize> = (0..queries.len())
            .filter(|&q| support.weight(&queries[q]) > 0.0)
            .collect();
        if mine.is_empty() {
            continue;
        }
        let p: Vec<[f64; 3]> = inside.iter().map(|&i| points[i]).collect();
        let s: Vec<u32> = inside.iter().map(|&i| segments[i]).collect();
        let q: Vec<[f64; 3]> = mine.iter().map(|&i| queries[i]).collect();
        let terms = solve_terms(&p, &s, &q, options)?;
        for (&qi, t) in mine.iter().zip(terms) {
            let w = support.weight(&queries[qi]);
            total[qi] += w;
            for term in t {
                let acc = &mut sum[qi];
                match acc.iter_mut().find(|x| x.segment == term.segment) {
                    Some(x) => (0..4).for_each(|k| x.h[k] += w * term.h[k]),
                    None => acc.push(Term {
                        segment: term.segment,
                        h: term.h.map(|v| w * v),
                    }),
                }
            }
        }
    }
    for (terms, w) in sum.iter_mut().zip(&total) {
        for t in terms.iter_mut() {
            t.h = t.h.map(|v| v / w);
        }
        terms.sort_by_key(|t| t.segment);
    }
    Ok(sum)
}

/// One region's setup and the blend terms of its nodes (aligned with `setup.nodes`).
type RegionSolution = (RegionSetup, Vec<Vec<Term>>);

/// Points kept so far, to refuse one within [`NearSet::TOL`] mm of a kept one.
#[derive(Default)]
struct NearSet {
    cells: HashMap<[i64; 3], Vec<[f64; 3]>>,
}

impl NearSet {
    /// Closer than this (mm) is the same point; kriging refuses points closer than 1e-9 of the
    /// region's size (about 1e-7 mm).
    const TOL: f64 = 1e-6;
    const CELL: f64 = 1e-3;

    fn cell(p: &[f64; 3]) -> [i64; 3] {
        p.map(|c| (c / Self::CELL).floor() as i64)
    }

    /// Keep `p` unless a kept point is within `TOL`; whether it was kept.
    fn insert(&mut self, p: [f64; 3]) -> bool {
        let c = Self::cell(&p);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let k = [c[0] + dx, c[1] + dy, c[2] + dz];
                    if let Some(list) = self.cells.get(&k) {
                        if list.iter().any(|q| d2(q, &p) <= Self::TOL * Self::TOL) {
                            return false;
                        }
                    }
                }
            }
        }
        self.cells.entry(c).or_default().push(p);
        true
    }
}

/// What every region's solve reads.
struct RegionContext<'a> {
    positions: &'a [[f64; 3]],
    bone_segment: &'a [Option<u32>],
    slit: &'a [bool],
    home: &'a [u32],
    region_of: &'a [Option<u32>],
    options: &'a PrepareOptions,
}

impl RegionContext<'_> {
    /// Control points of region `k` (bone nodes near it, the rigid soft tissue of a shell around
    /// it), decimated, and the kriged blend terms of its nodes.
    fn solve(&self, k: usize, r: &Region) -> Result<RegionSolution, PrepareError> {
        let (positions, options) = (self.positions, self.options);
        let n = positions.len();
        let nodes: Vec<usize> = (0..n)
            .filter(|&i| self.region_of[i] == Some(k as u32))
            .collect();
        let (inner, outer) = (
            r.radius * (1.0 + options.bone_reach),
            r.radius * (1.0 + options.shell),
        );
        let mut seen = NearSet::default();
        let candidates: Vec<usize> = (0..n)
            .filter(|&i| {
                let d = d2(&positions[i], &r.centre).sqrt();
                match self.bone_segment[i] {
                    Some(_) => d < inner && !self.slit[i],
                    None => self.region_of[i].is_none() && d >= r.radius && d < outer,
                }
            })
            // Coincident candidates (joint node pairs of two bones; after a posing step, nodes that
            // coincided and moved alike up to rounding) would make the system singular.
            .filter(|&i| seen.insert(positions[i]))
            .collect();
        let mut setup = RegionSetup {
            name: r.name.clone(),
            nodes,
            control_points: Vec::new(),
            control_segments: Vec::new(),
            candidates: candidates.len(),
        };
        if setup.nodes.is_empty() {
            return Ok((setup, Vec::new()));
        }
        let cand_points: Vec<[f64; 3]> = candidates.iter().map(|&i| positions[i]).collect();
        let keep = voxel_decimate(&cand_points, options.max_control_points);
        setup.control_points = keep.iter().map(|&j| cand_points[j]).collect();
        setup.control_segments = keep.iter().map(|&j| self.home[candidates[j]]).collect();
        let err = |source| PrepareError::Kriging {
            name: r.name.clone(),
            source,
        };
        let queries: Vec<[f64; 3]> = setup.nodes.iter().map(|&i| positions[i]).collect();
        let terms = if setup.control_points.len() <= options.dense_limit.max(4) {
            solve_terms(
                &setup.control_points,
                &setup.control_segments,
                &queries,
                options,
            )
            .map_err(err)?
        } else {
            pu_blend(
                &setup.control_points,
                &setup.control_segments,
                &queries,
                options,
            )
            .map_err(err)?
        };
        Ok((setup, terms))
    }
}
