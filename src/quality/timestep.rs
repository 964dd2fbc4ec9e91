//! LS-DYNA's explicit time-step estimate per element, and the material each part uses for it.
//!
//! Units: the model's, normally mm-ms-kg-kN (density kg/mm^3, modulus GPa), which gives ms.
//! - shells: dt = L_s / c, c = sqrt(E / (rho (1 - nu^2))), L_s from ISDO = 0:
//!   quad A / max(L1..L4), triangle 2 A / max(L1, L2, L3);
//! - solids: dt = L_e / c, c = sqrt(E (1 - nu) / ((1 + nu) (1 - 2 nu) rho)) (no bulk viscosity),
//!   hex |V| / A_max, tet the smallest altitude 3 |V| / A_max, **penta |V| / A_max** over its five
//!   faces, as for the hex it is written as in the deck (a degenerate hex);
//! - beams: dt = L / sqrt(E / rho).
//!
//! Rigid materials (`*MAT_RIGID`, `*MAT_020`) do not limit LS-DYNA's time step; their elements get
//! no time step (NaN) and the report lists their parts.

use serde::Serialize;

use crate::model::{ElementKind, FeModel, Material, Part, PartKind};

/// The properties the time step needs (density kg/mm^3, Young's modulus GPa in mm-ms-kg-kN).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MaterialProps {
    pub density: f64,
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
}

impl MaterialProps {
    /// Typical values (mm-ms-kg-kN) for a part without a usable material:
    /// - bone (cortical): rho 2.0e-6 kg/mm^3, E 15 GPa, nu 0.3;
    /// - flesh (muscle, fat): rho 1.0e-6, E 0.001 GPa (1 MPa), nu 0.45;
    /// - skin: rho 1.1e-6, E 0.01 GPa, nu 0.45;
    /// - ligament: rho 1.1e-6, E 0.3 GPa, nu 0.4;
    /// - other: rho 1.0e-6, E 0.01 GPa, nu 0.3.
    pub fn typical(kind: PartKind) -> MaterialProps {
        let (density, youngs_modulus, poisson_ratio) = match kind {
            PartKind::Bone => (2.0e-6, 15.0, 0.3),
            PartKind::Flesh => (1.0e-6, 0.001, 0.45),
            PartKind::Skin => (1.1e-6, 0.01, 0.45),
            PartKind::Ligament => (1.1e-6, 0.3, 0.4),
            PartKind::Other => (1.0e-6, 0.01, 0.3),
        };
        MaterialProps {
            density,
            youngs_modulus,
            poisson_ratio,
        }
    }

    /// Wave speed for an element kind (shell, solid or bar formula).
    pub fn wave_speed(&self, kind: ElementKind) -> f64 {
        let (rho, e, nu) = (self.density, self.youngs_modulus, self.poisson_ratio);
        match kind {
            ElementKind::Quad4 | ElementKind::Tri3 => (e / (rho * (1.0 - nu * nu))).sqrt(),
            ElementKind::Hex8 | ElementKind::Penta6 | ElementKind::Tet4 => {
                (e * (1.0 - nu) / ((1.0 + nu) * (1.0 - 2.0 * nu) * rho)).sqrt()
            }
            ElementKind::Beam2 => (e / rho).sqrt(),
        }
    }

    /// The element time step from its characteristic length.
    pub fn time_step(&self, kind: ElementKind, characteristic_length: f64) -> f64 {
        characteristic_length / self.wave_speed(kind)
    }
}

/// Why a part's elements use [`MaterialProps::typical`] values.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum DefaultReason {
    /// Elements refer to a part id the model does not define.
    PartNotDefined,
    /// The part has material id 0.
    NoMaterialAssigned,
    /// The part's material id is not defined.
    MaterialNotFound { material: u64 },
    /// The material card lacks a property (`density`, `youngs_modulus`, `poisson_ratio`).
    MissingProperty {
        material: u64,
        property: &'static str,
    },
    /// A property is out of range (density and modulus must be positive, -1 < nu < 0.5).
    InvalidProperty {
        material: u64,
        property: &'static str,
        value: f64,
    },
}

