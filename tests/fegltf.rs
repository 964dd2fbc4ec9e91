//! FE-glTF: lossless round trips, the display surface, glTF conformance and hostile input.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use proptest::prelude::*;
use repose::io::fegltf::{read_glb, six_signed_volume, write_glb, FeGltfError};
use repose::model::{
    Element, ElementKind, FeModel, Material, Node, NodeSet, Part, PartKind, PartSet, Section,
    SectionKind, VerbatimBlock,
};
use serde_json::{json, Value};

// ---------------------------------------------------------------- models

const CUBE: [[f64; 3]; 8] = common::UNIT_HEX;

fn element(id: u64, part: u64, kind: ElementKind, ids: &[u64]) -> Element {
    let mut nodes = [0u64; 8];
    for (slot, &n) in nodes.iter_mut().zip(ids) {
        *slot = n;
    }
    Element {
        id,
        part,
        kind,
        nodes,
    }
}

fn part(id: u64, title: &str, kind: PartKind) -> Part {
    Part {
        id,
        title: title.into(),
        kind,
        section: id,
        material: id,
        ..Part::default()
    }
}

/// One element of every kind, each in its own place, with awkward ids and coordinates, and every
/// kind of model data.
fn every_kind() -> FeModel {
    let mut nodes = Vec::new();
    let mut add = |base: u64, dx: f64, pts: &[[f64; 3]]| {
        for (i, p) in pts.iter().enumerate() {
            nodes.push(Node {
                id: base + i as u64,
                pos: [p[0] + dx, p[1] * 0.1, p[2] - 1e-300],
            });
        }
    };
    add(1, 0.0, &CUBE); // hex 1..8
    add(
        11,
        2.0,
        &[CUBE[0], CUBE[1], CUBE[2], CUBE[3], CUBE[4], CUBE[7]],
    ); // penta 11..16
    add(21, 4.0, &[CUBE[0], CUBE[1], CUBE[3], CUBE[4]]); // tet 21..24
    add(31, 6.0, &CUBE[..4]); // quad 31..34
    add(41, 8.0, &CUBE[..3]); // tri 41..43
    add(u64::MAX - 2, 10.0, &[CUBE[0], CUBE[1], CUBE[3]]); // beam, orientation node
    nodes.push(Node {
        id: 99,
        pos: [-0.0, std::f64::consts::PI, 1.0 / 3.0],
    }); // on no element
    FeModel {
        title: Some("every kind \"quoted\" ünïcode".into()),
        nodes,
        elements: vec![
            element(1, 1, ElementKind::Hex8, &[1, 2, 3, 4, 5, 6, 7, 8]),
            element(2, 1, ElementKind::Penta6, &[11, 12, 13, 14, 15, 16]),
            element(3, 2, ElementKind::Tet4, &[21, 22, 23, 24]),
            element(4, 3, ElementKind::Quad4, &[31, 32, 33, 34]),
            element(1 << 40, 3, ElementKind::Tri3, &[41, 42, 43]),
            element(
                6,
                4,
                ElementKind::Beam2,
                &[u64::MAX - 2, u64::MAX - 1, u64::MAX],
            ),
        ],
        parts: vec![
            part(1, "Femur_R cortical", PartKind::Bone),
            part(2, "", PartKind::Flesh),
            Part {
                eosid: 3,
                hgid: 4,
                grav: 5,
                adpopt: 6,
                tmid: 7,
                ..part(3, "skin", PartKind::Skin)
            },
            part(4, "ACL ligament", PartKind::Ligament),
            part(5, "empty part", PartKind::Other),
        ],
        sections: vec![
            Section {
                id: 1,
                kind: SectionKind::Solid,
                title: None,
                elform: Some(-2),
                thickness: None,
                text: "*SECTION_SOLID\n         1         1\n".into(),
            },
            Section {
                id: 3,
                kind: SectionKind::Shell,
                title: Some("skin shell".into()),
                elform: Some(16),
                thickness: Some(0.1),
                text: "*SECTION_SHELL_TITLE\nskin shell\n$ comment\n  3  16  0.1\n".into(),
            },
            Section {
                id: 4,
                kind: SectionKind::Beam,
                title: None,
                elform: None,
                thickness: Some(f64::INFINITY),
                text: String::new(),
            },
        ],
        materials: vec![
            Material {
                id: 1,
                keyword: "*MAT_ELASTIC".into(),
                title: None,
                density: Some(2.0e-6),
                youngs_modulus: Some(15.0),
                poisson_ratio: Some(0.3),
                text: "*MAT_ELASTIC\n1,2.0e-6,15.0,0.3\n".into(),
            },
            Material {
                id: 3,
                keyword: "*MAT_RIGID_TITLE".into(),
                title: Some("rigid".into()),
                density: Some(f64::MIN_POSITIVE),
                youngs_modulus: None,
                poisson_ratio: Some(-0.0),
                text: "*MAT_RIGID_TITLE\nrigid\n\t3  1.0\r\n".into(),
            },
        ],
        node_sets: vec![
            NodeSet {
                id: 1,
                title: Some("femoral head".into()),
                attributes: [1.0, 0.5, -2.25, 1e10],
                nodes: vec![1, 2, 3],
            },
            NodeSet {
                id: 2,
                title: None,
                attributes: [0.0; 4],
                nodes: vec![],
            },
        ],
        part_sets: vec![PartSet {
            id: 7,
            title: Some("all".into()),
            attributes: [0.1, 0.2, 0.3, 0.4],
            parts: vec![1, 2, 3, 4, 5],
        }],
        verbatim: vec![
            VerbatimBlock {
                keyword: "*CONSTRAINED_JOINT_SPHERICAL_ID".into(),
                text: "*CONSTRAINED_JOINT_SPHERICAL_ID\n1\n 1 2\n".into(),
            },
            VerbatimBlock {
                keyword: "*KEYWORD".into(),
                text: "*KEYWORD\n".into(),
            },
        ],
    }
}

