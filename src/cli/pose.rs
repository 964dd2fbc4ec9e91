//! The `joints`, `posture check` and `pose` commands.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use anyhow::{bail, Context, Result};
use repose::anatomy::Binding;
use repose::kinematics::{apply_rigid, Catalog, Posture, RangeWarning, Skeleton};
use repose::model::FeModel;
use repose::smoothing::{
    bone_segments, drifting, joint_pairs, merge, steps_for, tolerance, Blend, Positioner,
    PrepareOptions, Refine, RefinedPose,
};

use super::load;

pub fn catalog() -> Result<Catalog> {
    Catalog::builtin().context("the built-in joint files")
}

/// `repose joints`: every motion with its axis landmarks, normal range and source.
pub fn joints() -> Result<()> {
    use std::fmt::Write as _;
    let cat = catalog()?;
    let mut out = String::new();
    for j in &cat.joints {
        let _ = writeln!(out, "{} ({})", j.joint, j.title);
        match (&j.region, &j.region_note) {
            (Some(r), _) => {
                let _ = writeln!(out, "  region  {} mm around {}", r.radius_mm, r.centre);
            }
            (None, Some(note)) => {
                let _ = writeln!(out, "  region  {note}");
            }
            (None, None) => {}
        }
        let levels = j.articulations();
        for m in &j.motions {
            let _ = writeln!(
                out,
                "  {:<30} + {} / - {} ({} plane)",
                m.id, m.positive, m.negative, m.plane
            );
            for l in &levels {
                if let Some(axis) = l.axes.get(&m.id) {
                    if levels.len() > 1 {
                        let _ = writeln!(out, "      axis at {:<8} {axis}", l.name);
                    } else {
                        let _ = writeln!(out, "      axis   {axis}");
                    }
                }
            }
            match (&m.range_deg, &m.coupled) {
                (_, Some(c)) => {
                    let _ = writeln!(
                        out,
                        "      coupled  {} x {} (not set directly)",
                        c.ratio, c.to
                    );
                }
                (Some(r), None) => {
                    let _ = writeln!(
                        out,
                        "      range  {} {} / {} {} deg",
                        m.positive, r.positive, m.negative, r.negative
                    );
                }
                (None, None) => {}
            }
            if let Some(d) = &m.distribution {
                let _ = writeln!(
                    out,
                    "      shared   first {} deg at {}, the rest equally over {}",
                    d.first_up_to_deg,
                    d.first,
                    d.rest.join(", ")
                );
            }
            let _ = writeln!(out, "      source {}", m.range_source);
        }
    }
    // A closed pipe (`repose joints | head`) is not an error worth a panic.
    let _ = std::io::Write::write_all(&mut std::io::stdout(), out.as_bytes());
    Ok(())
}

/// Read a posture from a file, or from a URL fragment given in place of the file.
fn read_posture(arg: &str, cat: &Catalog) -> Result<(Posture, Vec<RangeWarning>)> {
    if arg.starts_with("#pose=") || arg.starts_with("pose=") {
        return Ok(Posture::from_fragment(arg, cat)?);
    }
    let path = Path::new(arg);
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    Posture::from_json(&bytes, cat).with_context(|| path.display().to_string())
}

fn print_warnings(warnings: &[RangeWarning]) {
    for w in warnings {
        eprintln!("warning: {w}");
    }
}

/// `repose posture check FILE`: the validated posture (JSON and URL fragment) and its warnings.
pub fn posture_check(file: &str) -> Result<()> {
    let cat = catalog()?;
    let (posture, warnings) = read_posture(file, &cat)?;
    print!("{}", posture.to_json());
    if posture.anatomical {
        println!("(angles from the anatomical position: `repose pose` turns them into angles from its model's reference posture, and the page's link is made there)");
    } else {
        println!("{}", posture.to_fragment());
    }
    print_warnings(&warnings);
    if warnings.is_empty() {
        println!("ok: every angle within its normal range");
    } else {
        println!(
            "ok, with {} angle(s) beyond the normal range",
            warnings.len()
        );
    }
    println!(
        "(ranges counted from the anatomical position, as for a model posed there; `repose pose` counts them from its model's reference posture)"
    );
    Ok(())
}

