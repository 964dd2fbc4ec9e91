//! The `quality` and `sweep` commands.

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use clap::Args;
use repose::kinematics::{apply_rigid, Posture, Skeleton};
use repose::model::Topology;
use repose::quality::{evaluate, Metric, QualityOptions, QualityReport, Thresholds};
use repose::smoothing::{steps_for, Blend, Positioner};
use repose::FeModel;

/// `repose quality MODEL [--json | --csv FILE]`: mesh quality and explicit time step.
#[derive(Args, Debug, Clone)]
pub struct QualityArgs {
    /// Input model (.k, .key, .dyn or .glb).
    pub model: PathBuf,
    /// Print the report as JSON instead of a readable summary, with one record per element.
    #[arg(long, conflicts_with = "csv")]
    pub json: bool,
    /// With --json: leave out the per-element records (for very large models).
    #[arg(long, requires = "json")]
    pub summary_only: bool,
    /// Write one CSV row per element to FILE (and print the summary).
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Count elements whose Jacobian ratio is below this.
    #[arg(long, default_value_t = 0.3)]
    pub jacobian_min: f64,
    /// Count elements whose warpage is above this, degrees.
    #[arg(long, default_value_t = 30.0)]
    pub warpage_max: f64,
    /// Count elements whose aspect ratio is above this.
    #[arg(long, default_value_t = 5.0)]
    pub aspect_ratio_max: f64,
    /// Count elements whose skew is above this, degrees.
    #[arg(long, default_value_t = 60.0)]
    pub skew_max: f64,
    /// Count elements whose time step is below this, in the model's time unit.
    #[arg(long)]
    pub time_step_min: Option<f64>,
}

impl QualityArgs {
    pub fn options(&self) -> QualityOptions {
        QualityOptions {
            thresholds: Thresholds {
                jacobian_ratio_min: self.jacobian_min,
                warpage_deg_max: self.warpage_max,
                aspect_ratio_max: self.aspect_ratio_max,
                skew_deg_max: self.skew_max,
                time_step_min: self.time_step_min,
            },
            ..QualityOptions::default()
        }
    }
}

/// `repose sweep MODEL --motion ID --from A --to B --step S`: quality over a range of one motion.
#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    /// Input model (.k, .key, .dyn or .glb; default: the standard reference body).
    pub model: Option<PathBuf>,
    /// Motion id, e.g. `knee_r.flexion`.
    #[arg(long)]
    pub motion: String,
    /// First angle, degrees.
    #[arg(long)]
    pub from: f64,
    /// Last angle, degrees.
    #[arg(long)]
    pub to: f64,
    /// Angle step, degrees.
    #[arg(long)]
    pub step: f64,
    /// The binding file (default: NAME.binding.json beside a deck, extras.repose.binding in .glb).
    #[arg(long, value_name = "FILE")]
    pub binding: Option<PathBuf>,
    /// Move only the bones (soft tissue stays): the baseline the smoothing improves on.
    #[arg(long)]
    pub rigid_only: bool,
    /// The rotation-aware blend instead of plain kriging (see `repose pose --rotation-aware`).
    #[arg(long, conflicts_with = "rigid_only")]
    pub rotation_aware: bool,
    #[command(flatten)]
    pub smoothing: super::pose::SmoothingArgs,
    #[command(flatten)]
    pub steps: super::pose::StepArgs,
}

