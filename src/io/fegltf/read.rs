//! Reading FE-glTF: the exact model from `asset.extras.repose`, or a plain glTF's triangles.

use std::borrow::Cow;

use serde_json::Value;

use super::json::At;
use super::{
    glb, kind_from_code, plain, Attachments, Blobs, FeGltfError, FORMAT_VERSION, MODEL_KEYS,
};
use crate::model::{
    Element, FeModel, Material, Node, NodeSet, Part, PartKind, PartSet, Section, SectionKind,
    VerbatimBlock,
};

/// The glTF document and the data of its buffers: the GLB binary chunk for a buffer without `uri`,
/// the decoded payload of a `data:` URI, `None` for anything else (external files).
pub(crate) struct Doc<'a> {
    pub root: At<'a>,
    pub buffers: Vec<Option<Cow<'a, [u8]>>>,
}

impl<'a> Doc<'a> {
    fn new(root: &'a Value, bin: Option<&'a [u8]>) -> Self {
        let buffers = root
            .get("buffers")
            .and_then(Value::as_array)
            .map(|list| {
                list.iter()
                    .enumerate()
                    .map(|(i, b)| match b.get("uri").and_then(Value::as_str) {
                        None if i == 0 => bin.map(Cow::Borrowed),
                        None => None,
                        Some(uri) => glb::decode_data_uri(uri).map(Cow::Owned),
                    })
                    .collect()
            })
            .unwrap_or_default();
        Doc {
            root: At::root(root),
            buffers,
        }
    }

    /// The bytes of bufferView `view` (which `path` refers to), checked against its buffer.
    pub fn view_bytes(&self, path: &str, view: u64) -> Result<&[u8], FeGltfError> {
        let err = |reason| FeGltfError::BufferView {
            path: path.to_owned(),
            view,
            reason,
        };
        let v = self
            .root
            .get("bufferViews")?
            .item(view)?
            .ok_or_else(|| err("does not exist"))?;
        let buffer = v.get("buffer")?.usize()?;
        let data = self
            .buffers
            .get(buffer)
            .and_then(|b| b.as_deref())
            .ok_or_else(|| {
                err("is in a buffer that is neither the GLB binary chunk nor a data: URI")
            })?;
        let offset = v.opt("byteOffset")?.map_or(Ok(0), |o| o.usize())?;
        let len = v.get("byteLength")?.usize()?;
        offset
            .checked_add(len)
            .and_then(|end| data.get(offset..end))
            .ok_or_else(|| err("runs past the end of its buffer"))
    }
}

/// Read a GLB (or glTF JSON) file: an FE-glTF file gives back exactly the model it was written
/// from; a file without `asset.extras.repose` is imported as `Tri3` shells, one part per triangle
/// primitive.
pub fn read_glb(bytes: &[u8]) -> Result<FeModel, FeGltfError> {
    read_glb_with(bytes).map(|(model, _)| model)
}

/// [`read_glb`], and the attachments stored beside the model: every key of `asset.extras.repose`
/// that is not one of [`MODEL_KEYS`] (none for a plain glTF).
pub fn read_glb_with(bytes: &[u8]) -> Result<(FeModel, Attachments), FeGltfError> {
    read_glb_full(bytes).map(|(m, a, _)| (m, a))
}

