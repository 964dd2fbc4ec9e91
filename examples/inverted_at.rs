//! Diagnosis of where a pose fails: pose an FE-glTF (with its binding) and list its inverted hexes
//! grouped by what their nodes are (which bone part, or soft tissue), with one element id each.
//!
//! `cargo run --release --example inverted_at -- BODY.glb knee_r.flexion=60 [MOTION=DEG ...]
//!  [--stepped DEG] [--untangle] [--tries N] [--rotation-aware] [--below SJ] [--show ELEMENT]`
//!
//! `--below SJ` lists the hexes at scaled Jacobian SJ or less instead of the inverted ones (0).

use std::collections::{BTreeMap, HashMap};

use repose::anatomy::Binding;
use repose::kinematics::{Catalog, Posture};
use repose::model::{ElementKind, PartKind};
use repose::quality::element_quality;
use repose::smoothing::{steps_for, Blend, Positioner, PrepareOptions, Refine};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: inverted_at BODY.glb MOTION=DEG ...")?;
    let (mut posture, mut stepped, mut untangle, mut blend, mut show) =
        (Posture::new(), None, false, Blend::Kriging, None);
    let (mut below, mut tries) = (0.0, Refine::DEFAULT_TRIES);
    while let Some(a) = args.next() {
        match a.as_str() {
            "--stepped" => stepped = Some(args.next().ok_or("--stepped DEG")?.parse::<f64>()?),
            "--untangle" => untangle = true,
            "--tries" => tries = args.next().ok_or("--tries N")?.parse()?,
            "--below" => below = args.next().ok_or("--below SJ")?.parse::<f64>()?,
            "--rotation-aware" => blend = Blend::RotationAware,
            "--show" => show = Some(args.next().ok_or("--show ELEMENT")?.parse::<u64>()?),
            _ => {
                let (m, v) = a.split_once('=').ok_or("expected MOTION=DEG")?;
                posture = posture.with(m, v.parse()?);
            }
        }
    }
    let bytes = std::fs::read(&path)?;
    let (model, attachments, _) = repose::io::fegltf::read_glb_full(&bytes)?;
    let binding = Binding::from_value(attachments.get("binding").ok_or("no binding")?)?;
    let catalog = Catalog::builtin()?;
    let options = PrepareOptions::default();
    let p = Positioner::prepare(&catalog, &model, &binding, &options)?;
    let mut steps = stepped.map_or(1, |d| steps_for(&posture, d));
    let pos = if untangle {
        // As `repose pose --untangle`: the best of the tries in more steps if the first fails.
        let r = p.pose_refined(
            &model,
            &posture,
            blend,
            &options,
            &Refine {
                tries,
                ..Refine::stepped(stepped.unwrap_or(f64::INFINITY))
            },
        )?;
        println!(
            "refined in {} steps ({} tries): {:?}",
            r.steps, r.tries, r.refine
        );
        // The try kept may have taken more steps than the first.
        steps = r.steps;
        r.positions
    } else {
        p.pose_stepped(&posture, blend, steps, &options)?
    };
    if untangle {
        let contacts = repose::io::keyword::contact_sides(&model);
        for q in repose::quality::penetrations(&model, &contacts, &pos, 2e-3) {
            if q.nodes > 0 {
                println!(
                    "  penetration {}: {} nodes, deepest {:.2} mm",
                    q.title, q.nodes, q.deepest_mm
                );
            }
        }
    }
    let index: HashMap<u64, usize> = model
        .nodes
        .iter()
        .enumerate()
        .map(|(i, n)| (n.id, i))
        .collect();
    let kind: HashMap<u64, PartKind> = model.parts.iter().map(|p| (p.id, p.kind)).collect();
    let title: HashMap<u64, &str> = model
        .parts
        .iter()
        .map(|p| (p.id, p.title.as_str()))
        .collect();
    // The bone part of every bone node.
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
    // Nodes of shells (the skin), which the untangling keeps in place.
    let mut skin = vec![false; model.nodes.len()];
    for e in model.elements.iter().filter(|e| e.kind.is_shell()) {
        for id in e.node_ids() {
            skin[index[id]] = true;
        }
    }
    let corners = |e: &repose::model::Element| -> Vec<[f64; 3]> {
        e.node_ids().iter().map(|id| pos[index[id]]).collect()
    };
    let mut min_sj = f64::INFINITY;
    let mut groups: BTreeMap<String, Vec<u64>> = BTreeMap::new();
    for e in model
        .elements
        .iter()
        .filter(|e| e.kind == ElementKind::Hex8)
    {
        let sj = element_quality(e.kind, &corners(e))?.scaled_jacobian;
        min_sj = min_sj.min(sj);
        if sj > below {
            continue;
        }
        let mut sig: BTreeMap<&str, usize> = BTreeMap::new();
        for id in e.node_ids() {
            *sig.entry(bone_part[index[id]].map_or("soft", |p| title[&p]))
                .or_default() += 1;
        }
        let sig: Vec<String> = sig.iter().map(|(k, n)| format!("{k}:{n}")).collect();
        groups
            .entry(format!("{} [{}]", title[&e.part], sig.join(", ")))
            .or_default()
            .push(e.id);
    }
    let total: usize = groups.values().map(Vec::len).sum();
    println!("{total} hexes at scaled Jacobian {below} or less in {steps} step(s); min scaled Jacobian {min_sj:.3}");
    let mut rows: Vec<(&String, &Vec<u64>)> = groups.iter().collect();
    rows.sort_by_key(|(_, ids)| std::cmp::Reverse(ids.len()));
    for (k, ids) in rows {
        println!("{:>5}  {k}  e.g. element {}", ids.len(), ids[0]);
    }
    if let Some(id) = show {
        let e = model
            .elements
            .iter()
            .find(|e| e.id == id)
            .ok_or("no such element")?;
        let q = element_quality(e.kind, &corners(e))?;
        println!(
            "element {id}, part {}: scaled Jacobian {:.3}",
            title[&e.part], q.scaled_jacobian
        );
        for n in e.node_ids() {
            let i = index[n];
            let seg = |s: u32| {
                p.skeleton
                    .segments
                    .get(s as usize)
                    .map_or("?", |g| g.name.as_str())
            };
            println!(
                "  node {n} ({}; home {}, {}): {:?} -> {:?}",
                bone_part[i].map_or(if skin[i] { "skin" } else { "soft" }, |p| title[&p]),
                seg(p.prepared.home[i]),
                p.prepared.region_of[i].map_or("no region".to_string(), |r| format!(
                    "region {}",
                    p.prepared
                        .regions
                        .get(r as usize)
                        .map_or("?", |g| g.name.as_str())
                )),
                model.nodes[i].pos,
                pos[i]
            );
        }
    }
    Ok(())
}
