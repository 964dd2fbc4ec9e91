//! The binding of the reference body (`docs/binding.md`): one segment per bone part, and every
//! landmark `joints/` names as a node, a node-set centroid or a fitted sphere on bone nodes.

use std::collections::{BTreeMap, HashMap};

use serde::{Deserialize, Serialize};

use super::bones::{asis, symphysis, Joints, Placed, Shape, Side, FLESH};
use super::geom::{add, dist, dot, lerp, normalize, scale, sub, V3};
use super::grid::Domain;
use super::mesh::{HexMesh, FIRST_BONE_PART};
use crate::model::FeModel;

/// A segment: the parts that move with it.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Segment {
    pub parts: Vec<u64>,
}

/// A landmark definition on the model's nodes.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LandmarkDef {
    Node(u64),
    Centroid(Vec<u64>),
    Sphere(Vec<u64>),
}

/// A binding, version 1.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Binding {
    pub version: u64,
    pub model: String,
    pub segments: BTreeMap<String, Segment>,
    pub landmarks: BTreeMap<String, LandmarkDef>,
}

impl Binding {
    pub fn to_json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }

    /// Every landmark's position on `model` (landmarks whose nodes are missing are left out).
    pub fn evaluate(&self, model: &FeModel) -> BTreeMap<String, V3> {
        let index: HashMap<u64, V3> = model.nodes.iter().map(|n| (n.id, n.pos)).collect();
        let pts = |ids: &[u64]| -> Option<Vec<V3>> {
            ids.iter().map(|i| index.get(i).copied()).collect()
        };
        let mut out = BTreeMap::new();
        for (name, def) in &self.landmarks {
            let p = match def {
                LandmarkDef::Node(id) => index.get(id).copied(),
                LandmarkDef::Centroid(ids) => pts(ids).and_then(|p| centroid(&p)),
                LandmarkDef::Sphere(ids) => pts(ids).and_then(|p| fit_sphere(&p).map(|s| s.0)),
            };
            if let Some(p) = p {
                out.insert(name.clone(), p);
            }
        }
        out
    }
}

fn centroid(p: &[V3]) -> Option<V3> {
    if p.is_empty() {
        return None;
    }
    let mut c = [0.0; 3];
    for q in p {
        c = add(c, *q);
    }
    Some(scale(c, 1.0 / p.len() as f64))
}

// Gaussian elimination reads clearest with row and column indices.
#[allow(clippy::needless_range_loop)]
/// Least-squares sphere through points (centre, radius): |p|^2 = 2 c.p + k, solved in a frame at
/// the points' centroid. `None` for fewer than 4 points or a singular (coplanar) set.
pub fn fit_sphere(p: &[V3]) -> Option<(V3, f64)> {
    if p.len() < 4 {
        return None;
    }
    let m = centroid(p)?;
    let mut a = [[0.0f64; 5]; 4];
    for q in p {
        let d = sub(*q, m);
        let row = [2.0 * d[0], 2.0 * d[1], 2.0 * d[2], 1.0];
        let rhs = dot(d, d);
        for i in 0..4 {
            for j in 0..4 {
                a[i][j] += row[i] * row[j];
            }
            a[i][4] += row[i] * rhs;
        }
    }
    // Gaussian elimination with partial pivoting.
    for col in 0..4 {
        let piv = (col..4).max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))?;
        if a[piv][col].abs() < 1e-9 {
            return None;
        }
        a.swap(col, piv);
        for r in 0..4 {
            if r != col {
                let f = a[r][col] / a[col][col];
                for k in col..5 {
                    a[r][k] -= f * a[col][k];
                }
            }
        }
    }
    let c = [a[0][4] / a[0][0], a[1][4] / a[1][1], a[2][4] / a[2][2]];
    let k = a[3][4] / a[3][3];
    let r2 = k + dot(c, c);
    (r2 > 0.0).then(|| (add(m, c), r2.sqrt()))
}

struct Ctx<'a> {
    m: &'a HexMesh,
    /// Hexes (indices) of each bone.
    bone_hexes: Vec<Vec<usize>>,
    /// Per node: whether it touches a hex that is not of the given bone (filled per query).
    bone_of_title: HashMap<&'a str, usize>,
}

