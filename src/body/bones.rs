//! Joint centres from the rig, the bone shapes built on them, and their placement as cells of the
//! grid core: every bone part a set of core cells at least one cell inside the flesh, and no two
//! segments' bones sharing a node (the joint spaces between them are flesh).

use super::geom::{add, cross, dist, dot, lerp, normalize, scale, sub, V3};
use super::grid::{Capsule, Core, Domain};
use super::source::Source;
use super::BodyError;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    L,
    R,
}

impl Side {
    pub fn suffix(self) -> &'static str {
        match self {
            Side::L => "_l",
            Side::R => "_r",
        }
    }
    /// +1 for the left (+Y), -1 for the right.
    pub fn sign(self) -> f64 {
        match self {
            Side::L => 1.0,
            Side::R => -1.0,
        }
    }
    fn rig(self) -> &'static str {
        match self {
            Side::L => ".L",
            Side::R => ".R",
        }
    }
}

/// How far `SideJoints::toe_tip` lies behind the skin's farthest vertex along the foot, mm.
pub const TOE_TIP_BACK_MM: f64 = 8.0;

/// The joint centres of one side, project frame.
#[derive(Clone, Debug)]
pub struct SideJoints {
    pub hip: V3,
    pub knee: V3,
    pub ankle: V3,
    pub toe_tip: V3,
    pub mtp1: V3,
    pub mtp5: V3,
    pub clavicle_medial: V3,
    pub clavicle_lateral: V3,
    pub shoulder: V3,
    pub elbow: V3,
    pub wrist: V3,
    pub hand_end: V3,
    /// The hand's end pulled back a little: the end of the mitten's axis.
    pub hand_end_inner: V3,
    /// Unit vector from the little finger to the thumb side at the wrist (radial).
    pub radial: V3,
    /// The elbow flexion axis, pointing laterally (radial side).
    pub elbow_axis: V3,
}

/// The joint centres of the rig used by the builder.
#[derive(Clone, Debug)]
pub struct Joints {
    pub left: SideJoints,
    pub right: SideJoints,
    /// Spine line from the pelvis up: spine05, spine04, spine03, spine02, spine01, neck01 heads.
    pub spine: [V3; 6],
    pub head: V3,
    pub head_top: V3,
    pub chin: V3,
    pub eyes: V3,
    /// The left eye's centre (the right one is its mirror image).
    pub eye_l: V3,
    /// A point in the mouth's cavity (the rig's tongue02 head).
    pub mouth: V3,
}