/// Everything a display must survive: non-finite and out-of-f32-range coordinates, a duplicate
/// node id, a dangling node, an inverted and a degenerate hex, an element of an undefined part.
fn awkward() -> FeModel {
    let mut m = every_kind();
    m.nodes[0].pos = [1e300, f64::NAN, f64::NEG_INFINITY];
    m.nodes[1].pos = [1e-320, -0.0, 3.5e38];
    m.nodes.push(Node {
        id: 3,
        pos: [5.0, 5.0, 5.0],
    });
    m.elements
        .push(element(7, 1, ElementKind::Tri3, &[1, 2, 12345]));
    m.elements
        .push(element(8, 2, ElementKind::Hex8, &[5, 6, 7, 8, 1, 2, 3, 4]));
    m.elements
        .push(element(9, 2, ElementKind::Hex8, &[1, 2, 3, 4, 5, 5, 8, 8]));
    m.elements
        .push(element(10, 77, ElementKind::Quad4, &[1, 2, 3, 4]));
    m
}

/// Two unit hexes side by side along x (a 2x1x1 block), one part.
fn two_hexes() -> FeModel {
    let mut nodes = Vec::new();
    for (i, x) in [0.0, 1.0, 2.0].into_iter().enumerate() {
        for (j, (y, z)) in [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
            .into_iter()
            .enumerate()
        {
            nodes.push(Node {
                id: (10 * i + j + 1) as u64,
                pos: [x, y, z],
            });
        }
    }
    // Node (i, j): id 10 i + j + 1; plane x = i, corners j around the yz square.
    let hex = |id: u64, i: u64| {
        let a = 10 * i;
        let b = 10 * (i + 1);
        // Bottom face n1..n4 at x = i (counter-clockwise seen from +x), top face n5..n8 at x = i + 1.
        element(
            id,
            1,
            ElementKind::Hex8,
            &[a + 1, a + 2, a + 3, a + 4, b + 1, b + 2, b + 3, b + 4],
        )
    };
    FeModel {
        nodes,
        elements: vec![hex(1, 0), hex(2, 1)],
        parts: vec![part(1, "block", PartKind::Flesh)],
        ..FeModel::default()
    }
}

fn positions(m: &FeModel) -> Vec<[f64; 3]> {
    m.nodes.iter().map(|n| n.pos).collect()
}

// ---------------------------------------------------------------- GLB surgery for the tests

/// The JSON and BIN chunks of a GLB this crate wrote.
fn split(glb: &[u8]) -> (Value, Vec<u8>) {
    let len = u32::from_le_bytes(glb[12..16].try_into().expect("4 bytes")) as usize;
    let json = serde_json::from_slice(&glb[20..20 + len]).expect("JSON chunk");
    let bin = if glb.len() > 28 + len {
        glb[28 + len..].to_vec()
    } else {
        Vec::new()
    };
    (json, bin)
}

fn assemble(json: &Value, bin: &[u8]) -> Vec<u8> {
    let mut j = serde_json::to_vec(json).expect("serialises");
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let total = 12 + 8 + j.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let mut out = Vec::new();
    for w in [0x4654_6C67u32, 2, total as u32, j.len() as u32, 0x4E4F_534A] {
        out.extend_from_slice(&w.to_le_bytes());
    }
    out.extend_from_slice(&j);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&0x004E_4942u32.to_le_bytes());
        out.extend_from_slice(bin);
    }
    out
}

/// Write, edit the JSON, reassemble, read: the error it gives.
fn read_edited(m: &FeModel, edit: impl FnOnce(&mut Value)) -> FeGltfError {
    let (mut json, bin) = split(&write_glb(m).expect("writes"));
    edit(&mut json);
    read_glb(&assemble(&json, &bin)).expect_err("the edit should make the file invalid")
}

// ---------------------------------------------------------------- round trips

#[test]
fn every_kind_round_trips_exactly_and_deterministically() {
    let m = every_kind();
    let glb = write_glb(&m).expect("writes");
    assert_eq!(read_glb(&glb).expect("reads"), m);
    assert_eq!(
        write_glb(&m.clone()).expect("writes"),
        glb,
        "writing twice must give the same bytes"
    );
    // Bit-exact coordinates, including -0.0 and subnormal-scale offsets.
    let back = read_glb(&glb).expect("reads");
    for (a, b) in m.nodes.iter().zip(&back.nodes) {
        assert_eq!(a.pos.map(f64::to_bits), b.pos.map(f64::to_bits));
    }
    assert_eq!(
        back.elements[5].nodes[2],
        u64::MAX,
        "the beam keeps its orientation node"
    );
}

