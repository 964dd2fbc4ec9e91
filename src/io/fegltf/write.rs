//! Writing FE-glTF (layout in `docs/fe-gltf.md`).

use serde_json::{json, Map, Value};

use super::json::f64_value;
use super::surface::{node_normals, part_surfaces, PartSurface};
use super::{
    glb, kind_code, kind_colour, Attachments, Blobs, FeGltfError, FORMAT_VERSION, MODEL_KEYS,
};
use crate::model::{FeModel, PartKind, SectionKind};

const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;
const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const TRIANGLES: u32 = 4;
const LINES: u32 = 1;

/// A JSON object under construction; members set to `None` are left out.
struct Obj(Map<String, Value>);

impl Obj {
    fn new() -> Self {
        Obj(Map::new())
    }

    fn set(mut self, key: &str, v: impl Into<Value>) -> Self {
        self.0.insert(key.into(), v.into());
        self
    }

    fn opt<T: Into<Value>>(mut self, key: &str, v: Option<T>) -> Self {
        if let Some(v) = v {
            self.0.insert(key.into(), v.into());
        }
        self
    }

    fn done(self) -> Value {
        Value::Object(self.0)
    }
}

/// The binary chunk under construction and its bufferViews (each starts on an 8-byte boundary).
#[derive(Default)]
struct Bin {
    data: Vec<u8>,
    views: Vec<Value>,
}

impl Bin {
    fn align(&mut self) {
        while !self.data.len().is_multiple_of(8) {
            self.data.push(0);
        }
    }

    /// Append a bufferView; `None` for empty data, since glTF forbids empty views.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> Option<usize> {
        if bytes.is_empty() {
            return None;
        }
        self.align();
        let view = Obj::new()
            .set("buffer", 0)
            .set("byteOffset", self.data.len())
            .set("byteLength", bytes.len())
            .opt("target", target);
        self.data.extend_from_slice(bytes);
        self.views.push(view.done());
        Some(self.views.len() - 1)
    }
}

