//! Reads elements as JSON on stdin (`[{"kind": "hex8", "corners": [[x, y, z], ...]}, ...]`, LS-DYNA
//! node order) and prints their quality as a JSON array (NaN as null). Used by
//! `scripts/verdict_oracle.py` to compare repose with VTK.

use std::io::Read;

use repose::model::ElementKind;
use repose::quality::element_quality;

#[derive(serde::Deserialize)]
struct Input {
    kind: ElementKind,
    corners: Vec<[f64; 3]>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut text = String::new();
    std::io::stdin().read_to_string(&mut text)?;
    let inputs: Vec<Input> = serde_json::from_str(&text)?;
    let mut out = Vec::with_capacity(inputs.len());
    for e in &inputs {
        out.push(element_quality(e.kind, &e.corners)?);
    }
    println!("{}", serde_json::to_string(&out)?);
    Ok(())
}