impl Joints {
    pub fn new(s: &Source) -> Result<Joints, BodyError> {
        let head = |n: &str| {
            s.heads
                .get(n)
                .copied()
                .ok_or_else(|| BodyError::MissingJoint { name: n.to_owned() })
        };
        let tail = |n: &str| {
            s.tails
                .get(n)
                .copied()
                .ok_or_else(|| BodyError::MissingJoint { name: n.to_owned() })
        };
        let skin = &s.skin.vertices;
        let side = |sd: Side| -> Result<SideJoints, BodyError> {
            let n = |b: &str| format!("{b}{}", sd.rig());
            let shoulder = head(&n("upperarm01"))?;
            let hip = head(&n("upperleg01"))?;
            // The rig belongs to MakeHuman's default body, not exactly to this skin: centre the
            // limb joints in the skin's cross-sections (keeping their position along the limb).
            let elbow = recentre(head(&n("lowerarm01"))?, shoulder, skin);
            let wrist = recentre(head(&n("wrist"))?, elbow, skin);
            let knee = recentre(head(&n("lowerleg01"))?, hip, skin);
            let ankle = recentre(head(&n("foot"))?, knee, skin);
            let hand_end = farthest(skin, wrist, sub(tail(&n("finger3-3"))?, wrist), 260.0, 8.0);
            let toe_tip = farthest(skin, ankle, [1.0, 0.0, -0.3], 300.0, TOE_TIP_BACK_MM);
            let thumb = head(&n("finger1-1"))?;
            let pinky = head(&n("finger5-1"))?;
            let fore = normalize(sub(wrist, elbow));
            let r0 = sub(thumb, pinky);
            let radial = normalize(sub(r0, scale(fore, dot(r0, fore))));
            let upper = normalize(sub(elbow, shoulder));
            let mut axis = normalize(cross(upper, fore));
            if dot(axis, radial) < 0.0 {
                axis = scale(axis, -1.0);
            }
            Ok(SideJoints {
                hip,
                knee,
                ankle,
                toe_tip,
                mtp1: head(&n("toe1-1"))?,
                mtp5: head(&n("toe5-1"))?,
                clavicle_medial: head(&n("clavicle"))?,
                clavicle_lateral: head(&n("shoulder01"))?,
                shoulder,
                elbow,
                wrist,
                hand_end,
                hand_end_inner: lerp(wrist, hand_end, 0.85),
                radial,
                elbow_axis: axis,
            })
        };
        // The rig's spine runs along this skin's back surface: put each spine joint at a fixed
        // fraction of the body's depth from the back at its height (vertebral bodies lie about a
        // third of the way in; the neck's a little deeper).
        let spine_at = |p: V3, frac: f64| -> V3 {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for v in skin
                .iter()
                .filter(|v| (v[2] - p[2]).abs() < 15.0 && v[1].abs() < 50.0)
            {
                lo = lo.min(v[0]);
                hi = hi.max(v[0]);
            }
            if lo < hi {
                [lo + frac * (hi - lo), 0.0, p[2]]
            } else {
                p
            }
        };
        Ok(Joints {
            left: side(Side::L)?,
            right: side(Side::R)?,
            spine: [
                spine_at(head("spine05")?, 0.35),
                spine_at(head("spine04")?, 0.3),
                spine_at(head("spine03")?, 0.3),
                spine_at(head("spine02")?, 0.3),
                spine_at(head("spine01")?, 0.3),
                spine_at(head("neck01")?, 0.4),
            ],
            head: head("head")?,
            head_top: tail("head")?,
            chin: tail("jaw")?,
            eyes: {
                let l = head("eye.L")?;
                let r = head("eye.R")?;
                lerp(l, r, 0.5)
            },
            eye_l: head("eye.L")?,
            mouth: head("tongue02")?,
        })
    }

    pub fn side(&self, s: Side) -> &SideJoints {
        match s {
            Side::L => &self.left,
            Side::R => &self.right,
        }
    }

    /// Centre of cervical vertebra `n` (1..=7).
    pub fn cervical(&self, n: usize) -> V3 {
        let top = add(self.head, [0.0, 0.0, -14.0]);
        let bottom = add(self.spine[5], [0.0, 0.0, 8.0]);
        lerp(top, bottom, (n.saturating_sub(1)) as f64 / 6.0)
    }
}

/// `p` moved, in the plane across the limb axis `p - parent`, to the centroid of the skin vertices
/// in a thin slab there (three passes).
fn recentre(p: V3, parent: V3, skin: &[V3]) -> V3 {
    let mut p = p;
    for _ in 0..3 {
        let ax = normalize(sub(p, parent));
        let mut sum = [0.0; 3];
        let mut n = 0usize;
        for &v in skin {
            let q = sub(v, p);
            let t = dot(q, ax);
            let radial = sub(q, scale(ax, t));
            if t.abs() < 8.0 && dot(radial, radial) < 90.0 * 90.0 {
                sum = add(sum, radial);
                n += 1;
            }
        }
        if n < 6 {
            break;
        }
        p = add(p, scale(sum, 1.0 / n as f64));
    }
    p
}

