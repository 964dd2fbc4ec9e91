//! Part colours by kind (sRGB), with a small deterministic lightness step per part so that neighbouring
//! parts of one kind stay distinguishable.

use crate::model::PartKind;

/// Base colour of a part kind (sRGB).
fn kind_srgb(kind: PartKind) -> [f32; 3] {
    match kind {
        // Ivory.
        PartKind::Bone => [0.92, 0.88, 0.76],
        // Muscle red.
        PartKind::Flesh => [0.72, 0.26, 0.22],
        // A skin tone.
        PartKind::Skin => [0.90, 0.71, 0.58],
        // Pale blue.
        PartKind::Ligament => [0.62, 0.78, 0.93],
        PartKind::Other => [0.62, 0.62, 0.63],
    }
}

/// Colour of part number `index` of `kind` (sRGB): the kind's colour scaled by one of five steps within
/// +-8 %.
pub fn part_color_srgb(kind: PartKind, index: usize) -> [f32; 3] {
    const STEPS: [f32; 5] = [1.0, 0.92, 1.05, 0.96, 1.08];
    let scale = STEPS[index % STEPS.len()];
    kind_srgb(kind).map(|c| (c * scale).min(1.0))
}
