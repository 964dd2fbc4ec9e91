//! Frame check: draws the skin (vertices) and the rig's joint centres after mapping to the project
//! frame, from the front (looking at the face: +Y, the body's left, on the image's right) and from
//! the side (+X, anterior, on the right), as SVG.
//!
//! `cargo run --release --example body_overlay -- notoes.obj rig.default.json out.svg [body.glb]`

use std::fmt::Write as _;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(obj), Some(rig), Some(out)) = (args.get(1), args.get(2), args.get(3)) else {
        return Err("usage: body_overlay OBJ RIG OUT.svg [MODEL.glb]".into());
    };
    let src = repose::body::load_source(&std::fs::read(obj)?, &std::fs::read(rig)?)?;
    let mesh_pts: Vec<[f64; 3]> = match args.get(4) {
        Some(glb) => repose::io::fegltf::read_glb(&std::fs::read(glb)?)?
            .nodes
            .iter()
            .map(|n| n.pos)
            .collect(),
        None => Vec::new(),
    };
    let s = 0.45; // px per mm
    let (w, hgt) = (1400.0, 1900.0 * s + 60.0);
    let mut svg = format!(
        "<svg xmlns='http://www.w3.org/2000/svg' width='{w}' height='{hgt}'><rect width='100%' height='100%' fill='white'/>"
    );
    // Front view centred at x=350 px, side view at x=1050 px.
    let views: [(f64, usize, f64, &str); 2] = [
        (350.0, 1, 1.0, "front: +Y (left) to the right"),
        (1050.0, 0, 1.0, "side: +X (anterior) to the right"),
    ];
    for (cx, axis, sign, title) in views {
        let _ = write!(
            svg,
            "<text x='{}' y='20' font-size='16'>{title}</text>",
            cx - 150.0
        );
        for p in &src.skin.vertices {
            let _ = write!(
                svg,
                "<circle cx='{:.1}' cy='{:.1}' r='0.5' fill='#999'/>",
                cx + sign * p[axis] * s,
                hgt - 20.0 - p[2] * s
            );
        }
        for p in &mesh_pts {
            let _ = write!(
                svg,
                "<circle cx='{:.1}' cy='{:.1}' r='0.6' fill='#2a2'/>",
                cx + sign * p[axis] * s,
                hgt - 20.0 - p[2] * s
            );
        }
        for (name, p) in &src.heads {
            let colour = if name.ends_with(".L") {
                "red"
            } else if name.ends_with(".R") {
                "blue"
            } else {
                "black"
            };
            let _ = write!(
                svg,
                "<circle cx='{:.1}' cy='{:.1}' r='2.5' fill='{colour}'/>",
                cx + sign * p[axis] * s,
                hgt - 20.0 - p[2] * s
            );
            let keep = [
                "upperarm01.L",
                "lowerarm01.L",
                "wrist.L",
                "upperleg01.L",
                "lowerleg01.L",
                "foot.L",
                "head",
                "neck01",
                "toe2-1.L",
                "upperleg01.R",
            ];
            if keep.contains(&name.as_str()) {
                let _ = write!(
                    svg,
                    "<text x='{:.1}' y='{:.1}' font-size='11' fill='{colour}'>{name}</text>",
                    cx + sign * p[axis] * s + 4.0,
                    hgt - 20.0 - p[2] * s
                );
            }
        }
    }
    svg.push_str("</svg>");
    std::fs::write(out, svg)?;
    Ok(())
}
