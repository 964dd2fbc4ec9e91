//! Importing a plain glTF (one without `asset.extras.repose`): its triangles as `Tri3` shells.
//!
//! Every mesh primitive of mode TRIANGLES, TRIANGLE_STRIP or TRIANGLE_FAN becomes one part (ids
//! 1, 2, ... in the order of `meshes` and their `primitives`, kind other, titled after the mesh).
//! Each distinct `POSITION` accessor becomes a run of nodes (ids 1..n in order of first use), so
//! primitives that share an accessor share their nodes. Node transforms are not applied: positions
//! are those of the accessors. Triangles that repeat a vertex are dropped; points and lines are
//! skipped.

use std::collections::HashMap;

use super::read::Doc;
use super::FeGltfError;
use crate::model::{Element, ElementKind, FeModel, Node, Part, PartKind};

const FLOAT: u64 = 5126;
const UNSIGNED_BYTE: u64 = 5121;
const UNSIGNED_SHORT: u64 = 5123;
const UNSIGNED_INT: u64 = 5125;

/// An accessor's elements, each `elem` bytes long, `stride` bytes apart.
struct Elements<'d> {
    bytes: &'d [u8],
    stride: usize,
    elem: usize,
    count: usize,
}

impl<'d> Elements<'d> {
    fn get(&self, i: usize) -> &'d [u8] {
        let start = i.saturating_mul(self.stride);
        self.bytes
            .get(start..start.saturating_add(self.elem))
            .unwrap_or(&[])
    }
}

fn invalid(path: &str, reason: impl Into<String>) -> FeGltfError {
    FeGltfError::Invalid {
        path: path.to_owned(),
        reason: reason.into(),
    }
}

/// Accessor `index` (named at `path`), which must have the given component types and type.
fn accessor<'d>(
    doc: &'d Doc,
    path: &str,
    index: u64,
    components: &[u64],
    ty: &str,
) -> Result<Elements<'d>, FeGltfError> {
    let a = doc
        .root
        .get("accessors")?
        .item(index)?
        .ok_or_else(|| invalid(path, format!("accessor {index} does not exist")))?;
    let component = a.get("componentType")?;
    let ct = component.u64()?;
    let size = match ct {
        UNSIGNED_BYTE => 1,
        UNSIGNED_SHORT => 2,
        UNSIGNED_INT | FLOAT => 4,
        _ => 0,
    };
    if size == 0 || !components.contains(&ct) {
        return Err(invalid(
            &component.path,
            format!("component type {ct} is not usable here"),
        ));
    }
    let type_at = a.get("type")?;
    if type_at.str()? != ty {
        return Err(invalid(&type_at.path, format!("should be {ty}")));
    }
    if a.opt("sparse")?.is_some() {
        return Err(FeGltfError::Unsupported {
            path: format!("{}.sparse", a.path),
            what: "a sparse accessor",
        });
    }
    let view_at = a.get("bufferView")?;
    let view = view_at.u64()?;
    let view_bytes = doc.view_bytes(&view_at.path, view)?;
    let stride_at = match doc.root.get("bufferViews")?.item(view)? {
        Some(v) => v.opt("byteStride")?,
        None => None,
    };
    let elem = size * if ty == "VEC3" { 3 } else { 1 };
    let stride = stride_at.map_or(Ok(elem), |s| s.usize())?;
    let offset = a.opt("byteOffset")?.map_or(Ok(0), |o| o.usize())?;
    let count = a.get("count")?.usize()?;
    let extent = match count {
        0 => Some(offset),
        _ => (count - 1)
            .checked_mul(stride)
            .and_then(|x| x.checked_add(elem))
            .and_then(|x| x.checked_add(offset)),
    };
    let bytes = extent
        .and_then(|end| view_bytes.get(offset..end))
        .ok_or_else(|| invalid(&a.path, "runs past the end of its bufferView"))?;
    Ok(Elements {
        bytes,
        stride,
        elem,
        count,
    })
}

fn le_u32(b: &[u8]) -> u32 {
    let mut a = [0u8; 4];
    for (x, y) in a.iter_mut().zip(b) {
        *x = *y;
    }
    u32::from_le_bytes(a)
}

struct Budget {
    left: usize,
}

impl Budget {
    fn spend(&mut self, path: &str, bytes: usize) -> Result<(), FeGltfError> {
        self.left = self.left.checked_sub(bytes).ok_or_else(|| {
            invalid(
                path,
                "imports far more data than the file holds (aliased accessors)",
            )
        })?;
        Ok(())
    }
}