#[test]
fn non_finite_values_round_trip() {
    let mut m = every_kind();
    m.nodes[0].pos = [f64::INFINITY, f64::NEG_INFINITY, 1e300];
    m.node_sets[1].attributes = [f64::INFINITY, f64::NEG_INFINITY, f64::MAX, -f64::MAX];
    let back = read_glb(&write_glb(&m).expect("writes")).expect("reads");
    assert_eq!(back, m);
    // NaN is never == itself, so compare its bits.
    m.nodes[1].pos[0] = f64::NAN;
    m.materials[0].density = Some(f64::NAN);
    let back = read_glb(&write_glb(&m).expect("writes")).expect("reads");
    assert_eq!(back.nodes[1].pos[0].to_bits(), f64::NAN.to_bits());
    assert!(back.materials[0].density.is_some_and(f64::is_nan));
}

#[test]
fn awkward_model_round_trips() {
    let m = awkward();
    let back = read_glb(&write_glb(&m).expect("writes")).expect("reads");
    // NaN != NaN, so compare the debug text and the coordinate bits.
    assert_eq!(format!("{back:?}"), format!("{m:?}"));
    for (a, b) in m.nodes.iter().zip(&back.nodes) {
        assert_eq!(a.pos.map(f64::to_bits), b.pos.map(f64::to_bits));
    }
}

#[test]
fn small_models_round_trip() {
    let empty = FeModel::default();
    let only_nodes = FeModel {
        nodes: vec![Node {
            id: 5,
            pos: [1.0, 2.0, 3.0],
        }],
        ..FeModel::default()
    };
    let beams_only = FeModel {
        nodes: vec![
            Node {
                id: 1,
                pos: [0.0; 3],
            },
            Node {
                id: 2,
                pos: [1.0, 0.0, 0.0],
            },
        ],
        elements: vec![element(1, 1, ElementKind::Beam2, &[1, 2])],
        parts: vec![part(1, "beam", PartKind::Other)],
        ..FeModel::default()
    };
    let dangling = FeModel {
        elements: vec![element(1, 9, ElementKind::Tri3, &[1, 2, 3])],
        ..FeModel::default()
    };
    for m in [empty, only_nodes, beams_only, dangling, two_hexes()] {
        let glb = write_glb(&m).expect("writes");
        assert_eq!(read_glb(&glb).expect("reads"), m);
    }
}

// ---------------------------------------------------------------- the surface

/// The triangles of every TRIANGLES primitive in the file, and the positions, through the gltf crate.
/// Positions, triangles and normals as a glTF client sees them.
struct FileSurface {
    pos: Vec<[f64; 3]>,
    tris: Vec<[u32; 3]>,
    nrm: Vec<[f32; 3]>,
}

fn file_surface(glb: &[u8]) -> FileSurface {
    let g = gltf::Gltf::from_slice(glb).expect("the gltf crate opens the file");
    let bin = g.blob.as_deref().expect("GLB binary chunk");
    let mut tris = Vec::new();
    let mut pos = Vec::new();
    let mut nrm = Vec::new();
    for mesh in g.meshes() {
        for p in mesh.primitives() {
            let r = p.reader(|_| Some(bin));
            pos = r
                .read_positions()
                .expect("POSITION")
                .map(|p| p.map(f64::from))
                .collect();
            nrm = r.read_normals().expect("NORMAL").collect();
            if p.mode() == gltf::mesh::Mode::Triangles {
                let ix: Vec<u32> = r.read_indices().expect("indices").into_u32().collect();
                tris.extend(ix.chunks_exact(3).map(|t| [t[0], t[1], t[2]]));
            }
        }
    }
    FileSurface { pos, tris, nrm }
}

#[test]
fn two_hex_block_has_ten_outward_boundary_quads() {
    let m = two_hexes();
    let glb = write_glb(&m).expect("writes");
    let FileSurface { pos, tris, .. } = file_surface(&glb);
    assert_eq!(
        tris.len(),
        20,
        "10 boundary quads, 2 triangles each; the shared face is dropped"
    );
    let volume = six_signed_volume(&pos, &tris) / 6.0;
    assert!(
        (volume - 2.0).abs() < 1e-6,
        "closed, outward surface encloses the model volume: {volume}"
    );
    // No triangle on the shared face x = 1.
    assert!(tris
        .iter()
        .all(|t| !t.iter().all(|&i| pos[i as usize][0] == 1.0)));
}

#[test]
fn surface_is_per_part() {
    let mut m = two_hexes();
    m.elements[1].part = 2;
    m.parts.push(part(2, "second", PartKind::Bone));
    let FileSurface { pos, tris, .. } = file_surface(&write_glb(&m).expect("writes"));
    assert_eq!(tris.len(), 24, "each part is closed on its own");
    assert!((six_signed_volume(&pos, &tris) / 6.0 - 2.0).abs() < 1e-6);
}

#[test]
fn every_solid_kind_is_drawn_outward() {
    let m = every_kind();
    let FileSurface { pos, tris, nrm } = file_surface(&write_glb(&m).expect("writes"));
    assert_eq!(
        pos.len(),
        m.nodes.len(),
        "one POSITION accessor over every node"
    );
    assert_eq!(nrm.len(), m.nodes.len());
    for n in &nrm {
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-6, "unit normals: {n:?}");
    }
    // Solids: hex (1) + penta (1/2) + tet (1/6), scaled by 0.1 in y. Shells add no volume as
    // long as they are flat in z = 0 (their triangles' signed volume is zero there, up to the z shift).
    let solids: Vec<[u32; 3]> = tris
        .into_iter()
        .filter(|t| t.iter().all(|&i| pos[i as usize][0] < 5.5))
        .collect();
    let v = six_signed_volume(&pos, &solids) / 6.0;
    assert!((v - 0.1 * (1.0 + 0.5 + 1.0 / 6.0)).abs() < 1e-6, "{v}");
}

