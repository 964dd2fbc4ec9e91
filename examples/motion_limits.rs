//! The limit of every motion on a model: for each settable motion and direction, the largest angle
//! (in steps of `--step` degrees, up to the end of its normal range) with no inverted element
//! (hex or shell) and every hex's scaled Jacobian at least 0.2, for plain kriging (the blend table)
//! and for the refined pose (`repose pose --stepped STEP --untangle`), the deepest contact
//! penetration at the refined limit, and at the first angle that fails, what the worst hex touches.
//! Prints Markdown.
//!
//! `cargo run --release --example motion_limits -- BODY.glb [--step 10] [--only MOTION] [--feed]`
//! (`--feed`: each step starts from the untangled positions of the step before)

use std::collections::{BTreeSet, HashMap};

use repose::anatomy::Binding;
use repose::kinematics::{Catalog, Posture};
use repose::model::{ElementKind, FeModel, PartKind};
use repose::quality::element_quality;
use repose::smoothing::{refine_positions, Blend, Positioner, PrepareOptions};

/// Inverted elements, the worst hex scaled Jacobian and that hex's index.
fn judge(model: &FeModel, index: &HashMap<u64, usize>, x: &[[f64; 3]]) -> (usize, f64, usize) {
    let (mut inverted, mut worst, mut at) = (0, f64::INFINITY, 0);
    for (k, e) in model.elements.iter().enumerate() {
        if !matches!(e.kind, ElementKind::Hex8 | ElementKind::Quad4) {
            continue;
        }
        let p: Vec<[f64; 3]> = e.node_ids().iter().map(|id| x[index[id]]).collect();
        let Ok(q) = element_quality(e.kind, &p) else {
            continue;
        };
        let sj = if q.scaled_jacobian.is_nan() {
            -1.0
        } else {
            q.scaled_jacobian
        };
        inverted += usize::from(sj <= 0.0);
        if e.kind == ElementKind::Hex8 && sj < worst {
            worst = sj;
            at = k;
        }
    }
    (inverted, worst, at)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: motion_limits BODY.glb [--step DEG] [--only MOTION] [--feed]")?;
    let (mut step, mut only, mut feed) = (10.0_f64, None::<String>, false);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--step" => step = args.next().ok_or("--step DEG")?.parse()?,
            "--only" => only = Some(args.next().ok_or("--only MOTION")?),
            "--feed" => feed = true,
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let bytes = std::fs::read(&path)?;
    let (model, attachments, _) = repose::io::fegltf::read_glb_full(&bytes)?;
    let binding = Binding::from_value(attachments.get("binding").ok_or("no binding")?)?;
    let catalog = Catalog::builtin()?;
    let options = PrepareOptions::default();
    let p = Positioner::prepare(&catalog, &model, &binding, &options)?;
    let index: HashMap<u64, usize> = model
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.id, i))
        .collect();
    let title: HashMap<u64, &str> = model
        .parts
        .iter()
        .map(|p| (p.id, p.title.as_str()))
        .collect();
    let kind: HashMap<u64, PartKind> = model.parts.iter().map(|p| (p.id, p.kind)).collect();
    let mut bone_part: Vec<Option<u64>> = vec![None; model.nodes.len()];
    for e in model
        .elements
        .iter()
        .filter(|e| kind[&e.part] == PartKind::Bone)
    {
        for id in e.node_ids() {
            bone_part[index[id]] = Some(e.part);
        }
    }
    // What the worst hex is: its part and the bones its nodes are on.
    let describe = |k: usize| -> String {
        let e = &model.elements[k];
        let bones: BTreeSet<&str> = e
            .node_ids()
            .iter()
            .filter_map(|id| bone_part[index[id]].map(|b| title[&b]))
            .collect();
        let soft = e
            .node_ids()
            .iter()
            .filter(|id| bone_part[index[*id]].is_none())
            .count();
        let on = if bones.is_empty() {
            "soft tissue only".to_string()
        } else {
            format!(
                "{soft} soft nodes, on {}",
                bones.into_iter().collect::<Vec<_>>().join(" + ")
            )
        };
        format!("{} (element {}): {on}", title[&e.part], e.id)
    };
    let ok = |(inv, sj, _): (usize, f64, usize)| inv == 0 && sj >= 0.2;
    let contacts = repose::io::keyword::contact_sides(&model);
    let tol = repose::smoothing::tolerance(&model);
    println!("| motion | direction | normal range end | plain: limit | refined: limit | deepest contact penetration there, mm | refined fails at | worst hex there |");
    println!("|---|---|---|---|---|---|---|---|");
    for (_, m) in catalog.motions().filter(|(_, m)| m.coupled.is_none()) {
        if only.as_deref().is_some_and(|o| o != m.id) {
            continue;
        }
        let Some(range) = m.range_deg else { continue };
        for (sign, end, name) in [
            (1.0, range.positive, &m.positive),
            (-1.0, range.negative, &m.negative),
        ] {
            if end <= 0.0 {
                continue;
            }
            // Equal steps of at most `step` to the range end, as `--stepped STEP` walks it.
            let n = (end / step).ceil() as usize;
            let angle = |k: usize| sign * end * k as f64 / n as f64;
            // Plain: the blend table at each angle.
            let mut plain = 0.0;
            for k in 1..=n {
                let x = p.pose(&Posture::new().with(&m.id, angle(k)))?;
                if !ok(judge(&model, &index, &x)) {
                    break;
                }
                plain = angle(k);
            }
            // Refined: one walk in steps, untangling a copy at every angle.
            let (mut refined, mut fail, mut deepest) = (0.0, None, 0.0_f64);
            let posture = Posture::new().with(&m.id, angle(n));
            let mut bad: Option<String> = None;
            p.pose_stepped_each(&posture, Blend::Kriging, n, &options, &mut |k, x| {
                let mut y = x.clone();
                refine_positions(&model, &p.bone, &p.prepared.region_of, &mut y, 0.2);
                if feed {
                    x.clone_from(&y);
                }
                let j = judge(&model, &index, &y);
                if ok(j) {
                    refined = angle(k);
                    deepest = repose::quality::penetrations(&model, &contacts, &y, tol)
                        .iter()
                        .map(|q| q.deepest_mm)
                        .fold(0.0, f64::max);
                    true
                } else {
                    fail = Some(angle(k));
                    bad = Some(format!(
                        "{} inverted, min SJ {:.2}; worst: {}",
                        j.0,
                        j.1,
                        describe(j.2)
                    ));
                    false
                }
            })?;
            println!(
                "| {} | {name} | {} | {} | {} | {deepest:.1} | {} | {} |",
                m.id,
                sign * end,
                deg(plain),
                deg(refined),
                fail.map_or("-".to_string(), deg),
                bad.unwrap_or_else(|| "none to the end of the range".into())
            );
        }
    }
    Ok(())
}

/// An angle as the table prints it: whole degrees as integers, others to 0.1 deg.
fn deg(a: f64) -> String {
    if (a - a.round()).abs() < 1e-9 {
        format!("{}", a.round())
    } else {
        format!("{a:.1}")
    }
}