/// How the soft tissue is prepared (shared by pose, prepare, sweep and explain).
#[derive(clap::Args, Clone, Copy, Debug)]
pub struct SmoothingArgs {
    /// Control points per joint region after decimation. Up to 1000 a region is one dense kriging
    /// solve; above, it is covered by overlapping boxes of at most 1000 control points blended by a
    /// partition of unity (slower to prepare, closer to the bones' surfaces).
    #[arg(long, default_value_t = 1000, value_name = "N")]
    pub control_points: usize,
}

impl SmoothingArgs {
    pub fn options(&self) -> Result<PrepareOptions> {
        if self.control_points < 8 {
            bail!(
                "--control-points {}: at least 8 are needed for a kriging solve with a linear drift",
                self.control_points
            );
        }
        Ok(PrepareOptions {
            max_control_points: self.control_points,
            ..PrepareOptions::default()
        })
    }
}

/// Posture-dependent refinements of the smoothing (pose and sweep).
#[derive(clap::Args, Clone, Copy, Debug, Default)]
pub struct StepArgs {
    /// Reach the posture in steps of at most DEG degrees of any motion, the soft tissue re-kriged
    /// from where each step left it. Large angles deform far better (a blend of the segments'
    /// motions follows a small rotation, not a large one) at the cost of one regional solve per
    /// step; `repose sweep` tables show the difference. Without it: one step (the blend table).
    #[arg(long, value_name = "DEG")]
    pub stepped: Option<f64>,
    /// After posing, move the soft-tissue nodes that lie inside a bone they slide on (a contact's
    /// master side) out onto it, then the soft-tissue nodes of hexes whose scaled Jacobian fell
    /// below 0.2 (bones stay, the skin and those nodes slide in their tangent planes) until none is
    /// below or no move helps. If hexes stay below, the posture is reached again in one step more
    /// and refined again, up to --tries tries; if all of them leave hexes below, the same tries
    /// are made in the other blend (see --one-blend), and the best kept. Prints what it did.
    #[arg(long)]
    pub untangle: bool,
    /// With --untangle: the most tries, each in one step more than the one before, while hexes stay
    /// below 0.2 (near a motion's limit the result is sensitive to the step count). Each try costs
    /// a stepped pose and a refinement; 1 makes only the first.
    #[arg(long, value_name = "N", default_value_t = Refine::DEFAULT_TRIES, requires = "untangle")]
    pub tries: usize,
    /// With --untangle: make the tries in the chosen blend only. By default, when every one of
    /// them leaves a hex below 0.2, they are made again in the other blend (rotation-aware, or
    /// plain kriging with --rotation-aware) and the best of all kept.
    #[arg(long, requires = "untangle")]
    pub one_blend: bool,
}

impl StepArgs {
    pub fn max_step(&self) -> Result<Option<f64>> {
        match self.stepped {
            Some(d) if !(d.is_finite() && d > 0.0) => {
                bail!("--stepped {d}: the step must be a positive number of degrees")
            }
            other => Ok(other),
        }
    }

    /// The refinement `--untangle` makes (`--stepped`, `--tries`).
    pub fn refine(&self) -> Result<Refine> {
        if self.tries == 0 {
            bail!("--tries 0: at least one try is needed");
        }
        Ok(Refine {
            tries: self.tries,
            other_blend: !self.one_blend,
            ..Refine::stepped(self.max_step()?.unwrap_or(f64::INFINITY))
        })
    }
}

pub struct PoseArgs {
    pub model: Option<PathBuf>,
    pub set: Vec<String>,
    pub posture: Option<String>,
    pub mirror: bool,
    pub rigid_only: bool,
    pub merge_joints: bool,
    pub rotation_aware: bool,
    pub deck: bool,
    pub binding: Option<PathBuf>,
    pub output: PathBuf,
    pub smoothing: SmoothingArgs,
    pub steps: StepArgs,
}

