//! The GLB container (glTF 2.0 binary: a 12-byte header, a JSON chunk, an optional BIN chunk) and
//! the `data:` URIs of plain `.gltf` files.

use super::FeGltfError;

const MAGIC: u32 = 0x4654_6C67; // "glTF"
const CHUNK_JSON: u32 = 0x4E4F_534A; // "JSON"
const CHUNK_BIN: u32 = 0x004E_4942; // "BIN\0"

/// The parts of a glTF file: its JSON text and the GLB binary chunk, if any.
pub(crate) struct Container<'a> {
    pub json: &'a [u8],
    pub bin: Option<&'a [u8]>,
}

fn u32_at(bytes: &[u8], at: usize, what: &'static str) -> Result<u32, FeGltfError> {
    let b = at
        .checked_add(4)
        .and_then(|end| bytes.get(at..end))
        .ok_or(FeGltfError::Truncated {
            what,
            offset: at,
            len: bytes.len(),
        })?;
    let mut a = [0u8; 4];
    a.copy_from_slice(b);
    Ok(u32::from_le_bytes(a))
}

/// Split a GLB into its chunks; a file whose first non-blank byte is `{` is taken as glTF JSON.
pub(crate) fn split(bytes: &[u8]) -> Result<Container<'_>, FeGltfError> {
    let text = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    if text.iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'{') {
        return Ok(Container {
            json: text,
            bin: None,
        });
    }
    let magic = u32_at(bytes, 0, "GLB header")?;
    if magic != MAGIC {
        return Err(FeGltfError::NotGltf { magic });
    }
    let version = u32_at(bytes, 4, "GLB header")?;
    if version != 2 {
        return Err(FeGltfError::GlbVersion { version });
    }
    let length = u32_at(bytes, 8, "GLB header")? as usize;
    let bytes = bytes.get(..length).ok_or(FeGltfError::Truncated {
        what: "GLB file",
        offset: length,
        len: bytes.len(),
    })?;
    let mut at = 12;
    let mut json = None;
    let mut bin = None;
    let mut index = 0usize;
    while at < bytes.len() {
        let chunk_len = u32_at(bytes, at, "GLB chunk header")? as usize;
        let chunk_type = u32_at(bytes, at + 4, "GLB chunk header")?;
        let start = at + 8;
        let data = start
            .checked_add(chunk_len)
            .and_then(|end| bytes.get(start..end))
            .ok_or(FeGltfError::Truncated {
                what: "GLB chunk",
                offset: start,
                len: bytes.len(),
            })?;
        match (index, chunk_type) {
            (0, CHUNK_JSON) => json = Some(data),
            (0, _) => {
                return Err(FeGltfError::GlbChunk {
                    index,
                    chunk_type,
                    reason: "the first chunk must be JSON",
                })
            }
            (1, CHUNK_BIN) => bin = Some(data),
            (_, CHUNK_JSON | CHUNK_BIN) => {
                return Err(FeGltfError::GlbChunk {
                    index,
                    chunk_type,
                    reason: "JSON may only be the first chunk and BIN only the second",
                })
            }
            _ => {} // Unknown chunks are skipped, as glTF requires.
        }
        at = start + chunk_len;
        index += 1;
    }
    let json = json.ok_or(FeGltfError::Truncated {
        what: "GLB JSON chunk",
        offset: 12,
        len: bytes.len(),
    })?;
    Ok(Container { json, bin })
}

fn pad(bytes: &mut Vec<u8>, to: usize, with: u8) {
    while !bytes.len().is_multiple_of(to) {
        bytes.push(with);
    }
}

/// Assemble a GLB from JSON text and binary data (each padded to 4 bytes: JSON with spaces, BIN with
/// zeros). `bin` may be empty, in which case no BIN chunk is written.
pub(crate) fn assemble(json: &[u8], bin: &[u8]) -> Result<Vec<u8>, FeGltfError> {
    let mut json = json.to_vec();
    pad(&mut json, 4, b' ');
    let mut bin = bin.to_vec();
    pad(&mut bin, 4, 0);
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let too_large = || FeGltfError::TooLarge {
        what: "bytes in the GLB file",
        count: total,
        limit: u32::MAX as usize,
    };
    let total32 = u32::try_from(total).map_err(|_| too_large())?;
    let json32 = u32::try_from(json.len()).map_err(|_| too_large())?;
    let bin32 = u32::try_from(bin.len()).map_err(|_| too_large())?;
    let mut out = Vec::with_capacity(total);
    for word in [MAGIC, 2, total32, json32, CHUNK_JSON] {
        out.extend_from_slice(&word.to_le_bytes());
    }
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&bin32.to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(&bin);
    }
    Ok(out)
}

/// Decode the payload of a base64 `data:` URI (`data:...;base64,PAYLOAD`); `None` if it is not one.
pub(crate) fn decode_data_uri(uri: &str) -> Option<Vec<u8>> {
    let rest = uri.strip_prefix("data:")?;
    let (header, payload) = rest.split_once(',')?;
    if !header.ends_with(";base64") {
        return None;
    }
    let mut out = Vec::with_capacity(payload.len() / 4 * 3);
    let mut acc: u32 = 0;
    let mut bits = 0;
    for c in payload.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' | b'-' => 62,
            b'/' | b'_' => 63,
            b'=' => break,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assemble_and_split_round_trip() {
        let glb = assemble(br#"{"asset":{"version":"2.0"}}"#, &[1, 2, 3]).expect("small");
        assert_eq!(glb.len() % 4, 0);
        let c = split(&glb).expect("valid");
        assert!(c.json.starts_with(b"{\"asset\""));
        assert_eq!(c.bin, Some(&[1u8, 2, 3, 0][..]));
    }

    #[test]
    fn data_uris_decode() {
        assert_eq!(
            decode_data_uri("data:application/octet-stream;base64,AQIDBA==").as_deref(),
            Some(&[1u8, 2, 3, 4][..])
        );
        assert_eq!(decode_data_uri("buffer.bin"), None);
        assert_eq!(decode_data_uri("data:;base64,!!"), None);
    }
}
