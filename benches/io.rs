//! Reading and writing speed on a generated 150k-node hex block (run: `cargo bench --bench io`).
//! Prints milliseconds per operation, the best of several runs.

use std::time::Instant;

use repose::io::{fegltf, keyword};
use repose::model::{Element, ElementKind, FeModel, Node, Part};

fn block(n: usize) -> FeModel {
    let id = |i: usize, j: usize, k: usize| (1 + i + (n + 1) * (j + (n + 1) * k)) as u64;
    let mut m = FeModel::default();
    for k in 0..=n {
        for j in 0..=n {
            for i in 0..=n {
                let jitter = ((i * 7 + j * 13 + k * 17) % 11) as f64 * 0.01;
                m.nodes.push(Node {
                    id: id(i, j, k),
                    pos: [
                        i as f64 * 2.0 + jitter,
                        j as f64 * 2.0,
                        k as f64 * 2.0 - jitter,
                    ],
                });
            }
        }
    }
    let mut e = 1;
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let nodes = [
                    id(i, j, k),
                    id(i + 1, j, k),
                    id(i + 1, j + 1, k),
                    id(i, j + 1, k),
                    id(i, j, k + 1),
                    id(i + 1, j, k + 1),
                    id(i + 1, j + 1, k + 1),
                    id(i, j + 1, k + 1),
                ];
                m.elements.push(Element {
                    id: e,
                    part: 1,
                    kind: ElementKind::Hex8,
                    nodes,
                });
                e += 1;
            }
        }
    }
    m.parts.push(Part {
        id: 1,
        title: "block".into(),
        ..Part::default()
    });
    m
}

fn best<T>(runs: usize, mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..runs {
        let t = Instant::now();
        let v = f();
        best = best.min(t.elapsed().as_secs_f64() * 1e3);
        out = Some(v);
    }
    (best, out.expect("at least one run"))
}

fn main() {
    let m = block(52);
    println!("model: {} nodes, {} hex8", m.nodes.len(), m.elements.len());
    let (t, deck_bytes) = best(3, || keyword::write_deck(&m, None).expect("writes"));
    println!(
        "write_deck            {t:8.1} ms  ({:.1} MB)",
        deck_bytes.len() as f64 / 1e6
    );
    let mut none = |_: &str| None;
    let (t, deck) = best(3, || {
        keyword::read_deck(
            "block.k",
            deck_bytes.clone(),
            &mut none,
            &keyword::ReadOptions::default(),
        )
        .expect("reads")
    });
    println!("read_deck             {t:8.1} ms");
    let moved: Vec<[f64; 3]> = m
        .nodes
        .iter()
        .map(|n| [n.pos[0] + 0.5, n.pos[1], n.pos[2]])
        .collect();
    let (t, _) = best(3, || deck.write_with_positions(&moved).expect("writes"));
    println!("write_with_positions  {t:8.1} ms  (every node moved)");
    let (t, _) = best(3, || {
        keyword::write_node_include(&m, Some(&moved)).expect("writes")
    });
    println!("write_node_include    {t:8.1} ms");
    let (t, glb) = best(3, || fegltf::write_glb(&m).expect("writes"));
    println!(
        "write_glb             {t:8.1} ms  ({:.1} MB)",
        glb.len() as f64 / 1e6
    );
    let (t, back) = best(3, || fegltf::read_glb(&glb).expect("reads"));
    println!("read_glb              {t:8.1} ms");
    assert_eq!(back.nodes.len(), m.nodes.len());
    let (t, _) = best(3, || m.validate());
    println!("validate              {t:8.1} ms");
}
