//! The source data: the Anny skin (OBJ) and the joint centres of its rig (JSON), as bytes, mapped to
//! the project frame (mm, Z up, X anterior, Y to the body's left) and made exactly left-right
//! symmetric.
//!
//! Frames, verified by overlaying the joints on the skin (`docs/reference-body.md`): the OBJ is in
//! metres, Y up, the face towards +Z and the body's left at +X; the rig is Blender's (x, y, z) =
//! OBJ (x, -z, y). The project frame is therefore (X, Y, Z) = 1000 * (obj_z, obj_x, obj_y) and
//! 1000 * (-rig_y, rig_x, rig_z), then shifted so that the soles touch Z = 0.

use std::collections::{BTreeMap, HashMap};

use super::geom::{mirror_y, V3};
use super::BodyError;

/// Named points (rig bone heads or tails), project frame.
pub type PointMap = BTreeMap<String, V3>;

/// The skin: a closed triangle surface, project frame.
#[derive(Clone, Debug)]
pub struct Skin {
    pub vertices: Vec<V3>,
    pub triangles: Vec<[u32; 3]>,
}

/// The skin and the joint centres (bone heads and tails by rig bone name), project frame.
#[derive(Clone, Debug)]
pub struct Source {
    pub skin: Skin,
    pub heads: BTreeMap<String, V3>,
    pub tails: BTreeMap<String, V3>,
}

fn obj_to_project(p: V3) -> V3 {
    [p[2] * 1000.0, p[0] * 1000.0, p[1] * 1000.0]
}

fn rig_to_project(p: V3) -> V3 {
    [-p[1] * 1000.0, p[0] * 1000.0, p[2] * 1000.0]
}

/// Parse a Wavefront OBJ: `v x y z` and `f a b c [d ...]` lines (polygons fanned into triangles,
/// `a/b/c` and negative indices accepted); everything else is ignored.
pub fn parse_obj(bytes: &[u8]) -> Result<Skin, BodyError> {
    let text = std::str::from_utf8(bytes).map_err(|_| BodyError::Obj {
        line: 0,
        reason: "not UTF-8 text".into(),
    })?;
    let mut vertices = Vec::new();
    let mut triangles = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let err = |reason: &str| BodyError::Obj {
            line: line_no,
            reason: reason.into(),
        };
        let mut it = line.split_whitespace();
        match it.next() {
            Some("v") => {
                let mut p = [0.0; 3];
                for c in &mut p {
                    *c = it
                        .next()
                        .and_then(|s| s.parse::<f64>().ok())
                        .filter(|x| x.is_finite())
                        .ok_or_else(|| err("a vertex needs three finite coordinates"))?;
                }
                vertices.push(p);
            }
            Some("f") => {
                let mut idx = Vec::new();
                for tok in it {
                    let first = tok.split('/').next().unwrap_or("");
                    let v: i64 = first.parse().map_err(|_| err("bad face index"))?;
                    let n = vertices.len() as i64;
                    let k = if v > 0 { v - 1 } else { n + v };
                    if k < 0 || k >= n {
                        return Err(err("face index out of range"));
                    }
                    idx.push(k as u32);
                }
                if idx.len() < 3 {
                    return Err(err("a face needs at least three vertices"));
                }
                for w in 1..idx.len() - 1 {
                    triangles.push([idx[0], idx[w], idx[w + 1]]);
                }
            }
            _ => {}
        }
    }
    if triangles.is_empty() {
        return Err(BodyError::Obj {
            line: 0,
            reason: "no faces".into(),
        });
    }
    Ok(Skin {
        vertices,
        triangles,
    })
}

/// Parse the rig: for every bone, `head.default_position` and `tail.default_position`.
pub fn parse_rig(bytes: &[u8]) -> Result<(PointMap, PointMap), BodyError> {
    let v: serde_json::Value =
        serde_json::from_slice(bytes).map_err(|e| BodyError::Rig(e.to_string()))?;
    let bones = v
        .as_object()
        .ok_or_else(|| BodyError::Rig("the rig is not a JSON object".into()))?;
    let mut heads = BTreeMap::new();
    let mut tails = BTreeMap::new();
    for (name, bone) in bones {
        let get = |end: &str| -> Option<V3> {
            let a = bone.get(end)?.get("default_position")?.as_array()?;
            let mut p = [0.0; 3];
            for (c, x) in p.iter_mut().zip(a) {
                *c = x.as_f64().filter(|x| x.is_finite())?;
            }
            (a.len() == 3).then_some(p)
        };
        if let Some(h) = get("head") {
            heads.insert(name.clone(), rig_to_project(h));
        }
        if let Some(t) = get("tail") {
            tails.insert(name.clone(), rig_to_project(t));
        }
    }
    Ok((heads, tails))
}

/// Make a point map exactly symmetric: `x.L` and `x.R` become mirror images (their mean), points
/// without a side move onto the midplane.
fn symmetrise_points(points: &mut BTreeMap<String, V3>) {
    let names: Vec<String> = points.keys().cloned().collect();
    for name in names {
        if let Some(base) = name.strip_suffix(".L") {
            let r = format!("{base}.R");
            if let (Some(&l), Some(&rp)) = (points.get(&name), points.get(&r)) {
                let m = mirror_y(rp);
                let avg = [
                    (l[0] + m[0]) / 2.0,
                    (l[1] + m[1]) / 2.0,
                    (l[2] + m[2]) / 2.0,
                ];
                points.insert(name.clone(), avg);
                points.insert(r, mirror_y(avg));
            }
        } else if !name.ends_with(".R") {
            if let Some(p) = points.get_mut(&name) {
                p[1] = 0.0;
            }
        }
    }
}

