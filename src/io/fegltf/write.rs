//! Writing FE-glTF.

use serde_json::{json, Map, Value};

use super::json::f64_value;
use super::surface::{node_normals, part_surfaces};
use super::{glb, kind_code, kind_colour, FeGltfError, FORMAT_VERSION};
use crate::model::{FeModel, PartKind, SectionKind};

const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const TRIANGLES: u32 = 4;
const LINES: u32 = 1;

/// The binary chunk under construction and its bufferViews (each starts on an 8-byte boundary).
#[derive(Default)]
struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
}

impl Bin {
    /// Append a bufferView; `None` for empty data, since glTF forbids empty views.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> Option<usize> {
        if bytes.is_empty() {
            return None;
        }
        while !self.data.len().is_multiple_of(8) {
            self.data.push(0);
        }
        let mut v =
            json!({ "buffer": 0, "byteOffset": self.data.len(), "byteLength": bytes.len() });
        if let (Some(t), Some(o)) = (target, v.as_object_mut()) {
            o.insert("target".into(), t.into());
        }
        self.data.extend_from_slice(bytes);
        self.views.push(v);
        Some(self.views.len() - 1)
    }
}

fn le_bytes<T: Copy, const N: usize>(
    items: impl IntoIterator<Item = T>,
    f: impl Fn(T) -> [u8; N],
) -> Vec<u8> {
    items.into_iter().flat_map(f).collect()
}

/// An f64 coordinate for `POSITION`: finite and within f32 range (non-finite values become 0; the
/// exact value is in the f64 bufferView).
fn display_f32(x: f64) -> f32 {
    if x.is_finite() {
        x.clamp(f64::from(f32::MIN), f64::from(f32::MAX)) as f32
    } else {
        0.0
    }
}

fn opt_insert(o: &mut Map<String, Value>, key: &str, v: Option<Value>) {
    if let Some(v) = v {
        o.insert(key.into(), v);
    }
}

fn section_kind_name(k: SectionKind) -> &'static str {
    match k {
        SectionKind::Shell => "shell",
        SectionKind::Solid => "solid",
        SectionKind::Beam => "beam",
    }
}

