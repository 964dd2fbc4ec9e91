//! Blend-table prepare and pose update on generated limbs (run: `cargo bench --bench positioner`),
//! the whole model and one limb moved (what a slider move poses again).
//! Each limb is a column of soft tissue around two bones with a knee region; the model holds
//! `limbs` of them side by side, so node counts scale while each region stays knee-sized.

use std::time::Instant;

use repose::smoothing::{prepare, Affine, PrepareOptions, Region, SegmentRows, IDENTITY};

fn limbs(count: usize) -> (Vec<[f64; 3]>, Vec<Option<u32>>, Vec<Region>) {
    let mut positions = Vec::new();
    let mut bone = Vec::new();
    let mut regions = Vec::new();
    for l in 0..count {
        let x0 = l as f64 * 200.0;
        for k in -100..=100 {
            let z = k as f64 * 4.0;
            for i in -12..=12 {
                for j in -12..=12 {
                    let (x, y) = (i as f64 * 4.0, j as f64 * 4.0);
                    if x * x + y * y > 48.0 * 48.0 {
                        continue;
                    }
                    positions.push([x0 + x, y, z]);
                    let is_bone = x * x + y * y <= 12.0 * 12.0 && z.abs() >= 16.0;
                    bone.push(is_bone.then_some((2 * l + usize::from(z < 0.0)) as u32));
                }
            }
        }
        regions.push(Region {
            name: format!("knee{l}"),
            centre: [x0, 0.0, 0.0],
            radius: 90.0,
        });
    }
    (positions, bone, regions)
}

fn main() {
    for count in [2usize, 13] {
        let (positions, bone, regions) = limbs(count);
        let segments = 2 * count;
        let t = Instant::now();
        let p = prepare(
            &positions,
            &bone,
            segments,
            &regions,
            &PrepareOptions::default(),
        )
        .expect("prepares");
        let t_prep = t.elapsed().as_secs_f64();
        let smoothed: usize = p.regions.iter().map(|r| r.nodes.len()).sum();
        let (s, c) = 40f64.to_radians().sin_cos();
        let flex: Affine = [[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0]];
        let transforms: Vec<Affine> = (0..segments)
            .map(|i| if i % 2 == 1 { flex } else { IDENTITY })
            .collect();
        let mut out = Vec::new();
        let mut best = f64::INFINITY;
        for _ in 0..50 {
            let t = Instant::now();
            p.table.pose_into(&transforms, &mut out).expect("poses");
            best = best.min(t.elapsed().as_secs_f64());
        }
        // A slider move: one limb's lower segment turns by a degree more or less each time, and
        // only its nodes are posed again.
        let flex_by = |deg: f64| -> Affine {
            let (s, c) = deg.to_radians().sin_cos();
            [[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0]]
        };
        let rows = SegmentRows::new(&p.table);
        let mut previous = transforms.clone();
        let mut best_move = f64::INFINITY;
        for k in 0..50 {
            let mut next = previous.clone();
            next[1] = flex_by(if k % 2 == 0 { 41.0 } else { 40.0 });
            let t = Instant::now();
            p.table
                .pose_changed_into(&next, &previous, &rows, &mut out, 256)
                .expect("poses");
            best_move = best_move.min(t.elapsed().as_secs_f64());
            previous = next;
        }
        println!(
            "{} nodes ({} smoothed in {} regions, {} table terms): prepare {:.2} s, pose {:.2} ms, one limb moved {:.2} ms (best of 50)",
            positions.len(),
            smoothed,
            regions.len(),
            p.table.terms.len(),
            t_prep,
            best * 1e3,
            best_move * 1e3
        );
    }
}