/// [`read_glb_with`], and the binary blobs stored beside the model (`asset.extras.repose.blobs`).
pub fn read_glb_full(bytes: &[u8]) -> Result<(FeModel, Attachments, Blobs), FeGltfError> {
    let container = glb::split(bytes)?;
    let value: Value = serde_json::from_slice(container.json)?;
    let doc = Doc::new(&value, container.bin);
    let asset = doc.root.get("asset")?;
    let repose = match asset.opt("extras")? {
        Some(extras) if extras.v.is_object() => extras.opt("repose")?,
        _ => None,
    };
    let Some(r) = repose else {
        return Ok((plain::import(&doc)?, Attachments::new(), Blobs::new()));
    };
    let model = read_repose(&doc, &r)?;
    let attachments =
        r.v.as_object()
            .into_iter()
            .flatten()
            .filter(|(k, _)| !MODEL_KEYS.contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
    let mut blobs = Blobs::new();
    if let Some(b) = r.opt("blobs")? {
        for (key, _) in b.v.as_object().into_iter().flatten() {
            let path = format!("asset.extras.repose.blobs.{key}");
            let view = b.get(key)?.u64()?;
            blobs.insert(key.clone(), doc.view_bytes(&path, view)?.to_vec());
        }
    }
    Ok((model, attachments, blobs))
}

/// `count` fixed-size records from the bufferView that `obj.key` names (absent when `count` is 0).
fn records<const N: usize>(
    doc: &Doc,
    obj: &At,
    key: &str,
    count: usize,
) -> Result<Vec<[u8; N]>, FeGltfError> {
    let Some(at) = obj.opt(key)? else {
        if count == 0 {
            return Ok(Vec::new());
        }
        return Err(FeGltfError::Missing {
            path: format!("{}.{key}", obj.path),
        });
    };
    let view = at.u64()?;
    let bytes = doc.view_bytes(&at.path, view)?;
    let need = count.checked_mul(N).ok_or_else(|| FeGltfError::Invalid {
        path: at.path.clone(),
        reason: "count overflows".into(),
    })?;
    let bytes = bytes.get(..need).ok_or(FeGltfError::BufferView {
        path: at.path.clone(),
        view,
        reason: "is shorter than its count requires",
    })?;
    Ok(bytes
        .chunks_exact(N)
        .map(|c| {
            let mut a = [0u8; N];
            a.copy_from_slice(c);
            a
        })
        .collect())
}

fn read_repose(doc: &Doc, r: &At) -> Result<FeModel, FeGltfError> {
    let version = r.get("version")?;
    if version.u64()? != FORMAT_VERSION {
        return Err(FeGltfError::Version {
            path: version.path.clone(),
            found: version.u64()?,
        });
    }
    let nodes_at = r.get("nodes")?;
    let n = nodes_at.get("count")?.usize()?;
    let ids = records::<8>(doc, &nodes_at, "ids", n)?;
    let pos = records::<24>(doc, &nodes_at, "positions", n)?;
    let f64_at = |b: &[u8; 24], k: usize| {
        let mut a = [0u8; 8];
        a.copy_from_slice(b.get(8 * k..8 * k + 8).unwrap_or(&[0; 8]));
        f64::from_le_bytes(a)
    };
    let nodes = ids
        .iter()
        .zip(&pos)
        .map(|(id, p)| Node {
            id: u64::from_le_bytes(*id),
            pos: [f64_at(p, 0), f64_at(p, 1), f64_at(p, 2)],
        })
        .collect();

    let el = r.get("elements")?;
    let m = el.get("count")?.usize()?;
    let ids = records::<8>(doc, &el, "ids", m)?;
    let parts = records::<8>(doc, &el, "parts", m)?;
    let kinds = records::<1>(doc, &el, "kinds", m)?;
    let conn = records::<64>(doc, &el, "nodes", m)?;
    let mut elements = Vec::with_capacity(m);
    for (i, (((id, part), [code]), c)) in ids.iter().zip(&parts).zip(&kinds).zip(&conn).enumerate()
    {
        let kind = kind_from_code(*code).ok_or_else(|| FeGltfError::Invalid {
            path: format!("{}.kinds[{i}]", el.path),
            reason: format!("element kind code {code} is not one of 0..=5"),
        })?;
        let mut nodes = [0u64; 8];
        for (slot, b) in nodes.iter_mut().zip(c.chunks_exact(8)) {
            let mut a = [0u8; 8];
            a.copy_from_slice(b);
            *slot = u64::from_le_bytes(a);
        }
        elements.push(Element {
            id: u64::from_le_bytes(*id),
            part: u64::from_le_bytes(*part),
            kind,
            nodes,
        });
    }

    let list = |key: &str| -> Result<Vec<At>, FeGltfError> {
        r.opt(key)?.map_or(Ok(Vec::new()), |a| a.array())
    };
    let parts = list("parts")?
        .iter()
        .map(read_part)
        .collect::<Result<_, _>>()?;
    let sections = list("sections")?
        .iter()
        .map(read_section)
        .collect::<Result<_, _>>()?;
    let materials = list("materials")?
        .iter()
        .map(read_material)
        .collect::<Result<_, _>>()?;
    let node_sets = list("node_sets")?
        .iter()
        .map(|s| {
            Ok(NodeSet {
                id: s.get("id")?.u64()?,
                title: s.opt_str("title")?,
                attributes: attributes(s)?,
                nodes: s.get("nodes")?.u64_array()?,
            })
        })
        .collect::<Result<_, FeGltfError>>()?;
    let part_sets = list("part_sets")?
        .iter()
        .map(|s| {
            Ok(PartSet {
                id: s.get("id")?.u64()?,
                title: s.opt_str("title")?,
                attributes: attributes(s)?,
                parts: s.get("parts")?.u64_array()?,
            })
        })
        .collect::<Result<_, FeGltfError>>()?;
    let verbatim = list("verbatim")?
        .iter()
        .map(|b| {
            Ok(VerbatimBlock {
                keyword: b.get("keyword")?.str()?.to_owned(),
                text: b.get("text")?.str()?.to_owned(),
            })
        })
        .collect::<Result<_, FeGltfError>>()?;
    Ok(FeModel {
        title: r.opt_str("title")?,
        nodes,
        elements,
        parts,
        sections,
        materials,
        node_sets,
        part_sets,
        verbatim,
    })
}

fn attributes(s: &At) -> Result<[f64; 4], FeGltfError> {
    let a = s.get("attributes")?;
    let items = a.array()?;
    if items.len() != 4 {
        return Err(FeGltfError::Invalid {
            path: a.path.clone(),
            reason: format!("has {} values, not 4", items.len()),
        });
    }
    let mut out = [0.0; 4];
    for (o, v) in out.iter_mut().zip(&items) {
        *o = v.f64()?;
    }
    Ok(out)
}

fn read_part(p: &At) -> Result<Part, FeGltfError> {
    let kind_at = p.get("kind")?;
    let kind = PartKind::from_name(kind_at.str()?).ok_or_else(|| FeGltfError::Invalid {
        path: kind_at.path.clone(),
        reason: "is not one of bone, flesh, skin, ligament, other".into(),
    })?;
    Ok(Part {
        id: p.get("id")?.u64()?,
        title: p.opt_str("title")?.unwrap_or_default(),
        kind,
        section: p.u64_or_0("section")?,
        material: p.u64_or_0("material")?,
        eosid: p.u64_or_0("eosid")?,
        hgid: p.u64_or_0("hgid")?,
        grav: p.u64_or_0("grav")?,
        adpopt: p.u64_or_0("adpopt")?,
        tmid: p.u64_or_0("tmid")?,
    })
}

fn read_section(s: &At) -> Result<Section, FeGltfError> {
    let kind_at = s.get("kind")?;
    let kind = match kind_at.str()? {
        "shell" => SectionKind::Shell,
        "solid" => SectionKind::Solid,
        "beam" => SectionKind::Beam,
        _ => {
            return Err(FeGltfError::Invalid {
                path: kind_at.path.clone(),
                reason: "is not one of shell, solid, beam".into(),
            })
        }
    };
    Ok(Section {
        id: s.get("id")?.u64()?,
        kind,
        title: s.opt_str("title")?,
        elform: s.opt("elform")?.map(|v| v.i64()).transpose()?,
        thickness: s.opt_f64("thickness")?,
        text: s.get("text")?.str()?.to_owned(),
    })
}

fn read_material(m: &At) -> Result<Material, FeGltfError> {
    Ok(Material {
        id: m.get("id")?.u64()?,
        keyword: m.get("keyword")?.str()?.to_owned(),
        title: m.opt_str("title")?,
        density: m.opt_f64("density")?,
        youngs_modulus: m.opt_f64("youngs_modulus")?,
        poisson_ratio: m.opt_f64("poisson_ratio")?,
        text: m.get("text")?.str()?.to_owned(),
    })
}