fn le_bytes<T, const N: usize>(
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

/// The glTF objects that display the model.
#[derive(Default)]
struct Display {
    accessors: Vec<Value>,
    materials: Vec<Value>,
    meshes: Vec<Value>,
    /// The mesh index of each part, `None` for a part with nothing to draw.
    part_mesh: Vec<Option<usize>>,
}

fn material(kind: PartKind) -> Value {
    let (colour, blend) = kind_colour(kind);
    let pbr = json!({ "baseColorFactor": colour, "metallicFactor": 0.0, "roughnessFactor": 0.7 });
    Obj::new()
        .set("name", kind.name())
        .set("pbrMetallicRoughness", pbr)
        .set("doubleSided", true)
        .opt("alphaMode", blend.then_some("BLEND"))
        .done()
}

/// POSITION and NORMAL over every node, one mesh per part with something to draw, one material per
/// part kind drawn.
fn display(model: &FeModel, surfaces: &[PartSurface], bin: &mut Bin) -> Display {
    let mut out = Display {
        part_mesh: vec![None; model.parts.len()],
        ..Display::default()
    };
    let n = model.nodes.len();
    let positions = model.positions();
    let pos32: Vec<[f32; 3]> = positions.iter().map(|p| p.map(display_f32)).collect();
    let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
    for p in &pos32 {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let normals = node_normals(&positions, surfaces);
    let pos_view = bin.view(
        &le_bytes(pos32.into_iter().flatten(), f32::to_le_bytes),
        Some(ARRAY_BUFFER),
    );
    let nrm_view = bin.view(
        &le_bytes(normals.into_iter().flatten(), f32::to_le_bytes),
        Some(ARRAY_BUFFER),
    );
    let (Some(pos_view), Some(nrm_view)) = (pos_view, nrm_view) else {
        return out; // No nodes: nothing to draw.
    };
    out.accessors.push(json!({
        "bufferView": pos_view, "componentType": FLOAT, "count": n, "type": "VEC3",
        "min": lo.map(f64::from), "max": hi.map(f64::from),
    }));
    out.accessors.push(
        json!({ "bufferView": nrm_view, "componentType": FLOAT, "count": n, "type": "VEC3" }),
    );

    let drawn = |s: &PartSurface| !s.triangles.is_empty() || !s.lines.is_empty();
    let mut kinds: Vec<PartKind> = model
        .parts
        .iter()
        .zip(surfaces)
        .filter(|(_, s)| drawn(s))
        .map(|(p, _)| p.kind)
        .collect();
    kinds.sort_unstable();
    kinds.dedup();
    out.materials = kinds.iter().map(|&k| material(k)).collect();

    let mut indices: Vec<u8> = Vec::new();
    let mut ranges: Vec<(usize, usize)> = Vec::new(); // (byte offset, count) per index accessor
    for ((part, s), mesh) in model.parts.iter().zip(surfaces).zip(&mut out.part_mesh) {
        let material = kinds.iter().position(|&k| k == part.kind);
        let mut primitives = Vec::new();
        let triangles = s.triangles.iter().flatten().copied().collect::<Vec<u32>>();
        let lines = s.lines.iter().flatten().copied().collect::<Vec<u32>>();
        for (mode, flat) in [(TRIANGLES, triangles), (LINES, lines)] {
            if flat.is_empty() {
                continue;
            }
            let accessor = 2 + ranges.len();
            ranges.push((indices.len(), flat.len()));
            indices.extend(le_bytes(flat, u32::to_le_bytes));
            primitives.push(
                Obj::new()
                    .set("attributes", json!({ "POSITION": 0, "NORMAL": 1 }))
                    .set("indices", accessor)
                    .opt("material", material)
                    .set("mode", mode)
                    .done(),
            );
        }
        if !primitives.is_empty() {
            let name = if part.title.is_empty() {
                format!("part {}", part.id)
            } else {
                part.title.clone()
            };
            out.meshes
                .push(json!({ "name": name, "primitives": primitives }));
            *mesh = Some(out.meshes.len() - 1);
        }
    }
    if let Some(view) = bin.view(&indices, Some(ELEMENT_ARRAY_BUFFER)) {
        for (offset, count) in ranges {
            out.accessors.push(json!({
                "bufferView": view, "byteOffset": offset, "componentType": UNSIGNED_INT, "count": count,
                "type": "SCALAR",
            }));
        }
    }
    out
}

/// The binary FE arrays: `nodes` and `elements` of `asset.extras.repose`.
fn fe_arrays(model: &FeModel, bin: &mut Bin) -> (Value, Value) {
    let nodes = &model.nodes;
    let el = &model.elements;
    let nodes_obj = Obj::new()
        .set("count", nodes.len())
        .opt(
            "ids",
            bin.view(
                &le_bytes(nodes.iter().map(|x| x.id), u64::to_le_bytes),
                None,
            ),
        )
        .opt(
            "positions",
            bin.view(
                &le_bytes(nodes.iter().flat_map(|x| x.pos), f64::to_le_bytes),
                None,
            ),
        );
    let kinds: Vec<u8> = el.iter().map(|e| kind_code(e.kind)).collect();
    let elements_obj = Obj::new()
        .set("count", el.len())
        .opt(
            "ids",
            bin.view(&le_bytes(el.iter().map(|e| e.id), u64::to_le_bytes), None),
        )
        .opt(
            "parts",
            bin.view(&le_bytes(el.iter().map(|e| e.part), u64::to_le_bytes), None),
        )
        .opt("kinds", bin.view(&kinds, None))
        .opt(
            "nodes",
            bin.view(
                &le_bytes(el.iter().flat_map(|e| e.nodes), u64::to_le_bytes),
                None,
            ),
        );
    (nodes_obj.done(), elements_obj.done())
}

fn section_kind_name(k: SectionKind) -> &'static str {
    match k {
        SectionKind::Shell => "shell",
        SectionKind::Solid => "solid",
        SectionKind::Beam => "beam",
    }
}

/// `asset.extras.repose`: everything of the model that is not in the binary arrays.
fn repose_json(
    model: &FeModel,
    nodes: Value,
    elements: Value,
    part_mesh: &[Option<usize>],
) -> Value {
    let parts: Vec<Value> = model
        .parts
        .iter()
        .zip(part_mesh)
        .map(|(p, mesh)| {
            Obj::new()
                .set("id", p.id)
                .set("title", p.title.as_str())
                .set("kind", p.kind.name())
                .set("section", p.section)
                .set("material", p.material)
                .set("eosid", p.eosid)
                .set("hgid", p.hgid)
                .set("grav", p.grav)
                .set("adpopt", p.adpopt)
                .set("tmid", p.tmid)
                .opt("mesh", *mesh)
                .done()
        })
        .collect();
    let sections: Vec<Value> = model
        .sections
        .iter()
        .map(|s| {
            Obj::new()
                .set("id", s.id)
                .set("kind", section_kind_name(s.kind))
                .opt("title", s.title.as_deref())
                .opt("elform", s.elform)
                .opt("thickness", s.thickness.map(f64_value))
                .set("text", s.text.as_str())
                .done()
        })
        .collect();
    let materials: Vec<Value> = model
        .materials
        .iter()
        .map(|m| {
            Obj::new()
                .set("id", m.id)
                .set("keyword", m.keyword.as_str())
                .opt("title", m.title.as_deref())
                .opt("density", m.density.map(f64_value))
                .opt("youngs_modulus", m.youngs_modulus.map(f64_value))
                .opt("poisson_ratio", m.poisson_ratio.map(f64_value))
                .set("text", m.text.as_str())
                .done()
        })
        .collect();
    let set = |id: u64, title: Option<&str>, attributes: &[f64; 4], key: &str, members: &[u64]| {
        Obj::new()
            .set("id", id)
            .opt("title", title)
            .set("attributes", attributes.map(f64_value).to_vec())
            .set(key, members)
            .done()
    };
    let node_sets: Vec<Value> = model
        .node_sets
        .iter()
        .map(|s| set(s.id, s.title.as_deref(), &s.attributes, "nodes", &s.nodes))
        .collect();
    let part_sets: Vec<Value> = model
        .part_sets
        .iter()
        .map(|s| set(s.id, s.title.as_deref(), &s.attributes, "parts", &s.parts))
        .collect();
    let verbatim: Vec<Value> = model
        .verbatim
        .iter()
        .map(|b| json!({ "keyword": b.keyword, "text": b.text }))
        .collect();
    Obj::new()
        .set("version", FORMAT_VERSION)
        .opt("title", model.title.as_deref())
        .set("nodes", nodes)
        .set("elements", elements)
        .set("parts", parts)
        .set("sections", sections)
        .set("materials", materials)
        .set("node_sets", node_sets)
        .set("part_sets", part_sets)
        .set("verbatim", verbatim)
        .done()
}

/// Write a model as FE-glTF (GLB). Deterministic: the same model gives the same bytes. Fails only for
/// models beyond glTF's limits (2^32 - 1 nodes, a 4 GiB file).
pub fn write_glb(model: &FeModel) -> Result<Vec<u8>, FeGltfError> {
    write_glb_with(model, &Attachments::new())
}

/// [`write_glb`] with attachments stored beside the model in `asset.extras.repose` (for instance a
/// `binding`). A key that is one of [`MODEL_KEYS`] is refused.
pub fn write_glb_with(model: &FeModel, attachments: &Attachments) -> Result<Vec<u8>, FeGltfError> {
    write_glb_full(model, attachments, &Blobs::new())
}

/// [`write_glb_with`] with binary `blobs` too, each in a bufferView of its own after the model's.
pub fn write_glb_full(
    model: &FeModel,
    attachments: &Attachments,
    blobs: &Blobs,
) -> Result<Vec<u8>, FeGltfError> {
    if let Some(key) = attachments
        .keys()
        .find(|k| MODEL_KEYS.contains(&k.as_str()))
    {
        return Err(FeGltfError::Invalid {
            path: format!("asset.extras.repose.{key}"),
            reason: "is a key of the model itself, not free for an attachment".into(),
        });
    }
    if u32::try_from(model.nodes.len()).map_or(true, |n| n == u32::MAX) {
        return Err(FeGltfError::TooLarge {
            what: "nodes",
            count: model.nodes.len(),
            limit: u32::MAX as usize - 1,
        });
    }
    let surfaces = part_surfaces(model);
    let mut bin = Bin::default();
    let display = display(model, &surfaces, &mut bin);
    let (nodes, elements) = fe_arrays(model, &mut bin);
    let blob_views: serde_json::Map<String, Value> = blobs
        .iter()
        .filter_map(|(k, b)| bin.view(b, None).map(|v| (k.clone(), Value::from(v))))
        .collect();
    bin.align();
    let mut repose = repose_json(model, nodes, elements, &display.part_mesh);
    if let Value::Object(o) = &mut repose {
        o.extend(attachments.iter().map(|(k, v)| (k.clone(), v.clone())));
        if !blob_views.is_empty() {
            o.insert("blobs".into(), Value::Object(blob_views));
        }
    }

    // A root node turns the model frame (X anterior, Y left, Z up; mm) into glTF's (+Z the front of
    // the asset, +X its left, +Y up; m): the rotation (x, y, z) -> (y, z, x), and a scale of 1/1000.
    let children: Vec<usize> = (1..=display.meshes.len()).collect();
    let root = Obj::new()
        .set("name", model.title.as_deref().unwrap_or("repose model"))
        .set("rotation", vec![-0.5, -0.5, -0.5, 0.5])
        .set("scale", vec![0.001, 0.001, 0.001])
        .opt("children", (!children.is_empty()).then_some(children))
        .done();
    let mut nodes = vec![root];
    for (i, mesh) in display.meshes.iter().enumerate() {
        nodes.push(json!({ "name": mesh.get("name"), "mesh": i }));
    }
    let nonempty = |list: Vec<Value>| (!list.is_empty()).then_some(list);
    let doc = Obj::new()
        .set("asset", json!({ "version": "2.0", "generator": "repose FE-glTF", "extras": { "repose": repose } }))
        .set("scene", 0)
        .set("scenes", json!([{ "nodes": [0] }]))
        .set("nodes", nodes)
        .opt("meshes", nonempty(display.meshes))
        .opt("materials", nonempty(display.materials))
        .opt("accessors", nonempty(display.accessors))
        .opt("bufferViews", nonempty(bin.views))
        .opt("buffers", (!bin.data.is_empty()).then(|| json!([{ "byteLength": bin.data.len() }])))
        .done();
    let text = serde_json::to_vec(&doc)?;
    glb::assemble(&text, &bin.data)
}