/// The material a part's elements use for their time step.
#[derive(Clone, Debug, PartialEq)]
pub enum PartMaterial {
    /// The part's own material.
    Own(MaterialProps),
    /// A rigid material: no time step.
    Rigid { material: u64 },
    /// Typical values of the part's kind, and why.
    Typical {
        kind: PartKind,
        props: MaterialProps,
        reason: DefaultReason,
    },
}

impl PartMaterial {
    /// Resolve the material of part `part_id`.
    pub fn resolve(model: &FeModel, part_id: u64) -> PartMaterial {
        Self::resolve_from(model.part(part_id), |id| model.material(id))
    }

    /// Resolve the material of `part` (None: not defined), its material found by `material`.
    pub(crate) fn resolve_from<'m>(
        part: Option<&Part>,
        material: impl Fn(u64) -> Option<&'m Material>,
    ) -> PartMaterial {
        let Some(part) = part else {
            return Self::typical(PartKind::Other, DefaultReason::PartNotDefined);
        };
        let typical = |reason| Self::typical(part.kind, reason);
        if part.material == 0 {
            return typical(DefaultReason::NoMaterialAssigned);
        }
        let Some(m) = material(part.material) else {
            return typical(DefaultReason::MaterialNotFound {
                material: part.material,
            });
        };
        if m.keyword.starts_with("*MAT_RIGID") || m.keyword.starts_with("*MAT_020") {
            return PartMaterial::Rigid { material: m.id };
        }
        let get = |property: &'static str, value: Option<f64>, ok: fn(f64) -> bool| {
            let v = value.ok_or(DefaultReason::MissingProperty {
                material: m.id,
                property,
            })?;
            if ok(v) {
                Ok(v)
            } else {
                Err(DefaultReason::InvalidProperty {
                    material: m.id,
                    property,
                    value: v,
                })
            }
        };
        let props = || -> Result<MaterialProps, DefaultReason> {
            Ok(MaterialProps {
                density: get("density", m.density, |v| v > 0.0 && v.is_finite())?,
                youngs_modulus: get("youngs_modulus", m.youngs_modulus, |v| {
                    v > 0.0 && v.is_finite()
                })?,
                poisson_ratio: get("poisson_ratio", m.poisson_ratio, |v| v > -1.0 && v < 0.5)?,
            })
        };
        match props() {
            Ok(p) => PartMaterial::Own(p),
            Err(reason) => typical(reason),
        }
    }

    fn typical(kind: PartKind, reason: DefaultReason) -> PartMaterial {
        PartMaterial::Typical {
            kind,
            props: MaterialProps::typical(kind),
            reason,
        }
    }

    /// The properties used, or `None` for a rigid material.
    pub fn props(&self) -> Option<&MaterialProps> {
        match self {
            PartMaterial::Own(p) | PartMaterial::Typical { props: p, .. } => Some(p),
            PartMaterial::Rigid { .. } => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wave_speeds_follow_the_formulas() {
        let m = MaterialProps {
            density: 1.0e-6,
            youngs_modulus: 1.0,
            poisson_ratio: 0.0,
        };
        // With nu = 0 all three formulas give sqrt(E / rho) = 1000 mm/ms.
        for kind in ElementKind::ALL {
            assert!((m.wave_speed(kind) - 1000.0).abs() < 1e-9, "{kind:?}");
        }
        let m = MaterialProps {
            density: 1.0e-6,
            youngs_modulus: 1.0,
            poisson_ratio: 0.25,
        };
        let shell = (1.0_f64 / (1.0e-6 * (1.0 - 0.0625))).sqrt();
        let solid = (0.75_f64 / (1.25 * 0.5 * 1.0e-6)).sqrt();
        assert!((m.wave_speed(ElementKind::Quad4) - shell).abs() < 1e-9);
        assert!((m.wave_speed(ElementKind::Hex8) - solid).abs() < 1e-9);
        assert!((m.wave_speed(ElementKind::Beam2) - 1000.0).abs() < 1e-9);
    }

    #[test]
    fn typical_values_are_usable() {
        for kind in PartKind::ALL {
            let m = MaterialProps::typical(kind);
            for e in ElementKind::ALL {
                assert!(m.wave_speed(e).is_finite() && m.wave_speed(e) > 0.0);
            }
        }
    }
}
