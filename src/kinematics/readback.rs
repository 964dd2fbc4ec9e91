//! Read-back: the anatomical angles of a positioned model, from its landmarks.
//!
//! The posture is the one whose forward kinematics best moves the reference landmarks (each riding
//! on its segment) onto the measured ones: a damped least-squares (Levenberg-Marquardt) fit over
//! every free motion, starting from zero. For a model posed by this skeleton the fit is exact; for
//! a model posed elsewhere it is the best rigid-segment explanation, and `rms_mm` says how good.

use std::collections::BTreeMap;

use nalgebra::{DMatrix, DVector, Point3};

use super::posture::Posture;
use super::skeleton::{Drive, Skeleton};

/// How many articulations lie between each segment and the root (0 for the root and the segments
/// rigid with it).
fn segment_depths(skeleton: &Skeleton) -> Vec<usize> {
    let mut seg_depth = vec![0usize; skeleton.segments.len()];
    for (i, s) in skeleton.segments.iter().enumerate() {
        let parent = s
            .parent
            .and_then(|p| seg_depth.get(p).copied())
            .unwrap_or(0);
        seg_depth[i] = parent + usize::from(s.articulation.is_some());
    }
    seg_depth
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ReadBackError {
    #[error("landmark '{landmark}' rides on segment '{segment}', which is not in the skeleton")]
    UnknownSegment { landmark: String, segment: String },
    #[error("no landmark is both in the reference and in the measured model")]
    NoLandmarks,
}

/// The result of a read-back.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadBack {
    /// Every free motion's angle (degrees, in (-180, 180]).
    pub posture: Posture,
    /// Root-mean-square and largest landmark distance left after the fit (mm).
    pub rms_mm: f64,
    pub max_mm: f64,
    pub landmarks_used: usize,
    /// Motions that no landmark observes (reported as 0).
    pub unobserved: Vec<String>,
}

