//! What several test files share: the Anny data the reference body is built from, and the unit
//! hexahedron.
//!
//! It lives in the cache of `scripts/fetch-anny.sh` (`$REPOSE_CACHE`, else `$XDG_CACHE_HOME/repose`,
//! else `~/.cache/repose`). When it is missing the script runs (it downloads from PyPI) and the test
//! fails if that does not work: a test never passes without the data.

#![allow(dead_code)]

use std::path::PathBuf;
use std::process::Command;

/// The unit cube as a hexahedron in LS-DYNA node order (the bottom face anticlockwise seen from
/// above, then the top face above it).
pub const UNIT_HEX: [[f64; 3]; 8] = [
    [0.0, 0.0, 0.0],
    [1.0, 0.0, 0.0],
    [1.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
    [1.0, 0.0, 1.0],
    [1.0, 1.0, 1.0],
    [0.0, 1.0, 1.0],
];

pub const OBJ: &str = "anny/data/topology/notoes.obj";
pub const RIG: &str = "anny/data/mpfb2/rigs/standard/rig.default.json";

/// The cache folder holding `anny/data/...`, fetched first when the data is missing.
pub fn anny_dir() -> PathBuf {
    let base = std::env::var_os("REPOSE_CACHE")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("XDG_CACHE_HOME").map(|x| PathBuf::from(x).join("repose")))
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/repose")))
        .expect("no cache folder: set HOME, XDG_CACHE_HOME or REPOSE_CACHE");
    let dir = base.join("anny-0.6.2");
    if !dir.join(OBJ).is_file() || !dir.join(RIG).is_file() {
        let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scripts/fetch-anny.sh");
        let ok = Command::new("bash")
            .arg(script)
            .status()
            .expect("cannot run scripts/fetch-anny.sh")
            .success();
        assert!(ok, "scripts/fetch-anny.sh failed: the Anny data is needed");
    }
    dir
}

/// The skin OBJ and the rig JSON.
pub fn anny_source() -> (Vec<u8>, Vec<u8>) {
    let dir = anny_dir();
    (
        std::fs::read(dir.join(OBJ)).expect("skin OBJ"),
        std::fs::read(dir.join(RIG)).expect("rig JSON"),
    )
}
