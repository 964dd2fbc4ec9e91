//! The limit of every motion on a model: for each settable motion and direction, the largest angle
//! (up to the end of its normal range) with no inverted element (hex or shell) and every hex's
//! scaled Jacobian at least 0.2, for plain kriging (the blend table) and for the refined pose
//! (`repose pose --stepped STEP --untangle`), the deepest contact penetration at the refined limit,
//! and at the first angle that fails, what the worst hex touches and how close the bones that the
//! motion moves come to those it does not (bone meeting bone is a limit no tissue move can lift).
//! Normal ranges are anatomical and posture angles relative to the model's reference posture, so a
//! direction is walked from the reference to where its range ends anatomically (the reference
//! read back as `repose posture read` reads it: an A-pose body's shoulders start at about 42 deg of
//! abduction, so their abduction is walked to 138 deg and their adduction to -42); the table gives
//! each limit both ways and its share of the normal range (the anatomical angle reached over the
//! range's end, to a tenth of a percent: the positioner issue's goal, 100 of 135 deg, is 74.07 %;
//! `-` for a direction with no range past the anatomical position, adduction of the shoulder and
//! extension of the elbow).
//! The range is walked in equal steps of at most `--step` degrees; between the last angle that
//! passes and the first that fails, the limit is then bisected to `--resolution` degrees (each
//! angle posed as `repose pose --set MOTION=ANGLE` would pose it; 0: no bisection). Prints Markdown.
//!
//! A refined angle is what the command gives: when the refinement of the first try leaves a hex
//! bad, the tries in more steps (`Positioner::pose_refined`) are made too, and when all of them
//! leave one, the same tries rotation-aware; the best kept.
//!
//! `cargo run --release --example motion_limits -- BODY.glb [--step 10] [--resolution 1]
//!  [--only MOTION[+|-]]... [--tries N] [--feed]` (`--only`: that motion, or only its positive or
//! negative direction, repeatable; `--tries`: the refined pose's most tries, as `repose pose
//! --tries`, default 4; `--feed`: each step of the walk starts from the untangled positions of
//! the step before; the bisection does not feed)

use std::collections::{BTreeSet, HashMap};

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use repose::anatomy::Binding;
use repose::kinematics::{Catalog, Posture, Skeleton};
use repose::model::{ElementKind, FeModel, PartKind};
use repose::quality::element_quality;
use repose::smoothing::{refine_positions, steps_for, Blend, Positioner, PrepareOptions, Refine};

