//! The rotation-aware blend: a region node turns with the joint instead of following a linear mix of
//! the segments' transformed positions (which shrinks the tissue on the inside of a bent joint, as
//! linear blend skinning does).
//!
//! For a region with centre `c` and proximal segment `P`, every segment `s` moves relative to `P` by
//! `R_s = P⁻¹ T_s`, written as a rotation vector `ω_s` (the log of its rotation) and the motion
//! `t_s = R_s(c) - c` of the centre. A node with kriged segment weights `w_s` (the fourth component of
//! its `h_s`, clamped to [0, 1] and renormalised) and reference position `x` goes to
//! `P (c + Σ w_s t_s + exp(Σ w_s ω_s) (x - c))`. At a control point of segment `s` the weight is 1 for
//! `s`, so the node moves exactly with `T_s`; when every segment moves alike, every node moves rigidly.
//! The weights and `x` come from the same blend table, so this mode needs no other preparation.

use nalgebra::{Matrix3, Rotation3, Vector3};

use super::table::{Affine, BlendTable, PoseError};

/// What the rotation-aware blend needs of a region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegionFrame {
    pub centre: [f64; 3],
    /// The segment the region's motion is measured against (the joint's proximal segment).
    pub proximal: u32,
}

fn mat(t: &Affine) -> (Matrix3<f64>, Vector3<f64>) {
    (
        Matrix3::new(
            t[0][0], t[0][1], t[0][2], t[1][0], t[1][1], t[1][2], t[2][0], t[2][1], t[2][2],
        ),
        Vector3::new(t[0][3], t[1][3], t[2][3]),
    )
}

/// Node positions with the rotation-aware blend in the regions (`region_of` per node, `frames` per
/// region) and the plain blend elsewhere.
pub fn pose_rotation_aware(
    table: &BlendTable,
    region_of: &[Option<u32>],
    frames: &[RegionFrame],
    transforms: &[Affine],
) -> Result<Vec<[f64; 3]>, PoseError> {
    let mut out = table.pose(transforms)?;
    let segments = transforms.len();
    // Per region and segment: the rotation vector and centre motion relative to the proximal segment.
    let mut rel: Vec<Vec<(Vector3<f64>, Vector3<f64>)>> = Vec::with_capacity(frames.len());
    let mut proximal: Vec<Option<(Matrix3<f64>, Vector3<f64>)>> = Vec::with_capacity(frames.len());
    for f in frames {
        let Some(p) = transforms.get(f.proximal as usize) else {
            rel.push(Vec::new());
            proximal.push(None);
            continue;
        };
        let (pr, pt) = mat(p);
        let (pr_inv, pt_inv) = (pr.transpose(), -(pr.transpose() * pt));
        let c = Vector3::from(f.centre);
        rel.push(
            (0..segments)
                .map(|s| {
                    let (r, t) = mat(&transforms[s]);
                    let (rr, rt) = (pr_inv * r, pr_inv * t + pt_inv);
                    let omega = Rotation3::from_matrix_unchecked(rr).scaled_axis();
                    (omega, rr * c + rt - c)
                })
                .collect(),
        );
        proximal.push(Some((pr, pt)));
    }
    for (i, o) in out.iter_mut().enumerate() {
        let Some(r) = region_of.get(i).copied().flatten() else {
            continue;
        };
        let (Some(f), Some(Some((pr, pt))), Some(rel)) = (
            frames.get(r as usize),
            proximal.get(r as usize),
            rel.get(r as usize),
        ) else {
            continue;
        };
        let terms = table.terms_of(i);
        let total: f64 = terms.iter().map(|t| t.h[3].clamp(0.0, 1.0)).sum();
        if total <= 0.0 {
            continue;
        }
        let (mut omega, mut shift, mut x) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        for t in terms {
            x += Vector3::new(t.h[0], t.h[1], t.h[2]);
            let w = t.h[3].clamp(0.0, 1.0) / total;
            if let Some((om, sh)) = rel.get(t.segment as usize) {
                omega += w * om;
                shift += w * sh;
            }
        }
        let c = Vector3::from(f.centre);
        let y = c + shift + Rotation3::new(omega) * (x - c);
        let z = pr * y + pt;
        *o = [z.x, z.y, z.z];
    }
    Ok(out)
}
