//! The catalog: every joint both sides, and the motions a posture may set.

use super::spec::{builtin_joints, expand_sides, JointSpec, MotionSpec, SpecError};

/// The joints in use (sides expanded) and their motions.
#[derive(Clone, Debug, PartialEq)]
pub struct Catalog {
    pub joints: Vec<JointSpec>,
}

impl Catalog {
    /// The joints of `joints/`, embedded in the library.
    pub fn builtin() -> Result<Catalog, SpecError> {
        Ok(Catalog {
            joints: builtin_joints()?,
        })
    }

    /// The built-in joints with user files replacing those of the same `joint` name (file name,
    /// bytes); a file for a new joint is added.
    pub fn with_overrides(files: &[(&str, &[u8])]) -> Result<Catalog, SpecError> {
        let mut cat = Catalog::builtin()?;
        for (file, bytes) in files {
            let spec = JointSpec::from_slice(file, bytes)?;
            let mut new = Vec::new();
            expand_sides(spec, &mut new);
            for j in new {
                match cat.joints.iter_mut().find(|x| x.joint == j.joint) {
                    Some(slot) => *slot = j,
                    None => cat.joints.push(j),
                }
            }
        }
        Ok(cat)
    }

    /// Every motion, in file order, right side before left.
    pub fn motions(&self) -> impl Iterator<Item = (&JointSpec, &MotionSpec)> {
        self.joints
            .iter()
            .flat_map(|j| j.motions.iter().map(move |m| (j, m)))
    }

    pub fn motion(&self, id: &str) -> Option<&MotionSpec> {
        self.motions().map(|(_, m)| m).find(|m| m.id == id)
    }
}
