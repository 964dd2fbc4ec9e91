//! The embedded default model: the standard reference body, built once from the cached Anny data
//! and kept in the cache beside it (never committed).

use std::path::PathBuf;

use anyhow::{Context, Result};
use repose::body::{self, Level};

/// The builder's revision: bump it whenever `src/body/` changes what it builds, so that a body cached
/// by an older builder is not used.
const BUILDER_REVISION: u32 = 9;

/// Where the built standard reference body is cached.
pub fn cached_path() -> Result<PathBuf> {
    let anny = super::body::default_cache()
        .context("no cache folder: set HOME, XDG_CACHE_HOME or REPOSE_CACHE")?;
    let root = anny.parent().map(PathBuf::from).unwrap_or(anny);
    Ok(root.join(format!(
        "reference-body-standard-{}-r{BUILDER_REVISION}.glb",
        env!("CARGO_PKG_VERSION")
    )))
}

/// The standard reference body's file, built and cached on first use.
pub fn path() -> Result<PathBuf> {
    let path = cached_path()?;
    if path.is_file() {
        return Ok(path);
    }
    eprintln!(
        "building the standard reference body once (cached as {})",
        path.display()
    );
    let (obj, rig) = super::body::read_source(None)
        .context("the default model (the standard reference body) is built from the Anny data")?;
    let b = body::build(&obj, &rig, Level::Standard)?;
    let attachments = [("binding".to_string(), b.binding.to_json())]
        .into_iter()
        .collect();
    let bytes = repose::io::fegltf::write_glb_with(&b.model, &attachments)?;
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    }
    // Write beside and rename, so an interrupted build leaves no half file behind.
    let tmp = path.with_extension("glb.tmp");
    std::fs::write(&tmp, bytes).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, &path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(path)
}