pub(crate) fn import(doc: &Doc) -> Result<FeModel, FeGltfError> {
    let mut model = FeModel::default();
    // Accessors may alias the same bytes; a budget on what is imported, relative to the data the
    // file holds, keeps a small file from making the import allocate without bound.
    let data: usize = doc.buffers.iter().flatten().map(|b| b.len()).sum();
    let mut budget = Budget {
        left: data.saturating_mul(4).saturating_add(4096),
    };
    let mut node_runs: HashMap<u64, (u64, usize)> = HashMap::new(); // accessor -> (first node id - 1, count)
    let meshes = doc
        .root
        .opt("meshes")?
        .map_or(Ok(Vec::new()), |m| m.array())?;
    for (mi, mesh) in meshes.iter().enumerate() {
        let name = mesh
            .opt_str("name")?
            .unwrap_or_else(|| format!("mesh {mi}"));
        let primitives = mesh.get("primitives")?.array()?;
        let several = primitives.len() > 1;
        for (pi, prim) in primitives.iter().enumerate() {
            let mode = prim.opt("mode")?.map_or(Ok(4), |m| m.u64())?;
            if !matches!(mode, 4..=6) {
                continue;
            }
            let pos_at = prim.get("attributes")?.get("POSITION")?;
            let pos_accessor = pos_at.u64()?;
            let (base, count) = match node_runs.get(&pos_accessor) {
                Some(&run) => run,
                None => {
                    let pts = accessor(doc, &pos_at.path, pos_accessor, &[FLOAT], "VEC3")?;
                    budget.spend(&pos_at.path, pts.count.saturating_mul(12))?;
                    let base = model.nodes.len() as u64;
                    for i in 0..pts.count {
                        let b = pts.get(i);
                        let c = |k: usize| {
                            f64::from(f32::from_bits(le_u32(b.get(4 * k..).unwrap_or(&[]))))
                        };
                        model.nodes.push(Node {
                            id: base + i as u64 + 1,
                            pos: [c(0), c(1), c(2)],
                        });
                    }
                    node_runs.insert(pos_accessor, (base, pts.count));
                    (base, pts.count)
                }
            };
            let indices: Vec<u32> = match prim.opt("indices")? {
                Some(ix) => {
                    let e = accessor(
                        doc,
                        &ix.path,
                        ix.u64()?,
                        &[UNSIGNED_BYTE, UNSIGNED_SHORT, UNSIGNED_INT],
                        "SCALAR",
                    )?;
                    budget.spend(&ix.path, e.count)?;
                    let mut out = Vec::with_capacity(e.count);
                    for k in 0..e.count {
                        let v = le_u32(e.get(k));
                        if v as usize >= count {
                            let reason = format!(
                                "index {v} at position {k} is not below the vertex count {count}"
                            );
                            return Err(invalid(&ix.path, reason));
                        }
                        out.push(v);
                    }
                    out
                }
                None => {
                    budget.spend(&prim.path, count)?;
                    (0..u32::try_from(count).unwrap_or(u32::MAX)).collect()
                }
            };
            let part = model.parts.len() as u64 + 1;
            let title = if several {
                format!("{name} {pi}")
            } else {
                name.clone()
            };
            model.parts.push(Part {
                id: part,
                title,
                kind: PartKind::Other,
                ..Part::default()
            });
            for [a, b, c] in triangles(mode, &indices) {
                if a == b || b == c || a == c {
                    continue;
                }
                let id = |i: u32| base + u64::from(i) + 1;
                let nodes = [id(a), id(b), id(c), 0, 0, 0, 0, 0];
                let eid = model.elements.len() as u64 + 1;
                model.elements.push(Element {
                    id: eid,
                    part,
                    kind: ElementKind::Tri3,
                    nodes,
                });
            }
        }
    }
    Ok(model)
}

/// The triangles of a primitive of mode 4 (list), 5 (strip) or 6 (fan).
fn triangles(mode: u64, ix: &[u32]) -> Vec<[u32; 3]> {
    match mode {
        4 => ix.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
        5 => ix
            .windows(3)
            .enumerate()
            .map(|(k, w)| {
                if k % 2 == 0 {
                    [w[0], w[1], w[2]]
                } else {
                    [w[1], w[0], w[2]]
                }
            })
            .collect(),
        6 => match ix.split_first() {
            Some((&first, rest)) => rest.windows(2).map(|w| [first, w[0], w[1]]).collect(),
            None => Vec::new(),
        },
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::triangles;

    #[test]
    fn strips_and_fans_keep_their_winding() {
        assert_eq!(triangles(5, &[0, 1, 2, 3]), vec![[0, 1, 2], [2, 1, 3]]);
        assert_eq!(triangles(6, &[0, 1, 2, 3]), vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(triangles(4, &[0, 1, 2, 3]), vec![[0, 1, 2]]);
        assert!(triangles(6, &[]).is_empty());
    }
}