impl Ctx<'_> {
    fn bone(&self, title: &str) -> Option<usize> {
        self.bone_of_title.get(title).copied()
    }

    fn nodes(&self, b: usize) -> Vec<u32> {
        let mut v: Vec<u32> = self.bone_hexes[b]
            .iter()
            .flat_map(|&h| self.m.hexes[h])
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// The node of bone `b` nearest `t`; when several are as near (a midplane target between
    /// mirror-image nodes), the centroid of them all.
    fn node_near(&self, b: usize, t: V3) -> Option<LandmarkDef> {
        let nodes = self.nodes(b);
        let best = nodes
            .iter()
            .map(|&v| dist(self.m.pos[v as usize], t))
            .fold(f64::INFINITY, f64::min);
        let ties: Vec<u64> = nodes
            .iter()
            .filter(|&&v| dist(self.m.pos[v as usize], t) <= best + 1e-9)
            .map(|&v| u64::from(v) + 1)
            .collect();
        match ties.as_slice() {
            [] => None,
            [one] => Some(LandmarkDef::Node(*one)),
            _ => Some(LandmarkDef::Centroid(ties)),
        }
    }

    /// The node of bone `b` furthest along `dir` among its nodes within `reach` of the bone's nearest
    /// node to `c` (ties: the one nearest `c + reach * dir`). On a bone only a cell or two thick this
    /// still gives distinct points on opposite sides, where `node_near` of two targets may pick the
    /// same node.
    fn node_toward(&self, b: usize, c: V3, dir: V3, reach: f64) -> Option<LandmarkDef> {
        let nodes = self.nodes(b);
        let d = |v: u32| dist(self.m.pos[v as usize], c);
        let nearest = nodes.iter().map(|&v| d(v)).fold(f64::INFINITY, f64::min);
        let target = add(c, scale(dir, reach));
        let key = |v: u32| {
            let p = self.m.pos[v as usize];
            (dot(sub(p, c), dir), -dist(p, target))
        };
        nodes
            .into_iter()
            .filter(|&v| d(v) <= nearest + reach)
            .max_by(|&x, &y| {
                key(x)
                    .partial_cmp(&key(y))
                    .unwrap_or(std::cmp::Ordering::Equal)
            })
            .map(|v| LandmarkDef::Node(u64::from(v) + 1))
    }

    /// The centroid of the nodes of the bone's hex nearest `t` (of all the nearest hexes when
    /// several are as near, so that a midplane target gets a midplane landmark).
    fn cell_near(&self, b: usize, t: V3) -> Option<LandmarkDef> {
        let centre =
            |h: usize| centroid(&self.m.hexes[h].map(|v| self.m.pos[v as usize])).unwrap_or(t);
        let best = self.bone_hexes[b]
            .iter()
            .map(|&h| dist(centre(h), t))
            .fold(f64::INFINITY, f64::min);
        let mut ids: Vec<u64> = self.bone_hexes[b]
            .iter()
            .filter(|&&h| dist(centre(h), t) <= best + 1e-9)
            .flat_map(|&h| self.m.hexes[h].iter().map(|&v| u64::from(v) + 1))
            .collect();
        ids.sort_unstable();
        ids.dedup();
        (!ids.is_empty()).then_some(LandmarkDef::Centroid(ids))
    }

    /// The centroid of the bone's highest nodes.
    fn top(&self, b: usize) -> Option<LandmarkDef> {
        let nodes = self.nodes(b);
        let zmax = nodes
            .iter()
            .map(|&v| self.m.pos[v as usize][2])
            .fold(f64::NEG_INFINITY, f64::max);
        let ids: Vec<u64> = nodes
            .iter()
            .filter(|&&v| self.m.pos[v as usize][2] >= zmax - 1e-9)
            .map(|&v| u64::from(v) + 1)
            .collect();
        (!ids.is_empty()).then_some(LandmarkDef::Centroid(ids))
    }

    /// A sphere fitted to the bone's boundary nodes around `c` (radius about `r`), away from
    /// `away` (the neck or shaft direction); the nearest cell when too few nodes qualify.
    fn sphere(&self, b: usize, c: V3, r: f64, away: V3, h: f64) -> Option<LandmarkDef> {
        let own: std::collections::HashSet<usize> = self.bone_hexes[b].iter().copied().collect();
        let mut inside = vec![false; self.m.pos.len()];
        let mut outside = vec![false; self.m.pos.len()];
        for (hi, hex) in self.m.hexes.iter().enumerate() {
            for &v in hex {
                if own.contains(&hi) {
                    inside[v as usize] = true;
                } else {
                    outside[v as usize] = true;
                }
            }
        }
        let away = normalize(away);
        let ids: Vec<u64> = (0..self.m.pos.len())
            .filter(|&v| {
                let p = self.m.pos[v];
                let d = dist(p, c);
                inside[v] && outside[v] && d <= r + 1.5 * h && dot(normalize(sub(p, c)), away) < 0.5
            })
            .map(|v| v as u64 + 1)
            .collect();
        let pts: Vec<V3> = ids.iter().map(|&i| self.m.pos[i as usize - 1]).collect();
        match fit_sphere(&pts) {
            Some((centre, _)) if ids.len() >= 6 && dist(centre, c) < r + h => {
                Some(LandmarkDef::Sphere(ids))
            }
            _ => self.cell_near(b, c),
        }
    }
}

