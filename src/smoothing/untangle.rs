//! Untangling after a pose, the way an engineer fixes the last bad elements of a positioned model
//! by hand, automated: the soft-tissue nodes of hexes whose scaled Jacobian fell below a target
//! move to where their hexes are untangled. The objective of a move is the sum over the hexes it
//! touches of the untangling measure of [`crate::body::hex_tangle`] (every corner's normalised
//! Jacobian short of the target, summed: 0 when all reach it), so a move that spoils a good
//! neighbour pays for it; in a model, shells (the skin) below a scaled Jacobian of 0.2 count too,
//! by how far short they are.
//! Moves are pattern searches (14 directions, shrinking step) of single nodes, then of the movable
//! nodes of each bad hex's faces and of the whole hex together (a sheared layer must move as one),
//! and of each folded shell. What those moves leave below the target is then polished worst first:
//! each movable node within two hex neighbourhoods of a bad hex moves (the same pattern search) to
//! where the scaled Jacobians of its elements, capped a little above the target, are largest in
//! the leximin order (the least first, then the next): a neighbour of a bad hex makes room for it
//! without becoming bad itself, which a move judged by the bad hexes alone cannot see. The
//! polishing is kept only if it leaves fewer inverted hexes, or as many and fewer below the
//! target, or as many of both and a higher least scaled Jacobian. What it still leaves below the
//! target goes to a joint ascent of the same nodes, all moving at once along the gradient of a
//! soft minimum of their elements' corner Jacobians (the pattern searches stop where a corner
//! rises only when several nodes move together), kept on the same terms.
//! Bones and other fixed nodes stay; a node given a plane (the skin's nodes in their tangent
//! plane, nodes just moved out of a bone on its surface) slides in it; a node moved out of a bone
//! may also move further out. No edge may shrink below a fifth of its length before untangling, so
//! elements cannot collapse; no move may invert a hex that is not inverted, fold a shell that is
//! not folded, nor take a contact's slave node into its master's solids. Sweeps repeat while
//! anything improves.

use std::collections::HashMap;

use crate::body::{hex_jacobians, hex_scaled_jacobian, hex_tangle_and_sj, HEX_EDGES as EDGES};
use crate::model::{ElementKind, FeModel};
use crate::quality::MasterSolid;

/// What [`untangle`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UntangleReport {
    /// Hexes below the target before and after.
    pub below_before: usize,
    pub below_after: usize,
    /// Inverted hexes (scaled Jacobian at most 0) before and after.
    pub inverted_before: usize,
    pub inverted_after: usize,
    /// Nodes moved at least once.
    pub moved: usize,
    pub sweeps: usize,
    /// Steps of the joint ascent that were kept (0 where none ran or it was not kept).
    pub ascent_steps: usize,
}

/// Untangle a posed model: the movable nodes are the soft tissue of the joint regions (`bone` has
/// no segment for them, `region_of` a region); the nodes of shells (the skin) among them slide in
/// the skin's tangent plane (the area-weighted normal of their shells where they are posed). The
/// model's hex8 elements and its shells are looked at; elements whose node ids do not resolve are
/// skipped.
pub fn untangle_model(
    model: &FeModel,
    bone: &[Option<u32>],
    region_of: &[Option<u32>],
    x: &mut [[f64; 3]],
    target: f64,
) -> UntangleReport {
    untangle_model_sliding(model, bone, region_of, x, target, &[])
}

/// As [`untangle_model`], the nodes of `planes` (node index, unit normal) sliding in the plane
/// through them normal to that (which takes the place of a skin node's own plane).
pub fn untangle_model_sliding(
    model: &FeModel,
    bone: &[Option<u32>],
    region_of: &[Option<u32>],
    x: &mut [[f64; 3]],
    target: f64,
    planes: &[(usize, [f64; 3])],
) -> UntangleReport {
    let mesh = ModelMesh::new(model, &model.node_index(), bone, region_of);
    mesh.untangle(x, target, planes, &[])
}

/// What the untangling needs of a model, by node index: its hex8 elements, its shells (the skin)
/// and which nodes are the soft tissue of the joint regions. Elements whose node ids do not resolve
/// are left out.
struct ModelMesh {
    hexes: Vec<[u32; 8]>,
    shells: Vec<Vec<u32>>,
    soft: Vec<bool>,
}

impl ModelMesh {
    fn new(
        model: &FeModel,
        index: &HashMap<u64, usize>,
        bone: &[Option<u32>],
        region_of: &[Option<u32>],
    ) -> Self {
        let mut hexes = Vec::new();
        let mut shells = Vec::new();
        for e in &model.elements {
            let Some(nodes) = e
                .node_ids()
                .iter()
                .map(|id| index.get(id).map(|&i| i as u32))
                .collect::<Option<Vec<u32>>>()
            else {
                continue;
            };
            match e.kind {
                ElementKind::Hex8 => {
                    if let Ok(h) = <[u32; 8]>::try_from(nodes) {
                        hexes.push(h);
                    }
                }
                ElementKind::Quad4 | ElementKind::Tri3 => shells.push(nodes),
                _ => {}
            }
        }
        ModelMesh {
            hexes,
            shells,
            soft: soft_region_nodes(model, bone, region_of),
        }
    }

    /// Which nodes may move at `x` (the soft tissue and the nodes of `planes`) and the plane each
    /// moving node slides in: the skin's tangent plane for shell nodes (the area-weighted normal of
    /// their shells at `x`, so the surface keeps its place to second order; NaN, held, where there
    /// is none), the given one for the nodes of `planes`.
    fn sliding(
        &self,
        x: &[[f64; 3]],
        planes: &[(usize, [f64; 3])],
    ) -> (Vec<bool>, Vec<Option<[f64; 3]>>) {
        let n = self.soft.len();
        let mut normal: Vec<Option<[f64; 3]>> = vec![None; n];
        for f in &self.shells {
            let p: Vec<[f64; 3]> = f.iter().map(|&v| x[v as usize]).collect();
            // Twice the area vector of the polygon (Newell's formula).
            let mut a = [0.0; 3];
            for k in 0..p.len() {
                let (u, w) = (p[k], p[(k + 1) % p.len()]);
                a[0] += (u[1] - w[1]) * (u[2] + w[2]);
                a[1] += (u[2] - w[2]) * (u[0] + w[0]);
                a[2] += (u[0] - w[0]) * (u[1] + w[1]);
            }
            for &v in f {
                let s = normal[v as usize].get_or_insert([0.0; 3]);
                for c in 0..3 {
                    s[c] += a[c];
                }
            }
        }
        let mut slide: Vec<Option<[f64; 3]>> = normal
            .into_iter()
            .map(|s| {
                s.map(|n| {
                    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
                    if l > 0.0 && l.is_finite() {
                        n.map(|c| c / l)
                    } else {
                        [f64::NAN; 3]
                    }
                })
            })
            .collect();
        let mut movable = self.soft.clone();
        for &(v, n) in planes {
            if let Some(s) = slide.get_mut(v) {
                *s = Some(n);
                movable[v] = true;
            }
        }
        (movable, slide)
    }

    /// Untangle at `x`, the nodes of `planes` on them (or off them on their normals' side), no
    /// move taking a slave node of `solids` into its master.
    fn untangle(
        &self,
        x: &mut [[f64; 3]],
        target: f64,
        planes: &[(usize, [f64; 3])],
        solids: &[MasterSolid],
    ) -> UntangleReport {
        let (movable, slide) = self.sliding(x, planes);
        // A node moved out of a bone may also move further out of it, not into it.
        let mut outward = vec![false; x.len()];
        for &(v, _) in planes {
            if let Some(o) = outward.get_mut(v) {
                *o = true;
            }
        }
        let guard = Guard::new(solids, x.len());
        untangle_constrained(
            x,
            (&self.hexes, &self.shells),
            &movable,
            (&slide, &outward, &guard),
            target,
            (200, POLISH_SWEEPS, ASCENT_ITERATIONS),
        )
    }

