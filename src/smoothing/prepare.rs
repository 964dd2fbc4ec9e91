//! Preparing the blend table: home segments, transitional regions, control points, one kriging solve
//! per region. Plain data in (positions, the segment of every bone node, region spheres), so the
//! smoothing knows nothing of file formats or joint files.

use std::collections::HashSet;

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
    /// At most this many control points per region after decimation (a dense solve each).
    pub max_control_points: usize,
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
    let n = positions.len();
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
    let bones: Vec<usize> = (0..n).filter(|&i| bone_segment[i].is_some()).collect();
    if bones.is_empty() {
        return Err(PrepareError::NoBone);
    }
    let bone_points: Vec<[f64; 3]> = bones.iter().map(|&i| positions[i]).collect();
    let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&bone_points);
    let home: Vec<u32> = (0..n)
        .map(|i| {
            bone_segment[i].unwrap_or_else(|| {
                let nn = tree.nearest_one::<SquaredEuclidean>(&positions[i]);
                bones
                    .get(nn.item as usize)
                    .and_then(|&b| bone_segment[b])
                    .unwrap_or(0)
            })
        })
        .collect();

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

    let ctx = RegionContext {
        positions,
        bone_segment,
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

/// One region's setup and the blend terms of its nodes (aligned with `setup.nodes`).
type RegionSolution = (RegionSetup, Vec<Vec<Term>>);

/// What every region's solve reads.
struct RegionContext<'a> {
    positions: &'a [[f64; 3]],
    bone_segment: &'a [Option<u32>],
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
        let mut seen = HashSet::new();
        let candidates: Vec<usize> = (0..n)
            .filter(|&i| {
                let d = d2(&positions[i], &r.centre).sqrt();
                match self.bone_segment[i] {
                    Some(_) => d < inner,
                    None => self.region_of[i].is_none() && d >= r.radius && d < outer,
                }
            })
            // Coincident candidates (joint node pairs of two bones) would make the system singular.
            .filter(|&i| seen.insert(positions[i].map(f64::to_bits)))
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
        let kriging =
            Kriging::new(&setup.control_points, options.kernel, options.nugget).map_err(err)?;
        // Compact the region's segments to 0..m for the solve.
        let mut used: Vec<u32> = setup.control_segments.clone();
        used.sort_unstable();
        used.dedup();
        let local: Vec<usize> = setup
            .control_segments
            .iter()
            .map(|s| used.binary_search(s).unwrap_or(0))
            .collect();
        let queries: Vec<[f64; 3]> = setup.nodes.iter().map(|&i| positions[i]).collect();
        let h = segment_blend(
            &kriging,
            &setup.control_points,
            &local,
            used.len(),
            &queries,
        )
        .map_err(err)?;
        let terms = (0..setup.nodes.len())
            .map(|q| {
                used.iter()
                    .enumerate()
                    .map(|(s, &segment)| Term {
                        segment,
                        h: h[q * used.len() + s],
                    })
                    .collect()
            })
            .collect();
        Ok((setup, terms))
    }
}