/// Write a model as FE-glTF (GLB). Deterministic: the same model gives the same bytes.
pub fn write_glb(model: &FeModel) -> Result<Vec<u8>, FeGltfError> {
    let n = model.nodes.len();
    if u32::try_from(n).is_err() {
        return Err(FeGltfError::TooLarge {
            what: "node index range",
            bytes: n,
        });
    }
    let surfaces = part_surfaces(model);
    let positions = model.positions();
    let mut bin = Bin::default();
    let mut accessors: Vec<Value> = Vec::new();

    // Display data: positions, normals, one index range per primitive.
    let pos32: Vec<[f32; 3]> = positions.iter().map(|p| p.map(display_f32)).collect();
    let mut lo = [f32::MAX; 3];
    let mut hi = [f32::MIN; 3];
    for p in &pos32 {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let normals = node_normals(&positions, &surfaces);
    let pos_view = bin.view(
        &le_bytes(pos32.iter().flatten().copied(), f32::to_le_bytes),
        Some(ARRAY_BUFFER),
    );
    let nrm_view = bin.view(
        &le_bytes(normals.iter().flatten().copied(), f32::to_le_bytes),
        Some(ARRAY_BUFFER),
    );
    let attributes = match (pos_view, nrm_view) {
        (Some(pv), Some(nv)) => {
            accessors.push(json!({
                "bufferView": pv, "componentType": FLOAT, "count": n, "type": "VEC3",
                "min": lo.map(f64::from), "max": hi.map(f64::from),
            }));
            accessors.push(
                json!({ "bufferView": nv, "componentType": FLOAT, "count": n, "type": "VEC3" }),
            );
            Some(json!({ "POSITION": 0, "NORMAL": 1 }))
        }
        _ => None,
    };

    let mut kinds_used: Vec<PartKind> = model
        .parts
        .iter()
        .zip(&surfaces)
        .filter(|(_, s)| !s.triangles.is_empty() || !s.lines.is_empty())
        .map(|(p, _)| p.kind)
        .collect();
    kinds_used.sort_unstable();
    kinds_used.dedup();
    let materials: Vec<Value> = kinds_used
        .iter()
        .map(|&k| {
            let (colour, blend) = kind_colour(k);
            let mut m = json!({
                "name": k.name(),
                "pbrMetallicRoughness": { "baseColorFactor": colour, "metallicFactor": 0.0, "roughnessFactor": 0.7 },
                "doubleSided": true,
            });
            if let (true, Some(o)) = (blend, m.as_object_mut()) {
                o.insert("alphaMode".into(), "BLEND".into());
            }
            m
        })
        .collect();

    let mut indices: Vec<u8> = Vec::new();
    let mut index_accessors: Vec<(usize, usize)> = Vec::new(); // (byte offset, count)
    let mut meshes: Vec<Value> = Vec::new();
    let mut part_mesh: Vec<Option<usize>> = Vec::with_capacity(model.parts.len());
    for (part, s) in model.parts.iter().zip(&surfaces) {
        let Some(attributes) = &attributes else {
            part_mesh.push(None);
            continue;
        };
        let material = kinds_used.iter().position(|&k| k == part.kind);
        let mut primitives = Vec::new();
        for (mode, flat) in [
            (
                TRIANGLES,
                s.triangles.iter().flatten().copied().collect::<Vec<u32>>(),
            ),
            (LINES, s.lines.iter().flatten().copied().collect()),
        ] {
            if flat.is_empty() {
                continue;
            }
            let accessor = 2 + index_accessors.len();
            index_accessors.push((indices.len(), flat.len()));
            indices.extend(le_bytes(flat, u32::to_le_bytes));
            primitives.push(json!({ "attributes": attributes, "indices": accessor, "material": material, "mode": mode }));
        }
        if primitives.is_empty() {
            part_mesh.push(None);
        } else {
            let name = if part.title.is_empty() {
                format!("part {}", part.id)
            } else {
                part.title.clone()
            };
            meshes.push(json!({ "name": name, "primitives": primitives }));
            part_mesh.push(Some(meshes.len() - 1));
        }
    }
    if let Some(iv) = bin.view(&indices, Some(ELEMENT_ARRAY_BUFFER)) {
        for (offset, count) in index_accessors {
            accessors.push(json!({
                "bufferView": iv, "byteOffset": offset, "componentType": UNSIGNED_INT, "count": count, "type": "SCALAR",
            }));
        }
    }

    // The exact FE data.
    let node_ids = bin.view(
        &le_bytes(model.nodes.iter().map(|x| x.id), u64::to_le_bytes),
        None,
    );
    let node_pos = bin.view(
        &le_bytes(positions.iter().flatten().copied(), f64::to_le_bytes),
        None,
    );
    let el = &model.elements;
    let el_ids = bin.view(&le_bytes(el.iter().map(|e| e.id), u64::to_le_bytes), None);
    let el_parts = bin.view(&le_bytes(el.iter().map(|e| e.part), u64::to_le_bytes), None);
    let el_kinds: Vec<u8> = el.iter().map(|e| kind_code(e.kind)).collect();
    let el_kinds = bin.view(&el_kinds, None);
    let el_nodes = bin.view(
        &le_bytes(el.iter().flat_map(|e| e.nodes), u64::to_le_bytes),
        None,
    );
    while !bin.data.len().is_multiple_of(8) {
        bin.data.push(0);
    }

    let parts: Vec<Value> = model
        .parts
        .iter()
        .zip(&part_mesh)
        .map(|(p, mesh)| {
            let mut v = json!({
                "id": p.id, "title": p.title, "kind": p.kind.name(), "section": p.section, "material": p.material,
                "eosid": p.eosid, "hgid": p.hgid, "grav": p.grav, "adpopt": p.adpopt, "tmid": p.tmid,
            });
            if let Some(o) = v.as_object_mut() {
                opt_insert(o, "mesh", mesh.map(Value::from));
            }
            v
        })
        .collect();
    let sections: Vec<Value> = model
        .sections
        .iter()
        .map(|s| {
            let mut v = json!({ "id": s.id, "kind": section_kind_name(s.kind), "text": s.text });
            if let Some(o) = v.as_object_mut() {
                opt_insert(o, "title", s.title.clone().map(Value::from));
                opt_insert(o, "elform", s.elform.map(Value::from));
                opt_insert(o, "thickness", s.thickness.map(f64_value));
            }
            v
        })
        .collect();
    let mats: Vec<Value> = model
        .materials
        .iter()
        .map(|m| {
            let mut v = json!({ "id": m.id, "keyword": m.keyword, "text": m.text });
            if let Some(o) = v.as_object_mut() {
                opt_insert(o, "title", m.title.clone().map(Value::from));
                opt_insert(o, "density", m.density.map(f64_value));
                opt_insert(o, "youngs_modulus", m.youngs_modulus.map(f64_value));
                opt_insert(o, "poisson_ratio", m.poisson_ratio.map(f64_value));
            }
            v
        })
        .collect();
    let set =
        |id: u64, title: &Option<String>, attributes: &[f64; 4], key: &str, members: &[u64]| {
            let mut v = json!({ "id": id, "attributes": attributes.map(f64_value), key: members });
            if let Some(o) = v.as_object_mut() {
                opt_insert(o, "title", title.clone().map(Value::from));
            }
            v
        };
    let node_sets: Vec<Value> = model
        .node_sets
        .iter()
        .map(|s| set(s.id, &s.title, &s.attributes, "nodes", &s.nodes))
        .collect();
    let part_sets: Vec<Value> = model
        .part_sets
        .iter()
        .map(|s| set(s.id, &s.title, &s.attributes, "parts", &s.parts))
        .collect();
    let verbatim: Vec<Value> = model
        .verbatim
        .iter()
        .map(|b| json!({ "keyword": b.keyword, "text": b.text }))
        .collect();

    let mut nodes_obj = json!({ "count": n });
    let mut elements_obj = json!({ "count": el.len() });
    for (obj, entries) in [
        (
            &mut nodes_obj,
            vec![("ids", node_ids), ("positions", node_pos)],
        ),
        (
            &mut elements_obj,
            vec![
                ("ids", el_ids),
                ("parts", el_parts),
                ("kinds", el_kinds),
                ("nodes", el_nodes),
            ],
        ),
    ] {
        if let Some(o) = obj.as_object_mut() {
            for (key, view) in entries {
                opt_insert(o, key, view.map(Value::from));
            }
        }
    }
    let mut repose = json!({
        "version": FORMAT_VERSION, "nodes": nodes_obj, "elements": elements_obj, "parts": parts,
        "sections": sections, "materials": mats, "node_sets": node_sets, "part_sets": part_sets, "verbatim": verbatim,
    });
    if let Some(o) = repose.as_object_mut() {
        opt_insert(o, "title", model.title.clone().map(Value::from));
    }

    // Scene: a root node that turns the model frame (Z up, mm) into glTF's (Y up, m), one child per mesh.
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let mut gltf_nodes = vec![json!({
        "name": model.title.clone().unwrap_or_else(|| "repose model".into()),
        "rotation": [-half, 0.0, 0.0, half],
        "scale": [0.001, 0.001, 0.001],
    })];
    for (i, mesh) in meshes.iter().enumerate() {
        gltf_nodes.push(json!({ "name": mesh.get("name"), "mesh": i }));
    }
    if let Some(o) = gltf_nodes.first_mut().and_then(Value::as_object_mut) {
        if !meshes.is_empty() {
            o.insert(
                "children".into(),
                (1..=meshes.len()).collect::<Vec<_>>().into(),
            );
        }
    }

    let mut doc = json!({
        "asset": { "version": "2.0", "generator": "repose FE-glTF", "extras": { "repose": repose } },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": gltf_nodes,
    });
    if let Some(o) = doc.as_object_mut() {
        for (key, list) in [
            ("meshes", meshes),
            ("materials", materials),
            ("accessors", accessors),
            ("bufferViews", bin.views),
        ] {
            if !list.is_empty() {
                o.insert(key.into(), list.into());
            }
        }
        if !bin.data.is_empty() {
            o.insert("buffers".into(), json!([{ "byteLength": bin.data.len() }]));
        }
    }
    let text = serde_json::to_vec(&doc)?;
    glb::assemble(&text, &bin.data)
}