/// Evaluate `model` and print the summary (or JSON); write the CSV if asked.
pub fn run_quality(args: &QualityArgs, model: &FeModel) -> Result<()> {
    let topo = Topology::new(model).context("cannot resolve the model's connectivity")?;
    let report = evaluate(model, &topo, &model.positions(), &args.options())?;
    if let Some(path) = &args.csv {
        std::fs::write(path, report.to_csv())
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    if args.json {
        let mut v = serde_json::to_value(&report)?;
        if !args.summary_only {
            if let Some(obj) = v.as_object_mut() {
                obj.insert("elements".into(), element_records(&report));
            }
        }
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        print!("{}", summary(&report));
    }
    Ok(())
}

/// One JSON object per element: ids, kind, every metric that applies and has a value (a metric that
/// does not apply to the kind, or has no value on a degenerate element, is left out), and the flags.
fn element_records(report: &QualityReport) -> serde_json::Value {
    let rows = report
        .elements
        .iter()
        .map(|r| {
            let mut o = serde_json::Map::new();
            o.insert("element_id".into(), r.id.into());
            o.insert("part_id".into(), r.part.into());
            o.insert("kind".into(), r.kind.name().into());
            for m in Metric::ALL {
                let x = r.value(m);
                if x.is_finite() {
                    o.insert(m.name().into(), x.into());
                }
            }
            o.insert("inverted".into(), r.quality.is_inverted().into());
            o.insert("degenerate".into(), r.quality.degenerate.into());
            serde_json::Value::Object(o)
        })
        .collect();
    serde_json::Value::Array(rows)
}

/// Node positions for a posture.
type PoseFn<'a> = Box<dyn Fn(&Posture) -> Result<Vec<[f64; 3]>> + 'a>;

/// The positioning paper's Table I for one motion: quality of the posed model at each angle.
pub fn run_sweep(args: &SweepArgs) -> Result<()> {
    if !(args.step.is_finite() && args.step > 0.0 && args.from.is_finite() && args.to.is_finite())
        || args.to < args.from
    {
        bail!("--from, --to and --step must be finite with --step > 0 and --from <= --to");
    }
    let count = ((args.to - args.from) / args.step + 1e-9).floor() as usize + 1;
    if count > 1000 {
        bail!("{count} angles: use a larger --step (at most 1000 angles)");
    }
    let cat = super::pose::catalog()?;
    if cat.motion(&args.motion).is_none() {
        bail!(
            "unknown motion '{}' (repose joints lists them)",
            args.motion
        );
    }
    // The flags are checked before the model is loaded (the default one may be built first).
    let smoothing = if args.rigid_only {
        None
    } else {
        Some((args.smoothing.options()?, args.steps.max_step()?))
    };
    let s = super::pose::setup(args.model.as_deref(), args.binding.as_deref())?;
    let model = &s.loaded.model;
    let topo = Topology::new(model).context("cannot resolve the model's connectivity")?;
    let options = QualityOptions::default();
    let pose: PoseFn = if let Some((options, max_step)) = smoothing {
        let positioner =
            Positioner::prepare(&cat, model, &s.binding, &options).with_context(|| {
                format!(
                    "{}: preparing the soft-tissue smoothing",
                    s.model_path.display()
                )
            })?;
        let blend = if args.rotation_aware {
            Blend::RotationAware
        } else {
            Blend::Kriging
        };
        let refine = args
            .steps
            .untangle
            .then(|| args.steps.refine())
            .transpose()?;
        Box::new(move |p| {
            if let Some(refine) = &refine {
                return Ok(positioner
                    .pose_refined(model, p, blend, &options, refine)?
                    .positions);
            }
            let steps = max_step.map_or(1, |d| steps_for(p, d));
            Ok(positioner.pose_stepped(p, blend, steps, &options)?)
        })
    } else {
        let skeleton =
            Skeleton::on_model(&cat, model, &s.binding).with_context(|| s.source.clone())?;
        let nodes = s
            .binding
            .segment_nodes(model)
            .with_context(|| s.source.clone())?;
        let before = model.positions();
        Box::new(move |p| {
            Ok(apply_rigid(
                &before,
                &nodes,
                &skeleton,
                &skeleton.forward(p)?,
            ))
        })
    };
    // Table I's figures over the elements the motion deforms: those whose shape (an edge or
    // diagonal length) changes at the sweep's largest angle. Elements that only move rigidly keep
    // their quality, and the whole model's extremes are usually elsewhere.
    let far = if args.to.abs() >= args.from.abs() {
        args.to
    } else {
        args.from
    };
    let far_positions = pose(&Posture::new().with(&args.motion, far))?;
    let reference = model.positions();
    let subset: Vec<usize> = (0..model.elements.len())
        .filter(|&i| {
            let nodes = topo.nodes_of(model, i);
            let d = |p: &[[f64; 3]], a: u32, b: u32| match (p.get(a as usize), p.get(b as usize)) {
                (Some(x), Some(y)) => (0..3).map(|k| (x[k] - y[k]).powi(2)).sum::<f64>().sqrt(),
                _ => 0.0,
            };
            nodes.iter().enumerate().any(|(k, &a)| {
                nodes[k + 1..]
                    .iter()
                    .any(|&b| (d(&far_positions, a, b) - d(&reference, a, b)).abs() > 1e-9)
            })
        })
        .collect();
    let blend_name = if args.rigid_only {
        "bones only".to_string()
    } else {
        let mut name = "soft tissue by kriging".to_string();
        if args.rotation_aware {
            name.push_str(", rotation-aware blend");
        }
        if let Some(d) = args.steps.stepped {
            name.push_str(&format!(", in steps of {d} deg"));
        }
        if args.steps.untangle {
            name.push_str(", untangled");
        }
        name
    };
    println!(
        "{} on {} ({blend_name}): the {} of {} elements it deforms; pre-processor metrics, Jacobian ratio at corner nodes",
        args.motion,
        s.model_path.display(),
        subset.len(),
        model.elements.len()
    );
    println!(
        "{:>9} {:>12} {:>12} {:>12} {:>14} {:>10} {:>9} {:>12}",
        "angle",
        "warpage max",
        "aspect max",
        "jacobian min",
        "time step min",
        "skew max",
        "inverted",
        "scaled J min"
    );
    // Beyond the normal range as counted from the model's reference posture.
    let reference = super::pose::reference_angles(&cat, model, &s.binding, &s.source);
    let mut any_beyond = false;
    for k in 0..count {
        let angle = args.from + k as f64 * args.step;
        let posture = Posture::new().with(&args.motion, angle);
        let beyond = !posture.validate_on(&cat, &reference)?.is_empty();
        any_beyond |= beyond;
        let positions = pose(&posture)?;
        let report = evaluate(model, &topo, &positions, &options)?;
        let records: Vec<_> = subset
            .iter()
            .filter_map(|&i| {
                report
                    .elements
                    .get(i)
                    .filter(|r| Some(r.id) == model.elements.get(i).map(|e| e.id))
            })
            .filter(|r| !r.quality.degenerate)
            .collect();
        let stat = |m: Metric, max: bool| {
            let values = records.iter().map(|r| r.value(m)).filter(|v| v.is_finite());
            let v = if max {
                values.fold(f64::NEG_INFINITY, f64::max)
            } else {
                values.fold(f64::INFINITY, f64::min)
            };
            if v.is_finite() {
                number(v)
            } else {
                "-".to_string()
            }
        };
        println!(
            "{:>8.2}{} {:>12} {:>12} {:>12} {:>14} {:>10} {:>9} {:>12}",
            angle,
            if beyond { "*" } else { " " },
            stat(Metric::WarpageDeg, true),
            stat(Metric::AspectRatio, true),
            stat(Metric::JacobianRatio, false),
            stat(Metric::TimeStep, false),
            stat(Metric::SkewDeg, true),
            records.iter().filter(|r| r.quality.is_inverted()).count(),
            stat(Metric::ScaledJacobian, false),
        );
    }
    if any_beyond {
        println!("* beyond the normal range of motion");
    }
    Ok(())
}

fn fmt_extreme(e: Option<repose::quality::Extreme>) -> String {
    e.map_or_else(
        || "-".to_string(),
        |e| format!("{} (element {})", number(e.value), e.element),
    )
}

/// Four decimals in the usual range, scientific notation outside it.
fn number(v: f64) -> String {
    if v == 0.0 || (1e-2..1e5).contains(&v.abs()) {
        format!("{v:.4}")
    } else {
        format!("{v:.4e}")
    }
}

fn ids(list: &[u64]) -> String {
    const SHOWN: usize = 20;
    let mut s: Vec<String> = list.iter().take(SHOWN).map(u64::to_string).collect();
    if list.len() > SHOWN {
        s.push(format!("... {} more", list.len() - SHOWN));
    }
    s.join(" ")
}

/// A readable summary of a report.
pub fn summary(report: &QualityReport) -> String {
    use std::fmt::Write as _;
    let o = &report.overall;
    let t = &report.options.thresholds;
    let mut s = String::new();
    let kinds: Vec<String> = o
        .by_kind
        .iter()
        .map(|(k, n)| format!("{n} {}", k.name()))
        .collect();
    let _ = writeln!(s, "{} elements: {}", o.elements, kinds.join(", "));
    let _ = writeln!(s, "{}", report.conventions);
    let _ = writeln!(s, "\n{:<24} {:>34} {:>34}", "metric", "min", "max");
    for m in &o.metrics {
        let _ = writeln!(
            s,
            "{:<24} {:>34} {:>34}",
            m.metric.name(),
            fmt_extreme(m.min),
            fmt_extreme(m.max)
        );
    }
    let b = &o.beyond_thresholds;
    let _ = writeln!(s, "\nbeyond thresholds:");
    let _ = writeln!(
        s,
        "  jacobian_ratio < {}: {}",
        t.jacobian_ratio_min, b.jacobian_ratio_below
    );
    let _ = writeln!(
        s,
        "  warpage_deg > {}: {}",
        t.warpage_deg_max, b.warpage_deg_above
    );
    let _ = writeln!(
        s,
        "  aspect_ratio > {}: {}",
        t.aspect_ratio_max, b.aspect_ratio_above
    );
    let _ = writeln!(s, "  skew_deg > {}: {}", t.skew_deg_max, b.skew_deg_above);
    if let Some(min) = t.time_step_min {
        let _ = writeln!(s, "  time_step < {min}: {}", b.time_step_below);
    }
    let _ = writeln!(s, "inverted: {} {}", o.inverted.len(), ids(&o.inverted));
    let _ = writeln!(
        s,
        "degenerate: {} {}",
        o.degenerate.len(),
        ids(&o.degenerate)
    );
    if let Some(dt) = report.solver_time_step {
        let _ = writeln!(
            s,
            "solver time step (TSSFAC {} x smallest): {:.4e} (element {})",
            report.options.tssfac, dt.value, dt.element
        );
    }
    if !report.parts_with_default_material.is_empty() {
        let _ = writeln!(s, "\nparts using typical material values:");
        for p in report
            .parts
            .iter()
            .filter(|p| report.parts_with_default_material.contains(&p.part))
        {
            let _ = writeln!(
                s,
                "  part {} {:?}: {}",
                p.part,
                p.title,
                serde_json::to_string(&p.material).unwrap_or_default()
            );
        }
    }
    if !report.rigid_parts.is_empty() {
        let _ = writeln!(
            s,
            "rigid parts (no time step): {}",
            ids(&report.rigid_parts)
        );
    }
    let _ = writeln!(
        s,
        "\n{:<8} {:<28} {:>8} {:>10} {:>10} {:>12}",
        "part", "title", "elements", "jac min", "warp max", "dt min"
    );
    for p in &report.parts {
        let stat = |m: Metric, min: bool| {
            p.summary
                .stats(m)
                .and_then(|st| if min { st.min } else { st.max })
                .map_or_else(|| "-".to_string(), |e| format!("{:.4}", e.value))
        };
        let dt = p
            .summary
            .stats(Metric::TimeStep)
            .and_then(|st| st.min)
            .map_or_else(|| "-".to_string(), |e| format!("{:.4e}", e.value));
        let _ = writeln!(
            s,
            "{:<8} {:<28} {:>8} {:>10} {:>10} {:>12}",
            p.part,
            p.title.chars().take(28).collect::<String>(),
            p.summary.elements,
            stat(Metric::JacobianRatio, true),
            stat(Metric::WarpageDeg, false),
            dt
        );
    }
    s
}
