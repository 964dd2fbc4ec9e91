//! Full quality evaluation of a generated 150k-element hex model (structured 50 x 50 x 60 grid of
//! 2 mm cells with seeded jitter), natively. Prints ms per evaluation: the element metrics on one
//! core, batched (`hex_qualities`) and one by one (`element_quality`), and the full report on
//! every core (`evaluate` splits the elements into chunks with rayon) and on one, and on every core
//! for the same grid split into 2,000 parts.
//!
//!     cargo bench --bench quality [-- RUNS]
//!
//! RUNS (default 20) sets the timed runs of each; `-- 1` suits `valgrind --tool=callgrind`.

use std::hint::black_box;
use std::time::Instant;

use repose::model::{Element, ElementKind, FeModel, Material, Node, Part, PartKind, Topology};
use repose::quality::{element_quality, evaluate, hex_qualities, QualityOptions};

/// A small xorshift generator: deterministic jitter without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The grid's elements fall into `parts` runs of consecutive elements, one part each, with four
/// materials among the parts.
fn grid(nx: usize, ny: usize, nz: usize, h: f64, jitter: f64, seed: u64, parts: usize) -> FeModel {
    let mut rng = Rng(seed);
    let id = |i: usize, j: usize, k: usize| (1 + i + (nx + 1) * (j + (ny + 1) * k)) as u64;
    let mut nodes = Vec::with_capacity((nx + 1) * (ny + 1) * (nz + 1));
    for k in 0..=nz {
        for j in 0..=ny {
            for i in 0..=nx {
                let mut pos = [i as f64 * h, j as f64 * h, k as f64 * h];
                for c in &mut pos {
                    *c += jitter * h * (rng.next() - 0.5);
                }
                nodes.push(Node {
                    id: id(i, j, k),
                    pos,
                });
            }
        }
    }
    let mut elements = Vec::with_capacity(nx * ny * nz);
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let n = [
                    id(i, j, k),
                    id(i + 1, j, k),
                    id(i + 1, j + 1, k),
                    id(i, j + 1, k),
                    id(i, j, k + 1),
                    id(i + 1, j, k + 1),
                    id(i + 1, j + 1, k + 1),
                    id(i, j + 1, k + 1),
                ];
                let part = 1 + (elements.len() * parts / (nx * ny * nz)) as u64;
                elements.push(Element {
                    id: elements.len() as u64 + 1,
                    part,
                    kind: ElementKind::Hex8,
                    nodes: n,
                });
            }
        }
    }
    let parts = (1..=parts as u64)
        .map(|id| Part {
            id,
            title: format!("block {id}"),
            kind: PartKind::Flesh,
            material: 1 + (id - 1) % 4,
            ..Part::default()
        })
        .collect();
    let materials = (1..=4)
        .map(|id| Material {
            id,
            keyword: "*MAT_ELASTIC".into(),
            title: None,
            density: Some(1.0e-6),
            youngs_modulus: Some(0.01 * id as f64),
            poisson_ratio: Some(0.45),
            text: String::new(),
        })
        .collect();
    FeModel {
        nodes,
        elements,
        parts,
        materials,
        ..FeModel::default()
    }
}

fn main() {
    let model = grid(50, 50, 60, 2.0, 0.4, 0x5eed_2026, 4);
    let topo = Topology::new(&model).expect("generated topology");
    let positions = model.positions();
    let options = QualityOptions::default();
    // cargo passes `--bench`; the first argument that is a number is the run count.
    let runs = std::env::args()
        .skip(1)
        .find_map(|a| a.parse::<usize>().ok())
        .unwrap_or(20);
    println!(
        "{} hex elements, {} nodes",
        model.elements.len(),
        model.nodes.len()
    );

    let time = |label: &str, runs: usize, f: &mut dyn FnMut()| {
        f();
        let mut best = f64::INFINITY;
        let mut total = 0.0;
        for _ in 0..runs {
            let t = Instant::now();
            f();
            let ms = t.elapsed().as_secs_f64() * 1e3;
            best = best.min(ms);
            total += ms;
        }
        println!(
            "{label}: best {best:.2} ms, mean {:.2} ms over {runs} runs",
            total / runs as f64
        );
    };
    let mut qualities = Vec::with_capacity(topo.element_nodes.len());
    time(
        "element metrics (hex_qualities, batched)",
        runs,
        &mut || {
            qualities.clear();
            let corners = |idx: &[u32; 8]| idx.map(|i| positions[i as usize]);
            hex_qualities(topo.element_nodes.iter().map(corners), &mut qualities);
            black_box(&qualities);
        },
    );
    time(
        "element metrics (element_quality, one by one)",
        runs,
        &mut || {
            let mut corners = [[0.0; 3]; 8];
            let mut acc = 0.0;
            for idx in &topo.element_nodes {
                for (c, &i) in corners.iter_mut().zip(idx) {
                    *c = positions[i as usize];
                }
                acc +=
                    element_quality(ElementKind::Hex8, &corners).map_or(0.0, |q| q.scaled_jacobian);
            }
            black_box(acc);
        },
    );
    let threads = rayon::current_num_threads();
    time(
        &format!("full report (evaluate, {threads} threads)"),
        runs,
        &mut || {
            black_box(evaluate(&model, &topo, &positions, &options).expect("report"));
        },
    );
    // As many parts as a full human body model (THUMS, GHBMC: 1,000-2,000); the same nodes, so
    // the same positions.
    let many = grid(50, 50, 60, 2.0, 0.4, 0x5eed_2026, 2000);
    let many_topo = Topology::new(&many).expect("generated topology");
    time(
        &format!("full report, 2,000 parts (evaluate, {threads} threads)"),
        runs,
        &mut || {
            black_box(evaluate(&many, &many_topo, &positions, &options).expect("report"));
        },
    );
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool");
    time("full report (evaluate, 1 thread)", runs, &mut || {
        one.install(|| black_box(evaluate(&model, &topo, &positions, &options).expect("report")));
    });
}
