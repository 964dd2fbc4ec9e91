//! Classifying 8-node solid cards with repeated node ids: LS-DYNA writes wedges and tetrahedra as
//! degenerate hexahedra.

use crate::model::ElementKind;

/// Corner coordinates of the unit hex in LS-DYNA order (n1..n8).
const CORNERS: [[i8; 3]; 8] = [
    [0, 0, 0],
    [1, 0, 0],
    [1, 1, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [1, 1, 1],
    [0, 1, 1],
];

/// The 24 proper rotations of the cube as permutations of its corners: `perm[i]` is the corner that
/// corner `i` moves to.
fn rotations() -> Vec<[usize; 8]> {
    let mut out = Vec::with_capacity(24);
    let axes = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    for axis in axes {
        for signs in 0..8u8 {
            let s = [signs & 1 != 0, signs & 2 != 0, signs & 4 != 0];
            // det = parity(axis) * product of signs; keep det = +1.
            let parity = if matches!(axis, [0, 1, 2] | [1, 2, 0] | [2, 0, 1]) {
                1
            } else {
                -1
            };
            let sign_det = s.iter().fold(1, |d, &neg| if neg { -d } else { d });
            if parity * sign_det != 1 {
                continue;
            }
            let mut perm = [0usize; 8];
            for (i, c) in CORNERS.iter().enumerate() {
                let mut r = [0i8; 3];
                for a in 0..3 {
                    let v = c[axis[a]];
                    r[a] = if s[a] { 1 - v } else { v };
                }
                perm[i] = CORNERS.iter().position(|q| *q == r).unwrap_or(i);
            }
            out.push(perm);
        }
    }
    out
}

/// The element an 8-node solid card really is: its kind and node ids in the kind's LS-DYNA order
/// (see [`ElementKind`]). Cards whose repetitions match neither a wedge nor a tetrahedron stay hex8
/// (the validator reports the repeated nodes).
pub fn classify_solid(n: [u64; 8]) -> (ElementKind, [u64; 8]) {
    let mut distinct: Vec<u64> = Vec::with_capacity(8);
    for &id in &n {
        if !distinct.contains(&id) {
            distinct.push(id);
        }
    }
    match distinct.len() {
        4 => {
            let mut out = [0u64; 8];
            out[..4].copy_from_slice(&distinct);
            (ElementKind::Tet4, out)
        }
        6 => {
            for perm in rotations() {
                // h[perm[i]] = n[i]: relabel the card by the rotation.
                let mut h = [0u64; 8];
                for i in 0..8 {
                    h[perm[i]] = n[i];
                }
                let top_collapsed = h[4] == h[5] && h[6] == h[7] && h[4] != h[6];
                let rest_distinct = {
                    let six = [h[0], h[1], h[2], h[3], h[4], h[6]];
                    (0..6).all(|i| (i + 1..6).all(|j| six[i] != six[j]))
                };
                if top_collapsed && rest_distinct {
                    return (
                        ElementKind::Penta6,
                        [h[0], h[1], h[2], h[3], h[4], h[6], 0, 0],
                    );
                }
            }
            (ElementKind::Hex8, n)
        }
        _ => (ElementKind::Hex8, n),
    }
}

/// The 8-node card LS-DYNA expects for a solid.
pub fn solid_card(kind: ElementKind, n: &[u64; 8]) -> [u64; 8] {
    match kind {
        ElementKind::Penta6 => [n[0], n[1], n[2], n[3], n[4], n[4], n[5], n[5]],
        ElementKind::Tet4 => [n[0], n[1], n[2], n[3], n[3], n[3], n[3], n[3]],
        _ => *n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn there_are_24_distinct_rotations() {
        let mut r = rotations();
        assert_eq!(r.len(), 24);
        r.sort();
        r.dedup();
        assert_eq!(r.len(), 24);
    }

    #[test]
    fn lsdyna_wedge_and_tet() {
        assert_eq!(
            classify_solid([1051, 71, 1109, 1108, 70, 70, 1110, 1110]),
            (ElementKind::Penta6, [1051, 71, 1109, 1108, 70, 1110, 0, 0])
        );
        assert_eq!(
            classify_solid([1, 2, 3, 4, 4, 4, 4, 4]),
            (ElementKind::Tet4, [1, 2, 3, 4, 0, 0, 0, 0])
        );
        assert_eq!(
            classify_solid([1, 2, 3, 3, 4, 4, 4, 4]),
            (ElementKind::Tet4, [1, 2, 3, 4, 0, 0, 0, 0])
        );
        assert_eq!(
            classify_solid([1, 2, 3, 4, 5, 6, 7, 8]).0,
            ElementKind::Hex8
        );
        // pyramid: stays a hex (repeated nodes are reported by validation)
        assert_eq!(
            classify_solid([1, 2, 3, 4, 5, 5, 5, 5]).0,
            ElementKind::Hex8
        );
    }

    #[test]
    fn other_wedge_patterns_keep_their_orientation() {
        // Triangle prism written with the collapsed face on n3-n4 / n7-n8: bottom 1 2 3(=4), top 5 6 7(=8).
        let (kind, n) = classify_solid([1, 2, 3, 3, 5, 6, 7, 7]);
        assert_eq!(kind, ElementKind::Penta6);
        let card = solid_card(kind, &n);
        // The re-written card is the same solid: the same 6 nodes, with two collapsed edges.
        let mut a: Vec<u64> = card.to_vec();
        a.sort();
        a.dedup();
        assert_eq!(a, vec![1, 2, 3, 5, 6, 7]);
    }
}