#[test]
fn gltf_crate_sees_meshes_named_after_parts_and_kind_materials() {
    let g = gltf::Gltf::from_slice(&write_glb(&every_kind()).expect("writes")).expect("opens");
    let names: Vec<_> = g
        .meshes()
        .map(|m| m.name().unwrap_or("").to_owned())
        .collect();
    assert_eq!(
        names,
        ["Femur_R cortical", "part 2", "skin", "ACL ligament"]
    );
    let materials: Vec<_> = g
        .materials()
        .map(|m| m.name().unwrap_or("").to_owned())
        .collect();
    assert_eq!(materials, ["bone", "flesh", "skin", "ligament"]);
    let semantics: Vec<_> = g
        .meshes()
        .next()
        .expect("mesh")
        .primitives()
        .next()
        .expect("primitive")
        .attributes()
        .map(|(s, a)| (s, a.index()))
        .collect();
    assert!(semantics.contains(&(gltf::Semantic::Positions, 0)));
    assert!(semantics.contains(&(gltf::Semantic::Normals, 1)));
    let lines = g
        .meshes()
        .nth(3)
        .expect("ligament")
        .primitives()
        .map(|p| p.mode())
        .collect::<Vec<_>>();
    assert_eq!(lines, [gltf::mesh::Mode::Lines]);
}

// ---------------------------------------------------------------- plain glTF

#[test]
fn fe_gltf_without_extras_imports_its_surface_as_tri3() {
    let m = two_hexes();
    let (mut json, bin) = split(&write_glb(&m).expect("writes"));
    json["asset"]
        .as_object_mut()
        .expect("asset")
        .remove("extras");
    let plain = read_glb(&assemble(&json, &bin)).expect("imports");
    assert_eq!(plain.nodes.len(), 12);
    assert_eq!(plain.parts.len(), 1);
    assert_eq!(plain.parts[0].title, "block");
    assert_eq!(plain.parts[0].kind, PartKind::Other);
    assert_eq!(plain.count(ElementKind::Tri3), 20);
    assert_eq!(
        plain.nodes.iter().map(|n| n.id).collect::<Vec<_>>(),
        (1..=12).collect::<Vec<_>>()
    );
    let tris: Vec<[u32; 3]> = plain
        .elements
        .iter()
        .map(|e| [0, 1, 2].map(|k| (e.nodes[k] - 1) as u32))
        .collect();
    assert!((six_signed_volume(&positions(&plain), &tris) / 6.0 - 2.0).abs() < 1e-6);
}