/// A model loaded for posing, with its binding.
pub struct Setup {
    pub loaded: load::Loaded,
    pub binding: Binding,
    /// Where the binding came from, for messages.
    pub source: String,
    pub model_path: PathBuf,
}

/// Load a model and its binding (`--binding FILE`, or the model's own).
pub fn setup(model: Option<&Path>, binding: Option<&Path>) -> Result<Setup> {
    let model_path = match model {
        Some(p) => p.to_path_buf(),
        None => super::reference::path()?,
    };
    let model_path = model_path.as_path();
    let mut loaded = load::load(model_path)?;
    for w in &loaded.warnings {
        eprintln!("warning: {}:{}: {}", w.file, w.line, w.message);
    }
    if let Some(b) = binding {
        loaded.binding = Some((load::read_binding_file(b)?, b.display().to_string()));
    }
    let Some((value, source)) = loaded.binding.clone() else {
        bail!(
            "{}: no binding; put one in {} or pass --binding FILE (format: docs/binding.md)",
            model_path.display(),
            load::sidecar_binding_path(model_path).display()
        );
    };
    let binding = Binding::from_value(&value).with_context(|| source.clone())?;
    Ok(Setup {
        loaded,
        binding,
        source,
        model_path: model_path.to_path_buf(),
    })
}

