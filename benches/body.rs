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
        "| level | grid mm | nodes | hex8 | quad4 | penta6 | tet4 | inverted | min SJ | p5 SJ | median SJ | min edge mm | max edge ratio | min dt ms | skin->mesh mm | mesh->skin mm | build s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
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
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.3} | {:.2} | {:.1} | {:.2e} | {:.1} | {:.1} | {:.1} |",
            level.name(), r.grid_mm, r.nodes, r.hex8, r.quad4, r.penta6, r.tet4, r.inverted,
            r.min_scaled_jacobian, r.p05_scaled_jacobian, r.median_scaled_jacobian, r.min_edge_mm,
            r.max_edge_ratio, r.min_time_step_ms, r.skin_to_mesh_mm, r.mesh_to_skin_mm, s
        );
        eprintln!(
            "{}: worst solid at {:.0?}, farthest skin vertex at {:.0?}",
            level.name(),
            r.worst_at,
            r.skin_worst_at
        );
    }
}
