//! `repose body`: build the reference body from the Anny data and write it as FE-glTF or a deck.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use repose::body::{self, Level};

const OBJ: &str = "anny/data/topology/notoes.obj";
const RIG: &str = "anny/data/mpfb2/rigs/standard/rig.default.json";

/// The cache folder that `scripts/fetch-anny.sh` fills.
pub fn default_cache() -> Option<PathBuf> {
    if let Some(c) = std::env::var_os("REPOSE_CACHE") {
        return Some(PathBuf::from(c).join("anny-0.6.2"));
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))?;
    Some(base.join("repose").join("anny-0.6.2"))
}

/// Read a member of the wheel (a zip file) through Python's zipfile (the wheel is a Python
/// package; its set-up needs Python anyway).
fn from_wheel(wheel: &Path, name: &str) -> Result<Vec<u8>> {
    let out = std::process::Command::new("python3")
        .arg("-c")
        .arg("import sys, zipfile; sys.stdout.buffer.write(zipfile.ZipFile(sys.argv[1]).read(sys.argv[2]))")
        .arg(wheel)
        .arg(name)
        .output()
        .with_context(|| {
            format!(
                "reading {} needs python3; or unpack it with ANNY_WHEEL={} scripts/fetch-anny.sh",
                wheel.display(),
                wheel.display()
            )
        })?;
    if !out.status.success() {
        bail!(
            "{}: cannot read {name}: {}",
            wheel.display(),
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok(out.stdout)
}

/// The skin OBJ and rig JSON bytes from a folder (the cache, or an unpacked wheel).
pub(super) fn read_source(anny: Option<&Path>) -> Result<(Vec<u8>, Vec<u8>)> {
    let dir = match anny {
        Some(p) if p.is_file() => {
            let obj = from_wheel(p, OBJ)?;
            let rig = from_wheel(p, RIG)?;
            return Ok((obj, rig));
        }
        Some(p) => p.to_path_buf(),
        None => {
            default_cache().context("no cache folder: set HOME, XDG_CACHE_HOME or REPOSE_CACHE")?
        }
    };
    let obj_path = dir.join(OBJ);
    let rig_path = dir.join(RIG);
    if !obj_path.is_file() || !rig_path.is_file() {
        bail!(
            "the Anny data is missing in {} (need {OBJ} and {RIG}); fetch it with scripts/fetch-anny.sh \
             (it runs `pip download --no-deps anny==0.6.2`, checks the sha256 and unpacks the two files), \
             or give --anny FOLDER",
            dir.display()
        );
    }
    Ok((
        std::fs::read(&obj_path).with_context(|| format!("cannot read {}", obj_path.display()))?,
        std::fs::read(&rig_path).with_context(|| format!("cannot read {}", rig_path.display()))?,
    ))
}

pub fn run(level: &str, anny: Option<&Path>, output: &Path, report: bool) -> Result<()> {
    let level = Level::from_name(level)
        .with_context(|| format!("unknown level '{level}' (coarse, standard or fine)"))?;
    let (obj, rig) = read_source(anny)?;
    let body = body::build(&obj, &rig, level)?;
    let binding = body.binding.to_json();
    let ext = output
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "glb" => {
            let bytes = repose::io::fegltf::write_glb_with(
                &body.model,
                &[("binding".to_string(), binding.clone())]
                    .into_iter()
                    .collect(),
            )?;
            std::fs::write(output, bytes)
                .with_context(|| format!("cannot write {}", output.display()))?;
            println!("wrote {}", output.display());
        }
        "k" | "key" | "dyn" => {
            let bytes = repose::io::keyword::write_deck(&body.model, None)?;
            std::fs::write(output, bytes)
                .with_context(|| format!("cannot write {}", output.display()))?;
            let side = output.with_extension("binding.json");
            let mut text = serde_json::to_string_pretty(&binding)?;
            text.push('\n');
            std::fs::write(&side, text)
                .with_context(|| format!("cannot write {}", side.display()))?;
            println!("wrote {}", output.display());
            println!("wrote {}", side.display());
        }
        _ => bail!(
            "{}: unknown output format (expected .glb, .k, .key or .dyn)",
            output.display()
        ),
    }
    let c = &body.cavities;
    println!(
        "joint spaces: {} parts ({} riding on a bone), {} hexes, {} nodes split off",
        c.parts.len(),
        c.rides_on.len(),
        c.parts.iter().map(|p| p.1).sum::<usize>(),
        c.split_nodes
    );
    for (name, removed, rim) in &body.pockets.closed {
        if *removed == 0 {
            println!("pocket {name}: left open");
        } else {
            println!("pocket {name}: closed, {removed} skin vertices removed, rim of {rim}");
        }
    }
    if report {
        for (title, hexes) in &c.parts {
            println!("  {title}: {hexes} hexes");
        }
        println!("{}", serde_json::to_string_pretty(&body.report)?);
    }
    Ok(())
}
