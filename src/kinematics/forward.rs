//! Forward kinematics: a posture gives one rigid transform per segment, composed down the tree.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion};

use super::posture::{Posture, PostureError};
use super::skeleton::{Axis, Drive, Skeleton};
use crate::anatomy::SegmentNodes;

/// The transforms of one posture: `world_from_segment[i]` for `Skeleton::segments[i]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Pose {
    pub world_from_segment: Vec<Isometry3<f64>>,
    /// The angle of every articulation axis actually applied (radians), couplings and
    /// distributions resolved: `axis_angles_rad[a][k]` for `articulations[a].axes[k]`.
    pub axis_angles_rad: Vec<Vec<f64>>,
}

/// The rotation by `angle_rad` about `axis` (a line in space).
pub fn rotation_about(axis: &Axis, angle_rad: f64) -> Isometry3<f64> {
    let r = UnitQuaternion::from_axis_angle(&axis.direction, angle_rad);
    let t = axis.point.coords - r * axis.point.coords;
    Isometry3::from_parts(Translation3::from(t), r)
}

/// Share of `angle` that a distributed motion gives to its first level (up to `cap` either way) and
/// to each of its `n` other levels.
pub fn distribute(angle: f64, cap: f64, n: usize) -> (f64, f64) {
    if angle.abs() <= cap || n == 0 {
        (angle, 0.0)
    } else {
        let first = cap.copysign(angle);
        (first, (angle - first) / n as f64)
    }
}

impl Skeleton {
    /// The angle of every motion (radians, by motion index) for a posture; coupled motions follow
    /// their driver. Unknown or coupled ids in the posture are refused, and so is a posture counted
    /// from the anatomical position (`Skeleton::solve_anatomical` turns it into one this poses).
    pub fn motion_angles_rad(&self, posture: &Posture) -> Result<Vec<f64>, PostureError> {
        if posture.anatomical {
            return Err(PostureError::Anatomical);
        }
        let mut theta = vec![0.0; self.motions.len()];
        for (id, &deg) in &posture.angles_deg {
            let i = self
                .motion_index(id)
                .ok_or_else(|| PostureError::UnknownMotion { motion: id.clone() })?;
            if let Drive::Coupled { driver, .. } = self.motions[i].drive {
                return Err(PostureError::Coupled {
                    motion: id.clone(),
                    driver: self.motions[driver].spec.id.clone(),
                });
            }
            if !deg.is_finite() {
                return Err(PostureError::NonFinite { motion: id.clone() });
            }
            theta[i] = deg.to_radians();
        }
        Ok(theta)
    }

    /// The transforms for a posture.
    pub fn forward(&self, posture: &Posture) -> Result<Pose, PostureError> {
        Ok(self.forward_rad(&self.motion_angles_rad(posture)?))
    }

    /// The transforms for motion angles in radians (by motion index; the entries of coupled motions
    /// are ignored and recomputed, missing entries count as 0).
    pub fn forward_rad(&self, theta: &[f64]) -> Pose {
        let mut eff: Vec<f64> = (0..self.motions.len())
            .map(|i| theta.get(i).copied().unwrap_or(0.0))
            .collect();
        for (i, m) in self.motions.iter().enumerate() {
            if let Drive::Coupled { driver, ratio } = m.drive {
                eff[i] = ratio * theta.get(driver).copied().unwrap_or(0.0);
            }
        }
        let axis_angles_rad: Vec<Vec<f64>> = self
            .articulations
            .iter()
            .map(|a| {
                a.axes
                    .iter()
                    .map(|(mi, _)| {
                        let m = &self.motions[*mi];
                        match &m.spec.distribution {
                            None => eff[*mi],
                            Some(d) => {
                                let (first, rest) = distribute(
                                    eff[*mi],
                                    d.first_up_to_deg.to_radians(),
                                    d.rest.len(),
                                );
                                if a.level == d.first {
                                    first
                                } else if d.rest.contains(&a.level) {
                                    rest
                                } else {
                                    0.0
                                }
                            }
                        }
                    })
                    .collect()
            })
            .collect();
        let local: Vec<Isometry3<f64>> = self
            .articulations
            .iter()
            .zip(&axis_angles_rad)
            .map(|(a, angles)| {
                a.axes
                    .iter()
                    .zip(angles)
                    .fold(Isometry3::identity(), |t, ((_, axis), &q)| {
                        t * rotation_about(axis, q)
                    })
            })
            .collect();
        let mut world: Vec<Isometry3<f64>> = Vec::with_capacity(self.segments.len());
        for s in &self.segments {
            let parent = s
                .parent
                .and_then(|p| world.get(p).copied())
                .unwrap_or_else(Isometry3::identity);
            let joint = s
                .articulation
                .and_then(|a| local.get(a).copied())
                .unwrap_or_else(Isometry3::identity);
            world.push(parent * joint);
        }
        Pose {
            world_from_segment: world,
            axis_angles_rad,
        }
    }
}