/// Make the skin exactly symmetric: each vertex and its mirror image (matched to 0.5 mm) become
/// exact mirrors; a vertex within 0.5 mm of the midplane moves onto it.
fn symmetrise_skin(skin: &mut Skin) -> Result<(), BodyError> {
    let key = |p: V3| {
        [
            (p[0] * 2.0).round() as i64,
            (p[1] * 2.0).round() as i64,
            (p[2] * 2.0).round() as i64,
        ]
    };
    let mut by_key: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (i, &p) in skin.vertices.iter().enumerate() {
        by_key.entry(key(p)).or_default().push(i);
    }
    let find = |p: V3| -> Option<usize> {
        let k = key(p);
        let mut best: Option<(f64, usize)> = None;
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    let kk = [k[0] + dx, k[1] + dy, k[2] + dz];
                    for &j in by_key.get(&kk).map(Vec::as_slice).unwrap_or(&[]) {
                        let d = super::geom::dist(skin.vertices[j], p);
                        if d < 0.5 && best.is_none_or(|(bd, bj)| (d, j) < (bd, bj)) {
                            best = Some((d, j));
                        }
                    }
                }
            }
        }
        best.map(|(_, j)| j)
    };
    let mut out = skin.vertices.clone();
    let mut partner = vec![0usize; skin.vertices.len()];
    for (i, &p) in skin.vertices.iter().enumerate() {
        partner[i] = find(mirror_y(p)).ok_or(BodyError::NotSymmetric { vertex: i })?;
    }
    // Left and midplane vertices: the mean of the vertex and its partner's mirror image.
    for (i, &p) in skin.vertices.iter().enumerate() {
        if p[1] >= 0.0 {
            let m = mirror_y(skin.vertices[partner[i]]);
            let mut avg = [
                (p[0] + m[0]) / 2.0,
                (p[1] + m[1]) / 2.0,
                (p[2] + m[2]) / 2.0,
            ];
            if partner[i] == i || avg[1].abs() < 0.25 {
                avg[1] = 0.0;
            }
            out[i] = avg;
        }
    }
    // Right vertices: the exact mirror image of their left partner.
    for (i, &p) in skin.vertices.iter().enumerate() {
        if p[1] < 0.0 {
            let j = partner[i];
            if skin.vertices[j][1] >= 0.0 {
                out[i] = mirror_y(out[j]);
            } else {
                out[i][1] = 0.0;
            }
        }
    }
    skin.vertices = out;
    Ok(())
}

/// Read the skin OBJ and the rig JSON (bytes) into the project frame, symmetric, soles at Z = 0.
pub fn load(obj: &[u8], rig: &[u8]) -> Result<Source, BodyError> {
    let mut skin = parse_obj(obj)?;
    for v in &mut skin.vertices {
        *v = obj_to_project(*v);
    }
    let (mut heads, mut tails) = parse_rig(rig)?;
    symmetrise_skin(&mut skin)?;
    symmetrise_points(&mut heads);
    symmetrise_points(&mut tails);
    let z0 = skin
        .vertices
        .iter()
        .map(|p| p[2])
        .fold(f64::INFINITY, f64::min);
    for p in skin
        .vertices
        .iter_mut()
        .chain(heads.values_mut())
        .chain(tails.values_mut())
    {
        p[2] -= z0;
    }
    Ok(Source { skin, heads, tails })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obj_faces_are_fanned_and_indices_checked() {
        let s =
            parse_obj(b"# c\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1/1 2/2 3/3 4/4\nf -4 -3 -2\n")
                .expect("parses");
        assert_eq!(s.triangles, vec![[0, 1, 2], [0, 2, 3], [0, 1, 2]]);
        assert!(matches!(
            parse_obj(b"v 0 0 0\nf 1 2 3\n"),
            Err(BodyError::Obj { line: 2, .. })
        ));
        assert!(matches!(
            parse_obj(b"v 0 0 nan\n"),
            Err(BodyError::Obj { line: 1, .. })
        ));
        assert!(matches!(
            parse_obj(b"v 0 0 0\n"),
            Err(BodyError::Obj { line: 0, .. })
        ));
        assert!(parse_obj(&[0xff, 0xfe]).is_err());
    }

    #[test]
    fn rig_heads_and_tails_map_to_the_project_frame() {
        let rig = br#"{"a.L": {"head": {"default_position": [0.1, -0.2, 0.3]},
                        "tail": {"default_position": [0.1, -0.2, "x"]}}}"#;
        let (heads, tails) = parse_rig(rig).expect("parses");
        let h = heads["a.L"];
        assert!(
            (h[0] - 200.0).abs() < 1e-9
                && (h[1] - 100.0).abs() < 1e-9
                && (h[2] - 300.0).abs() < 1e-9
        );
        assert!(tails.is_empty());
        assert!(matches!(parse_rig(b"[1]"), Err(BodyError::Rig(_))));
        assert!(matches!(parse_rig(b"{"), Err(BodyError::Rig(_))));
    }

    #[test]
    fn symmetrised_points_are_exact_mirrors() {
        let mut m = PointMap::new();
        m.insert("x.L".into(), [1.0, 10.0, 2.0]);
        m.insert("x.R".into(), [1.2, -10.4, 2.0]);
        m.insert("mid".into(), [0.0, 0.3, 5.0]);
        symmetrise_points(&mut m);
        assert_eq!(m["x.R"], mirror_y(m["x.L"]));
        assert_eq!(m["mid"][1], 0.0);
    }
}