pub fn make(model: &FeModel, m: &HexMesh, placed: &Placed, j: &Joints, d: &Domain) -> Binding {
    let _ = model;
    let mut bone_hexes = vec![Vec::new(); placed.bones.len()];
    for (h, &cell) in m.hex_cell.iter().enumerate() {
        if cell != u32::MAX {
            if let Some(&b) = placed.cell_bone.get(cell as usize) {
                if b != FLESH {
                    bone_hexes[b as usize].push(h);
                }
            }
        }
    }
    let ctx = Ctx {
        m,
        bone_hexes,
        bone_of_title: placed
            .bones
            .iter()
            .enumerate()
            .map(|(i, b)| (b.title.as_str(), i))
            .collect(),
    };
    let mut segments = BTreeMap::new();
    for (i, b) in placed.bones.iter().enumerate() {
        segments
            .entry(b.segment.clone())
            .or_insert_with(|| Segment { parts: Vec::new() })
            .parts
            .push(FIRST_BONE_PART + i as u64);
    }
    let mut lm: BTreeMap<String, LandmarkDef> = BTreeMap::new();
    let mut put = |name: String, def: Option<LandmarkDef>| {
        if let Some(def) = def {
            lm.insert(name, def);
        }
    };
    let h = d.h;
    let o = |p: V3, x: f64, y: f64, z: f64| add(p, [x, y, z]);
    let bone = |t: &str| ctx.bone(t);
    let sp = j.spine;
    if let Some(b) = bone("pelvis") {
        for side in [Side::L, Side::R] {
            put(
                format!("asis{}", side.suffix()),
                ctx.node_near(b, asis(j.side(side), side)),
            );
        }
        put("pubic_symphysis".into(), ctx.cell_near(b, symphysis(j)));
    }
    for side in [Side::L, Side::R] {
        let s = j.side(side);
        let l = side.sign();
        let x = side.suffix();
        let n = |base: &str| format!("{base}{x}");
        if let Some(b) = bone(&n("femur")) {
            put(
                n("femoral_head"),
                ctx.sphere(b, s.hip, 24.0, [0.0, l, -0.6], h),
            );
            put(
                n("femur_medial_epicondyle"),
                ctx.node_near(b, o(s.knee, -5.0, -42.0 * l, 18.0)),
            );
            put(
                n("femur_lateral_epicondyle"),
                ctx.node_near(b, o(s.knee, -5.0, 42.0 * l, 18.0)),
            );
        }
        if let Some(b) = bone(&n("tibia")) {
            put(
                n("tibia_eminence_medial"),
                ctx.node_near(b, o(s.knee, 0.0, -8.0 * l, -15.0)),
            );
            put(
                n("medial_malleolus"),
                ctx.node_near(b, o(s.ankle, 0.0, -22.0 * l, -8.0)),
            );
        }
        if let Some(b) = bone(&n("fibula")) {
            put(
                n("lateral_malleolus"),
                ctx.node_near(b, o(s.ankle, -10.0, 28.0 * l, -15.0)),
            );
        }
        if let Some(b) = bone(&n("patella")) {
            put(
                n("patella_centre"),
                ctx.cell_near(b, placed.bones[b].anchor),
            );
        }
        if let Some(b) = bone(&n("foot")) {
            put(
                n("navicular"),
                ctx.node_near(b, o(s.ankle, 35.0, -15.0 * l, -25.0)),
            );
            let heel = match &placed.bones[b].shape {
                Shape::Capsules(cs) => cs.first().map_or(s.ankle, |c| c.b),
                Shape::Skull { .. } => s.ankle,
            };
            put(
                n("calcaneus_posterior"),
                ctx.node_near(b, o(heel, -15.0, 5.0 * l, -15.0)),
            );
            // The most anterior node of the foot: distinct from the navicular even on a coarse foot.
            put(
                n("toe_tip"),
                ctx.node_toward(b, s.toe_tip, [1.0, 0.0, 0.0], 1e6),
            );
        }
        let e = s.elbow_axis;
        let fore = normalize(sub(s.wrist, s.elbow));
        let hd = normalize(sub(s.hand_end, s.wrist));
        if let Some(b) = bone(&n("humerus")) {
            put(
                n("humeral_head"),
                ctx.sphere(b, s.shoulder, 22.0, sub(s.elbow, s.shoulder), h),
            );
            put(
                n("humerus_medial_epicondyle"),
                ctx.node_toward(b, s.elbow, scale(e, -1.0), 30.0),
            );
            put(
                n("humerus_lateral_epicondyle"),
                ctx.node_toward(b, s.elbow, e, 30.0),
            );
        }
        if let Some(b) = bone(&n("radius")) {
            put(
                n("radial_head"),
                ctx.cell_near(b, add(s.elbow, add(scale(e, 14.0), scale(fore, 12.0)))),
            );
            put(
                n("radial_styloid"),
                ctx.node_near(b, add(s.wrist, scale(s.radial, 16.0))),
            );
        }
        if let Some(b) = bone(&n("ulna")) {
            put(
                n("ulnar_head"),
                ctx.cell_near(b, add(s.wrist, scale(s.radial, -12.0))),
            );
        }
        if let Some(b) = bone(&n("hand")) {
            put(
                n("capitate"),
                ctx.cell_near(b, add(s.wrist, scale(hd, 30.0))),
            );
            put(n("lunate"), ctx.cell_near(b, add(s.wrist, scale(hd, 14.0))));
            put(n("middle_finger_tip"), ctx.node_near(b, s.hand_end));
        }
        if let Some(b) = bone(&n("scapula")) {
            put(
                n("acromion"),
                ctx.node_near(b, o(s.shoulder, -8.0, 0.0, 48.0)),
            );
        }
    }
    if let Some(b) = bone("trunk_skeleton") {
        put(
            "jugular_notch".into(),
            ctx.cell_near(b, [sp[5][0] + 150.0, 0.0, sp[5][2] - 35.0]),
        );
        put(
            "xiphoid".into(),
            ctx.cell_near(b, [sp[3][0] + 150.0, 0.0, sp[3][2] + 45.0]),
        );
        put(
            "t1_body".into(),
            ctx.cell_near(b, o(sp[5], 0.0, 0.0, -20.0)),
        );
        put("t8_body".into(), ctx.cell_near(b, lerp(sp[4], sp[3], 0.4)));
        put("l1_body".into(), ctx.cell_near(b, lerp(sp[3], sp[2], 0.6)));
        put("l5_body".into(), ctx.cell_near(b, lerp(sp[2], sp[1], 0.6)));
    }
    for k in 1..=7 {
        if let Some(b) = bone(&format!("c{k}")) {
            let name = if k == 1 {
                "c1_centre".to_owned()
            } else {
                format!("c{k}_body")
            };
            put(name, ctx.cell_near(b, j.cervical(k)));
            if k == 2 {
                put(
                    "dens_tip".into(),
                    ctx.node_near(b, o(j.cervical(2), 0.0, 0.0, 14.0)),
                );
            }
        }
    }
    if let Some(b) = bone("skull") {
        put(
            "occipital_condyle_l".into(),
            ctx.node_near(b, o(j.head, 0.0, 12.0, 0.0)),
        );
        put(
            "occipital_condyle_r".into(),
            ctx.node_near(b, o(j.head, 0.0, -12.0, 0.0)),
        );
        put("vertex".into(), ctx.top(b));
        let eyes = [j.eyes[0], 0.0, j.eyes[2]];
        let front = d.skin.ray(eyes, [1.0, 0.0, 0.0]).unwrap_or(40.0);
        put(
            "sellion".into(),
            ctx.cell_near(b, o(eyes, front - 8.0, 0.0, 0.0)),
        );
    }
    Binding {
        version: 1,
        model: format!(
            "repose reference body, grid {h} mm, built from Anny 0.6.2 (NAVER Corp.; MakeHuman assets)"
        ),
        segments,
        landmarks: lm,
    }
}
