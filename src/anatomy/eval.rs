//! Evaluating a binding on a model: landmark positions and the nodes of each segment.

use std::collections::{BTreeMap, HashMap};

use nalgebra::{DMatrix, DVector};

use super::{AnatomyError, Binding, LandmarkDef, NodeSource};
use crate::model::{FeModel, PartKind};

/// The nodes of each segment, as indices into `FeModel::nodes`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SegmentNodes {
    /// Segment name to its node indices (sorted, no repeats).
    pub by_segment: BTreeMap<String, Vec<usize>>,
    /// Ids of nodes on elements of two segments; they stay with the segment whose name sorts first.
    pub shared: Vec<u64>,
    /// Ids of bone parts that no segment names (they do not move).
    pub unbound_bone_parts: Vec<u64>,
}

impl SegmentNodes {
    /// The segment a node index belongs to, if any.
    pub fn segment_of(&self) -> HashMap<usize, &str> {
        let mut out = HashMap::new();
        for (name, nodes) in &self.by_segment {
            for &i in nodes {
                out.entry(i).or_insert(name.as_str());
            }
        }
        out
    }
}

impl Binding {
    /// Every landmark's position on `model` (mm), by name.
    pub fn landmarks_on(
        &self,
        model: &FeModel,
    ) -> Result<BTreeMap<String, [f64; 3]>, AnatomyError> {
        let index: HashMap<u64, usize> = model
            .nodes
            .iter()
            .enumerate()
            .map(|(i, n)| (n.id, i))
            .collect();
        let mut out = BTreeMap::new();
        for (name, def) in &self.landmarks {
            out.insert(name.clone(), eval_landmark(name, def, model, &index)?);
        }
        Ok(out)
    }

    /// The segment each landmark moves with: the one segment all its nodes belong to. Landmarks
    /// on nodes of no segment, or of several, are left out.
    pub fn landmark_segments(
        &self,
        model: &FeModel,
        nodes: &SegmentNodes,
    ) -> BTreeMap<String, String> {
        let index: HashMap<u64, usize> = model
            .nodes
            .iter()
            .enumerate()
            .map(|(i, n)| (n.id, i))
            .collect();
        let of = nodes.segment_of();
        let mut out = BTreeMap::new();
        for (name, def) in &self.landmarks {
            let ids: &[u64] = match def {
                LandmarkDef::Node(id) => std::slice::from_ref(id),
                LandmarkDef::Centroid(src) | LandmarkDef::Sphere(src) => {
                    match node_ids(name, src, model) {
                        Ok(ids) => ids,
                        Err(_) => continue,
                    }
                }
            };
            let mut segs = ids
                .iter()
                .map(|id| index.get(id).and_then(|i| of.get(i)).copied());
            if let Some(Some(first)) = segs.next() {
                if segs.all(|s| s == Some(first)) {
                    out.insert(name.clone(), first.to_owned());
                }
            }
        }
        out
    }

    /// The node indices of every segment: the nodes of the elements of its parts.
    pub fn segment_nodes(&self, model: &FeModel) -> Result<SegmentNodes, AnatomyError> {
        let mut part_segment: HashMap<u64, &str> = HashMap::new();
        for (name, seg) in &self.segments {
            for &part in &seg.parts {
                if model.part(part).is_none() {
                    return Err(AnatomyError::MissingPart {
                        segment: name.clone(),
                        part,
                    });
                }
                if let Some(first) = part_segment.insert(part, name) {
                    return Err(AnatomyError::PartInTwoSegments {
                        part,
                        first: first.to_owned(),
                        second: name.clone(),
                    });
                }
            }
        }
        let index: HashMap<u64, usize> = model
            .nodes
            .iter()
            .enumerate()
            .map(|(i, n)| (n.id, i))
            .collect();
        let mut node_segment: HashMap<usize, &str> = HashMap::new();
        let mut shared = Vec::new();
        for e in &model.elements {
            let Some(&seg) = part_segment.get(&e.part) else {
                continue;
            };
            for id in e.node_ids() {
                let Some(&i) = index.get(id) else { continue };
                match node_segment.get(&i) {
                    None => {
                        node_segment.insert(i, seg);
                    }
                    Some(&other) if other != seg => {
                        shared.push(*id);
                        if seg < other {
                            node_segment.insert(i, seg);
                        }
                    }
                    Some(_) => {}
                }
            }
        }
        let mut by_segment: BTreeMap<String, Vec<usize>> = self
            .segments
            .keys()
            .map(|k| (k.clone(), Vec::new()))
            .collect();
        for (i, seg) in node_segment {
            if let Some(list) = by_segment.get_mut(seg) {
                list.push(i);
            }
        }
        for list in by_segment.values_mut() {
            list.sort_unstable();
        }
        shared.sort_unstable();
        shared.dedup();
        let unbound_bone_parts = model
            .parts
            .iter()
            .filter(|p| p.kind == PartKind::Bone && !part_segment.contains_key(&p.id))
            .map(|p| p.id)
            .collect();
        Ok(SegmentNodes {
            by_segment,
            shared,
            unbound_bone_parts,
        })
    }
}