/// The skin vertex farthest from `from` along `dir` within `range` and 35 degrees of `dir`,
/// pulled back by `back` mm.
fn farthest(skin: &[V3], from: V3, dir: V3, range: f64, back: f64) -> V3 {
    let dir = normalize(dir);
    let mut best: Option<(f64, V3)> = None;
    for &v in skin {
        let q = sub(v, from);
        let t = dot(q, dir);
        let l = super::geom::norm(q);
        if l < range && t > 0.82 * l && best.is_none_or(|(b, _)| t > b) {
            best = Some((t, v));
        }
    }
    best.map_or(add(from, scale(dir, 100.0)), |(_, v)| {
        add(v, scale(dir, -back))
    })
}

/// A bone part's shape.
#[derive(Clone, Debug)]
pub enum Shape {
    Capsules(Vec<Capsule>),
    /// The skull: the head above the atlas and the face in front of the neck.
    Skull {
        above_z: f64,
        chin_z: f64,
        face_x: f64,
    },
}

impl Shape {
    fn contains(&self, p: V3) -> bool {
        match self {
            Shape::Capsules(cs) => cs.iter().any(|c| c.sd(p) >= 0.0),
            Shape::Skull {
                above_z,
                chin_z,
                face_x,
            } => p[2] > *above_z || (p[2] > *chin_z && p[0] > *face_x),
        }
    }
}

/// One bone part.
#[derive(Clone, Debug)]
pub struct BoneDef {
    /// Part title and segment: `femur_l`, `trunk`, `c3`, `head`.
    pub segment: String,
    pub title: String,
    pub shape: Shape,
    /// Where a bone that found no cell in its shape is put instead.
    pub anchor: V3,
}

fn cap(a: V3, b: V3, r: f64) -> Capsule {
    Capsule { a, b, r }
}

fn o(p: V3, x: f64, y: f64, z: f64) -> V3 {
    add(p, [x, y, z])
}

/// Skin distance along a ray from `p`, or `fallback`.
fn depth(d: &Domain, p: V3, dir: V3, fallback: f64) -> f64 {
    d.skin.ray(p, normalize(dir)).unwrap_or(fallback)
}

/// How near a rib ring comes to a humeral head's centre, mm: the ribs of the upper chest lie well
/// medial to the glenoid (the head's radius, 22 mm, and about 28 mm of flesh).
pub const RIB_CLEARANCE: f64 = 50.0;

/// A rib ring's half-width `ay` at height `z`, narrowed where it would come within
/// [`RIB_CLEARANCE`] of a humeral head. At the shoulders the ray to the side that sets the ring's
/// width leaves the body through the deltoid, so the ring would wrap the head as a socket of the
/// trunk, which only the scapula's glenoid is.
fn clear_of_heads(j: &Joints, z: f64, ay: f64) -> f64 {
    [Side::L, Side::R].iter().fold(ay, |ay, &side| {
        let sh = j.side(side).shoulder;
        let dz = z - sh[2];
        if dz.abs() >= RIB_CLEARANCE {
            ay
        } else {
            ay.min(sh[1].abs() - (RIB_CLEARANCE * RIB_CLEARANCE - dz * dz).sqrt())
        }
    })
}