impl Pose {
    /// The transform of a segment by name.
    pub fn world_from(&self, skeleton: &Skeleton, segment: &str) -> Option<Isometry3<f64>> {
        skeleton
            .segment_index(segment)
            .and_then(|i| self.world_from_segment.get(i).copied())
    }
}

/// Node positions after moving every segment's nodes rigidly by the pose; nodes of no segment (soft
/// tissue, and segments outside the tree) stay where they are.
pub fn apply_rigid(
    positions: &[[f64; 3]],
    nodes: &SegmentNodes,
    skeleton: &Skeleton,
    pose: &Pose,
) -> Vec<[f64; 3]> {
    let mut out = positions.to_vec();
    for (name, list) in &nodes.by_segment {
        let Some(t) = pose.world_from(skeleton, name) else {
            continue;
        };
        for &i in list {
            if let Some(p) = out.get_mut(i) {
                let q = t * Point3::new(p[0], p[1], p[2]);
                *p = [q.x, q.y, q.z];
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Unit, Vector3};

    #[test]
    fn distribution_fills_the_first_level_then_shares() {
        assert_eq!(distribute(30.0, 45.0, 5), (30.0, 0.0));
        assert_eq!(distribute(-45.0, 45.0, 5), (-45.0, 0.0));
        assert_eq!(distribute(60.0, 45.0, 5), (45.0, 3.0));
        assert_eq!(distribute(-60.0, 45.0, 5), (-45.0, -3.0));
        assert_eq!(distribute(10.0, 0.0, 2), (0.0, 5.0));
        assert_eq!(distribute(10.0, 5.0, 0), (10.0, 0.0));
    }

    #[test]
    fn rotations_about_a_line_across_plus_minus_pi() {
        let axis = Axis {
            point: Point3::new(10.0, -85.0, 900.0),
            direction: Unit::new_normalize(Vector3::new(0.1, -1.0, 0.2)),
        };
        let off = Point3::new(30.0, -70.0, 500.0);
        let r0 = (off - axis.point).norm();
        for k in -8..=8 {
            let q = k as f64 * std::f64::consts::FRAC_PI_4 + 1e-9 * k as f64;
            let t = rotation_about(&axis, q);
            assert!((t * axis.point - axis.point).norm() < 1e-9);
            let p = t * off;
            assert!(p.coords.iter().all(|c| c.is_finite()));
            assert!(((p - axis.point).norm() - r0).abs() < 1e-9);
            let back = rotation_about(&axis, -q) * p;
            assert!((back - off).norm() < 1e-9);
        }
        // +pi and -pi are the same rotation.
        let a = rotation_about(&axis, std::f64::consts::PI) * off;
        let b = rotation_about(&axis, -std::f64::consts::PI) * off;
        assert!((a - b).norm() < 1e-9);
    }
}
