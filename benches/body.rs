//! Builds the reference body and prints its quality per level (nodes, elements by kind, scaled
//! Jacobian minimum and 5th percentile, min edge, max edge ratio, min time step, skin distance,
//! build time). `cargo bench --bench body [-- coarse standard fine]` (default: coarse standard).
//! Needs the Anny data in the cache of `scripts/fetch-anny.sh`.

use std::path::PathBuf;
use std::time::Instant;

use repose::body::{self, Level};

fn main() {
    let cache = std::env::var_os("REPOSE_CACHE")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("XDG_CACHE_HOME").map(|x| PathBuf::from(x).join("repose")))
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/repose")))
        .map(|c| c.join("anny-0.6.2"));
    let Some(dir) = cache else {
        eprintln!("no cache folder");
        std::process::exit(1);
    };
    let read = |p: &str| match std::fs::read(dir.join(p)) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("{}: {e}; run scripts/fetch-anny.sh", dir.join(p).display());
            std::process::exit(1);
        }
    };
    let obj = read("anny/data/topology/notoes.obj");
    let rig = read("anny/data/mpfb2/rigs/standard/rig.default.json");
    let mut levels: Vec<Level> = std::env::args()
        .skip(1)
        .filter_map(|a| Level::from_name(&a))
        .collect();
    if levels.is_empty() {
        levels = vec![Level::Coarse, Level::Standard];
    }
    println!(
        "| level | grid mm | nodes | hex8 | quad4 | penta6 | tet4 | inverted (hex / skin) | min SJ | p5 SJ | median SJ | min skin SJ | min edge mm | max edge ratio | min dt ms | skin->mesh mm | mesh->skin mm | build s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut failed = false;
    for level in levels {
        let t = Instant::now();
        let b = match body::build(&obj, &rig, level) {
            Ok(b) => b,
            Err(e) => {
                eprintln!("{}: {e}", level.name());
                std::process::exit(1);
            }
        };
        let s = t.elapsed().as_secs_f64();
        let r = &b.report;
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {} / {} | {:.3} | {:.3} | {:.3} | {:.3} | {:.2} | {:.1} | {:.2e} | {:.1} | {:.1} | {:.1} |",
            level.name(), r.grid_mm, r.nodes, r.hex8, r.quad4, r.penta6, r.tet4, r.inverted,
            r.skin_inverted, r.min_scaled_jacobian, r.p05_scaled_jacobian,
            r.median_scaled_jacobian, r.min_skin_scaled_jacobian, r.min_edge_mm,
            r.max_edge_ratio, r.min_time_step_ms, r.skin_to_mesh_mm, r.mesh_to_skin_mm, s
        );
        // Landmarks: inside or on a hex of a bone part (bone hexes are grid cubes), and mirrored.
        let pos: std::collections::HashMap<u64, [f64; 3]> =
            b.model.nodes.iter().map(|n| (n.id, n.pos)).collect();
        let bone_parts: std::collections::HashSet<u64> = b
            .model
            .parts
            .iter()
            .filter(|p| p.kind == repose::model::PartKind::Bone)
            .map(|p| p.id)
            .collect();
        let boxes: Vec<([f64; 3], [f64; 3])> = b
            .model
            .elements
            .iter()
            .filter(|e| bone_parts.contains(&e.part))
            .map(|e| {
                let mut lo = [f64::INFINITY; 3];
                let mut hi = [f64::NEG_INFINITY; 3];
                for id in e.node_ids() {
                    let p = pos[id];
                    for a in 0..3 {
                        lo[a] = lo[a].min(p[a]);
                        hi[a] = hi[a].max(p[a]);
                    }
                }
                (lo, hi)
            })
            .collect();
        let lm = b.binding.evaluate(&b.model);
        let inside = lm
            .values()
            .filter(|p| {
                boxes
                    .iter()
                    .any(|(lo, hi)| (0..3).all(|a| p[a] >= lo[a] - 1e-9 && p[a] <= hi[a] + 1e-9))
            })
            .count();
        let mirror = lm
            .iter()
            .filter_map(|(n, p)| {
                let q = lm.get(&format!("{}_r", n.strip_suffix("_l")?))?;
                Some(((p[0] - q[0]).powi(2) + (p[1] + q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt())
            })
            .fold(0.0f64, f64::max);
        eprintln!(
            "{}: {} landmarks, {inside} inside or on a bone, largest left-right mirror error {mirror:.2e} mm",
            level.name(),
            lm.len()
        );
        // The floors of the issue: no inverted solid or folded or inward-facing skin shell,
        // scaled Jacobian at least 0.2, no edge under a tenth of the grid, every landmark on its
        // bone, left and right within 1 mm.
        let floors = [
            (r.inverted == 0, "an inverted solid"),
            (r.skin_inverted == 0, "a folded skin quad"),
            (r.skin_misoriented == 0, "a skin quad facing into its hex"),
            (
                r.min_scaled_jacobian >= 0.2,
                "a solid below scaled Jacobian 0.2",
            ),
            (
                r.min_edge_mm >= 0.1 * r.grid_mm,
                "an edge under a tenth of the grid",
            ),
            (inside == lm.len(), "a landmark off its bone"),
            (mirror <= 1.0, "left and right landmarks over 1 mm apart"),
        ];
        for (ok, what) in floors {
            if !ok {
                eprintln!("{}: FAILS: {what}", level.name());
                failed = true;
            }
        }
        eprintln!(
            "{}: worst solid at {:.0?}, farthest skin vertex at {:.0?}; closed mouth and eyes {:.1} mm from the mesh ({})",
            level.name(),
            r.worst_at,
            r.skin_worst_at,
            r.closed_pockets_to_mesh_mm,
            b.pockets
                .closed
                .iter()
                .map(|(n, v, _)| format!("{n}: {v} vertices removed"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    if failed {
        std::process::exit(1);
    }
}
