//! A prepared blend table as bytes: what the browser's prepare worker hands the page, and what an
//! FE-glTF file can carry so that a model opens already prepared.
//!
//! The bytes start with the fingerprint of everything the preparation read (reference positions, the
//! segment of every bone node, the regions, the options), so a table is only ever used for the
//! inputs it was made from. Layout, little-endian throughout:
//!
//! ```text
//! "RPBT" u32 version  u64 fingerprint  u32 segments  u32 nodes  u32 terms
//! u32 offsets[nodes + 1]   (u32 segment, f64 h[4])[terms]   u32 home[nodes]
//! u32 region_of[nodes] (u32::MAX: none)   u32 regions, then per region:
//!   u32 name_len, name (UTF-8)  u32 n, u32 nodes[n]  u32 m, f64 points[m][3], u32 segments[m]
//!   u32 candidates
//! ```

use super::prepare::{PrepareOptions, Prepared, Region, RegionSetup};
use super::table::{BlendTable, Term};

const MAGIC: &[u8; 4] = b"RPBT";
const VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CacheError {
    #[error("not a prepared blend table (it does not start with RPBT)")]
    Magic,
    #[error("prepared blend table version {0}; this reader knows version {VERSION}")]
    Version(u32),
    #[error("the prepared blend table was made for another model, binding or joint set (fingerprint {found:016x}, expected {expected:016x})")]
    Fingerprint { found: u64, expected: u64 },
    #[error("the prepared blend table is cut short at byte {0}")]
    Truncated(usize),
    #[error("the prepared blend table is inconsistent: {0}")]
    Invalid(String),
}

/// FNV-1a, 64 bit: a stable hash (the same on every platform and build), which `std`'s hasher is not.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
}

/// The fingerprint of a preparation's inputs.
pub fn fingerprint(
    positions: &[[f64; 3]],
    bone_segment: &[Option<u32>],
    segments: usize,
    regions: &[Region],
    options: &PrepareOptions,
) -> u64 {
    let mut h = Fnv::new();
    h.u64(u64::from(VERSION));
    h.u64(positions.len() as u64);
    for p in positions {
        p.iter().for_each(|&c| h.f64(c));
    }
    for s in bone_segment {
        h.u64(s.map_or(u64::MAX, u64::from));
    }
    h.u64(segments as u64);
    h.u64(regions.len() as u64);
    for r in regions {
        h.u64(r.name.len() as u64);
        h.bytes(r.name.as_bytes());
        r.centre.iter().for_each(|&c| h.f64(c));
        h.f64(r.radius);
    }
    h.bytes(options.kernel.name().as_bytes());
    h.f64(options.nugget);
    h.u64(options.max_control_points as u64);
    h.u64(options.dense_limit as u64);
    h.f64(options.shell);
    h.f64(options.bone_reach);
    h.0
}

struct Out(Vec<u8>);

impl Out {
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn len(&mut self, n: usize) {
        self.u32(u32::try_from(n).unwrap_or(u32::MAX));
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
}

/// The bytes of a prepared table made from inputs with `fingerprint`.
pub fn to_bytes(prepared: &Prepared, fingerprint: u64) -> Vec<u8> {
    let t = &prepared.table;
    let mut o = Out(Vec::with_capacity(
        32 + t.offsets.len() * 12 + t.terms.len() * 36,
    ));
    o.0.extend_from_slice(MAGIC);
    o.u32(VERSION);
    o.0.extend_from_slice(&fingerprint.to_le_bytes());
    o.len(t.segments);
    o.len(t.node_count());
    o.len(t.terms.len());
    t.offsets.iter().for_each(|&v| o.u32(v));
    for term in &t.terms {
        o.u32(term.segment);
        term.h.iter().for_each(|&v| o.f64(v));
    }
    prepared.home.iter().for_each(|&v| o.u32(v));
    prepared
        .region_of
        .iter()
        .for_each(|r| o.u32(r.unwrap_or(u32::MAX)));
    o.len(prepared.regions.len());
    for r in &prepared.regions {
        o.len(r.name.len());
        o.0.extend_from_slice(r.name.as_bytes());
        o.len(r.nodes.len());
        r.nodes.iter().for_each(|&i| o.len(i));
        o.len(r.control_points.len());
        r.control_points.iter().flatten().for_each(|&v| o.f64(v));
        r.control_segments.iter().for_each(|&s| o.u32(s));
        o.len(r.candidates);
    }
    o.0
}

struct In<'a> {
    b: &'a [u8],
    at: usize,
}