type Res<T> = Result<T, Box<dyn std::error::Error>>;
/// The positions of a pose.
type Posed = Res<Vec<[f64; 3]>>;
/// What a walk calls after every angle `k` of its grid with the positions there; false stops it.
type Each<'a> = dyn FnMut(usize, &mut Vec<[f64; 3]>) -> bool + 'a;
/// A walk over the grid of angles.
type Walk<'a> = dyn FnMut(&mut Each) -> Res<()> + 'a;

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
    let path = args.next().ok_or(
        "usage: motion_limits BODY.glb [--step DEG] [--resolution DEG] [--only MOTION[+|-]]... [--tries N] [--feed]",
    )?;
    let (mut step, mut resolution, mut only, mut feed) =
        (10.0_f64, 1.0_f64, Vec::<String>::new(), false);
    let mut tries = Refine::DEFAULT_TRIES;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--step" => step = args.next().ok_or("--step DEG")?.parse()?,
            "--resolution" => resolution = args.next().ok_or("--resolution DEG")?.parse()?,
            "--only" => only.push(args.next().ok_or("--only MOTION")?),
            "--feed" => feed = true,
            "--tries" => tries = args.next().ok_or("--tries N")?.parse()?,
            other => return Err(format!("unknown argument {other}").into()),
        }
    }
    let bytes = std::fs::read(&path)?;
    let (model, attachments, _) = repose::io::fegltf::read_glb_full(&bytes)?;
    let binding = Binding::from_value(attachments.get("binding").ok_or("no binding")?)?;
    let catalog = Catalog::builtin()?;
    let reference = Skeleton::anatomical_angles_on_model(&catalog, &model, &binding)?;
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
    let rest: Vec<[f64; 3]> = model.nodes.iter().map(|n| n.pos).collect();
    // How close the bone nodes the pose moved come to the bone nodes it left: the distance, that
    // pair's distance at rest and their bones.
    let bone_gap = |x: &[[f64; 3]]| -> Option<(f64, f64, String)> {
        let (mut moved, mut still) = (Vec::new(), Vec::new());
        for (i, b) in bone_part.iter().enumerate() {
            if b.is_some() {
                let d: f64 = (0..3).map(|c| (x[i][c] - rest[i][c]).powi(2)).sum();
                if d > 1e-12 {
                    moved.push(i)
                } else {
                    still.push(i)
                }
            }
        }
        let at: Vec<[f64; 3]> = still.iter().map(|&i| x[i]).collect();
        if at.is_empty() {
            return None;
        }
        let tree: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&at);
        let (d, i, j) = moved
            .iter()
            .map(|&i| {
                let n = tree.nearest_one::<SquaredEuclidean>(&x[i]);
                (n.distance, i, still[n.item as usize])
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))?;
        let r: f64 = (0..3).map(|c| (rest[i][c] - rest[j][c]).powi(2)).sum();
        let bones = [i, j].map(|k| bone_part[k].map_or("?", |b| title[&b]));
        Some((d.sqrt(), r.sqrt(), bones.join(" - ")))
    };
    println!("| motion | direction | reference posture (anatomical) | normal range end: anatomical (from the reference) | plain | rotation-aware | stepped | refined | refined, anatomical | share of the normal range | deepest contact penetration there, mm | refined fails at | worst hex there | closest bone approach there, mm (at rest) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (_, m) in catalog.motions().filter(|(_, m)| m.coupled.is_none()) {
        let Some(range) = m.range_deg else { continue };
        // None: a motion the reference posture is not read back for (its angles count from 0).
        let read = reference.get(&m.id).copied();
        let r0 = read.unwrap_or(0.0);
        let (lo, hi) = range.in_posture(r0);
        for (sign, end, name, anatomical_end) in [
            (1.0, hi, &m.positive, range.positive),
            (-1.0, -lo, &m.negative, -range.negative),
        ] {
            let suffix = if sign > 0.0 { "+" } else { "-" };
            let chosen = only.is_empty()
                || only
                    .iter()
                    .any(|o| *o == m.id || *o == format!("{}{suffix}", m.id));
            // `end`: how far the direction's range reaches from the reference (none when the
            // reference is already at or past its end).
            if end <= 1e-9 || !chosen {
                continue;
            }
            let posture = |a: f64| Posture::new().with(&m.id, a);
            // Equal steps of at most `step` to the range end, as `--stepped STEP` walks it.
            let n = (end / step).ceil() as usize;
            let angle = |k: usize| sign * end * k as f64 / n as f64;
            // The angle between a last pass and a first fail, bisected to `resolution`, with the
            // positions of the last pass and of the last fail the bisection posed (`at`: the
            // positions at an angle).
            let bisect = |mut pass: f64, mut fail: f64, at: &dyn Fn(f64) -> Posed| {
                let (mut pass_x, mut fail_x) = (None, None);
                while resolution > 0.0 && (fail - pass).abs() > resolution {
                    let mid = 0.5 * (pass + fail);
                    let x = at(mid)?;
                    if ok(judge(&model, &index, &x)) {
                        (pass, pass_x) = (mid, Some(x));
                    } else {
                        (fail, fail_x) = (mid, Some(x));
                    }
                }
                Ok::<_, Box<dyn std::error::Error>>((pass, fail, pass_x, fail_x))
            };
            // The limit of one way of posing: the walk's last angle that passes, then bisected
            // towards its first that fails, each angle of the bisection posed on its own as
            // `repose pose --set MOTION=ANGLE` would pose it.
            type Limit = (
                f64,
                Option<f64>,
                Option<Vec<[f64; 3]>>,
                Option<Vec<[f64; 3]>>,
            );
            let limit = |walk: &mut Walk, at: &dyn Fn(f64) -> Posed| -> Res<Limit> {
                let (mut pass, mut fail) = (0.0, None);
                let (mut pass_x, mut fail_x) = (None, None);
                walk(&mut |k, x| {
                    let good = ok(judge(&model, &index, x));
                    if good {
                        (pass, pass_x) = (angle(k), Some(x.clone()));
                    } else {
                        (fail, fail_x) = (Some(angle(k)), Some(x.clone()));
                    }
                    good
                })?;
                if let Some(f) = fail {
                    let (a, b, px, fx) = bisect(pass, f, at)?;
                    (pass, fail) = (a, Some(b));
                    pass_x = px.or(pass_x);
                    fail_x = fx.or(fail_x);
                }
                Ok((pass, fail, pass_x, fail_x))
            };
            // One pose per angle (plain, rotation-aware): the grid walked by posing each angle.
            let grid = |at: &dyn Fn(f64) -> Posed| {
                limit(
                    &mut |each| {
                        for k in 1..=n {
                            let mut x = at(angle(k))?;
                            if !each(k, &mut x) {
                                break;
                            }
                        }
                        Ok(())
                    },
                    at,
                )
            };
            let plain_at = |a: f64| -> Posed { Ok(p.pose(&posture(a))?) };
            let aware_at = |a: f64| -> Posed {
                Ok(p.pose_stepped(&posture(a), Blend::RotationAware, 1, &options)?)
            };
            let plain = grid(&plain_at)?.0;
            let aware = grid(&aware_at)?.0;
            // Stepped, and stepped and refined: one walk in steps (refining a copy at every angle).
            let stepped = |refine: bool| {
                // As `repose pose --stepped STEP [--untangle]`: refined, the best of the tries
                // in more steps when the first leaves hexes bad.
                let at = |a: f64| -> Posed {
                    let q = posture(a);
                    if refine {
                        let r = p.pose_refined(
                            &model,
                            &q,
                            Blend::Kriging,
                            &options,
                            &Refine {
                                tries,
                                ..Refine::stepped(step)
                            },
                        )?;
                        return Ok(r.positions);
                    }
                    Ok(p.pose_stepped(&q, Blend::Kriging, steps_for(&q, step), &options)?)
                };
                limit(
                    &mut |each| {
                        p.pose_stepped_each(
                            &posture(angle(n)),
                            Blend::Kriging,
                            n,
                            &options,
                            &mut |k, x| {
                                if !refine {
                                    return each(k, x);
                                }
                                let mut y = x.clone();
                                refine_positions(
                                    &model,
                                    &p.bone,
                                    &p.prepared.region_of,
                                    &mut y,
                                    0.2,
                                );
                                if feed {
                                    x.clone_from(&y);
                                } else if !ok(judge(&model, &index, &y)) {
                                    // A first try that fails: the tries in more steps, as the
                                    // command makes them.
                                    match at(angle(k)) {
                                        Ok(z) => y = z,
                                        Err(e) => {
                                            eprintln!("{}: {e}", m.id);
                                            return false;
                                        }
                                    }
                                }
                                each(k, &mut y)
                            },
                        )?;
                        Ok(())
                    },
                    &at,
                )
            };
            let stepped_only = stepped(false)?.0;
            let (refined, fail, pass_x, fail_x) = stepped(true)?;
            let deepest = pass_x.map_or(0.0, |x| {
                repose::quality::penetrations(&model, &contacts, &x, tol)
                    .iter()
                    .map(|q| q.deepest_mm)
                    .fold(0.0, f64::max)
            });
            let (bad, gap) = match fail_x {
                Some(y) => {
                    let j = judge(&model, &index, &y);
                    let gap = bone_gap(&y)
                        .map_or("-".to_string(), |(d, r, b)| format!("{b}: {d:.1} ({r:.1})"));
                    let bad = format!(
                        "{} inverted, min SJ {:.2}; worst: {}",
                        j.0,
                        j.1,
                        describe(j.2)
                    );
                    (bad, gap)
                }
                None => ("none to the end of the range".into(), "-".into()),
            };
            // The share: the anatomical angle reached over the range's end (a direction that
            // reaches its end has all of it).
            let share = if fail.is_none() {
                "100 %".to_string()
            } else if anatomical_end.abs() < 1e-9 {
                "-".to_string()
            } else {
                format!(
                    "{:.1} %",
                    100.0 * ((r0 + refined) / anatomical_end).clamp(0.0, 1.0)
                )
            };
            println!(
                "| {} | {name} | {} | {} ({}) | {} | {} | {} | {} | {} | {share} | {deepest:.1} | {} | {bad} | {gap} |",
                m.id,
                read.map_or("-".to_string(), deg),
                deg(anatomical_end),
                deg(sign * end),
                deg(plain),
                deg(aware),
                deg(stepped_only),
                deg(refined),
                deg(r0 + refined),
                fail.map_or("-".to_string(), deg),
            );
        }
    }
    Ok(())
}

/// An angle as the table prints it: whole degrees as integers, others to 0.1 deg.
fn deg(a: f64) -> String {
    // Reference angles are read to about 1e-12, so a sum that should be whole is whole to 1e-6.
    if (a - a.round()).abs() < 1e-6 {
        format!("{}", a.round() + 0.0)
    } else {
        format!("{a:.1}")
    }
}
