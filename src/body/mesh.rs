//! The hex mesh: core cells, one pillow layer projected onto the skin, quad shells on the outside;
//! quality-preserving smoothing and a local node optimisation with an edge-length barrier.

use std::collections::HashMap;

use super::bones::{Placed, FLESH};
use super::geom::{add, dist, scale, sub, V3};
use super::grid::{Core, Domain};
use super::quality::{hex_scaled_jacobian, hex_tangle, quad_scaled_jacobian, HEX_EDGES};
use crate::model::{
    Element, ElementKind, FeModel, Material, Node, Part, PartKind, Section, SectionKind,
};

/// The mesh under construction (indices, not ids).
pub struct HexMesh {
    pub pos: Vec<V3>,
    pub hexes: Vec<[u32; 8]>,
    /// The grid cell of each hex, `u32::MAX` for a pillow hex.
    pub hex_cell: Vec<u32>,
    pub quads: Vec<[u32; 4]>,
    /// Outer (pillow) nodes, which stay on the domain's surface.
    pub surface: Vec<bool>,
    /// Nodes of bone cells: never moved.
    pub frozen: Vec<bool>,
    /// Grid node index to mesh node, for the core nodes.
    pub grid_node: HashMap<usize, u32>,
}

/// Local node numbering of a grid cell (LS-DYNA hex order): offsets (dx, dy, dz).
const CELL_NODES: [[usize; 3]; 8] = [
    [0, 0, 0],
    [1, 0, 0],
    [1, 1, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [1, 1, 1],
    [0, 1, 1],
];

/// Faces by outward direction, local nodes counter-clockwise seen from outside.
const FACES: [([isize; 3], [usize; 4]); 6] = [
    ([0, 0, -1], [0, 3, 2, 1]),
    ([0, 0, 1], [4, 5, 6, 7]),
    ([0, -1, 0], [0, 1, 5, 4]),
    ([0, 1, 0], [2, 3, 7, 6]),
    ([-1, 0, 0], [0, 4, 7, 3]),
    ([1, 0, 0], [1, 2, 6, 5]),
];

pub fn assemble(core: &Core, d: &Domain, placed: &Placed) -> HexMesh {
    let [nx, ny, _] = d.n;
    let gid = |i: usize, j: usize, k: usize| (k * (ny + 1) + j) * (nx + 1) + i;
    let mut m = HexMesh {
        pos: Vec::new(),
        hexes: Vec::new(),
        hex_cell: Vec::new(),
        quads: Vec::new(),
        surface: Vec::new(),
        frozen: Vec::new(),
        grid_node: HashMap::new(),
    };
    for c in 0..core.occupied.len() {
        if !core.occupied[c] {
            continue;
        }
        let [i, j, k] = d.cell_ijk(c);
        let mut hex = [0u32; 8];
        for (slot, off) in hex.iter_mut().zip(CELL_NODES) {
            let g = gid(i + off[0], j + off[1], k + off[2]);
            let next = m.pos.len() as u32;
            let id = *m.grid_node.entry(g).or_insert(next);
            if id == next {
                m.pos.push(d.node_pos(i + off[0], j + off[1], k + off[2]));
                m.surface.push(false);
                m.frozen.push(false);
            }
            *slot = id;
        }
        if placed.cell_bone[c] != FLESH {
            for &n in &hex {
                m.frozen[n as usize] = true;
            }
        }
        m.hexes.push(hex);
        m.hex_cell.push(c as u32);
    }
    // Pillow layer.
    let mut pillow: HashMap<u32, u32> = HashMap::new();
    let core_hexes = m.hexes.len();
    for h in 0..core_hexes {
        let c = m.hex_cell[h] as usize;
        for (dir, face) in FACES {
            if d.neighbour(c, dir).is_some_and(|nb| core.occupied[nb]) {
                continue;
            }
            let inner = face.map(|l| m.hexes[h][l]);
            let outer = inner.map(|n| {
                let next = m.pos.len() as u32;
                let id = *pillow.entry(n).or_insert(next);
                if id == next {
                    let p = m.pos[n as usize];
                    m.pos.push(p);
                    m.surface.push(true);
                    m.frozen.push(false);
                }
                id
            });
            m.hexes.push([
                inner[0], inner[1], inner[2], inner[3], outer[0], outer[1], outer[2], outer[3],
            ]);
            m.hex_cell.push(u32::MAX);
            m.quads.push(outer);
        }
    }
    // Each outer node goes out from its core node along the core surface's normal there (the sum
    // of its boundary faces' outward normals) to where that ray leaves the domain.
    let mut normal: HashMap<u32, V3> = HashMap::new();
    for (q, hex_i) in m.quads.iter().zip(core_hexes..) {
        let inner = &m.hexes[hex_i];
        let a = m.pos[inner[0] as usize];
        let b = m.pos[inner[1] as usize];
        let c = m.pos[inner[2] as usize];
        let nrm = super::geom::normalize(super::geom::cross(sub(b, a), sub(c, a)));
        for &o in q {
            let e = normal.entry(o).or_insert([0.0; 3]);
            *e = add(*e, nrm);
        }
    }
    let mut outer: Vec<(u32, u32)> = pillow.iter().map(|(&c, &o)| (c, o)).collect();
    outer.sort_unstable();
    for (c, o) in outer {
        let p = m.pos[c as usize];
        let nrm = super::geom::normalize(normal.get(&o).copied().unwrap_or([0.0; 3]));
        let hit = if nrm == [0.0; 3] {
            None
        } else {
            d.ray_exit(p, nrm, 2.5 * d.h)
        };
        m.pos[o as usize] = hit.unwrap_or_else(|| d.project(p));
    }
    m
}

/// Node to hex and skin quad incidence and node neighbours (hex edges; surface nodes: quad edges).
struct Adjacency {
    node_hexes: Vec<Vec<u32>>,
    node_quads: Vec<Vec<u32>>,
    neighbours: Vec<Vec<u32>>,
}

fn adjacency(m: &HexMesh) -> Adjacency {
    let n = m.pos.len();
    let mut node_hexes = vec![Vec::new(); n];
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (h, hex) in m.hexes.iter().enumerate() {
        for &v in hex {
            node_hexes[v as usize].push(h as u32);
        }
        for e in HEX_EDGES {
            let (a, b) = (hex[e[0]], hex[e[1]]);
            let (sa, sb) = (m.surface[a as usize], m.surface[b as usize]);
            // A surface node's smoothing neighbours are its surface neighbours only.
            if !sa || sb {
                neighbours[a as usize].push(b);
            }
            if !sb || sa {
                neighbours[b as usize].push(a);
            }
        }
    }
    for v in &mut neighbours {
        v.sort_unstable();
        v.dedup();
    }
    let mut node_quads = vec![Vec::new(); n];
    for (q, quad) in m.quads.iter().enumerate() {
        for &v in quad {
            node_quads[v as usize].push(q as u32);
        }
    }
    Adjacency {
        node_hexes,
        node_quads,
        neighbours,
    }
}

fn hex_points(m: &HexMesh, h: u32) -> [V3; 8] {
    m.hexes[h as usize].map(|v| m.pos[v as usize])
}

fn quad_points(m: &HexMesh, q: u32) -> [V3; 4] {
    m.quads[q as usize].map(|v| m.pos[v as usize])
}

/// The skin quads at node `v`, worst scaled Jacobian (infinity for none).
fn node_skin_quality(m: &HexMesh, adj: &Adjacency, v: usize) -> f64 {
    adj.node_quads[v]
        .iter()
        .map(|&q| quad_scaled_jacobian(&quad_points(m, q)))
        .fold(f64::INFINITY, f64::min)
}

/// The goal for skin quads: the final pass lifts the nodes of any quad below it.
const SKIN_GOAL: f64 = 0.3;

/// The quality of the hexes at node `v`: their worst scaled Jacobian, where an incident edge
/// shorter than `min_edge` counts as `l / min_edge - 1` (the barrier), and a penalty
/// sum of (0.5 - q)^2 over those below 0.5.
fn node_quality(m: &HexMesh, adj: &Adjacency, v: usize, min_edge: f64) -> (f64, f64) {
    let mut q = f64::INFINITY;
    let mut pen = 0.0;
    for &h in &adj.node_hexes[v] {
        let qh = hex_node_quality(m, h, v, min_edge);
        if qh < 0.5 {
            pen += (0.5 - qh) * (0.5 - qh);
        }
        q = q.min(qh);
    }
    (q, pen)
}

/// Hex `h`'s scaled Jacobian, or the edge barrier `l / min_edge - 1` of an edge at node `v`
/// shorter than `min_edge`, whichever is lower.
fn hex_node_quality(m: &HexMesh, h: u32, v: usize, min_edge: f64) -> f64 {
    let p = hex_points(m, h);
    let mut qh = hex_scaled_jacobian(&p);
    let hex = &m.hexes[h as usize];
    for e in HEX_EDGES {
        if hex[e[0]] as usize == v || hex[e[1]] as usize == v {
            let l = dist(p[e[0]], p[e[1]]);
            if l < min_edge {
                qh = qh.min(l / min_edge - 1.0);
            }
        }
    }
    qh
}

fn better(new: (f64, f64), old: (f64, f64)) -> bool {
    new.0 >= old.0 && (new.1 < old.1 || (new.1 == old.1 && new.0 > old.0))
}

/// Try moving node `v` to `p`; keep it when the node quality does not drop.
fn try_move(m: &mut HexMesh, adj: &Adjacency, v: usize, p: V3, old_q: (f64, f64), min_edge: f64) {
    let old = m.pos[v];
    m.pos[v] = p;
    let q = node_quality(m, adj, v, min_edge);
    if !better(q, old_q) {
        m.pos[v] = old;
    }
}

pub fn improve(m: &mut HexMesh, d: &Domain) {
    let adj = adjacency(m);
    let h = d.h;
    let min_edge = 0.15 * h;
    let n = m.pos.len();
    // Movable: not frozen, within three edges of the surface.
    let mut ring = vec![u8::MAX; n];
    let mut frontier: Vec<usize> = (0..n).filter(|&v| m.surface[v]).collect();
    for &v in &frontier {
        ring[v] = 0;
    }
    for r in 1..=3u8 {
        let mut next = Vec::new();
        for &v in &frontier {
            for &h2 in &adj.node_hexes[v] {
                for &w in &m.hexes[h2 as usize] {
                    if ring[w as usize] == u8::MAX {
                        ring[w as usize] = r;
                        next.push(w as usize);
                    }
                }
            }
        }
        next.sort_unstable();
        frontier = next;
    }
    let movable: Vec<usize> = (0..n)
        .filter(|&v| ring[v] != u8::MAX && !m.frozen[v])
        .collect();
    // Quality-preserving Laplacian smoothing.
    for _ in 0..6 {
        for &v in &movable {
            let nb = &adj.neighbours[v];
            if nb.is_empty() {
                continue;
            }
            let mut c = [0.0; 3];
            for &w in nb {
                c = add(c, m.pos[w as usize]);
            }
            let mut c = scale(c, 1.0 / nb.len() as f64);
            if m.surface[v] {
                c = d.project(c);
            }
            let q = node_quality(m, &adj, v, min_edge);
            try_move(m, &adj, v, c, q, min_edge);
        }
    }
    // Local optimisation of the nodes of poor hexes: pattern search.
    for round in 0..28 {
        let qualities: Vec<f64> = (0..m.hexes.len())
            .map(|hi| hex_scaled_jacobian(&hex_points(m, hi as u32)))
            .collect();
        let bad = worst_first(
            m,
            qualities.into_iter().zip(m.hexes.iter().map(|h| &h[..])),
            0.45,
        );
        if bad.is_empty() {
            break;
        }
        for &(_, v) in &bad {
            // Later rounds let outer nodes leave the surface further (up to 0.75 h) to untangle
            // creases.
            let slack = match round {
                0..8 => 0.2,
                8..16 => 0.4,
                16..20 => 0.75,
                _ => 1.5,
            };
            optimise_node(m, &adj, d, v, min_edge, slack);
        }
        if round >= 12 {
            untangle(m, &adj, d, min_edge, 0.0);
        }
        if round >= 20 {
            untangle(m, &adj, d, min_edge, 0.3);
        }
        if round >= 8 {
            for hi in 0..m.hexes.len() {
                if hex_scaled_jacobian(&hex_points(m, hi as u32)) < 0.2 {
                    optimise_face(m, &adj, hi, min_edge, 4);
                    optimise_face(m, &adj, hi, min_edge, 0);
                }
            }
        }
    }
    lift_skin(m, &adj, d, min_edge);
}

/// The movable nodes of the elements whose quality is below `below`, each once with the quality of
/// the first such element listing it, worst first (then by node).
fn worst_first<'a>(
    m: &HexMesh,
    elements: impl Iterator<Item = (f64, &'a [u32])>,
    below: f64,
) -> Vec<(f64, usize)> {
    let mut out = Vec::new();
    let mut mark = vec![false; m.pos.len()];
    for (q, nodes) in elements {
        if q < below {
            for &v in nodes {
                let v = v as usize;
                if !mark[v] && !m.frozen[v] {
                    mark[v] = true;
                    out.push((q, v));
                }
            }
        }
    }
    out.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    out
}

/// The skin pass: every outer node of a skin quad below [`SKIN_GOAL`] (a shell folded or pinched
/// where the pillow layer turns a crease, such as the mitten's edge at the thumb) is moved by
/// pattern search to raise the worst of its quads and hexes (each capped at the goal), keeping
/// each of its hexes at or above its current quality (or the goal, if that is lower) and the edge
/// barrier, and staying within `0.4 h` of the surface. Worst quads first; a few sweeps, since lifting one quad can lower its neighbour.
fn lift_skin(m: &mut HexMesh, adj: &Adjacency, d: &Domain, min_edge: f64) {
    let h = d.h;
    let slack = 0.4 * h;
    for _sweep in 0..4 {
        let qualities: Vec<f64> = (0..m.quads.len())
            .map(|qi| quad_scaled_jacobian(&quad_points(m, qi as u32)))
            .collect();
        let nodes = worst_first(
            m,
            qualities.into_iter().zip(m.quads.iter().map(|q| &q[..])),
            SKIN_GOAL,
        );
        if nodes.is_empty() {
            return;
        }
        for &(_, v) in &nodes {
            // Each hex at the node keeps its quality, or the goal if that is lower.
            let floors: Vec<f64> = adj.node_hexes[v]
                .iter()
                .map(|&hx| hex_node_quality(m, hx, v, min_edge).min(SKIN_GOAL))
                .collect();
            let score = |m: &HexMesh| -> Option<(f64, f64)> {
                let mut worst = f64::INFINITY;
                for (&hx, &f) in adj.node_hexes[v].iter().zip(&floors) {
                    let q = hex_node_quality(m, hx, v, min_edge);
                    if q < f {
                        return None;
                    }
                    worst = worst.min(q);
                }
                let skin = node_skin_quality(m, adj, v).min(SKIN_GOAL);
                Some((skin.min(worst.min(SKIN_GOAL)), skin + worst))
            };
            let Some(mut best) = score(m) else {
                continue;
            };
            let mut step = 0.3 * h;
            let mut tries = 0;
            while best.0 < SKIN_GOAL && step > 0.01 * h && tries < 80 {
                tries += 1;
                let base = m.pos[v];
                let mut found: Option<((f64, f64), V3)> = None;
                for c in 0..27 {
                    if c == 13 {
                        continue;
                    }
                    let dir = super::geom::normalize([
                        (c % 3) as f64 - 1.0,
                        ((c / 3) % 3) as f64 - 1.0,
                        (c / 9) as f64 - 1.0,
                    ]);
                    let mut p = add(base, scale(dir, step));
                    if m.surface[v] {
                        let s = d.project(p);
                        if dist(s, p) > slack {
                            p = s;
                        }
                    }
                    m.pos[v] = p;
                    if let Some(sc) = score(m) {
                        let gain = sc.0 > best.0 || (sc.0 == best.0 && sc.1 > best.1);
                        let top =
                            found.is_none_or(|(f, _)| sc.0 > f.0 || (sc.0 == f.0 && sc.1 > f.1));
                        if gain && top {
                            found = Some((sc, p));
                        }
                    }
                }
                m.pos[v] = base;
                match found {
                    Some((sc, p)) => {
                        m.pos[v] = p;
                        best = sc;
                    }
                    None => step *= 0.5,
                }
            }
        }
    }
}

/// Untangling: for every node of an inverted hex, pattern search on the sum of the negative
/// normalised Jacobians of its hexes, keeping every other hex at the node at or above 0.05 (or its
/// current quality, if lower) and the edge barrier.
fn untangle(m: &mut HexMesh, adj: &Adjacency, d: &Domain, min_edge: f64, target: f64) {
    let mut nodes: Vec<usize> = Vec::new();
    for (hi, hex) in m.hexes.iter().enumerate() {
        if hex_scaled_jacobian(&hex_points(m, hi as u32)) <= target.min(0.2) {
            nodes.extend(hex.iter().map(|&v| v as usize).filter(|&v| !m.frozen[v]));
        }
    }
    nodes.sort_unstable();
    nodes.dedup();
    let score = |m: &HexMesh, v: usize| -> Option<f64> {
        let mut t = 0.0;
        for &h in &adj.node_hexes[v] {
            let p = hex_points(m, h);
            let hex = &m.hexes[h as usize];
            for e in HEX_EDGES {
                if (hex[e[0]] as usize == v || hex[e[1]] as usize == v)
                    && dist(p[e[0]], p[e[1]]) < min_edge
                {
                    return None;
                }
            }
            t += hex_tangle(&p, target);
        }
        Some(t)
    };
    // Hexes at the node that are fine stay at or above this (or their current quality).
    let fine = target.max(0.02);
    let floor = |m: &HexMesh, v: usize| -> f64 {
        adj.node_hexes[v]
            .iter()
            .map(|&h| hex_scaled_jacobian(&hex_points(m, h)))
            .filter(|&q| q > target.min(0.2))
            .fold(f64::INFINITY, f64::min)
            .min(fine)
    };
    for v in nodes {
        let Some(mut best) = score(m, v) else {
            continue;
        };
        let keep = floor(m, v);
        let mut step = 0.3 * d.h;
        let mut tries = 0;
        while step > 0.005 * d.h && tries < 120 && best < 0.0 {
            tries += 1;
            let base = m.pos[v];
            let mut found: Option<(f64, V3)> = None;
            for c in 0..27 {
                if c == 13 {
                    continue;
                }
                let dir = super::geom::normalize([
                    (c % 3) as f64 - 1.0,
                    ((c / 3) % 3) as f64 - 1.0,
                    (c / 9) as f64 - 1.0,
                ]);
                m.pos[v] = add(base, scale(dir, step));
                if let Some(t) = score(m, v) {
                    let ok = adj.node_hexes[v].iter().all(|&h| {
                        let q = hex_scaled_jacobian(&hex_points(m, h));
                        q <= target.min(0.2) || q >= keep
                    });
                    if ok && t > best && found.is_none_or(|(ft, _)| t > ft) {
                        found = Some((t, m.pos[v]));
                    }
                }
            }
            m.pos[v] = base;
            match found {
                Some((t, p)) => {
                    m.pos[v] = p;
                    best = t;
                }
                None => step *= 0.5,
            }
        }
    }
}

/// Pattern search moving four nodes of hex `hi` (its top face, `first` = 4, or bottom, 0) together (a crease fix where no
/// single node move helps).
fn normalize3(v: V3) -> V3 {
    super::geom::normalize(v)
}

fn optimise_face(m: &mut HexMesh, adj: &Adjacency, hi: usize, min_edge: f64, first: usize) {
    let outer: Vec<usize> = m.hexes[hi][first..first + 4]
        .iter()
        .map(|&v| v as usize)
        .collect();
    if outer.iter().any(|&v| m.frozen[v]) {
        return;
    }
    let quality = |m: &HexMesh| {
        outer
            .iter()
            .map(|&v| node_quality(m, adj, v, min_edge))
            .fold((f64::INFINITY, 0.0), |a, q| (a.0.min(q.0), a.1 + q.1))
    };
    let size = dist(m.pos[outer[0]], m.pos[outer[2]]).max(1e-9);
    let mut step = 0.3 * size;
    let mut q = quality(m);
    let mut tries = 0;
    while step > 0.005 * size && tries < 100 {
        tries += 1;
        let base: Vec<V3> = outer.iter().map(|&v| m.pos[v]).collect();
        let mut best: Option<((f64, f64), V3)> = None;
        for c in 0..26 {
            let dir = normalize3([
                (c % 3) as f64 - 1.0,
                ((c / 3) % 3) as f64 - 1.0,
                (c / 9) as f64 - 1.0,
            ]);
            if c == 13 {
                continue;
            }
            for (k, &v) in outer.iter().enumerate() {
                m.pos[v] = add(base[k], scale(dir, step));
            }
            let qn = quality(m);
            if better(qn, q) && best.is_none_or(|(bq, _)| better(qn, bq)) {
                best = Some((qn, dir));
            }
        }
        match best {
            Some((qn, dir)) => {
                for (k, &v) in outer.iter().enumerate() {
                    m.pos[v] = add(base[k], scale(dir, step));
                }
                q = qn;
            }
            None => {
                for (k, &v) in outer.iter().enumerate() {
                    m.pos[v] = base[k];
                }
                step *= 0.5;
            }
        }
    }
}

fn optimise_node(
    m: &mut HexMesh,
    adj: &Adjacency,
    d: &Domain,
    v: usize,
    min_edge: f64,
    slack: f64,
) {
    let h = d.h;
    let mut q = node_quality(m, adj, v, min_edge);
    let mut step = 0.3 * h;
    let s3 = 1.0 / 3f64.sqrt();
    let mut dirs: Vec<V3> = vec![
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
    let mut tries = 0;
    while step > 0.01 * h && tries < 80 {
        tries += 1;
        let base = m.pos[v];
        let mut best: Option<((f64, f64), V3)> = None;
        for &dir in &dirs {
            let mut p = add(base, scale(dir, step));
            if m.surface[v] {
                let s = d.project(p);
                if dist(s, p) > slack * h {
                    p = s;
                }
            }
            m.pos[v] = p;
            let qn = node_quality(m, adj, v, min_edge);
            if better(qn, q) && best.is_none_or(|(bq, _)| better(qn, bq)) {
                best = Some((qn, p));
            }
        }
        m.pos[v] = base;
        match best {
            Some((qn, p)) => {
                m.pos[v] = p;
                q = qn;
            }
            None => step *= 0.5,
        }
    }
}

pub const FLESH_PART: u64 = 1;
pub const SKIN_PART: u64 = 2;
pub const FIRST_BONE_PART: u64 = 11;

fn material(id: u64, title: &str, rho: f64, e: f64, nu: f64) -> Material {
    Material {
        id,
        keyword: "*MAT_ELASTIC".into(),
        title: Some(title.into()),
        density: Some(rho),
        youngs_modulus: Some(e),
        poisson_ratio: Some(nu),
        text: format!(
            "*MAT_ELASTIC_TITLE\n{title}\n$#     mid        ro         e        pr\n{id:>10}{:>10}{:>10}{:>10}",
            format!("{rho:.3E}"),
            format!("{e}"),
            format!("{nu}")
        ),
    }
}

/// The FE model: node ids 1.., hexes then quads; parts flesh (1), skin (2) and one per bone (11..).
pub fn to_model(m: &HexMesh, placed: &Placed) -> FeModel {
    let nodes: Vec<Node> = m
        .pos
        .iter()
        .enumerate()
        .map(|(i, &p)| Node {
            id: i as u64 + 1,
            pos: p,
        })
        .collect();
    let mut elements = Vec::with_capacity(m.hexes.len() + m.quads.len());
    for (i, (hex, &cell)) in m.hexes.iter().zip(&m.hex_cell).enumerate() {
        let part = if cell == u32::MAX {
            FLESH_PART
        } else {
            match placed.cell_bone.get(cell as usize) {
                Some(&b) if b != FLESH => FIRST_BONE_PART + u64::from(b),
                _ => FLESH_PART,
            }
        };
        let mut nodes = [0u64; 8];
        for (s, &v) in nodes.iter_mut().zip(hex) {
            *s = u64::from(v) + 1;
        }
        elements.push(Element {
            id: i as u64 + 1,
            part,
            kind: ElementKind::Hex8,
            nodes,
        });
    }
    let base = elements.len() as u64;
    for (i, q) in m.quads.iter().enumerate() {
        let mut nodes = [0u64; 8];
        for (s, &v) in nodes.iter_mut().zip(q) {
            *s = u64::from(v) + 1;
        }
        elements.push(Element {
            id: base + i as u64 + 1,
            part: SKIN_PART,
            kind: ElementKind::Quad4,
            nodes,
        });
    }
    let part = |id: u64, title: &str, kind: PartKind, section: u64, material: u64| Part {
        id,
        title: title.into(),
        kind,
        section,
        material,
        ..Part::default()
    };
    let mut parts = vec![
        part(FLESH_PART, "flesh", PartKind::Flesh, 1, 1),
        part(SKIN_PART, "skin", PartKind::Skin, 2, 2),
    ];
    for (b, bone) in placed.bones.iter().enumerate() {
        // Titles a deck reader recognises as bone (it guesses part kinds from titles).
        let title = if PartKind::guess(&bone.title, None) == PartKind::Bone {
            bone.title.clone()
        } else {
            format!("{} bone", bone.title)
        };
        parts.push(part(
            FIRST_BONE_PART + b as u64,
            &title,
            PartKind::Bone,
            1,
            3,
        ));
    }
    let sections = vec![
        Section {
            id: 1,
            kind: SectionKind::Solid,
            title: Some("hex8 constant stress".into()),
            elform: Some(1),
            thickness: None,
            text: "*SECTION_SOLID_TITLE\nhex8 constant stress\n$#   secid    elform       aet\n         1         1         0".into(),
        },
        Section {
            id: 2,
            kind: SectionKind::Shell,
            title: Some("skin shell 1.5 mm".into()),
            elform: Some(2),
            thickness: Some(1.5),
            text: "*SECTION_SHELL_TITLE\nskin shell 1.5 mm\n$#   secid    elform      shrf       nip     propt\n         2         2       1.0         2       1.0\n$#      t1        t2        t3        t4\n       1.5       1.5       1.5       1.5".into(),
        },
    ];
    let materials = vec![
        material(1, "flesh", 1.0e-6, 1.0e-4, 0.45),
        material(2, "skin", 1.1e-6, 5.0e-3, 0.45),
        material(3, "bone", 1.8e-6, 10.0, 0.3),
    ];
    FeModel {
        title: Some("repose reference body (from Anny, NAVER Corp., and MakeHuman)".into()),
        nodes,
        elements,
        parts,
        sections,
        materials,
        ..FeModel::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::surface::Surface;

    /// A box [-40, 40] x [-40, 40] x [-40, 0]: the pillow layer below caps its top face.
    fn slab_domain(h: f64) -> Domain {
        let (v, t) = crate::body::geom::box_triangles([-40.0, -40.0, -40.0], [40.0, 40.0, 0.0]);
        Domain {
            skin: Surface::new(v, t, 10.0),
            pockets: Default::default(),
            mittens: Vec::new(),
            fills: Vec::new(),
            h,
            origin: [-40.0, -40.0, -40.0],
            n: [8, 8, 4],
        }
    }

    /// 2 x 2 pillow hexes under the slab's top, the skin quads their outer faces.
    fn patch(h: f64) -> HexMesh {
        let mut m = HexMesh {
            pos: Vec::new(),
            hexes: Vec::new(),
            hex_cell: Vec::new(),
            quads: Vec::new(),
            surface: Vec::new(),
            frozen: Vec::new(),
            grid_node: HashMap::new(),
        };
        for layer in 0..2 {
            for j in 0..3 {
                for i in 0..3 {
                    let z = if layer == 0 { -h } else { 0.0 };
                    m.pos.push([(i as f64 - 1.0) * h, (j as f64 - 1.0) * h, z]);
                    m.surface.push(layer == 1);
                    m.frozen.push(layer == 0);
                }
            }
        }
        let id = |layer: u32, i: u32, j: u32| layer * 9 + j * 3 + i;
        for j in 0..2 {
            for i in 0..2 {
                let f = |l| {
                    [
                        id(l, i, j),
                        id(l, i + 1, j),
                        id(l, i + 1, j + 1),
                        id(l, i, j + 1),
                    ]
                };
                let (b, t) = (f(0), f(1));
                m.hexes
                    .push([b[0], b[1], b[2], b[3], t[0], t[1], t[2], t[3]]);
                m.hex_cell.push(u32::MAX);
                m.quads.push(t);
            }
        }
        m
    }

    fn worst_quad(m: &HexMesh) -> f64 {
        (0..m.quads.len())
            .map(|q| quad_scaled_jacobian(&quad_points(m, q as u32)))
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn the_skin_pass_unfolds_a_folded_skin_quad_without_inverting_a_hex() {
        let h = 10.0;
        let d = slab_domain(h);
        let mut m = patch(h);
        // Pull the middle outer node across its neighbours' diagonal: the quads around it fold.
        m.pos[13] = [8.0, 8.0, 0.0];
        assert!(worst_quad(&m) <= 0.0, "{}", worst_quad(&m));
        let adj = adjacency(&m);
        lift_skin(&mut m, &adj, &d, 0.15 * h);
        assert!(worst_quad(&m) >= SKIN_GOAL, "{}", worst_quad(&m));
        for hx in 0..m.hexes.len() {
            let q = hex_scaled_jacobian(&hex_points(&m, hx as u32));
            assert!(q > 0.0, "hex {hx}: {q}");
        }
        // Every skin quad still faces out of its hex (here: up).
        for q in &m.quads {
            let p = q.map(|v| m.pos[v as usize]);
            let n = super::super::geom::cross(sub(p[2], p[0]), sub(p[3], p[1]));
            assert!(n[2] > 0.0, "{n:?}");
        }
        // The outer nodes stayed near the surface (z = 0).
        for v in 9..18 {
            assert!(m.pos[v][2].abs() <= 0.4 * h + 1e-9, "{:?}", m.pos[v]);
        }
    }
}