/// Read the posture of `measured` landmark positions relative to `reference` ones; `on_segment`
/// names the segment each landmark moves with.
pub fn read_back(
    skeleton: &Skeleton,
    reference: &BTreeMap<String, [f64; 3]>,
    on_segment: &BTreeMap<String, String>,
    measured: &BTreeMap<String, [f64; 3]>,
) -> Result<ReadBack, ReadBackError> {
    let mut used: Vec<(usize, Point3<f64>, Point3<f64>)> = Vec::new();
    for (name, seg) in on_segment {
        let (Some(r), Some(m)) = (reference.get(name), measured.get(name)) else {
            continue;
        };
        let s = skeleton
            .segment_index(seg)
            .ok_or_else(|| ReadBackError::UnknownSegment {
                landmark: name.clone(),
                segment: seg.clone(),
            })?;
        used.push((s, Point3::from(*r), Point3::from(*m)));
    }
    if used.is_empty() {
        return Err(ReadBackError::NoLandmarks);
    }
    let free: Vec<usize> = (0..skeleton.motions.len())
        .filter(|&i| skeleton.motions[i].drive == Drive::Free)
        .collect();
    let n = free.len();
    let full = |x: &DVector<f64>| {
        let mut theta = vec![0.0; skeleton.motions.len()];
        for (k, &i) in free.iter().enumerate() {
            theta[i] = x[k];
        }
        theta
    };
    let seg_depth = segment_depths(skeleton);
    // Residuals of the landmarks on segments at most `limit` joints from the root (others 0).
    let residual_to = |x: &DVector<f64>, limit: usize| {
        let pose = skeleton.forward_rad(&full(x));
        let mut r = DVector::zeros(3 * used.len());
        for (k, (s, p, m)) in used.iter().enumerate() {
            if seg_depth[*s] > limit {
                continue;
            }
            let q = pose.world_from_segment[*s] * p;
            for a in 0..3 {
                r[3 * k + a] = q[a] - m[a];
            }
        }
        r
    };
    let jacobian = |x: &DVector<f64>, columns: &[usize], limit: usize| {
        let h = 1e-6;
        let mut j = DMatrix::zeros(3 * used.len(), columns.len());
        for (k, &c) in columns.iter().enumerate() {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[c] += h;
            xm[c] -= h;
            let d = (residual_to(&xp, limit) - residual_to(&xm, limit)) / (2.0 * h);
            j.set_column(k, &d);
        }
        j
    };

    // Proximal joints first: stage d fits the motions whose nearest articulation is at most d joints
    // from the root, to the landmarks of the segments that far out, so that a distal joint cannot
    // take up what a proximal one should; the last stage fits everything to every landmark.
    let depth: Vec<usize> = skeleton
        .articulations
        .iter()
        .map(|a| seg_depth.get(a.distal).copied().unwrap_or(0))
        .collect();
    let motion_depth: Vec<usize> = free
        .iter()
        .map(|&i| {
            skeleton.motions[i]
                .levels
                .iter()
                .map(|&a| depth[a])
                .min()
                .unwrap_or(usize::MAX)
        })
        .collect();
    let max_depth = motion_depth
        .iter()
        .copied()
        .filter(|&d| d != usize::MAX)
        .max()
        .unwrap_or(0);
    let all_depths = seg_depth.iter().copied().max().unwrap_or(0);
    let mut x = DVector::zeros(n);
    for stage in 1..=max_depth {
        let limit = if stage == max_depth {
            all_depths
        } else {
            stage
        };
        let mut r = residual_to(&x, limit);
        let mut cost = r.norm_squared();
        let active: Vec<usize> = (0..n).filter(|&k| motion_depth[k] <= stage).collect();
        let mut lambda = 1e-3;
        for _ in 0..200 {
            if cost < 1e-20 {
                break;
            }
            let j = jacobian(&x, &active, limit);
            let a = j.transpose() * &j;
            let g = j.transpose() * &r;
            let mut step_taken = None;
            for _ in 0..30 {
                let mut m = a.clone();
                for d in 0..active.len() {
                    m[(d, d)] += lambda * a[(d, d)] + 1e-12;
                }
                let Some(chol) = m.cholesky() else {
                    lambda *= 10.0;
                    continue;
                };
                let mut delta = chol.solve(&(-&g));
                // A trust region of half a radian per motion and step.
                let big = delta.amax();
                if big > 0.5 {
                    delta *= 0.5 / big;
                }
                let mut x_new = x.clone();
                for (k, &c) in active.iter().enumerate() {
                    x_new[c] += delta[k];
                }
                let r_new = residual_to(&x_new, limit);
                let c_new = r_new.norm_squared();
                if c_new < cost {
                    x = x_new;
                    r = r_new;
                    cost = c_new;
                    lambda = (lambda * 0.3).max(1e-12);
                    step_taken = Some(delta.amax());
                    break;
                }
                lambda *= 10.0;
            }
            match step_taken {
                Some(s) if s > 1e-13 => {}
                _ => break,
            }
        }
    }

    let all: Vec<usize> = (0..n).collect();
    let j = jacobian(&x, &all, all_depths);
    let r = residual_to(&x, all_depths);
    let cost = r.norm_squared();
    let mut posture = Posture::new();
    let mut unobserved = Vec::new();
    for (k, &i) in free.iter().enumerate() {
        let id = &skeleton.motions[i].spec.id;
        if j.column(k).amax() < 1e-9 {
            unobserved.push(id.clone());
        }
        let mut deg = x[k].to_degrees() % 360.0;
        if deg > 180.0 {
            deg -= 360.0;
        } else if deg <= -180.0 {
            deg += 360.0;
        }
        if deg.abs() < 1e-9 {
            deg = 0.0;
        }
        posture.angles_deg.insert(id.clone(), deg);
    }
    let dists: Vec<f64> = (0..used.len())
        .map(|k| (0..3).map(|a| r[3 * k + a].powi(2)).sum::<f64>().sqrt())
        .collect();
    Ok(ReadBack {
        posture,
        rms_mm: (cost / used.len() as f64).sqrt(),
        max_mm: dists.iter().copied().fold(0.0, f64::max),
        landmarks_used: used.len(),
        unobserved,
    })
}