impl In<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], CacheError> {
        let end = self
            .at
            .checked_add(n)
            .ok_or(CacheError::Truncated(self.at))?;
        let s = self
            .b
            .get(self.at..end)
            .ok_or(CacheError::Truncated(self.at))?;
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, CacheError> {
        let s = self.take(4)?;
        Ok(u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    }
    fn u64(&mut self) -> Result<u64, CacheError> {
        let s = self.take(8)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(s);
        Ok(u64::from_le_bytes(a))
    }
    fn f64(&mut self) -> Result<f64, CacheError> {
        Ok(f64::from_bits(self.u64()?))
    }
    /// A count of items of `size` bytes each, refused if the rest cannot hold them (so that a
    /// corrupt count never allocates).
    fn count(&mut self, size: usize) -> Result<usize, CacheError> {
        let n = self.u32()? as usize;
        if n.saturating_mul(size) > self.b.len() - self.at {
            return Err(CacheError::Truncated(self.at));
        }
        Ok(n)
    }
}

/// The fingerprint a table's bytes were made with (read without decoding the rest).
pub fn fingerprint_of(bytes: &[u8]) -> Result<u64, CacheError> {
    let mut r = In { b: bytes, at: 0 };
    if r.take(4)? != MAGIC {
        return Err(CacheError::Magic);
    }
    let v = r.u32()?;
    if v != VERSION {
        return Err(CacheError::Version(v));
    }
    r.u64()
}

/// Decode a prepared table, refusing one made from other inputs than `expected` or for another
/// node count, and any inconsistent one (offsets out of order, segments out of range).
pub fn from_bytes(bytes: &[u8], expected: u64, nodes: usize) -> Result<Prepared, CacheError> {
    let found = fingerprint_of(bytes)?;
    if found != expected {
        return Err(CacheError::Fingerprint { found, expected });
    }
    let mut r = In { b: bytes, at: 16 };
    let segments = r.u32()? as usize;
    let n = r.u32()? as usize;
    if n != nodes {
        return Err(CacheError::Invalid(format!(
            "{n} nodes, the model has {nodes}"
        )));
    }
    let terms_n = r.u32()? as usize;
    if n.saturating_add(1).saturating_mul(4) + terms_n.saturating_mul(36) > bytes.len() {
        return Err(CacheError::Truncated(r.at));
    }
    let offsets = (0..=n).map(|_| r.u32()).collect::<Result<Vec<_>, _>>()?;
    if offsets.first() != Some(&0)
        || offsets.last().map(|&v| v as usize) != Some(terms_n)
        || offsets.windows(2).any(|w| w[0] > w[1])
    {
        return Err(CacheError::Invalid("row offsets out of order".into()));
    }
    let mut terms = Vec::with_capacity(terms_n);
    for _ in 0..terms_n {
        let segment = r.u32()?;
        if segment as usize >= segments {
            return Err(CacheError::Invalid(format!(
                "a term names segment {segment} of {segments}"
            )));
        }
        let mut h = [0.0; 4];
        for v in &mut h {
            *v = r.f64()?;
        }
        terms.push(Term { segment, h });
    }
    let home = (0..n).map(|_| r.u32()).collect::<Result<Vec<_>, _>>()?;
    let region_of = (0..n)
        .map(|_| r.u32().map(|v| (v != u32::MAX).then_some(v)))
        .collect::<Result<Vec<_>, _>>()?;
    let count = r.count(16)?;
    let mut regions = Vec::with_capacity(count);
    for _ in 0..count {
        let len = r.count(1)?;
        let name = String::from_utf8(r.take(len)?.to_vec())
            .map_err(|_| CacheError::Invalid("a region name is not UTF-8".into()))?;
        let k = r.count(4)?;
        let nodes_of = (0..k)
            .map(|_| r.u32().map(|v| v as usize))
            .collect::<Result<Vec<_>, _>>()?;
        if nodes_of.iter().any(|&i| i >= n) {
            return Err(CacheError::Invalid(format!(
                "region {name} names a node out of range"
            )));
        }
        let m = r.count(28)?;
        let control_points = (0..m)
            .map(|_| Ok([r.f64()?, r.f64()?, r.f64()?]))
            .collect::<Result<Vec<_>, CacheError>>()?;
        let control_segments = (0..m).map(|_| r.u32()).collect::<Result<Vec<_>, _>>()?;
        let candidates = r.u32()? as usize;
        regions.push(RegionSetup {
            name,
            nodes: nodes_of,
            control_points,
            control_segments,
            candidates,
        });
    }
    if r.at != bytes.len() {
        return Err(CacheError::Invalid(format!(
            "{} bytes after the end",
            bytes.len() - r.at
        )));
    }
    Ok(Prepared {
        table: BlendTable {
            segments,
            offsets,
            terms,
        },
        home,
        region_of,
        regions,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::smoothing::prepare::prepare;

    fn sample() -> (Vec<[f64; 3]>, Vec<Option<u32>>, Vec<Region>) {
        // Two bones along x with tissue around the joint at the origin.
        let mut pos = Vec::new();
        let mut bone = Vec::new();
        for i in -10..=10 {
            let x = f64::from(i) * 10.0;
            pos.push([x, 0.0, 0.0]);
            bone.push(Some(u32::from(i > 0)));
            for (y, z) in [(15.0, 0.0), (-15.0, 0.0), (0.0, 15.0), (0.0, -15.0)] {
                pos.push([x, y, z]);
                bone.push(None);
            }
        }
        let regions = vec![Region {
            name: "knee".into(),
            centre: [0.0; 3],
            radius: 40.0,
        }];
        (pos, bone, regions)
    }

    #[test]
    fn round_trip_is_exact_and_guarded() {
        let (pos, bone, regions) = sample();
        let opts = PrepareOptions::default();
        let p = prepare(&pos, &bone, 2, &regions, &opts).expect("prepares");
        let fp = fingerprint(&pos, &bone, 2, &regions, &opts);
        let bytes = to_bytes(&p, fp);
        let back = from_bytes(&bytes, fp, pos.len()).expect("reads back");
        assert_eq!(back.table, p.table);
        assert_eq!(back.home, p.home);
        assert_eq!(back.region_of, p.region_of);
        assert_eq!(back.regions, p.regions);
        assert!(p.region_of.iter().any(Option::is_some));

        // Other inputs, another fingerprint: refused.
        let mut moved = pos.clone();
        moved[3][1] += 1e-9;
        let other = fingerprint(&moved, &bone, 2, &regions, &opts);
        assert_ne!(other, fp);
        assert!(matches!(
            from_bytes(&bytes, other, pos.len()),
            Err(CacheError::Fingerprint { .. })
        ));
        // Every cut is an error, never a panic.
        for cut in [0, 3, 8, 20, bytes.len() / 2, bytes.len() - 1] {
            assert!(
                from_bytes(&bytes[..cut], fp, pos.len()).is_err(),
                "cut at {cut}"
            );
        }
        let mut bad = bytes.clone();
        bad[0] = b'X';
        assert_eq!(
            from_bytes(&bad, fp, pos.len()).err(),
            Some(CacheError::Magic)
        );
        // A corrupt segment index in the first term is caught.
        let mut bad = bytes.clone();
        let first_term = 28 + (pos.len() + 1) * 4;
        bad[first_term..first_term + 4].copy_from_slice(&99u32.to_le_bytes());
        assert!(matches!(
            from_bytes(&bad, fp, pos.len()),
            Err(CacheError::Invalid(_))
        ));
    }
}