/// `repose pose`: move the model to a posture (bones rigidly, soft tissue by kriging) and write it.
pub fn pose(args: PoseArgs) -> Result<()> {
    let cat = catalog()?;
    let posture = posture_of(&cat, args.posture.as_deref(), &args.set, args.mirror)?;
    // The flags are checked before the model is loaded (the default one may be built first).
    let smoothing = if args.rigid_only {
        None
    } else {
        Some((
            args.smoothing.options()?,
            args.steps.max_step()?,
            args.steps.refine()?,
        ))
    };
    let Setup {
        loaded,
        binding,
        source,
        model_path,
    } = setup(args.model.as_deref(), args.binding.as_deref())?;
    let skeleton = Skeleton::on_model(&cat, &loaded.model, &binding)
        .with_context(|| format!("{}: evaluating the joints", source))?;
    let posture = on_model(&cat, &posture, &loaded.model, &binding, &source)?;
    let nodes = binding
        .segment_nodes(&loaded.model)
        .with_context(|| source.clone())?;
    for part in &nodes.unbound_bone_parts {
        eprintln!("warning: bone part {part} is in no segment of the binding; it stays in place");
    }
    if !nodes.shared.is_empty() {
        eprintln!(
            "warning: {} node(s) lie on elements of two segments and move with one of them (first: node {})",
            nodes.shared.len(),
            nodes.shared[0]
        );
    }
    let in_tree: BTreeSet<&str> = skeleton.segments.iter().map(|s| s.name.as_str()).collect();
    for name in nodes.by_segment.keys() {
        if !in_tree.contains(name.as_str()) {
            eprintln!("warning: segment '{name}' is in no joint of joints/; it stays in place");
        }
    }
    let before = loaded.model.positions();
    let blend = if args.rotation_aware {
        Blend::RotationAware
    } else {
        Blend::Kriging
    };
    let (after, how, bone) = if let Some((options, max_step, refine)) = smoothing {
        let positioner = positioner_of(&cat, &loaded, &binding, &model_path, &options)?;
        let mut steps = max_step.map_or(1, |d| steps_for(&posture, d));
        // The blend of the positions written: a refinement may keep the other blend's try.
        let mut kept = blend;
        let positions = if args.steps.untangle {
            let r = positioner.pose_refined(&loaded.model, &posture, blend, &options, &refine)?;
            print_untangled(&r, &refine, steps, blend);
            (steps, kept) = (r.steps, r.blend);
            r.positions
        } else {
            positioner.pose_stepped(&posture, blend, steps, &options)?
        };
        let smoothed: usize = positioner
            .prepared
            .regions
            .iter()
            .map(|r| r.nodes.len())
            .sum();
        let regions = positioner
            .prepared
            .regions
            .iter()
            .filter(|r| !r.nodes.is_empty())
            .count();
        (
            positions,
            format!(
                "(bones rigidly, {smoothed} soft-tissue nodes of {regions} joint regions by kriging{}{})",
                if kept == Blend::RotationAware { ", rotation-aware" } else { "" },
                if steps > 1 { format!(", in {steps} steps") } else { String::new() }
            ),
            positioner.bone,
        )
    } else {
        let pose = skeleton.forward(&posture)?;
        (
            apply_rigid(&before, &nodes, &skeleton, &pose),
            "rigidly (bones only)".to_string(),
            bone_segments(&loaded.model, &nodes, &skeleton).0,
        )
    };
    let mut after = after;
    let declared: Vec<(u64, u64)> = repose::io::keyword::joint_node_pairs(&loaded.model)
        .into_iter()
        .map(|p| p.nodes)
        .collect();
    let pairs = joint_pairs(&loaded.model, &bone, &declared);
    let tol = tolerance(&loaded.model);
    let drift = drifting(&loaded.model, &pairs, &after, tol);
    if !drift.is_empty() {
        eprintln!(
            "warning: {} of {} joint node pairs drift by more than {tol:.1e} mm (pairs of two bones off the motion axis):",
            drift.len(),
            pairs.len()
        );
        for d in drift.iter().take(10) {
            eprintln!(
                "  nodes {} and {}: {:.4} mm apart, {:.4} mm in the reference",
                d.nodes.0, d.nodes.1, d.after, d.before
            );
        }
        if args.merge_joints {
            let n = merge(&loaded.model, &pairs, &mut after);
            eprintln!("  merged again: {n} nodes moved to the mean of their coincident group");
        } else {
            eprintln!("  pass --merge-joints to merge coincident pairs again on export");
        }
    }
    report_penetrations(&loaded.model, &after, tol);
    let moved = before.iter().zip(&after).filter(|(a, b)| a != b).count();
    let written = load::save(&loaded, &after, &args.output, false, !args.deck)?;
    println!(
        "{}: {moved} of {} nodes moved {how}",
        posture.to_fragment(),
        before.len()
    );
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

/// Say which part-to-part contacts of the model have slave nodes inside their master side after the
/// pose (LS-DYNA moves them out at the start of a run, with a warning).
fn report_penetrations(model: &repose::model::FeModel, x: &[[f64; 3]], tol: f64) {
    let contacts = repose::io::keyword::contact_sides(model);
    let mut found = repose::quality::penetrations(model, &contacts, x, tol);
    found.retain(|p| p.nodes > 0);
    if found.is_empty() {
        return;
    }
    found.sort_by(|a, b| b.deepest_mm.total_cmp(&a.deepest_mm));
    eprintln!(
        "note: {} of {} contacts have slave nodes inside their master side (deeper than {tol:.1e} mm):",
        found.len(),
        contacts.len()
    );
    for p in found.iter().take(5) {
        eprintln!(
            "  {}: {} nodes, deepest {:.2} mm (node {})",
            if p.title.is_empty() {
                "contact"
            } else {
                &p.title
            },
            p.nodes,
            p.deepest_mm,
            p.deepest_node.unwrap_or(0)
        );
    }
}

/// The positioner of a loaded model: from the blend table cached in it when that table fits, else
/// prepared now.
fn positioner_of(
    cat: &Catalog,
    loaded: &load::Loaded,
    binding: &Binding,
    model_path: &Path,
    options: &PrepareOptions,
) -> Result<Positioner> {
    if let Some(bytes) = &loaded.prepared {
        match Positioner::from_cache(cat, &loaded.model, binding, options, bytes) {
            Ok(p) => return Ok(p),
            Err(e) => eprintln!(
                "warning: {}: the cached blend table is not used ({e}); preparing again",
                model_path.display()
            ),
        }
    }
    Positioner::prepare(cat, &loaded.model, binding, options).with_context(|| {
        format!(
            "{}: preparing the soft-tissue smoothing",
            model_path.display()
        )
    })
}

/// `repose prepare`: the model as FE-glTF with its blend table cached inside.
pub fn prepare(
    model: Option<&Path>,
    binding: Option<&Path>,
    output: &Path,
    smoothing: &SmoothingArgs,
) -> Result<()> {
    if load::file_kind(output)? != load::FileKind::Glb {
        bail!(
            "{}: the prepared model is written as FE-glTF (.glb)",
            output.display()
        );
    }
    let cat = catalog()?;
    let options = smoothing.options()?;
    let s = setup(model, binding)?;
    let started = std::time::Instant::now();
    let mut loaded = s.loaded;
    loaded.prepared = None;
    let p = positioner_of(&cat, &loaded, &s.binding, &s.model_path, &options)?;
    let secs = started.elapsed().as_secs_f64();
    let mut attachments = repose::io::fegltf::Attachments::new();
    attachments.insert("binding".into(), s.binding.to_value());
    let mut blobs = repose::io::fegltf::Blobs::new();
    blobs.insert(load::PREPARED_BLOB.into(), p.cache_bytes());
    let bytes = repose::io::fegltf::write_glb_full(&loaded.model, &attachments, &blobs)?;
    let inputs: Vec<PathBuf> = vec![s.model_path.clone()];
    load::write_one(output, &bytes, &inputs)?;
    let smoothed: usize = p.prepared.regions.iter().map(|r| r.nodes.len()).sum();
    println!(
        "prepared {} regions ({smoothed} soft-tissue nodes) in {secs:.2} s; wrote {} ({} bytes, table {} bytes)",
        p.regions.len(),
        output.display(),
        bytes.len(),
        blobs[load::PREPARED_BLOB].len()
    );
    Ok(())
}

/// The binding of a loaded model, or of `--binding FILE`.
fn binding_of(loaded: &load::Loaded, file: Option<&Path>, model: &Path) -> Result<Binding> {
    let (value, source) = match file {
        Some(f) => (load::read_binding_file(f)?, f.display().to_string()),
        None => loaded.binding.clone().with_context(|| {
            format!(
                "{}: no binding; put one in {} or pass --binding FILE (format: docs/binding.md)",
                model.display(),
                load::sidecar_binding_path(model).display()
            )
        })?,
    };
    Binding::from_value(&value).with_context(|| source)
}

/// A posture from `--posture FILE|#pose=...` and `--set ID=DEG` items (which override the file and
/// count from where it counts: the anatomical position for a file that says `"from":
/// "anatomical"`), mirrored on request, validated (angles beyond the normal range are warned about
/// once the model is read, `on_model`).
pub fn posture_of(
    cat: &Catalog,
    file: Option<&str>,
    set: &[String],
    mirror: bool,
) -> Result<Posture> {
    let mut posture = match file {
        Some(p) => read_posture(p, cat)?.0,
        None => Posture::new(),
    };
    for item in set {
        let (id, deg) = item.split_once('=').with_context(|| {
            format!("--set {item}: expected MOTION=DEGREES, e.g. knee_r.flexion=30")
        })?;
        let deg: f64 = deg
            .trim()
            .parse()
            .with_context(|| format!("--set {item}: '{deg}' is not a number of degrees"))?;
        posture.angles_deg.insert(id.trim().to_owned(), deg);
    }
    if mirror {
        posture = posture.mirrored(cat);
    }
    // Refused here; angles beyond their normal range are warned about once the model is read
    // (`warn_beyond_range`), since the range counts from the anatomical position.
    posture.validate(cat)?;
    Ok(posture)
}

/// A model's reference posture as anatomical angles, read back from its landmarks: what its
/// postures' normal ranges count from. Empty, with a warning, when they cannot be read.
pub fn reference_angles(
    cat: &Catalog,
    model: &FeModel,
    binding: &Binding,
    source: &str,
) -> BTreeMap<String, f64> {
    Skeleton::anatomical_angles_on_model(cat, model, binding).unwrap_or_else(|e| {
        eprintln!(
            "warning: {source}: the reference posture was not read back ({e}); normal ranges are checked as if it were the anatomical position"
        );
        BTreeMap::new()
    })
}

/// The posture as angles from the model's reference posture (an anatomical posture file's solved
/// for, `Skeleton::solve_anatomical`), with a warning for every angle beyond its normal range and
/// every anatomical angle that cannot be met.
fn on_model(
    cat: &Catalog,
    posture: &Posture,
    model: &FeModel,
    binding: &Binding,
    source: &str,
) -> Result<Posture> {
    let reference = reference_angles(cat, model, binding, source);
    let posture = if posture.anatomical {
        let solved = Skeleton::solve_anatomical_on_model(cat, model, binding, posture)
            .with_context(|| {
                format!("{source}: the posture counts from the anatomical position")
            })?;
        for (id, got) in &solved.unmet {
            let want = posture.angles_deg.get(id).copied().unwrap_or(0.0);
            match got {
                None => eprintln!(
                    "warning: {id}: {want} deg from the anatomical position cannot be read in this posture (the limb lies along its axis) and is not met; every other angle is"
                ),
                Some(a) => eprintln!(
                    "warning: {id}: {want} deg from the anatomical position is met only to {a:.3} deg"
                ),
            }
        }
        solved.posture
    } else {
        posture.clone()
    };
    print_warnings(&posture.validate_on(cat, &reference)?);
    Ok(posture)
}

pub struct ExplainArgs {
    pub model: Option<PathBuf>,
    pub joint: String,
    pub set: Vec<String>,
    pub posture: Option<String>,
    pub binding: Option<PathBuf>,
    pub output: PathBuf,
    pub smoothing: SmoothingArgs,
}

/// `repose explain`: one joint region's kriging problem and repose's answer, as JSON, for checking
/// against an independent implementation (scripts/explain_check.py runs scipy on it).
pub fn explain(args: ExplainArgs) -> Result<()> {
    let cat = catalog()?;
    let posture = posture_of(&cat, args.posture.as_deref(), &args.set, false)?;
    let options = args.smoothing.options()?;
    let s = setup(args.model.as_deref(), args.binding.as_deref())?;
    let posture = on_model(&cat, &posture, &s.loaded.model, &s.binding, &s.source)?;
    let positioner = Positioner::prepare(&cat, &s.loaded.model, &s.binding, &options)
        .with_context(|| {
            format!(
                "{}: preparing the soft-tissue smoothing",
                s.model_path.display()
            )
        })?;
    let Some(k) = positioner.regions.iter().position(|r| r.name == args.joint) else {
        let names: Vec<&str> = positioner.regions.iter().map(|r| r.name.as_str()).collect();
        bail!(
            "no region for joint '{}' (joints with regions: {})",
            args.joint,
            names.join(", ")
        );
    };
    let region = &positioner.prepared.regions[k];
    let transforms = positioner.transforms(&posture)?;
    let apply = |t: &repose::smoothing::Affine, x: &[f64; 3]| {
        [0, 1, 2].map(|r| t[r][0] * x[0] + t[r][1] * x[1] + t[r][2] * x[2] + t[r][3])
    };
    let posed_controls: Vec<[f64; 3]> = region
        .control_points
        .iter()
        .zip(&region.control_segments)
        .map(|(x, &sg)| transforms.get(sg as usize).map_or(*x, |t| apply(t, x)))
        .collect();
    let positions = positioner.prepared.table.pose(&transforms)?;
    let model = &s.loaded.model;
    let name = |sg: u32| {
        positioner
            .skeleton
            .segments
            .get(sg as usize)
            .map_or("?", |x| x.name.as_str())
    };
    let json = serde_json::json!({
        "joint": args.joint,
        "posture": posture.to_fragment(),
        "kernel": options.kernel.name(),
        "nugget": options.nugget,
        "centre": positioner.regions[k].centre,
        "radius": positioner.regions[k].radius,
        "control_points": region.control_points,
        "control_points_posed": posed_controls,
        "control_segments": region.control_segments.iter().map(|&sg| name(sg)).collect::<Vec<_>>(),
        "node_ids": region.nodes.iter().map(|&i| model.nodes[i].id).collect::<Vec<_>>(),
        "node_positions": region.nodes.iter().map(|&i| model.nodes[i].pos).collect::<Vec<_>>(),
        "node_positions_posed": region.nodes.iter().map(|&i| positions[i]).collect::<Vec<_>>(),
    });
    std::fs::write(&args.output, serde_json::to_string_pretty(&json)?)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    println!(
        "{}: {} control points, {} soft-tissue nodes; wrote {}",
        args.joint,
        region.control_points.len(),
        region.nodes.len(),
        args.output.display()
    );
    Ok(())
}

/// `repose posture read MODEL [--reference REF]`: the anatomical angles of a model from its
/// landmarks, and with a reference model the posture that takes the reference to it.
pub fn posture_read(model: &Path, reference: Option<&Path>, binding: Option<&Path>) -> Result<()> {
    let cat = catalog()?;
    let loaded = load::load(model)?;
    let ref_loaded = reference.map(load::load).transpose()?;
    // The binding: --binding, the model's own, or the reference's (same node ids).
    let b = match (&ref_loaded, reference) {
        (Some(r), Some(rp)) if binding.is_none() && loaded.binding.is_none() => {
            binding_of(r, None, rp)?
        }
        _ => binding_of(&loaded, binding, model)?,
    };
    let landmarks = b
        .landmarks_on(&loaded.model)
        .context("evaluating the landmarks")?;
    let segments: BTreeSet<String> = b.segments.keys().cloned().collect();
    let angles = Skeleton::anatomical_angles_deg(&cat, &landmarks, &segments)?;
    println!(
        "{}: anatomical angles (deg, planar, from the anatomical position):",
        model.display()
    );
    for (id, deg) in &angles {
        println!("  {id:<30} {deg:8.2}");
    }
    for (_, m) in cat.motions() {
        if m.neutral.is_some() && !angles.contains_key(&m.id) {
            println!(
                "  {:<30} not read: its landmarks put a neutral direction within 15 deg of its axis",
                m.id
            );
        }
    }
    let (Some(ref_loaded), Some(ref_path)) = (ref_loaded, reference) else {
        return Ok(());
    };
    let rb = b;
    let skeleton = Skeleton::on_model(&cat, &ref_loaded.model, &rb)?;
    let nodes = rb.segment_nodes(&ref_loaded.model)?;
    let on = rb.landmark_segments(&ref_loaded.model, &nodes);
    let ref_landmarks = rb.landmarks_on(&ref_loaded.model)?;
    let measured = rb.landmarks_on(&loaded.model)?;
    let got = repose::kinematics::read_back(&skeleton, &ref_landmarks, &on, &measured)?;
    println!(
        "posture relative to {} (read back from {} landmarks, rms {:.4} mm, largest {:.4} mm):",
        ref_path.display(),
        got.landmarks_used,
        got.rms_mm,
        got.max_mm
    );
    println!("{}", got.posture.to_fragment());
    for m in &got.unobserved {
        eprintln!("warning: no landmark observes {m}; read as 0");
    }
    Ok(())
}

/// What `--untangle` did: the refinement of the try kept, and which tries were made (`first`: the
/// first try's steps; the other blend's tries, made when all of `blend`'s leave a hex bad, count in
/// `r.tries`).
fn print_untangled(r: &RefinedPose, refine: &Refine, first: usize, blend: Blend) {
    let (q, target) = (&r.refine, refine.target);
    let u = &q.untangle;
    let last = first + r.tries.min(refine.tries) - 1;
    let tries = if r.tries > 1 {
        format!(" (the best of {} tries in {first} to {last} steps", r.tries)
            + match (r.tries > refine.tries, r.blend) {
                (false, _) => ")",
                (true, b) if b == blend => ", in both blends)",
                (true, Blend::Kriging) => ", in both blends, the one kept plain kriging)",
                (true, Blend::RotationAware) => ", in both blends, the one kept rotation-aware)",
            }
    } else {
        String::new()
    };
    println!(
        "untangled{}: {} soft-tissue nodes moved out of the bones they slide on, {} moved; hexes below {target} {} -> {}, inverted {} -> {}{tries}",
        if q.relaxed { " (the tissue around the bad hexes relaxed first)" } else { "" },
        q.pushed_out, u.moved, u.below_before, u.below_after, u.inverted_before, u.inverted_after,
    );
}