    /// A result's score (less is better): inverted elements (hexes and shells), then hexes below
    /// `target`, then minus the least hex scaled Jacobian.
    fn score(&self, x: &[[f64; 3]], target: f64) -> (usize, usize, f64) {
        let nan = |q: f64| if q.is_nan() { -1.0 } else { q };
        let (mut inverted, mut below, mut worst) = (0usize, 0usize, f64::INFINITY);
        for h in &self.hexes {
            let sj = nan(hex_scaled_jacobian(&h.map(|v| x[v as usize])));
            inverted += usize::from(sj <= 0.0);
            below += usize::from(sj < target);
            worst = worst.min(sj);
        }
        for f in &self.shells {
            inverted += usize::from(shell_sj(x, f) <= 0.0);
        }
        (inverted, below, -worst)
    }
}

/// Tolerance of [`refine_positions`]' contact check, mm: nodes less deep stay where they are.
pub const PUSH_OUT_TOL: f64 = 1e-3;

/// What [`refine_positions`] did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RefineReport {
    /// Soft-tissue nodes moved out of the solids of a contact's master side (each counted once
    /// per pass).
    pub pushed_out: usize,
    /// Whether the relaxed tissue was kept (see [`refine_positions`]).
    pub relaxed: bool,
    pub untangle: UntangleReport,
}

/// The refinement after a (stepped) pose: the soft-tissue nodes of the joint regions (as
/// [`untangle_model`] moves) and the nodes of rigid tissue that is no bone (a joint space riding on
/// its bone) that lie inside the solids of the master side of one of the model's contacts (a lining
/// kriged into the bone it slides on, the knee's joint space sunk into the condyles) move out onto
/// its surface, then the model is untangled, those nodes sliding in the surface's tangent plane or
/// moving further out, and no move taking a contact's slave node into its master (deeper than
/// [`PUSH_OUT_TOL`]; the masters' solids as they lie after the pose).
/// The untangling runs twice, on the pose and on the pose relaxed first ([`super::relax`]: the
/// soft tissue within three hex neighbourhoods of the hexes below `target` relaxed against its rest
/// shape, then moved out of the bones again), and the better result is kept: fewer inverted
/// elements (hexes and the skin's shells), then fewer hexes below `target`, then the higher least
/// scaled Jacobian (natively the two run side by side).
pub fn refine_positions(
    model: &FeModel,
    bone: &[Option<u32>],
    region_of: &[Option<u32>],
    x: &mut [[f64; 3]],
    target: f64,
) -> RefineReport {
    let contacts = crate::io::keyword::contact_sides(model);
    let index = model.node_index();
    let mesh = ModelMesh::new(model, &index, bone, region_of);
    // Rigid tissue that is no bone (a joint space riding on its bone) may be moved out too: it is
    // flesh in the deck, rigid only for the blend.
    let on_bone = model.bone_part_nodes(&index);
    let push_movable: Vec<bool> = mesh
        .soft
        .iter()
        .enumerate()
        .map(|(i, &soft)| soft || (bone.get(i).is_some_and(Option::is_some) && !on_bone[i]))
        .collect();
    // The bones stay where the pose put them: their solids are built once, for the moves out
    // and the untangling's guard.
    let solids: Vec<MasterSolid> = contacts
        .iter()
        .filter_map(|c| MasterSolid::new(model, &index, c, x))
        .collect();
    let pushed = crate::quality::push_out(&solids, x, &push_movable, PUSH_OUT_TOL);
    // Two ways from here, the better kept: untangle at once, or relax the tissue around the bad
    // hexes first (tissue squeezed into a bend flows out of it; but the relaxed state can leave
    // the untangling less to work with). Natively they run side by side.
    let mut relaxed = x.to_vec();
    let direct = |x: &mut [[f64; 3]]| (mesh.untangle(x, target, &pushed, &solids), pushed.len());
    let after_relax = |x: &mut [[f64; 3]]| {
        let (movable, slide) = mesh.sliding(x, &pushed);
        let active = near_bad(x, &mesh.hexes, &movable, target, RELAX_RINGS);
        let rest: Vec<[f64; 3]> = model.nodes.iter().map(|n| n.pos).collect();
        super::relax::relax(x, &rest, &mesh.hexes, &active, &slide);
        // The relaxation knows no contact: what it put inside a bone moves out again.
        let mut planes = pushed.clone();
        merge_planes(
            &mut planes,
            crate::quality::push_out(&solids, x, &push_movable, PUSH_OUT_TOL),
        );
        (mesh.untangle(x, target, &planes, &solids), planes.len())
    };
    #[cfg(not(target_arch = "wasm32"))]
    let ((a, pa), (b, pb)) = rayon::join(|| direct(x), || after_relax(&mut relaxed));
    #[cfg(target_arch = "wasm32")]
    let ((a, pa), (b, pb)) = (direct(x), after_relax(&mut relaxed));
    let take_relaxed = mesh.score(&relaxed, target) < mesh.score(x, target);
    if take_relaxed {
        x.copy_from_slice(&relaxed);
    }
    let (untangle, pushed_out) = if take_relaxed { (b, pb) } else { (a, pa) };
    RefineReport {
        pushed_out,
        relaxed: take_relaxed,
        untangle,
    }
}

/// `planes` with those of `more` (by node) taking the place of any they had.
fn merge_planes(planes: &mut Vec<(usize, [f64; 3])>, more: Vec<(usize, [f64; 3])>) {
    for q in more {
        match planes.iter_mut().find(|p| p.0 == q.0) {
            Some(p) => *p = q,
            None => planes.push(q),
        }
    }
}

/// The scaled Jacobian the untangling raises a shell (the skin) to when it is below; no move may
/// fold a shell (scaled Jacobian 0 or less) that is not folded.
const SKIN_TARGET: f64 = 0.2;

/// Hex neighbourhoods around the bad hexes that [`refine_positions`] relaxes.
const RELAX_RINGS: usize = 3;

/// Hex neighbourhoods around the hexes still bad after the untangling's moves whose nodes are
/// polished worst first, and how far above the target the polishing lifts what it can.
const POLISH_RINGS: usize = 2;
const POLISH_MARGIN: f64 = 0.1;
/// At most this many polishing sweeps (each visits every node near a bad hex once).
const POLISH_SWEEPS: usize = 50;
/// The joint ascent after the polishing: the soft minimum's sharpness (terms 0.01 above the least
/// weigh e^-1 of it) and at most this many gradient steps (tried or taken).
const ASCENT_BETA: f64 = 100.0;
const ASCENT_ITERATIONS: usize = 1000;

/// The movable nodes of the hexes within `rings` hex neighbourhoods (sharing a node) of a hex
/// below `target`.
fn near_bad(
    x: &[[f64; 3]],
    hexes: &[[u32; 8]],
    movable: &[bool],
    target: f64,
    rings: usize,
) -> Vec<bool> {
    let n = x.len();
    let mut node_hexes: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (h, hex) in hexes.iter().enumerate() {
        for &v in hex {
            node_hexes[v as usize].push(h as u32);
        }
    }
    let mut mark = vec![false; hexes.len()];
    let mut front: Vec<usize> = (0..hexes.len())
        .filter(|&h| {
            hexes[h].iter().all(|&v| (v as usize) < n) && {
                let q = hex_scaled_jacobian(&hexes[h].map(|v| x[v as usize]));
                q.is_nan() || q < target
            }
        })
        .collect();
    for &h in &front {
        mark[h] = true;
    }
    for _ in 0..rings {
        let mut next = Vec::new();
        for &h in &front {
            for &v in &hexes[h] {
                for &k in &node_hexes[v as usize] {
                    if !mark[k as usize] {
                        mark[k as usize] = true;
                        next.push(k as usize);
                    }
                }
            }
        }
        front = next;
    }
    let mut active = vec![false; n];
    for (h, hex) in hexes.iter().enumerate() {
        if mark[h] {
            for &v in hex {
                active[v as usize] = movable[v as usize];
            }
        }
    }
    active
}

/// Per node: soft tissue of a joint region (`bone` has no segment for it, `region_of` a region).
fn soft_region_nodes(
    model: &FeModel,
    bone: &[Option<u32>],
    region_of: &[Option<u32>],
) -> Vec<bool> {
    (0..model.nodes.len())
        .map(|i| {
            bone.get(i).is_some_and(Option::is_none)
                && region_of.get(i).is_some_and(Option::is_some)
        })
        .collect()
}

/// Hex faces by local nodes, in the order the groups are tried (the model's faces of
/// [`ElementKind::faces`], the last three in another order; the order changes which move wins).
const FACES: [[usize; 4]; 6] = [
    [0, 3, 2, 1],
    [4, 5, 6, 7],
    [0, 1, 5, 4],
    [2, 3, 7, 6],
    [0, 4, 7, 3],
    [1, 2, 6, 5],
];