/// A glTF from "another tool": two meshes, u16 indices, a strided shared POSITION, a strip.
fn foreign_gltf() -> (Value, Vec<u8>) {
    let mut bin = Vec::new();
    // 4 vertices, stride 16 (a float of padding after each).
    for p in [
        [0.0f32, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ] {
        for c in p.into_iter().chain([9.0]) {
            bin.extend_from_slice(&c.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    for i in [0u8, 1, 3, 2, 2, 0] {
        bin.push(i);
    }
    bin.extend_from_slice(&[0, 0]);
    let json = json!({
        "asset": { "version": "2.0", "generator": "another tool" },
        "buffers": [{ "byteLength": bin.len() }],
        "bufferViews": [
            { "buffer": 0, "byteOffset": 0, "byteLength": 64, "byteStride": 16 },
            { "buffer": 0, "byteOffset": 64, "byteLength": 12 },
            { "buffer": 0, "byteOffset": 76, "byteLength": 6 },
        ],
        "accessors": [
            { "bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0,0,0], "max": [1,1,0] },
            { "bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR" },
            { "bufferView": 2, "componentType": 5121, "count": 6, "type": "SCALAR" },
        ],
        "meshes": [
            { "name": "square", "primitives": [{ "attributes": { "POSITION": 0 }, "indices": 1 }] },
            { "primitives": [
                { "attributes": { "POSITION": 0 }, "indices": 2, "mode": 5 },
                { "attributes": { "POSITION": 0 }, "mode": 0 },
            ] },
        ],
    });
    (json, bin)
}

#[test]
fn a_foreign_glb_imports_as_tri3_parts() {
    let (json, bin) = foreign_gltf();
    let m = read_glb(&assemble(&json, &bin)).expect("imports");
    assert_eq!(
        m.nodes.len(),
        4,
        "primitives sharing a POSITION accessor share nodes"
    );
    assert_eq!(m.nodes[2].pos, [1.0, 1.0, 0.0]);
    assert_eq!(
        m.parts.iter().map(|p| p.title.as_str()).collect::<Vec<_>>(),
        ["square", "mesh 1 0"]
    );
    assert_eq!(m.elements.iter().filter(|e| e.part == 1).count(), 2);
    // The strip 0 1 3 2 2 0 gives (0 1 3), (3 1 2) and two degenerate triangles, which are dropped.
    let strip: Vec<_> = m
        .elements
        .iter()
        .filter(|e| e.part == 2)
        .map(|e| e.node_ids().to_vec())
        .collect();
    assert_eq!(strip, [vec![1, 2, 4], vec![4, 2, 3]]);
    assert!(m.elements.iter().all(|e| e.kind == ElementKind::Tri3));
    assert!(m.validate().is_clean(), "{:?}", m.validate());
}

#[test]
fn a_gltf_with_a_data_uri_imports() {
    let (mut json, bin) = foreign_gltf();
    const B64: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in bin.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..=c.len() {
            s.push(B64[(n >> (18 - 6 * k) & 63) as usize] as char);
        }
        s.push_str(&"=".repeat(3 - c.len()));
    }
    json["buffers"][0]["uri"] = format!("data:application/octet-stream;base64,{s}").into();
    let m = read_glb(&serde_json::to_vec(&json).expect("json")).expect("imports .gltf text");
    assert_eq!(m.count(ElementKind::Tri3), 4);
}

#[test]
fn aliased_accessors_cannot_blow_up_the_import() {
    let (mut json, bin) = foreign_gltf();
    let position = json["accessors"][0].clone();
    json["accessors"] = Value::Array(vec![position; 5000]);
    let primitives: Vec<Value> = (0..5000)
        .map(|i| json!({ "attributes": { "POSITION": i } }))
        .collect();
    json["meshes"] = json!([{ "primitives": primitives }]);
    let e = read_glb(&assemble(&json, &bin)).expect_err("budget");
    assert!(e.to_string().contains("aliased accessors"), "{e}");
}

#[test]
fn a_foreign_index_out_of_range_is_an_error_with_its_path() {
    let (json, mut bin) = foreign_gltf();
    bin[64] = 7;
    let e = read_glb(&assemble(&json, &bin)).expect_err("index 7 of 4 vertices");
    assert!(
        e.to_string().starts_with("meshes[0].primitives[0].indices"),
        "{e}"
    );
}

// ---------------------------------------------------------------- bad input

#[test]
fn every_truncation_is_an_error() {
    let glb = write_glb(&two_hexes()).expect("writes");
    for len in 0..glb.len() {
        assert!(read_glb(&glb[..len]).is_err(), "prefix of {len} bytes");
    }
}

#[test]
fn flipped_bytes_never_panic() {
    let glb = write_glb(&every_kind()).expect("writes");
    for i in 0..glb.len() {
        for mask in [0x01u8, 0x80, 0xFF] {
            let mut b = glb.clone();
            b[i] ^= mask;
            let _ = read_glb(&b);
        }
    }
}

#[test]
fn wrong_magic_and_version() {
    let mut glb = write_glb(&two_hexes()).expect("writes");
    glb[0] = b'X';
    assert!(matches!(read_glb(&glb), Err(FeGltfError::NotGltf { .. })));
    let mut glb = write_glb(&two_hexes()).expect("writes");
    glb[4] = 1;
    assert!(matches!(
        read_glb(&glb),
        Err(FeGltfError::GlbVersion { version: 1 })
    ));
    assert!(read_glb(b"").is_err());
    assert!(read_glb(b"{ not json").is_err());
}

#[test]
fn bad_extras_name_their_path() {
    let m = every_kind();
    fn r(j: &mut Value) -> &mut Value {
        &mut j["asset"]["extras"]["repose"]
    }
    type Edit = Box<dyn FnOnce(&mut Value)>;
    let cases: Vec<(Edit, &str)> = vec![
        (
            Box::new(|j| r(j)["version"] = 2.into()),
            "asset.extras.repose.version is version 2",
        ),
        (
            Box::new(|j| r(j)["version"] = "1".into()),
            "asset.extras.repose.version should be a non-negative integer",
        ),
        (
            Box::new(|j| {
                r(j).as_object_mut().expect("obj").remove("nodes");
            }),
            "asset.extras.repose.nodes is missing",
        ),
        (
            Box::new(|j| r(j)["nodes"]["count"] = 1000.into()),
            "asset.extras.repose.nodes.ids: bufferView",
        ),
        (
            Box::new(|j| r(j)["parts"][2]["title"] = 3.into()),
            "asset.extras.repose.parts[2].title should be a string",
        ),
        (
            Box::new(|j| r(j)["parts"][0]["kind"] = "muscle".into()),
            "asset.extras.repose.parts[0].kind: is not one of",
        ),
        (
            Box::new(|j| r(j)["materials"][1]["density"] = json!([1])),
            "asset.extras.repose.materials[1].density should be a number",
        ),
        (
            Box::new(|j| r(j)["node_sets"][0]["nodes"][1] = (-1).into()),
            "asset.extras.repose.node_sets[0].nodes[1] should be",
        ),
        (
            Box::new(|j| r(j)["part_sets"][0]["attributes"] = json!([1, 2])),
            "asset.extras.repose.part_sets[0].attributes: has 2 values",
        ),
        (
            Box::new(|j| r(j)["sections"][0]["kind"] = "thick".into()),
            "asset.extras.repose.sections[0].kind: is not one of",
        ),
        (
            Box::new(|j| {
                r(j)["verbatim"][0]
                    .as_object_mut()
                    .expect("obj")
                    .remove("text");
            }),
            "asset.extras.repose.verbatim[0].text is missing",
        ),
        (
            Box::new(|j| r(j)["elements"]["kinds"] = 99.into()),
            "asset.extras.repose.elements.kinds: bufferView 99 does not exist",
        ),
        (
            Box::new(|j| r(j)["elements"] = json!([])),
            "asset.extras.repose.elements should be an object",
        ),
        (
            Box::new(|j| j["bufferViews"][4]["byteOffset"] = 1_000_000.into()),
            "runs past the end of its buffer",
        ),
        (
            Box::new(|j| j["bufferViews"][4]["byteLength"] = u64::MAX.into()),
            "runs past the end of its buffer",
        ),
        (
            Box::new(|j| j["bufferViews"][4]["buffer"] = 3.into()),
            "neither the GLB binary chunk nor a data: URI",
        ),
        (
            Box::new(|j| {
                j.as_object_mut().expect("obj").remove("bufferViews");
            }),
            "bufferViews is missing",
        ),
    ];
    assert!(cases.len() >= 17);
    for (edit, expected) in cases {
        let e = read_edited(&m, edit).to_string();
        assert!(e.contains(expected), "expected {expected:?} in {e:?}");
    }
}

#[test]
fn a_bad_kind_code_names_the_element() {
    let m = every_kind();
    let (json, mut bin) = split(&write_glb(&m).expect("writes"));
    let view = json["asset"]["extras"]["repose"]["elements"]["kinds"]
        .as_u64()
        .expect("kinds view") as usize;
    let offset = json["bufferViews"][view]["byteOffset"]
        .as_u64()
        .expect("offset") as usize;
    bin[offset + 4] = 6;
    let e = read_glb(&assemble(&json, &bin)).expect_err("kind 6");
    assert_eq!(
        e.to_string(),
        "asset.extras.repose.elements.kinds[4]: element kind code 6 is not one of 0..=5"
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn random_mutations_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..16),
        cut in any::<prop::sample::Index>(),
        truncate in any::<bool>(),
    ) {
        let mut glb = write_glb(&every_kind()).expect("writes");
        for (at, byte) in edits {
            let i = at.index(glb.len());
            glb[i] = byte;
        }
        if truncate {
            glb.truncate(cut.index(glb.len()));
        }
        let _ = read_glb(&glb);
    }

    #[test]
    fn random_foreign_mutations_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
    ) {
        let (json, bin) = foreign_gltf();
        let mut glb = assemble(&json, &bin);
        for (at, byte) in edits {
            let i = at.index(glb.len());
            glb[i] = byte;
        }
        let _ = read_glb(&glb);
    }

    #[test]
    fn random_json_edits_never_panic(path in 0usize..400, foreign in any::<bool>(), value in prop_oneof![
        Just(json!(null)), Just(json!(-1)), Just(json!(u64::MAX)), Just(json!("x")), Just(json!([])),
        Just(json!({})), Just(json!(1e300)), Just(json!(3)), Just(json!(0)), Just(json!(16)),
    ]) {
        let (mut json, bin) = if foreign { foreign_gltf() } else { split(&write_glb(&every_kind()).expect("writes")) };
        // Replace the path-th scalar or container found in a depth-first walk.
        fn walk(v: &mut Value, n: &mut usize, target: usize, new: &Value) -> bool {
            if *n == target {
                *v = new.clone();
                return true;
            }
            *n += 1;
            match v {
                Value::Object(o) => o.values_mut().any(|c| walk(c, n, target, new)),
                Value::Array(a) => a.iter_mut().any(|c| walk(c, n, target, new)),
                _ => false,
            }
        }
        let mut n = 0;
        walk(&mut json, &mut n, path, &value);
        let _ = read_glb(&assemble(&json, &bin));
    }
}

// ---------------------------------------------------------------- the Khronos validator

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// Run `scripts/validate-gltf.mjs` on files; panics (fails the test) when the validator is missing.
fn validate(files: &[PathBuf]) -> (bool, String) {
    assert!(
        repo().join("node_modules/gltf-validator").is_dir(),
        "node_modules/gltf-validator is missing: run `npm ci` in {} (the validator is pinned in package.json)",
        repo().display()
    );
    let out = Command::new("node")
        .arg(repo().join("scripts/validate-gltf.mjs"))
        .args(files)
        .current_dir(repo())
        .output()
        .expect("`node` must be installed to run the glTF validator (then `npm ci`)");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.success(), text)
}

pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("repose-fegltf-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

#[test]
fn khronos_validator_reports_no_errors() {
    let dir = temp_dir("validator");
    let (foreign_json, foreign_bin) = foreign_gltf();
    let mut files = Vec::new();
    for (name, bytes) in [
        ("every-kind.glb", write_glb(&every_kind()).expect("writes")),
        ("two-hexes.glb", write_glb(&two_hexes()).expect("writes")),
        ("awkward.glb", write_glb(&awkward()).expect("writes")),
        ("empty.glb", write_glb(&FeModel::default()).expect("writes")),
        ("foreign.glb", assemble(&foreign_json, &foreign_bin)),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, bytes).expect("write temp file");
        files.push(path);
    }
    let (ok, report) = validate(&files);
    println!("{report}");
    assert!(ok, "the validator found errors:\n{report}");
    assert_eq!(
        report.matches(": 0 errors, 0 warnings").count(),
        files.len(),
        "{report}"
    );

    // Negative control: the harness does see errors (normals of length 2 in bufferView 1).
    let (json, mut bin) = split(&write_glb(&two_hexes()).expect("writes"));
    let nrm = json["bufferViews"][1]["byteOffset"]
        .as_u64()
        .expect("offset") as usize;
    bin[nrm..nrm + 4].copy_from_slice(&2.0f32.to_le_bytes());
    let broken = dir.join("broken-normal.glb");
    std::fs::write(&broken, assemble(&json, &bin)).expect("write temp file");
    let (ok, report) = validate(std::slice::from_ref(&broken));
    assert!(
        !ok && report.contains("ACCESSOR_VECTOR3_NON_UNIT"),
        "{report}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------- the VIVA+ shoe deck

const VIVA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/data/vivaplus");

fn viva_shoes() -> FeModel {
    let path = format!("{VIVA}/vivaplus-shoes-standing.k");
    let bytes = std::fs::read(&path).unwrap_or_else(|e| {
        panic!("{path}: {e} (the shared VIVA+ data must be beside the checkout)")
    });
    let mut loader = |p: &str| std::fs::read(p).ok();
    repose::io::keyword::read_model(&path, bytes, &mut loader).expect("the shoe deck reads")
}

#[test]
fn other_viva_decks_round_trip_and_validate() {
    let dir = temp_dir("viva-other");
    let mut files = Vec::new();
    let names = [
        "vivaplus-materials.k",
        "vivaplus-joints.k",
        "vivaplus-50F-standing_reference_points.k",
    ];
    for name in names {
        let path = format!("{VIVA}/{name}");
        let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        let mut no_includes = |_: &str| None;
        let m = repose::io::keyword::read_model(&path, bytes, &mut no_includes).expect("reads");
        let glb = write_glb(&m).expect("writes");
        assert_eq!(read_glb(&glb).expect("reads"), m, "{name}");
        let out = dir.join(name.replace(".k", ".glb"));
        std::fs::write(&out, &glb).expect("write temp file");
        files.push(out);
    }
    let (ok, report) = validate(&files);
    println!("{report}");
    assert!(ok, "{report}");
    assert_eq!(
        report.matches(": 0 errors, 0 warnings").count(),
        names.len(),
        "{report}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn unknown_extras_keys_are_ignored() {
    let m = every_kind();
    let (mut json, bin) = split(&write_glb(&m).expect("writes"));
    json["asset"]["extras"]["repose"]["binding"] = json!({ "segments": { "femur_r": [1] } });
    json["asset"]["extras"]["repose"]["blend_table"] = json!({ "count": 0 });
    json["asset"]["extras"]["other_tool"] = json!(true);
    assert_eq!(read_glb(&assemble(&json, &bin)).expect("reads"), m);
}

#[test]
fn attachments_such_as_a_binding_travel_with_the_model() {
    let m = every_kind();
    let mut att = repose::io::fegltf::Attachments::new();
    att.insert(
        "binding".into(),
        json!({ "version": 1, "segments": { "femur_r": { "parts": [1] } } }),
    );
    let glb = repose::io::fegltf::write_glb_with(&m, &att).expect("writes");
    let (back, back_att) = repose::io::fegltf::read_glb_with(&glb).expect("reads");
    assert_eq!((back, back_att), (m.clone(), att));
    assert_eq!(
        repose::io::fegltf::read_glb_with(&write_glb(&m).expect("writes"))
            .expect("reads")
            .1
            .len(),
        0
    );
    let mut clash = repose::io::fegltf::Attachments::new();
    clash.insert("nodes".into(), json!([]));
    let e = repose::io::fegltf::write_glb_with(&m, &clash).expect_err("reserved key");
    assert!(
        e.to_string().starts_with("asset.extras.repose.nodes"),
        "{e}"
    );
}

/// Volume enclosed by the parts' surfaces, summed over parts.
fn surface_volume(m: &FeModel) -> f64 {
    let pos = positions(m);
    repose::io::fegltf::part_surfaces(m)
        .iter()
        .map(|s| six_signed_volume(&pos, &s.triangles) / 6.0)
        .sum()
}

#[test]
fn viva_shoes_round_trip_and_validate() {
    let m = viva_shoes();
    assert_eq!(m.nodes.len(), 5298);
    assert_eq!(m.count(ElementKind::Hex8), 1884);
    assert_eq!(m.count(ElementKind::Penta6), 156);
    let glb = write_glb(&m).expect("writes");
    assert_eq!(
        read_glb(&glb).expect("reads"),
        m,
        "deck -> glb -> model is lossless"
    );
    assert_eq!(write_glb(&m).expect("writes"), glb);

    // The per-part outer surface of the solids encloses exactly the solids' volume: compare with
    // the model split into one part per solid element (every face then on the surface).
    let solids = FeModel {
        elements: m
            .elements
            .iter()
            .filter(|e| e.kind.is_solid())
            .copied()
            .collect(),
        ..m.clone()
    };
    let split = FeModel {
        elements: solids
            .elements
            .iter()
            .map(|e| Element { part: e.id, ..*e })
            .collect(),
        parts: solids
            .elements
            .iter()
            .map(|e| part(e.id, "", PartKind::Other))
            .collect(),
        ..solids.clone()
    };
    let (whole, pieces) = (surface_volume(&solids), surface_volume(&split));
    assert!(
        pieces > 0.0 && ((whole - pieces) / pieces).abs() < 1e-9,
        "{whole} vs {pieces}"
    );

    let dir = temp_dir("viva");
    let path = dir.join("vivaplus-shoes-standing.glb");
    std::fs::write(&path, &glb).expect("write temp file");
    let (ok, report) = validate(std::slice::from_ref(&path));
    println!("{report}");
    assert!(ok && report.contains(": 0 errors, 0 warnings"), "{report}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------- random models

fn any_text() -> impl Strategy<Value = String> {
    prop_oneof![Just(String::new()), "[ -~\n\täé*$]{0,40}".prop_map(|s| s)]
}

fn any_float() -> impl Strategy<Value = f64> {
    // Every finite bit pattern, plus the awkward ones; NaN is left out because it breaks `==`.
    prop_oneof![
        any::<u64>()
            .prop_map(f64::from_bits)
            .prop_filter("not NaN", |x| !x.is_nan()),
        Just(-0.0),
        Just(f64::INFINITY),
        Just(f64::MIN_POSITIVE / 3.0),
        -1e4..1e4f64,
    ]
}

fn any_model() -> impl Strategy<Value = FeModel> {
    let node =
        (0u64..40, proptest::array::uniform3(any_float())).prop_map(|(id, pos)| Node { id, pos });
    let kind = proptest::sample::select(ElementKind::ALL.to_vec());
    let element = (
        any::<u64>(),
        0u64..6,
        kind,
        proptest::array::uniform8(0u64..45),
    )
        .prop_map(|(id, part, kind, nodes)| Element {
            id,
            part,
            kind,
            nodes,
        });
    let part_kind = proptest::sample::select(PartKind::ALL.to_vec());
    let part = (
        0u64..6,
        any_text(),
        part_kind,
        proptest::array::uniform7(any::<u64>()),
    )
        .prop_map(|(id, title, kind, f)| Part {
            id,
            title,
            kind,
            section: f[0],
            material: f[1],
            eosid: f[2],
            hgid: f[3],
            grav: f[4],
            adpopt: f[5],
            tmid: f[6],
        });
    let section_kind = proptest::sample::select(vec![
        SectionKind::Shell,
        SectionKind::Solid,
        SectionKind::Beam,
    ]);
    let section = (
        any::<u64>(),
        section_kind,
        proptest::option::of(any_text()),
        proptest::option::of(any::<i64>()),
        proptest::option::of(any_float()),
        any_text(),
    )
        .prop_map(|(id, kind, title, elform, thickness, text)| Section {
            id,
            kind,
            title,
            elform,
            thickness,
            text,
        });
    let material = (
        any::<u64>(),
        any_text(),
        proptest::option::of(any_text()),
        proptest::array::uniform3(proptest::option::of(any_float())),
        any_text(),
    )
        .prop_map(|(id, keyword, title, p, text)| Material {
            id,
            keyword,
            title,
            density: p[0],
            youngs_modulus: p[1],
            poisson_ratio: p[2],
            text,
        });
    let ids = proptest::collection::vec(any::<u64>(), 0..5);
    let node_set = (
        any::<u64>(),
        proptest::option::of(any_text()),
        proptest::array::uniform4(any_float()),
        ids.clone(),
    )
        .prop_map(|(id, title, attributes, nodes)| NodeSet {
            id,
            title,
            attributes,
            nodes,
        });
    let part_set = (
        any::<u64>(),
        proptest::option::of(any_text()),
        proptest::array::uniform4(any_float()),
        ids,
    )
        .prop_map(|(id, title, attributes, parts)| PartSet {
            id,
            title,
            attributes,
            parts,
        });
    let verbatim =
        (any_text(), any_text()).prop_map(|(keyword, text)| VerbatimBlock { keyword, text });
    (
        proptest::option::of(any_text()),
        proptest::collection::vec(node, 0..30),
        proptest::collection::vec(element, 0..30),
        proptest::collection::vec(part, 0..5),
        (
            proptest::collection::vec(section, 0..3),
            proptest::collection::vec(material, 0..3),
            proptest::collection::vec(node_set, 0..3),
            proptest::collection::vec(part_set, 0..3),
            proptest::collection::vec(verbatim, 0..3),
        ),
    )
        .prop_map(
            |(
                title,
                nodes,
                elements,
                parts,
                (sections, materials, node_sets, part_sets, verbatim),
            )| FeModel {
                title,
                nodes,
                elements,
                parts,
                sections,
                materials,
                node_sets,
                part_sets,
                verbatim,
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    /// Any model, however inconsistent (duplicate ids, dangling nodes, degenerate elements, extreme
    /// floats), comes back exactly, and the display part stays valid glTF for the gltf crate.
    #[test]
    fn any_model_round_trips(m in any_model()) {
        let glb = write_glb(&m).expect("writes");
        prop_assert_eq!(read_glb(&glb).expect("reads"), m.clone());
        prop_assert_eq!(write_glb(&m).expect("writes"), glb.clone());
        let g = gltf::Gltf::from_slice(&glb).expect("the gltf crate opens it");
        for mesh in g.meshes() {
            for p in mesh.primitives() {
                let r = p.reader(|_| g.blob.as_deref());
                prop_assert!(r.read_normals().expect("normals").all(|n| ((n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt() - 1.0).abs() < 1e-5));
            }
        }
    }
}