/// The bone parts, in placement order (earlier bones win where two would touch).
pub fn definitions(j: &Joints, d: &Domain) -> Vec<BoneDef> {
    let h = d.h;
    let rmin = |r: f64| r.max(0.75 * h);
    let mut out = Vec::new();
    let mut add_bone = |segment: String, title: &str, shape: Shape, anchor: V3| {
        out.push(BoneDef {
            segment,
            title: title.to_owned(),
            shape,
            anchor,
        })
    };
    // Head and neck.
    add_bone(
        "head".into(),
        "skull",
        Shape::Skull {
            above_z: j.head[2] + 15.0,
            chin_z: j.chin[2] + 5.0,
            face_x: j.head[0] + 30.0,
        },
        lerp(j.head, j.head_top, 0.5),
    );
    for n in 1..=7 {
        let c = j.cervical(n);
        let name = format!("c{n}");
        add_bone(
            name.clone(),
            &name,
            Shape::Capsules(vec![cap(c, c, rmin(10.0))]),
            c,
        );
    }
    // Trunk: spine, rib rings, sternum.
    let sp = j.spine;
    let mut trunk = vec![
        cap(o(sp[5], 0.0, 0.0, -15.0), sp[4], rmin(14.0)),
        cap(sp[4], sp[3], rmin(15.0)),
        cap(sp[3], sp[2], rmin(17.0)),
        cap(sp[2], lerp(sp[2], sp[1], 0.7), rmin(18.0)),
    ];
    let z_top = sp[5][2] - 35.0;
    let z_bot = sp[3][2] + 15.0;
    let step = (2.0 * h).max(28.0);
    let rings = (((z_top - z_bot) / step).floor() as usize).max(1);
    let inset = (1.6 * h).max(18.0);
    let mut sternum = Vec::new();
    for r in 0..=rings {
        let z = z_top - (z_top - z_bot) * r as f64 / rings as f64;
        let t = (z - sp[3][2]) / (sp[5][2] - sp[3][2]);
        let spine_x = if t > 0.5 {
            lerp(sp[4], sp[5], (t - 0.5) * 2.0)[0]
        } else {
            lerp(sp[3], sp[4], t * 2.0)[0]
        };
        let c0 = [spine_x + 40.0, 0.0, z];
        let front = depth(d, c0, [1.0, 0.0, 0.0], 100.0);
        let back = depth(d, c0, [-1.0, 0.0, 0.0], 100.0);
        let lat = depth(d, c0, [0.0, 1.0, 0.0], 120.0).min(160.0);
        let cx = c0[0] + (front - back) / 2.0;
        let ax = ((front + back) / 2.0 - inset).max(h);
        let ay = clear_of_heads(j, z, (lat - inset).max(h));
        let pts: Vec<V3> = (0..=20)
            .map(|q| {
                let th = q as f64 / 20.0 * std::f64::consts::TAU;
                [cx + ax * th.cos(), ay * th.sin(), z]
            })
            .collect();
        for w in pts.windows(2) {
            trunk.push(cap(w[0], w[1], rmin(6.0)));
        }
        sternum.push([cx + ax, 0.0, z]);
    }
    let bottom = sternum.len().saturating_sub(2).max(1);
    if let (Some(&top), Some(&bottom)) = (sternum.first(), sternum.get(bottom).or(sternum.last())) {
        trunk.push(cap(top, bottom, rmin(9.0)));
    }
    add_bone(
        "trunk".into(),
        "trunk_skeleton",
        Shape::Capsules(trunk),
        lerp(sp[2], sp[3], 0.5),
    );
    // Pelvis.
    let p = sp[0];
    let mut pelvis = vec![cap(
        o(p, -25.0, 0.0, 40.0),
        o(p, -35.0, 0.0, -30.0),
        rmin(18.0),
    )];
    for side in [Side::L, Side::R] {
        let s = j.side(side);
        let l = side.sign();
        let hip = s.hip;
        let asis = asis(s, side);
        let sym = symphysis(j);
        pelvis.push(cap(o(p, -30.0, 40.0 * l, 55.0), asis, rmin(10.0)));
        pelvis.push(cap(
            o(hip, 0.0, 10.0 * l, 35.0),
            o(p, -10.0, 95.0 * l, 80.0),
            rmin(12.0),
        ));
        pelvis.push(cap(
            o(hip, -10.0, 10.0 * l, 35.0),
            o(p, -30.0, 40.0 * l, 55.0),
            rmin(12.0),
        ));
        pelvis.push(cap(o(hip, 25.0, -25.0 * l, -25.0), sym, rmin(9.0)));
        // The ischium leaves the acetabulum behind the femoral head and runs down to its
        // tuberosity: under the head lie the acetabular notch and the obturator foramen, soft
        // tissue (the obturator membrane and externus), into which the femoral neck swings in
        // adduction. (Straight under the head, 10 mm behind it, the ischium met the neck at 21
        // deg of adduction.)
        pelvis.push(cap(
            o(hip, -25.0, -12.0 * l, -35.0),
            o(hip, -35.0, -25.0 * l, -75.0),
            rmin(10.0),
        ));
        pelvis.push(cap(
            o(hip, -35.0, -25.0 * l, -75.0),
            o(hip, 20.0, -35.0 * l, -50.0),
            rmin(8.0),
        ));
    }
    add_bone(
        "pelvis".into(),
        "pelvis",
        Shape::Capsules(pelvis),
        o(p, -25.0, 0.0, 20.0),
    );
    // Legs and arms, left then right.
    for side in [Side::L, Side::R] {
        let s = j.side(side);
        let l = side.sign();
        let sx = side.suffix();
        let (hip, knee, ankle) = (s.hip, s.knee, s.ankle);
        add_bone(
            format!("femur{sx}"),
            &format!("femur{sx}"),
            Shape::Capsules(vec![
                cap(hip, hip, rmin(24.0)),
                cap(hip, o(hip, 0.0, 45.0 * l, -25.0), rmin(15.0)),
                cap(
                    o(hip, 0.0, 35.0 * l, -40.0),
                    o(knee, 0.0, 0.0, 60.0),
                    rmin(13.0),
                ),
                cap(
                    o(knee, -5.0, -28.0 * l, 18.0),
                    o(knee, -5.0, 28.0 * l, 18.0),
                    rmin(19.0),
                ),
            ]),
            o(hip, 0.0, 0.0, -100.0),
        );
        let tc = o(ankle, 5.0, 0.0, -10.0);
        add_bone(
            format!("talus{sx}"),
            &format!("talus{sx}"),
            Shape::Capsules(vec![cap(tc, tc, rmin(15.0))]),
            tc,
        );
        let heel_z = ankle[2] - 35.0;
        let back = depth(d, [ankle[0], ankle[1], heel_z], [-1.0, 0.0, 0.0], 60.0);
        let heel = [ankle[0] - back + (1.2 * h).max(12.0), ankle[1], heel_z];
        add_bone(
            format!("foot{sx}"),
            &format!("foot{sx}"),
            Shape::Capsules(vec![
                cap(o(ankle, -10.0, 0.0, -35.0), heel, rmin(16.0)),
                cap(o(ankle, 25.0, 0.0, -30.0), s.mtp1, rmin(10.0)),
                cap(o(ankle, 25.0, 0.0, -30.0), s.mtp5, rmin(10.0)),
                cap(o(ankle, 20.0, 0.0, -30.0), s.toe_tip, rmin(7.0)),
            ]),
            o(ankle, 30.0, 0.0, -35.0),
        );
        add_bone(
            format!("tibia{sx}"),
            &format!("tibia{sx}"),
            Shape::Capsules(vec![
                cap(
                    o(knee, -3.0, -28.0 * l, -28.0),
                    o(knee, -3.0, 28.0 * l, -28.0),
                    rmin(15.0),
                ),
                cap(
                    o(knee, 0.0, 0.0, -30.0),
                    o(ankle, 0.0, -3.0 * l, 28.0),
                    rmin(13.0),
                ),
                cap(
                    o(ankle, 0.0, -15.0 * l, 25.0),
                    o(ankle, 0.0, -20.0 * l, -5.0),
                    rmin(8.0),
                ),
            ]),
            lerp(knee, ankle, 0.4),
        );
        let front = depth(d, o(knee, 0.0, 0.0, 15.0), [1.0, 0.0, 0.0], 60.0);
        let pc = o(
            knee,
            (front - (1.6 * h).max(15.0)).max(front * 0.5),
            0.0,
            15.0,
        );
        add_bone(
            format!("patella{sx}"),
            &format!("patella{sx}"),
            Shape::Capsules(vec![cap(pc, pc, rmin(14.0))]),
            pc,
        );
        add_bone(
            format!("fibula{sx}"),
            &format!("fibula{sx}"),
            Shape::Capsules(vec![cap(
                o(knee, -15.0, 35.0 * l, -40.0),
                o(ankle, -10.0, 26.0 * l, -8.0),
                rmin(8.0),
            )]),
            lerp(knee, ankle, 0.5),
        );
        let (sh, el, wr) = (s.shoulder, s.elbow, s.wrist);
        let e = s.elbow_axis;
        let rd = s.radial;
        let fore = normalize(sub(wr, el));
        add_bone(
            format!("humerus{sx}"),
            &format!("humerus{sx}"),
            Shape::Capsules(vec![
                cap(sh, sh, rmin(22.0)),
                cap(sh, el, rmin(11.0)),
                cap(
                    add(el, scale(e, -28.0)),
                    add(el, scale(e, 28.0)),
                    rmin(11.0),
                ),
            ]),
            lerp(sh, el, 0.5),
        );
        let back_x = |y: f64, z: f64| {
            let c = [sp[4][0], y, z];
            c[0] - depth(d, c, [-1.0, 0.0, 0.0], 80.0) + (1.6 * h).max(20.0)
        };
        let g = o(sh, -10.0, -25.0 * l, 0.0);
        let m = [back_x(70.0 * l, sh[2] + 10.0), 70.0 * l, sh[2] + 10.0];
        let inf = [back_x(85.0 * l, sh[2] - 130.0), 85.0 * l, sh[2] - 130.0];
        let acr = o(sh, -8.0, 0.0, 40.0);
        add_bone(
            format!("scapula{sx}"),
            &format!("scapula{sx}"),
            Shape::Capsules(vec![
                cap(g, m, rmin(8.0)),
                cap(m, inf, rmin(8.0)),
                cap(inf, g, rmin(8.0)),
                cap(g, acr, rmin(8.0)),
            ]),
            lerp(m, inf, 0.5),
        );
        add_bone(
            format!("clavicle{sx}"),
            &format!("clavicle{sx}"),
            Shape::Capsules(vec![cap(s.clavicle_medial, s.clavicle_lateral, rmin(9.0))]),
            lerp(s.clavicle_medial, s.clavicle_lateral, 0.5),
        );
        add_bone(
            format!("ulna{sx}"),
            &format!("ulna{sx}"),
            Shape::Capsules(vec![cap(
                add(el, add(scale(e, -12.0), scale(fore, -10.0))),
                add(wr, scale(rd, -12.0)),
                rmin(9.0),
            )]),
            lerp(add(el, scale(e, -12.0)), add(wr, scale(rd, -12.0)), 0.5),
        );
        add_bone(
            format!("radius{sx}"),
            &format!("radius{sx}"),
            Shape::Capsules(vec![cap(
                add(el, add(scale(e, 14.0), scale(fore, 12.0))),
                add(wr, scale(rd, 12.0)),
                rmin(9.0),
            )]),
            lerp(add(el, scale(e, 14.0)), add(wr, scale(rd, 12.0)), 0.5),
        );
        let hd = normalize(sub(s.hand_end, wr));
        add_bone(
            format!("hand{sx}"),
            &format!("hand{sx}"),
            Shape::Capsules(vec![cap(
                add(wr, scale(hd, 12.0)),
                s.hand_end_inner,
                rmin(12.0),
            )]),
            add(wr, scale(hd, 40.0)),
        );
    }
    out
}