/// A shell's scaled Jacobian at `x` (a quad for 4 nodes, else a triangle; -1 where it is undefined:
/// degenerate).
fn shell_sj(x: &[[f64; 3]], shell: &[u32]) -> f64 {
    let kind = if shell.len() == 4 {
        ElementKind::Quad4
    } else {
        ElementKind::Tri3
    };
    let p: Vec<[f64; 3]> = shell.iter().map(|&v| x[v as usize]).collect();
    match crate::quality::element_quality(kind, &p) {
        Ok(q) if !q.scaled_jacobian.is_nan() => q.scaled_jacobian,
        _ => -1.0,
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Whether ascending `a` comes after ascending `b` in the leximin order (the first value that
/// differs by more than rounding is larger in `a`).
fn leximin_above(a: &[f64], b: &[f64]) -> bool {
    for (p, q) in a.iter().zip(b) {
        if p > &(q + 1e-12) {
            return true;
        }
        if p < &(q - 1e-12) {
            return false;
        }
    }
    false
}

/// The contacts' master solids a move must not take a slave node into (deeper than
/// [`PUSH_OUT_TOL`]) when it was not that deep before.
struct Guard<'a> {
    solids: &'a [MasterSolid],
    /// Per node: the solids it is a slave node of.
    slave_of: Vec<Vec<u32>>,
}

impl<'a> Guard<'a> {
    fn new(solids: &'a [MasterSolid], n: usize) -> Self {
        let mut slave_of: Vec<Vec<u32>> = vec![Vec::new(); n];
        for (k, s) in solids.iter().enumerate() {
            for &v in &s.slave_nodes {
                if let Some(l) = slave_of.get_mut(v) {
                    l.push(k as u32);
                }
            }
        }
        Guard { solids, slave_of }
    }

    /// Whether node `v` at `p` lies deeper than the tolerance in a solid it is a slave node of.
    fn deep(&self, v: usize, p: [f64; 3]) -> bool {
        self.slave_of[v].iter().any(|&k| {
            self.solids[k as usize]
                .depth(p)
                .is_some_and(|(_, d)| d > PUSH_OUT_TOL)
        })
    }
}

struct Mesh<'a> {
    hexes: &'a [[u32; 8]],
    /// Per node: the unit normal of the plane it slides in, if it slides.
    slide: &'a [Option<[f64; 3]>],
    /// Per node (where given): whether it may also leave its plane on its normal's side.
    outward: &'a [bool],
    guard: &'a Guard<'a>,
    node_hexes: Vec<Vec<u32>>,
    /// The shells (the skin) and, per node, those at it with a movable node.
    shells: &'a [Vec<u32>],
    node_shells: Vec<Vec<u32>>,
    /// Per node: the shortest allowed length of its edges.
    min_edge: Vec<f64>,
}

impl Mesh<'_> {
    fn points(&self, x: &[[f64; 3]], h: u32) -> [[f64; 3]; 8] {
        self.hexes[h as usize].map(|v| x[v as usize])
    }

    fn sj(&self, x: &[[f64; 3]], h: u32) -> f64 {
        let q = hex_scaled_jacobian(&self.points(x, h));
        if q.is_nan() {
            -1.0
        } else {
            q
        }
    }

    /// The elements of `per_node` (hexes or shells by node) at any node of `group`, each once.
    fn at(per_node: &[Vec<u32>], group: &[usize]) -> Vec<u32> {
        let mut found: Vec<u32> = group
            .iter()
            .flat_map(|&v| per_node[v].iter().copied())
            .collect();
        found.sort_unstable();
        found.dedup();
        found
    }

    fn shell_sj(&self, x: &[[f64; 3]], s: u32) -> f64 {
        shell_sj(x, &self.shells[s as usize])
    }

    /// The part of offset `o` node `v` may take: all of it, or its component in the plane `v`
    /// slides in (off the plane too where `v` may move outward and `o` points that way); nothing
    /// for a held node.
    fn allowed(&self, v: usize, o: [f64; 3]) -> [f64; 3] {
        match self.slide.get(v).copied().flatten() {
            Some(n) if n[0].is_nan() => [0.0; 3],
            Some(n) => {
                let d = o[0] * n[0] + o[1] * n[1] + o[2] * n[2];
                if d > 0.0 && self.outward.get(v).copied().unwrap_or(false) {
                    o
                } else {
                    [o[0] - d * n[0], o[1] - d * n[1], o[2] - d * n[2]]
                }
            }
            None => o,
        }
    }

    /// The scaled Jacobians of the hexes `hs` and shells `ss` at node `v`, each capped at `cap`,
    /// in ascending order; `None` where an edge at `v` is shorter than allowed.
    /// `None` too where a hex of `hs` marked `upright` is inverted or a shell of `ss` marked
    /// `unfolded` folded.
    fn capped(
        &self,
        x: &[[f64; 3]],
        v: usize,
        (hs, ss): (&[u32], &[u32]),
        cap: f64,
        (upright, unfolded): (&[bool], &[bool]),
    ) -> Option<Vec<f64>> {
        let mut q = Vec::with_capacity(hs.len() + ss.len());
        for (k, &h) in hs.iter().enumerate() {
            let hex = &self.hexes[h as usize];
            for e in EDGES {
                let (a, b) = (hex[e[0]] as usize, hex[e[1]] as usize);
                if (a == v || b == v) && dist(x[a], x[b]) < self.min_edge[v] {
                    return None;
                }
            }
            let sj = self.sj(x, h);
            if upright[k] && sj <= 0.0 {
                return None;
            }
            q.push(sj.min(cap));
        }
        // A shell's target is its own: scaled to the hexes' so that both compare on one scale.
        for (k, &s) in ss.iter().enumerate() {
            let sj = self.shell_sj(x, s);
            if unfolded[k] && sj <= 0.0 {
                return None;
            }
            q.push(sj.min(SKIN_TARGET) * cap / SKIN_TARGET);
        }
        q.sort_unstable_by(f64::total_cmp);
        Some(q)
    }

    /// Worst-first polishing of node `v`: a pattern search (directions `dirs`, shrinking step)
    /// for the position at which the scaled Jacobians of its hexes and shells, capped at `cap`,
    /// are largest in the leximin order (the least first, then the next, ...). A neighbour of a
    /// bad hex may so make room for it without being made bad itself, which a move judged by the
    /// bad hexes alone cannot see. Whether it moved.
    fn polish(&self, x: &mut [[f64; 3]], v: usize, cap: f64, dirs: &[[f64; 3]]) -> bool {
        let (hs, ss) = (&self.node_hexes[v], &self.node_shells[v]);
        let upright: Vec<bool> = hs.iter().map(|&h| self.sj(x, h) > 0.0).collect();
        let unfolded: Vec<bool> = ss.iter().map(|&s| self.shell_sj(x, s) > 0.0).collect();
        let keep = (upright.as_slice(), unfolded.as_slice());
        let Some(mut q) = self.capped(x, v, (hs, ss), cap, keep) else {
            return false;
        };
        if q.first().is_none_or(|&w| w >= cap) {
            return false;
        }
        let guarded = !self.guard.slave_of[v].is_empty() && !self.guard.deep(v, x[v]);
        let base = x[v];
        let mut step = 2.0 * self.min_edge[v];
        let floor = 0.05 * self.min_edge[v];
        let (mut offset, mut moved, mut tries) = ([0.0; 3], false, 0);
        while step > floor && tries < 60 {
            tries += 1;
            let mut best: Option<(Vec<f64>, [f64; 3])> = None;
            for d in dirs {
                let o = self.allowed(
                    v,
                    [
                        offset[0] + step * d[0],
                        offset[1] + step * d[1],
                        offset[2] + step * d[2],
                    ],
                );
                x[v] = [base[0] + o[0], base[1] + o[1], base[2] + o[2]];
                if guarded && self.guard.deep(v, x[v]) {
                    continue;
                }
                let Some(qn) = self.capped(x, v, (hs, ss), cap, keep) else {
                    continue;
                };
                if leximin_above(&qn, best.as_ref().map_or(&q, |b| &b.0)) {
                    best = Some((qn, o));
                }
            }
            match best {
                Some((qn, o)) => {
                    offset = o;
                    q = qn;
                    moved = true;
                }
                None => step *= 0.5,
            }
            x[v] = [
                base[0] + offset[0],
                base[1] + offset[1],
                base[2] + offset[2],
            ];
        }
        moved
    }

    /// The terms of [`Mesh::ascend`]'s objective at `x`: the nine normalised Jacobians (corners and
    /// centre) of each hex of `hs` and the scaled Jacobian of each shell of `ss` (scaled to the
    /// hexes' scale as in [`Mesh::capped`]), each capped at `cap`.
    fn terms(&self, x: &[[f64; 3]], (hs, ss): (&[u32], &[u32]), cap: f64, out: &mut Vec<f64>) {
        out.clear();
        for &h in hs {
            out.extend(self.hex_terms(x, h, cap));
        }
        for &s in ss {
            out.push(self.shell_term(x, s, cap));
        }
    }

    /// Hex `h`'s nine terms of [`Mesh::terms`].
    fn hex_terms(&self, x: &[[f64; 3]], h: u32, cap: f64) -> [f64; 9] {
        let (c, m) = hex_jacobians(&self.points(x, h));
        let mut t = [m; 9];
        t[..8].copy_from_slice(&c);
        t.map(|j| if j.is_nan() { -1.0 } else { j.min(cap) })
    }

    /// Shell `s`'s term of [`Mesh::terms`].
    fn shell_term(&self, x: &[[f64; 3]], s: u32, cap: f64) -> f64 {
        self.shell_sj(x, s).min(SKIN_TARGET) * cap / SKIN_TARGET
    }

    /// Whether a step from `from` to `x` keeps the rules of every move for the nodes `group`: no
    /// edge at one shorter than allowed and shorter than it was (the error names the node and the
    /// edge's other end), no slave node of `guarded` deep in its master (the node and
    /// `usize::MAX`), no hex of `hs` marked `upright`
    /// inverted, no shell of `ss` marked `unfolded` folded (an empty error).
    fn admissible(
        &self,
        (from, x): (&[[f64; 3]], &[[f64; 3]]),
        group: &[usize],
        (hs, ss): (&[u32], &[u32]),
        (upright, unfolded): (&[bool], &[bool]),
        guarded: &[usize],
    ) -> Result<(), Vec<(usize, usize)>> {
        let mut culprits: Vec<(usize, usize)> = guarded
            .iter()
            .filter(|&&v| self.guard.deep(v, x[v]))
            .map(|&v| (v, usize::MAX))
            .collect();
        for &v in group {
            for &h in &self.node_hexes[v] {
                let hex = &self.hexes[h as usize];
                for e in EDGES {
                    let (a, b) = (hex[e[0]] as usize, hex[e[1]] as usize);
                    if a != v && b != v {
                        continue;
                    }
                    let l = dist(x[a], x[b]);
                    if l < self.min_edge[v] && l < dist(from[a], from[b]) {
                        culprits.push((v, if a == v { b } else { a }));
                    }
                }
            }
        }
        if !culprits.is_empty() {
            culprits.sort_unstable();
            culprits.dedup();
            return Err(culprits);
        }
        let kept = hs
            .iter()
            .zip(upright)
            .all(|(&h, &up)| !up || self.sj(x, h) > 0.0)
            && ss
                .iter()
                .zip(unfolded)
                .all(|(&s, &up)| !up || self.shell_sj(x, s) > 0.0);
        if kept {
            Ok(())
        } else {
            Err(Vec::new())
        }
    }

    /// Joint ascent of the nodes `group` (all at once, where the pattern searches move one node
    /// or one face at a time): gradient steps on the soft minimum
    /// `m - ln(sum exp(-ASCENT_BETA (t - m))) / ASCENT_BETA` of the [`Mesh::terms`] at `cap`
    /// (`m` their least), the gradient by central differences and each node's part of it taken
    /// into the plane it slides in, the step grown after a success and halved after a failure.
    /// A step is taken when it raises the soft minimum and keeps [`Mesh::admissible`]. A bad hex
    /// whose worst corner can only rise when several nodes around it move together, each move
    /// alone lowering another corner, is lifted so. The steps taken.
    fn ascend(&self, x: &mut [[f64; 3]], group: &[usize], cap: f64, iterations: usize) -> usize {
        let group: Vec<usize> = group
            .iter()
            .copied()
            .filter(|&v| {
                !self
                    .slide
                    .get(v)
                    .copied()
                    .flatten()
                    .is_some_and(|n| n[0].is_nan())
            })
            .collect();
        let hs = Self::at(&self.node_hexes, &group);
        let ss = Self::at(&self.node_shells, &group);
        let upright: Vec<bool> = hs.iter().map(|&h| self.sj(x, h) > 0.0).collect();
        let unfolded: Vec<bool> = ss.iter().map(|&s| self.shell_sj(x, s) > 0.0).collect();
        let keep = (upright.as_slice(), unfolded.as_slice());
        let guarded: Vec<usize> = group
            .iter()
            .copied()
            .filter(|&v| !self.guard.slave_of[v].is_empty() && !self.guard.deep(v, x[v]))
            .collect();
        // The soft minimum is `m - ln(sum) / ASCENT_BETA` of the sum of `e^(-ASCENT_BETA (t - m))`
        // at any reference `m`: it rises where that sum, at the same reference, falls (compared
        // so, the logarithm is not needed).
        let least = |t: &[f64]| t.iter().copied().fold(f64::INFINITY, f64::min);
        let weight = |q: f64, m: f64| super::relax::exp(-ASCENT_BETA * (q - m));
        let sum = |t: &[f64], m: f64| t.iter().map(|&q| weight(q, m)).sum::<f64>();
        let mut t = Vec::new();
        self.terms(x, (&hs, &ss), cap, &mut t);
        if t.iter().all(|&q| q >= cap) {
            return 0;
        }
        let mut m = least(&t);
        let mut f = sum(&t, m);
        // The weight of each term in the soft minimum's gradient, by hex and by shell.
        let pos_h: HashMap<u32, usize> = hs.iter().enumerate().map(|(k, &h)| (h, k)).collect();
        let pos_s: HashMap<u32, usize> = ss.iter().enumerate().map(|(k, &s)| (s, k)).collect();
        let unit = group
            .iter()
            .map(|&v| self.min_edge[v])
            .fold(f64::INFINITY, f64::min);
        let mut step = 0.5 * unit;
        let floor = 1e-3 * unit;
        let mut steps = 0;
        let mut trial = x.to_vec();
        let mut tn = Vec::new();
        let mut frozen = vec![false; group.len()];
        // Per node: the nodes at the other end of its edges that may not come nearer.
        let mut apart: Vec<Vec<usize>> = vec![Vec::new(); group.len()];
        let (mut grad, mut largest): (Vec<[f64; 3]>, f64) = (Vec::new(), 0.0);
        let mut fresh = false;
        for _ in 0..iterations {
            if step <= floor {
                break;
            }
            // The gradient, again only where the nodes or their holds changed.
            if !fresh {
                fresh = true;
                let w: Vec<f64> = t.iter().map(|&q| weight(q, m)).collect();
                let total = f;
                let hd = 1e-4 * unit;
                grad.clear();
                largest = 0.0;
                for (k, &v) in group.iter().enumerate() {
                    if frozen[k] {
                        grad.push([0.0; 3]);
                        continue;
                    }
                    let mut g = [0.0; 3];
                    let (hv, sv) = (&self.node_hexes[v], &self.node_shells[v]);
                    let local = |x: &[[f64; 3]]| -> f64 {
                        let mut sum = 0.0;
                        for &h in hv {
                            let k = 9 * pos_h[&h];
                            for (i, j) in self.hex_terms(x, h, cap).into_iter().enumerate() {
                                sum += w[k + i] * j;
                            }
                        }
                        for &s in sv {
                            sum += w[9 * hs.len() + pos_s[&s]] * self.shell_term(x, s, cap);
                        }
                        sum
                    };
                    let base = x[v];
                    for (a, ga) in g.iter_mut().enumerate() {
                        x[v][a] = base[a] + hd;
                        let up = local(x);
                        x[v][a] = base[a] - hd;
                        let down = local(x);
                        x[v][a] = base[a];
                        *ga = (up - down) / (2.0 * hd * total);
                    }
                    let mut g = self.allowed(v, g);
                    // No nearer to an edge's end that is too near: the part of the step towards it
                    // is taken out (the ends that the plane leaves no room to get away from hold it).
                    for &o in &apart[k] {
                        let e = [x[v][0] - x[o][0], x[v][1] - x[o][1], x[v][2] - x[o][2]];
                        let l2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
                        let d = g[0] * e[0] + g[1] * e[1] + g[2] * e[2];
                        if l2 > 0.0 && d < 0.0 {
                            g = self.allowed(
                                v,
                                [
                                    g[0] - d * e[0] / l2,
                                    g[1] - d * e[1] / l2,
                                    g[2] - d * e[2] / l2,
                                ],
                            );
                        }
                    }
                    largest = largest.max((g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt());
                    grad.push(g);
                }
            }
            if largest <= 0.0 {
                break;
            }
            trial.copy_from_slice(x);
            for (&v, g) in group.iter().zip(&grad) {
                for a in 0..3 {
                    trial[v][a] = x[v][a] + step * g[a] / largest;
                }
            }
            // A slave node the step takes into its master goes back onto the master's surface.
            for &v in &guarded {
                for &k in &self.guard.slave_of[v] {
                    if let Some((q, d)) = self.guard.solids[k as usize].depth(trial[v]) {
                        if d > 0.5 * PUSH_OUT_TOL {
                            trial[v] = q;
                        }
                    }
                }
            }
            self.terms(&trial, (&hs, &ss), cap, &mut tn);
            let rise = sum(&tn, m) < f * (1.0 - 1e-10);
            let adm = self.admissible((x, &trial), &group, (&hs, &ss), keep, &guarded);
            match adm {
                Ok(()) if rise => {
                    for &v in &group {
                        x[v] = trial[v];
                    }
                    std::mem::swap(&mut t, &mut tn);
                    m = least(&t);
                    f = sum(&t, m);
                    steps += 1;
                    fresh = false;
                    step *= 1.5;
                }
                // Nodes held by an edge or a master hold still from here on; the step is tried
                // again without them.
                Err(culprits) if !culprits.is_empty() => {
                    fresh = false;
                    for (v, other) in culprits {
                        let Ok(k) = group.binary_search(&v) else {
                            continue;
                        };
                        if other == usize::MAX || apart[k].contains(&other) {
                            // Held by a master, or by an edge whose other end moves too.
                            frozen[k] = true;
                            if let Ok(j) = group.binary_search(&other) {
                                frozen[j] = true;
                            }
                        } else {
                            apart[k].push(other);
                        }
                    }
                }
                _ => step *= 0.5,
            }
        }
        steps
    }

    /// The sum of the untangling measures (see [`crate::body::hex_tangle`]: 0 when every corner
    /// reaches the target, more negative the worse) of `hs`, and of the shells `ss` short of
    /// [`SKIN_TARGET`]; `None` when a hex of `hs` marked `upright` is inverted, a shell of `ss`
    /// marked `unfolded` folded, or an edge at a node of `group` is shorter than allowed.
    fn tangle(
        &self,
        x: &[[f64; 3]],
        group: &[usize],
        (hs, ss): (&[u32], &[u32]),
        target: f64,
        (upright, unfolded): (&[bool], &[bool]),
    ) -> Option<f64> {
        let mut tangle = 0.0;
        for (k, &s) in ss.iter().enumerate() {
            let sj = self.shell_sj(x, s);
            if unfolded[k] && sj <= 0.0 {
                return None;
            }
            tangle += (sj - SKIN_TARGET).min(0.0);
        }
        for (k, &h) in hs.iter().enumerate() {
            let (t, sj) = hex_tangle_and_sj(&self.points(x, h), target);
            if upright[k] && (sj.is_nan() || sj <= 0.0) {
                return None;
            }
            let hex = &self.hexes[h as usize];
            for e in EDGES {
                let (a, b) = (hex[e[0]] as usize, hex[e[1]] as usize);
                for &v in group {
                    if (a == v || b == v) && dist(x[a], x[b]) < self.min_edge[v] {
                        return None;
                    }
                }
            }
            tangle += t;
        }
        Some(tangle)
    }

    /// Pattern search: translate the nodes of `group` together along 14 directions with a
    /// shrinking step while the untangling measure of their hexes improves. Whether it moved.
    fn search(&self, x: &mut [[f64; 3]], group: &[usize], target: f64, dirs: &[[f64; 3]]) -> bool {
        let hs = Self::at(&self.node_hexes, group);
        let ss = Self::at(&self.node_shells, group);
        // No move may invert a hex that is not inverted, nor fold a shell that is not folded.
        let upright: Vec<bool> = hs.iter().map(|&h| self.sj(x, h) > 0.0).collect();
        let unfolded: Vec<bool> = ss.iter().map(|&s| self.shell_sj(x, s) > 0.0).collect();
        let Some(mut q) = self.tangle(x, group, (&hs, &ss), target, (&upright, &unfolded)) else {
            return false;
        };
        if q >= 0.0 {
            return false;
        }
        let unit = group
            .iter()
            .map(|&v| self.min_edge[v])
            .fold(f64::INFINITY, f64::min);
        let mut step = 10.0 * unit;
        let floor = 0.05 * unit;
        let base: Vec<[f64; 3]> = group.iter().map(|&v| x[v]).collect();
        // Nodes deep in a master solid already may move (out, the untangling willing); others may
        // not move in.
        let guarded: Vec<usize> = group
            .iter()
            .copied()
            .filter(|&v| !self.guard.slave_of[v].is_empty() && !self.guard.deep(v, x[v]))
            .collect();
        let mut offset = [0.0; 3];
        let mut moved = false;
        let mut tries = 0;
        let place = |x: &mut [[f64; 3]], o: [f64; 3]| {
            for (k, &v) in group.iter().enumerate() {
                let o = self.allowed(v, o);
                x[v] = [base[k][0] + o[0], base[k][1] + o[1], base[k][2] + o[2]];
            }
        };
        while step > floor && tries < 60 && q < 0.0 {
            tries += 1;
            let mut best: Option<(f64, [f64; 3])> = None;
            for d in dirs {
                let o = [
                    offset[0] + step * d[0],
                    offset[1] + step * d[1],
                    offset[2] + step * d[2],
                ];
                place(x, o);
                let Some(qn) = self.tangle(x, group, (&hs, &ss), target, (&upright, &unfolded))
                else {
                    continue;
                };
                if qn > q + 1e-12
                    && best.is_none_or(|(bq, _)| qn > bq)
                    && !guarded.iter().any(|&v| self.guard.deep(v, x[v]))
                {
                    best = Some((qn, o));
                }
            }
            match best {
                Some((qn, o)) => {
                    offset = o;
                    q = qn;
                    moved = true;
                }
                None => step *= 0.5,
            }
            place(x, offset);
        }
        moved
    }
}

/// Untangle the hexes of `hexes` (node indices into `x`) whose scaled Jacobian is below `target`,
/// moving only nodes with `movable` set. Deterministic.
pub fn untangle(
    x: &mut [[f64; 3]],
    hexes: &[[u32; 8]],
    movable: &[bool],
    target: f64,
    max_sweeps: usize,
) -> UntangleReport {
    untangle_sliding(x, hexes, movable, &[], target, max_sweeps)
}

/// As [`untangle`], where a movable node `v` with `slide[v]` a unit normal moves only in the plane
/// through it normal to that (a node of the skin slides on the skin); a normal of NaN holds it.
pub fn untangle_sliding(
    x: &mut [[f64; 3]],
    hexes: &[[u32; 8]],
    movable: &[bool],
    slide: &[Option<[f64; 3]>],
    target: f64,
    max_sweeps: usize,
) -> UntangleReport {
    let guard = Guard::new(&[], x.len());
    untangle_constrained(
        x,
        (hexes, &[]),
        movable,
        (slide, &[], &guard),
        target,
        (max_sweeps, POLISH_SWEEPS.min(max_sweeps), ASCENT_ITERATIONS),
    )
}

/// As [`untangle_sliding`], a node `v` with `outward[v]` set moving in the half-space on the side
/// of its plane that its normal points to (its plane or off it that way) instead of in the plane.
fn untangle_constrained(
    x: &mut [[f64; 3]],
    (hexes, shells): (&[[u32; 8]], &[Vec<u32>]),
    movable: &[bool],
    (slide, outward, guard): (&[Option<[f64; 3]>], &[bool], &Guard),
    target: f64,
    (max_sweeps, polish_sweeps, ascent_iterations): (usize, usize, usize),
) -> UntangleReport {
    // Aim a hair above the target: a hex left exactly at it must still read as at it when the
    // scaled Jacobian is evaluated again elsewhere, in another order of rounding.
    let target = target + 1e-9;
    let n = x.len();
    let valid: Vec<bool> = hexes
        .iter()
        .map(|h| h.iter().all(|&v| (v as usize) < n))
        .collect();
    let mut node_hexes: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (h, hex) in hexes.iter().enumerate() {
        if valid[h] {
            for &v in hex {
                if movable.get(v as usize).copied().unwrap_or(false) {
                    node_hexes[v as usize].push(h as u32);
                }
            }
        }
    }
    for l in &mut node_hexes {
        l.dedup();
    }
    let mut node_shells: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (k, f) in shells.iter().enumerate() {
        if f.iter().all(|&v| (v as usize) < n) {
            for &v in f {
                if movable.get(v as usize).copied().unwrap_or(false) {
                    node_shells[v as usize].push(k as u32);
                }
            }
        }
    }
    for l in &mut node_shells {
        l.dedup();
    }
    // The shells with a node that may move, each once.
    let mut live_shells: Vec<u32> = node_shells.iter().flatten().copied().collect();
    live_shells.sort_unstable();
    live_shells.dedup();
    let mut min_edge = vec![0.0; n];
    for (v, list) in node_hexes.iter().enumerate() {
        let mut shortest = f64::INFINITY;
        for &h in list {
            let hex = &hexes[h as usize];
            for e in EDGES {
                let (a, b) = (hex[e[0]] as usize, hex[e[1]] as usize);
                if a == v || b == v {
                    shortest = shortest.min(dist(x[a], x[b]));
                }
            }
        }
        min_edge[v] = if shortest.is_finite() {
            0.2 * shortest
        } else {
            0.0
        };
    }
    let mesh = Mesh {
        hexes,
        slide,
        outward,
        guard,
        node_hexes,
        shells,
        node_shells,
        min_edge,
    };
    let count = |x: &[[f64; 3]]| -> (usize, usize) {
        let (mut below, mut inverted) = (0, 0);
        for (h, _) in valid.iter().enumerate().filter(|(_, &ok)| ok) {
            let q = mesh.sj(x, h as u32);
            below += usize::from(q < target);
            inverted += usize::from(q <= 0.0);
        }
        (below, inverted)
    };
    let (below_before, inverted_before) = count(x);
    let mut report = UntangleReport {
        below_before,
        inverted_before,
        ..UntangleReport::default()
    };
    let s3 = 1.0 / 3f64.sqrt();
    let mut dirs: Vec<[f64; 3]> = vec![
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
    ];
    for c in 0..8 {
        dirs.push([
            if c & 1 == 0 { s3 } else { -s3 },
            if c & 2 == 0 { s3 } else { -s3 },
            if c & 4 == 0 { s3 } else { -s3 },
        ]);
    }
    let mut moved = vec![false; n];
    for _ in 0..max_sweeps {
        let bad: Vec<usize> = (0..hexes.len())
            .filter(|&h| valid[h] && mesh.sj(x, h as u32) < target)
            .collect();
        // Shells below their target (with a node that may move).
        let folded: Vec<u32> = live_shells
            .iter()
            .copied()
            .filter(|&f| mesh.shell_sj(x, f) < SKIN_TARGET)
            .collect();
        if bad.is_empty() && folded.is_empty() {
            break;
        }
        report.sweeps += 1;
        // Single nodes first, then the movable nodes of each folded shell, of each bad hex's faces
        // and of the whole hex moved together (a sheared or folded layer needs its nodes to move
        // as one).
        let live = |nodes: &mut dyn Iterator<Item = &u32>| -> Vec<usize> {
            nodes
                .map(|&v| v as usize)
                .filter(|&v| !mesh.node_hexes[v].is_empty())
                .collect()
        };
        let mut singles = live(
            &mut bad
                .iter()
                .flat_map(|&h| &hexes[h])
                .chain(folded.iter().flat_map(|&f| &shells[f as usize])),
        );
        singles.sort_unstable();
        singles.dedup();
        let mut groups: Vec<Vec<usize>> = singles.into_iter().map(|v| vec![v]).collect();
        let mut together = folded
            .iter()
            .map(|&f| live(&mut shells[f as usize].iter()))
            .collect::<Vec<_>>();
        for &h in &bad {
            let hex = hexes[h];
            for face in FACES {
                together.push(live(&mut face.iter().map(|&l| &hex[l])));
            }
            together.push(live(&mut hex.iter()));
        }
        groups.extend(together.into_iter().filter(|g| g.len() >= 2));
        let mut any = false;
        for g in &groups {
            if mesh.search(x, g, target, &dirs) {
                any = true;
                for &v in g {
                    moved[v] = true;
                }
            }
        }
        if !any {
            break;
        }
    }
    // What the bad hexes' own moves could not lift: worst-first polishing of the nodes within
    // POLISH_RINGS hex neighbourhoods of them, sweep after sweep while it helps; kept only if it
    // leaves fewer inverted hexes, or as many and fewer below the target, or as many of both and a
    // higher least scaled Jacobian.
    let before = x.to_vec();
    let moved_before = moved.clone();
    let judge = |x: &[[f64; 3]]| {
        let (below, inverted) = count(x);
        let worst = (0..hexes.len())
            .filter(|&h| valid[h])
            .map(|h| mesh.sj(x, h as u32))
            .fold(f64::INFINITY, f64::min);
        (inverted, below, -worst)
    };
    let unpolished = judge(x);
    // The movable nodes within POLISH_RINGS hex neighbourhoods of the hexes below the target.
    let near_polish = |x: &[[f64; 3]]| -> Vec<usize> {
        let active = near_bad(x, hexes, &vec![true; n], target, POLISH_RINGS);
        (0..n)
            .filter(|&v| active[v] && !mesh.node_hexes[v].is_empty())
            .collect()
    };
    let mut polished = false;
    for _ in 0..polish_sweeps {
        let bad: Vec<bool> = (0..hexes.len())
            .map(|h| valid[h] && mesh.sj(x, h as u32) < target)
            .collect();
        if !bad.contains(&true) {
            break;
        }
        let mut any = false;
        for v in near_polish(x) {
            if mesh.polish(x, v, target + POLISH_MARGIN, &dirs) {
                moved[v] = true;
                any = true;
            }
        }
        polished = true;
        report.sweeps += 1;
        if !any {
            break;
        }
    }
    if polished && judge(x) >= unpolished {
        x.copy_from_slice(&before);
        moved = moved_before;
    }
    // What the polishing left below the target: the nodes near it ascend together, kept only if
    // that judges better (so a pose the moves above untangle is not touched).
    if ascent_iterations > 0 && count(x).0 > 0 {
        let start = judge(x);
        let before = x.to_vec();
        let group = near_polish(x);
        let steps = mesh.ascend(x, &group, target + POLISH_MARGIN, ascent_iterations);
        let did = steps > 0;
        if did && judge(x) < start {
            for &v in &group {
                moved[v] |= x[v] != before[v];
            }
            report.ascent_steps = steps;
        } else {
            x.copy_from_slice(&before);
        }
    }
    let (below_after, inverted_after) = count(x);
    report.below_after = below_after;
    report.inverted_after = inverted_after;
    report.moved = moved.iter().filter(|&&m| m).count();
    report
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::io::keyword::ContactSides;

    /// A 3x3x3 block of unit cubes, node (i, j, k) at index i + 4 j + 16 k, whose 8 interior nodes
    /// are movable.
    pub(in crate::smoothing) fn block() -> (Vec<[f64; 3]>, Vec<[u32; 8]>, Vec<bool>) {
        let id = |i: usize, j: usize, k: usize| (k * 16 + j * 4 + i) as u32;
        let mut x = Vec::new();
        let mut movable = Vec::new();
        for k in 0..4 {
            for j in 0..4 {
                for i in 0..4 {
                    x.push([i as f64, j as f64, k as f64]);
                    movable.push((1..3).contains(&i) && (1..3).contains(&j) && (1..3).contains(&k));
                }
            }
        }
        let mut hexes = Vec::new();
        for k in 0..3 {
            for j in 0..3 {
                for i in 0..3 {
                    hexes.push([
                        id(i, j, k),
                        id(i + 1, j, k),
                        id(i + 1, j + 1, k),
                        id(i, j + 1, k),
                        id(i, j, k + 1),
                        id(i + 1, j, k + 1),
                        id(i + 1, j + 1, k + 1),
                        id(i, j + 1, k + 1),
                    ]);
                }
            }
        }
        (x, hexes, movable)
    }

    #[test]
    fn a_node_pushed_through_its_neighbours_comes_back_and_nothing_stays_inverted() {
        let (mut x, hexes, movable) = block();
        // Interior node (1, 1, 1) pushed past (2, 2, 2): its hexes invert.
        x[21] = [2.4, 2.3, 2.2];
        let r = untangle(&mut x, &hexes, &movable, 0.2, 20);
        assert!(r.inverted_before > 0, "{r:?}");
        assert_eq!(r.inverted_after, 0, "{r:?}");
        assert_eq!(r.below_after, 0, "{r:?}");
        let worst = (0..hexes.len())
            .map(|h| hex_scaled_jacobian(&hexes[h].map(|v| x[v as usize])))
            .fold(f64::INFINITY, f64::min);
        assert!(worst >= 0.2, "{worst}");
        // Fixed nodes did not move.
        for (i, p) in x.iter().enumerate() {
            if !movable[i] {
                let id = i as f64;
                let want = [id % 4.0, (id / 4.0).floor() % 4.0, (id / 16.0).floor()];
                assert_eq!(*p, want, "node {i}");
            }
        }
    }

    /// [`block`] with its interior nodes thrown about by `amplitude` (the same throw for the same
    /// `seed`).
    fn thrown_block(seed: f64, amplitude: f64) -> (Vec<[f64; 3]>, Vec<[u32; 8]>, Vec<bool>) {
        let (mut x, hexes, movable) = block();
        for (v, p) in x.iter_mut().enumerate() {
            if movable[v] {
                let t = v as f64 + seed * 13.1;
                p[0] += amplitude * (1.7 * t).sin();
                p[1] += amplitude * (2.3 * t).cos();
                p[2] += amplitude * (0.9 * t).sin();
            }
        }
        (x, hexes, movable)
    }

    /// `x` untangled to 0.2 with no contacts, planes or shells: the positions and the report.
    fn untangled(
        x: &[[f64; 3]],
        hexes: &[[u32; 8]],
        movable: &[bool],
        sweeps: (usize, usize, usize),
    ) -> (Vec<[f64; 3]>, UntangleReport) {
        let guard = Guard::new(&[], x.len());
        let mut y = x.to_vec();
        let r = untangle_constrained(
            &mut y,
            (hexes, &[]),
            movable,
            (&[], &[], &guard),
            0.2,
            sweeps,
        );
        (y, r)
    }

    #[test]
    fn polishing_lifts_what_the_bad_hexes_own_moves_leave_below_the_target() {
        // Every interior node thrown about (a state found by search in which the moves of the bad
        // hexes' nodes leave one hex below 0.2 and two movable nodes unmoved).
        let (x, hexes, movable) = thrown_block(210.0, 0.5);
        let run = |polish: usize| untangled(&x, &hexes, &movable, (20, polish, 0));
        let (_, plain) = run(0);
        assert!(plain.below_after > 0 && plain.moved < 8, "{plain:?}");
        let (y, polished) = run(20);
        assert_eq!(
            (polished.below_after, polished.inverted_after),
            (0, 0),
            "{polished:?}"
        );
        assert_eq!(polished.moved, 8, "{polished:?}");
        let worst = (0..hexes.len())
            .map(|h| hex_scaled_jacobian(&hexes[h].map(|v| y[v as usize])))
            .fold(f64::INFINITY, f64::min);
        assert!(worst >= 0.2, "{worst}");
        for (i, p) in y.iter().enumerate() {
            if !movable[i] {
                assert_eq!(*p, x[i], "node {i}");
            }
        }
    }

    #[test]
    fn the_joint_ascent_lifts_what_the_polishing_leaves_below_the_target() {
        // A state found by search in which the node-by-node polishing leaves three hexes below
        // 0.2 (none inverted) and the nodes moving together lift them all.
        let (x, hexes, movable) = thrown_block(341.0, 0.7);
        let run = |ascent: usize| untangled(&x, &hexes, &movable, (20, 20, ascent));
        let worst = |y: &[[f64; 3]]| {
            (0..hexes.len())
                .map(|h| hex_scaled_jacobian(&hexes[h].map(|v| y[v as usize])))
                .fold(f64::INFINITY, f64::min)
        };
        let (before, polished) = run(0);
        assert_eq!(
            (
                polished.below_after,
                polished.inverted_after,
                polished.ascent_steps
            ),
            (3, 0, 0),
            "{polished:?}"
        );
        let (y, ascended) = run(ASCENT_ITERATIONS);
        assert_eq!(
            (ascended.below_after, ascended.inverted_after),
            (0, 0),
            "{ascended:?}"
        );
        assert!(ascended.ascent_steps > 0, "{ascended:?}");
        assert!(
            worst(&y) >= 0.2 && worst(&y) > worst(&before),
            "{}",
            worst(&y)
        );
        // What came before the ascent is the same, so it is where the two part.
        assert_eq!(ascended.sweeps, polished.sweeps);
        for (i, p) in y.iter().enumerate() {
            if !movable[i] {
                assert_eq!(*p, x[i], "node {i}");
            }
        }
        // The ascent shortens no edge below a fifth of the shortest edge before the untangling
        // at either end (the bound of the moves before it), nor one already shorter.
        let shortest = |v: usize| {
            hexes
                .iter()
                .flat_map(|hex| {
                    EDGES
                        .iter()
                        .map(move |e| (hex[e[0]] as usize, hex[e[1]] as usize))
                })
                .filter(|&(a, b)| a == v || b == v)
                .map(|(a, b)| dist(x[a], x[b]))
                .fold(f64::INFINITY, f64::min)
        };
        for hex in &hexes {
            for e in EDGES {
                let (a, b) = (hex[e[0]] as usize, hex[e[1]] as usize);
                let allowed = [a, b]
                    .into_iter()
                    .filter(|&v| movable[v])
                    .map(|v| 0.2 * shortest(v))
                    .fold(0.0, f64::max);
                let l = dist(y[a], y[b]);
                assert!(
                    l >= allowed.min(dist(before[a], before[b])),
                    "edge {a}-{b}: {l}"
                );
            }
        }
    }

    #[test]
    fn a_mesh_untangled_to_the_target_is_not_polished() {
        // The polishing starts only where the untangling's own moves left a hex below the target.
        let (mut x, hexes, movable) = block();
        x[21] = [2.4, 2.3, 2.2];
        let (a, ra) = untangled(&x, &hexes, &movable, (20, 0, 0));
        let (b, rb) = untangled(&x, &hexes, &movable, (20, 20, ASCENT_ITERATIONS));
        // Nothing was left below the target, so there was nothing to polish.
        assert_eq!(ra.below_after, 0);
        assert_eq!(a, b);
        assert_eq!(ra, rb);
    }

    #[test]
    fn a_sliding_node_moves_only_in_its_plane() {
        let (mut x, hexes, movable) = block();
        x[21] = [2.4, 2.3, 2.2];
        // Node 21 slides in the plane normal to z; node 22 is held (a NaN normal).
        let mut slide = vec![None; x.len()];
        slide[21] = Some([0.0, 0.0, 1.0]);
        slide[22] = Some([f64::NAN; 3]);
        let r = untangle_sliding(&mut x, &hexes, &movable, &slide, 0.2, 20);
        assert!(
            r.inverted_before > 0 && r.inverted_after < r.inverted_before,
            "{r:?}"
        );
        assert_eq!(x[21][2], 2.2);
        assert_eq!(x[22], [2.0, 1.0, 1.0]);
    }

    #[test]
    fn no_move_inverts_a_hex_that_was_not() {
        let (mut x, hexes, movable) = block();
        // Every interior node thrown about: some hexes inverted, the rest poor.
        for (v, p) in x.iter_mut().enumerate() {
            if movable[v] {
                let t = v as f64;
                // (A state in which, without the rule, the untangling inverts a hex.)
                p[0] += (5.07 * 1.7 * t).sin();
                p[1] += (5.07 * 2.3 * t).cos();
                p[2] += (5.07 * 0.9 * t).sin();
            }
        }
        let sj = |x: &[[f64; 3]], h: usize| hex_scaled_jacobian(&hexes[h].map(|v| x[v as usize]));
        let upright: Vec<bool> = (0..hexes.len()).map(|h| sj(&x, h) > 0.0).collect();
        assert!(upright.iter().any(|&u| !u) && upright.iter().any(|&u| u));
        let r = untangle(&mut x, &hexes, &movable, 0.2, 20);
        assert!(r.moved > 0, "{r:?}");
        for (h, &u) in upright.iter().enumerate() {
            assert!(!u || sj(&x, h) > 0.0, "hex {h} inverted by the untangling");
        }
    }

    #[test]
    fn a_node_free_to_leave_its_plane_leaves_it_only_on_its_normals_side() {
        // Node 21 (at rest (1, 1, 1)) pushed up past its neighbours; the untangling brings it
        // down. Its plane is normal to z; with the normal up it may not go down, with it down it
        // may.
        let run = |normal: [f64; 3]| {
            let (mut x, hexes, _) = block();
            let mut movable = vec![false; x.len()];
            movable[21] = true;
            x[21] = [2.4, 2.3, 2.2];
            let mut slide = vec![None; x.len()];
            slide[21] = Some(normal);
            let mut outward = vec![false; x.len()];
            outward[21] = true;
            let guard = Guard::new(&[], x.len());
            let r = untangle_constrained(
                &mut x,
                (&hexes, &[]),
                &movable,
                (&slide, &outward, &guard),
                0.2,
                (20, 20, ASCENT_ITERATIONS),
            );
            (x[21], r)
        };
        let (up, r) = run([0.0, 0.0, 1.0]);
        assert!(up[2] >= 2.2, "{up:?}");
        assert!(r.inverted_after < r.inverted_before, "{r:?}");
        let (down, r) = run([0.0, 0.0, -1.0]);
        assert!(down[2] < 2.0, "{down:?}");
        assert_eq!((r.inverted_after, r.below_after), (0, 0), "{r:?}");
    }

    type Segments = Vec<Option<u32>>;

    /// The block of [`block`] as a model (part 2, flesh; node ids from 1) with node 21 (at rest
    /// (1, 1, 1)) pushed past its neighbours, the soft tissue of a joint region, the rest bone; and
    /// a cube [1.05, 1.65]^3, part 1 (bone), the master of a contact whose slave is the block. The
    /// cube holds where the untangling would put node 21 but not all the places that untangle it.
    fn block_and_bone() -> (FeModel, Vec<ContactSides>, Segments, Segments) {
        use crate::model::{Element, Node, Part, PartKind};
        let (mut x, hexes, _) = block();
        let mut movable = vec![false; x.len()];
        movable[21] = true;
        x[21] = [2.4, 2.3, 2.2];
        let mut m = FeModel::default();
        for (i, p) in x.iter().enumerate() {
            m.nodes.push(Node {
                id: i as u64 + 1,
                pos: *p,
            });
        }
        for (k, h) in hexes.iter().enumerate() {
            m.elements.push(Element {
                id: k as u64 + 1,
                part: 2,
                kind: ElementKind::Hex8,
                nodes: h.map(|v| u64::from(v) + 1),
            });
        }
        let first = m.nodes.len() as u64 + 1;
        for k in 0..8 {
            // LS-DYNA order: the bottom face anticlockwise, then the top above it.
            let c = [[0, 0], [1, 0], [1, 1], [0, 1]][k % 4];
            m.nodes.push(Node {
                id: m.nodes.len() as u64 + 1,
                pos: [c[0], c[1], k / 4].map(|v| 1.05 + 0.6 * v as f64),
            });
        }
        m.elements.push(Element {
            id: 100,
            part: 1,
            kind: ElementKind::Hex8,
            nodes: std::array::from_fn(|k| first + k as u64),
        });
        for (id, kind) in [(1, PartKind::Bone), (2, PartKind::Flesh)] {
            m.parts.push(Part {
                id,
                kind,
                ..Part::default()
            });
        }
        let contacts = vec![ContactSides {
            keyword: "*CONTACT_AUTOMATIC_SURFACE_TO_SURFACE".into(),
            id: None,
            title: "block on bone".into(),
            slave: vec![2],
            master: vec![1],
        }];
        let n = m.nodes.len();
        let bone = (0..n)
            .map(|i| (i >= movable.len() || !movable[i]).then_some(0))
            .collect();
        let region_of = (0..n)
            .map(|i| (i < movable.len() && movable[i]).then_some(0))
            .collect();
        (m, contacts, bone, region_of)
    }

    #[test]
    fn no_move_takes_a_slave_node_into_its_master() {
        let (m, contacts, bone, region_of) = block_and_bone();
        let index = m.node_index();
        let mesh = ModelMesh::new(&m, &index, &bone, &region_of);
        let depth = |x: &[[f64; 3]]| {
            crate::quality::penetrations(&m, &contacts, x, PUSH_OUT_TOL)[0].deepest_mm
        };
        // Knowing no contact, the untangling takes node 21 into the cube.
        let mut blind = m.positions();
        let r = mesh.untangle(&mut blind, 0.2, &[], &[]);
        assert_eq!(r.inverted_after, 0, "{r:?}");
        assert!(depth(&blind) > 0.05, "{:?}", blind[21]);
        // Guarded, it stops outside, the hexes untangled all the same.
        let mut x = m.positions();
        let solids: Vec<MasterSolid> = contacts
            .iter()
            .filter_map(|c| MasterSolid::new(&m, &index, c, &x))
            .collect();
        let r = mesh.untangle(&mut x, 0.2, &[], &solids);
        assert_eq!((r.inverted_after, r.below_after), (0, 0), "{r:?}");
        assert_eq!(depth(&x), 0.0, "{:?}", x[21]);
    }

    #[test]
    fn no_move_folds_a_shell_that_was_not() {
        // Node 21 alone movable, pushed past its neighbours, and a shell through it and three fixed
        // nodes: upright there, folded where the untangling would put node 21 knowing no shell.
        let (mut x, hexes, _) = block();
        let mut movable = vec![false; x.len()];
        movable[21] = true;
        x[21] = [2.4, 2.3, 2.2];
        let shells = vec![vec![21, 2, 0, 46]];
        let guard = Guard::new(&[], x.len());
        let sj = |x: &[[f64; 3]]| {
            let p: Vec<[f64; 3]> = shells[0].iter().map(|&v| x[v as usize]).collect();
            crate::quality::element_quality(ElementKind::Quad4, &p)
                .expect("a quad")
                .scaled_jacobian
        };
        assert!(sj(&x) > 0.5);
        let run = |x: &mut [[f64; 3]], shells: &[Vec<u32>]| {
            untangle_constrained(
                x,
                (&hexes, shells),
                &movable,
                (&[], &[], &guard),
                0.2,
                (20, 20, ASCENT_ITERATIONS),
            )
        };
        let mut blind = x.clone();
        let r = run(&mut blind, &[]);
        assert_eq!(r.inverted_after, 0, "{r:?}");
        assert!(sj(&blind) < 0.0, "{}", sj(&blind));
        let r = run(&mut x, &shells);
        assert!(sj(&x) > 0.0, "{} at {:?}", sj(&x), x[21]);
        assert!(r.inverted_after < r.inverted_before, "{r:?}");
    }

    #[test]
    fn a_good_mesh_is_left_alone() {
        let (mut x, hexes, movable) = block();
        let before = x.clone();
        let r = untangle(&mut x, &hexes, &movable, 0.2, 20);
        assert_eq!(x, before);
        assert_eq!(r.moved, 0);
        assert_eq!(r.sweeps, 0);
    }

    #[test]
    fn with_nothing_movable_the_count_is_reported_and_nothing_moves() {
        let (mut x, hexes, _) = block();
        x[21] = [2.4, 2.3, 2.2];
        let before = x.clone();
        let fixed = vec![false; x.len()];
        let r = untangle(&mut x, &hexes, &fixed, 0.2, 20);
        assert_eq!(x, before);
        assert!(r.inverted_after > 0 && r.inverted_after == r.inverted_before);
    }
}