fn node_ids<'a>(
    name: &str,
    src: &'a NodeSource,
    model: &'a FeModel,
) -> Result<&'a [u64], AnatomyError> {
    match src {
        NodeSource::Ids(ids) => Ok(ids),
        NodeSource::Set { node_set } => model
            .node_sets
            .iter()
            .find(|s| s.id == *node_set)
            .map(|s| s.nodes.as_slice())
            .ok_or_else(|| AnatomyError::MissingNodeSet {
                landmark: name.to_owned(),
                set: *node_set,
            }),
    }
}

fn positions(
    name: &str,
    ids: &[u64],
    model: &FeModel,
    index: &HashMap<u64, usize>,
) -> Result<Vec<[f64; 3]>, AnatomyError> {
    ids.iter()
        .map(|&id| {
            let p = index
                .get(&id)
                .and_then(|&i| model.nodes.get(i))
                .map(|n| n.pos)
                .ok_or_else(|| AnatomyError::MissingNode {
                    landmark: name.to_owned(),
                    node: id,
                })?;
            if p.iter().all(|c| c.is_finite()) {
                Ok(p)
            } else {
                Err(AnatomyError::NonFinite {
                    landmark: name.to_owned(),
                })
            }
        })
        .collect()
}

fn eval_landmark(
    name: &str,
    def: &LandmarkDef,
    model: &FeModel,
    index: &HashMap<u64, usize>,
) -> Result<[f64; 3], AnatomyError> {
    match def {
        LandmarkDef::Node(id) => Ok(positions(name, &[*id], model, index)?[0]),
        LandmarkDef::Centroid(src) => {
            let pts = positions(name, node_ids(name, src, model)?, model, index)?;
            if pts.is_empty() {
                return Err(AnatomyError::TooFewPoints {
                    landmark: name.to_owned(),
                    kind: "a centroid",
                    need: 1,
                    got: 0,
                });
            }
            Ok(mean(&pts))
        }
        LandmarkDef::Sphere(src) => {
            let pts = positions(name, node_ids(name, src, model)?, model, index)?;
            if pts.len() < 4 {
                return Err(AnatomyError::TooFewPoints {
                    landmark: name.to_owned(),
                    kind: "a sphere",
                    need: 4,
                    got: pts.len(),
                });
            }
            fit_sphere(&pts)
                .map(|(c, _)| c)
                .ok_or_else(|| AnatomyError::DegenerateSphere {
                    landmark: name.to_owned(),
                })
        }
    }
}

fn mean(pts: &[[f64; 3]]) -> [f64; 3] {
    let n = pts.len().max(1) as f64;
    let mut m = [0.0; 3];
    for p in pts {
        for a in 0..3 {
            m[a] += p[a] / n;
        }
    }
    m
}

/// The least-squares sphere through `pts` (algebraic fit |x|^2 = 2 c.x + d, on centred and scaled
/// points): its centre and radius, or `None` when fewer than 4 points or the points are coplanar.
pub fn fit_sphere(pts: &[[f64; 3]]) -> Option<([f64; 3], f64)> {
    if pts.len() < 4 {
        return None;
    }
    let m = mean(pts);
    let scale = (pts
        .iter()
        .map(|p| (0..3).map(|a| (p[a] - m[a]).powi(2)).sum::<f64>())
        .sum::<f64>()
        / pts.len() as f64)
        .sqrt();
    if !scale.is_finite() || scale <= 0.0 {
        return None;
    }
    let q: Vec<[f64; 3]> = pts
        .iter()
        .map(|p| [0, 1, 2].map(|a| (p[a] - m[a]) / scale))
        .collect();
    let a = DMatrix::from_fn(q.len(), 4, |r, c| if c < 3 { 2.0 * q[r][c] } else { 1.0 });
    let b = DVector::from_fn(q.len(), |r, _| q[r].iter().map(|x| x * x).sum());
    let svd = a.svd(true, true);
    let (max, min) = svd
        .singular_values
        .iter()
        .fold((0.0f64, f64::MAX), |(hi, lo), &s| (hi.max(s), lo.min(s)));
    if min.is_nan() || min <= 1e-9 * max {
        return None;
    }
    let x = svd.solve(&b, 0.0).ok()?;
    let c = [x[0], x[1], x[2]];
    let r2 = x[3] + c.iter().map(|v| v * v).sum::<f64>();
    if r2.is_nan() || r2 <= 0.0 {
        return None;
    }
    Some(([0, 1, 2].map(|k| m[k] + scale * c[k]), scale * r2.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sphere_fit_recovers_centre_and_radius() {
        let c = [12.0, -80.5, 910.0];
        let r = 24.0;
        let mut pts = Vec::new();
        for i in 0..6 {
            for j in 0..4 {
                let (t, f) = (0.3 + 0.4 * i as f64, 0.5 * j as f64);
                pts.push([
                    c[0] + r * t.sin() * f.cos(),
                    c[1] + r * t.sin() * f.sin(),
                    c[2] + r * t.cos(),
                ]);
            }
        }
        let (got, rr) = fit_sphere(&pts).expect("fits");
        for a in 0..3 {
            assert!((got[a] - c[a]).abs() < 1e-9, "{got:?}");
        }
        assert!((rr - r).abs() < 1e-9);
    }

    #[test]
    fn coplanar_points_are_degenerate() {
        let pts: Vec<[f64; 3]> = (0..8)
            .map(|i| {
                let t = i as f64;
                [t.cos() * 10.0, t.sin() * 10.0, 5.0]
            })
            .collect();
        assert!(fit_sphere(&pts).is_none());
        assert!(fit_sphere(&pts[..3]).is_none());
    }
}