pub fn asis(s: &SideJoints, side: Side) -> V3 {
    o(s.hip, 45.0, 18.0 * side.sign(), 80.0)
}

pub fn symphysis(j: &Joints) -> V3 {
    let h = j.left.hip;
    [h[0] + 45.0, 0.0, h[2] - 45.0]
}

/// The bone parts placed in the grid.
pub struct Placed {
    pub bones: Vec<BoneDef>,
    /// Per cell: the index of its bone in `bones`, or `u16::MAX` for flesh.
    pub cell_bone: Vec<u16>,
}

pub const FLESH: u16 = u16::MAX;

/// Put every bone's cells into the grid.
pub fn place(core: &Core, joints: &Joints, d: &Domain) -> Result<Placed, BodyError> {
    let bones = definitions(joints, d);
    let occ = &core.occupied;
    let mut cell_bone = vec![FLESH; occ.len()];
    let offsets: Vec<[isize; 3]> = (0..27)
        .map(|q| [q % 3 - 1, (q / 3) % 3 - 1, q / 9 - 1])
        .filter(|o| *o != [0, 0, 0])
        .collect();
    let interior = |c: usize| -> bool {
        occ[c]
            && offsets
                .iter()
                .all(|&dd| d.neighbour(c, dd).is_some_and(|n| occ[n]))
    };
    let segment_of: Vec<&str> = bones.iter().map(|b| b.segment.as_str()).collect();
    // The femoral heads (the femurs' spheres) are theirs against the bones placed before them: a
    // bone keeps a cell from the cells inside another's head sphere as from its cells, so the head
    // stays round and its socket keeps the cell of flesh from it instead (placed first, the pelvis
    // cut the femoral head flat under the acetabular roof, and the head turned like a cam under its
    // joint space). Not the humeral heads: kept whole against the trunk skeleton, the shoulder's
    // motions measured 10 deg lower in three directions of four (docs/reference-body.md).
    let mut reserved = vec![FLESH; occ.len()];
    for (bi, bone) in bones.iter().enumerate() {
        if !bone.segment.starts_with("femur") {
            continue;
        }
        if let Shape::Capsules(caps) = &bone.shape {
            for c in caps.iter().filter(|c| c.a == c.b) {
                for (cell, r) in reserved.iter_mut().enumerate() {
                    if occ[cell] && *r == FLESH && dist(d.cell_centre(cell), c.a) <= c.r {
                        *r = bi as u16;
                    }
                }
            }
        }
    }
    // Candidate cells near any capsule: scan the bounding box of each shape.
    for (bi, bone) in bones.iter().enumerate() {
        let free = |c: usize, cell_bone: &[u16]| -> bool {
            offsets
                .iter()
                .chain(std::iter::once(&[0, 0, 0]))
                .all(|&dd| {
                    d.neighbour(c, dd).is_none_or(|n| {
                        let b = cell_bone[n];
                        let r = reserved[n];
                        (b == FLESH || segment_of[b as usize] == bone.segment)
                            && (r == FLESH || segment_of[r as usize] == bone.segment)
                    })
                })
        };
        // Below 10 mm grids, forearm and hand bones and the fibula only need flesh on their faces:
        // the forearm and the mitten are too thin for a full cell of flesh all round, and so is
        // the lateral side of the ankle (the fibula stopped 130 mm above its malleolus). (At coarser grids this
        // leaves no room for the radius beside the ulna; they take one cell each there.)
        let thin = d.h < 10.0
            && ["ulna", "radius", "hand", "fibula"]
                .iter()
                .any(|t| bone.segment.starts_with(t));
        let face6 = |c: usize| -> bool {
            [
                [1, 0, 0],
                [-1, 0, 0],
                [0, 1, 0],
                [0, -1, 0],
                [0, 0, 1],
                [0, 0, -1],
            ]
            .iter()
            .all(|&dd| d.neighbour(c, dd).is_some_and(|n| occ[n]))
        };
        let mut chosen: Vec<usize> = (0..occ.len())
            .filter(|&c| {
                occ[c]
                    && bone.shape.contains(d.cell_centre(c))
                    && (interior(c) || (thin && face6(c)))
                    && free(c, &cell_bone)
            })
            .collect();
        let face_interior = |c: usize| -> bool {
            occ[c]
                && [
                    [1, 0, 0],
                    [-1, 0, 0],
                    [0, 1, 0],
                    [0, -1, 0],
                    [0, 0, 1],
                    [0, 0, -1],
                ]
                .iter()
                .all(|&dd| d.neighbour(c, dd).is_some_and(|n| occ[n]))
        };
        // At coarse grids a limb's core is only a few cells across, so a slender bone's shaft has
        // few or no interior cells inside its capsule: without more, the humerus is its head alone and
        // the elbow's landmarks land at the shoulder. There, every cell its capsules' axes pass
        // through joins the bone where flesh covers its six faces, so each long bone reaches both of
        // its joints.
        // Only the single long bones of the limbs: the paired forearm and shank bones have no room
        // for two chains with flesh between them at these grids, and the spine, trunk and girdle
        // bones keep the cells whose landmarks the joints were checked with.
        let long = ["humerus", "femur", "tibia"]
            .iter()
            .any(|t| bone.segment.starts_with(t));
        if d.h >= 10.0 && long {
            if let Shape::Capsules(caps) = &bone.shape {
                // Long capsules only (shafts, not joint ends), and not their last two cells at
                // either end, which stay flesh for the joint space to the next bone.
                for c in caps.iter().filter(|c| dist(c.a, c.b) > 6.0 * d.h) {
                    let len = dist(c.a, c.b);
                    let steps = (len / (0.25 * d.h)).ceil().max(1.0) as usize;
                    let margin = 2.0 * d.h / len;
                    for k in 0..=steps {
                        let t = k as f64 / steps as f64;
                        if t < margin || t > 1.0 - margin {
                            continue;
                        }
                        let p = lerp(c.a, c.b, t);
                        let Some(at) = d.cell_containing(p) else {
                            continue;
                        };
                        // The admissible cell nearest the axis point, within two cells of it: the
                        // limb's core need not be centred on the rig's joint line.
                        let mut best: Option<(f64, usize)> = None;
                        for q in 0..125isize {
                            let o = [q % 5 - 2, (q / 5) % 5 - 2, q / 25 - 2];
                            let Some(cell) = d.neighbour(at, o) else {
                                continue;
                            };
                            let dd = dist(d.cell_centre(cell), p);
                            if dd <= 2.0 * d.h
                                && best.is_none_or(|(b, _)| dd < b)
                                && occ[cell]
                                && face_interior(cell)
                                && free(cell, &cell_bone)
                            {
                                best = Some((dd, cell));
                            }
                        }
                        if let Some((_, cell)) = best {
                            if !chosen.contains(&cell) {
                                chosen.push(cell);
                            }
                        }
                    }
                }
            }
        }
        for strict in [true, false] {
            if !chosen.is_empty() {
                break;
            }
            // The nearest admissible cell to the anchor, within 6 grid sizes; for a midline bone
            // a cell on the midplane.
            let midline = !bone.segment.ends_with("_l") && !bone.segment.ends_with("_r");
            let mut best: Option<(f64, usize)> = None;
            for c in 0..occ.len() {
                if midline && d.mirror_cell(c) != c {
                    continue;
                }
                let dd = dist(d.cell_centre(c), bone.anchor);
                if dd < 6.0 * d.h
                    && (if strict {
                        interior(c)
                    } else {
                        face_interior(c)
                    })
                    && free(c, &cell_bone)
                    && best.is_none_or(|(b, _)| dd < b)
                {
                    best = Some((dd, c));
                }
            }
            if let Some((_, c)) = best {
                chosen.push(c);
            }
        }
        if chosen.is_empty() {
            return Err(BodyError::NoRoomForBone {
                bone: bone.title.clone(),
            });
        }
        for c in chosen {
            cell_bone[c] = bi as u16;
        }
    }
    Ok(Placed { bones, cell_bone })
}
