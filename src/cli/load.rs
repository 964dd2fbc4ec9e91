//! Reading and writing models from and to files, and the `convert` and `info` commands.

use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

use anyhow::{bail, Context, Result};
use repose::io::keyword::{self, Deck, ReadOptions, Warning};
use repose::model::{ElementKind, PartKind};
use repose::FeModel;

/// A model read from a file, with the deck it came from when it was a keyword deck.
pub struct Loaded {
    pub model: FeModel,
    pub deck: Option<Deck>,
    pub warnings: Vec<Warning>,
    /// The model's binding (`docs/binding.md`) as JSON: the FE-glTF's `extras.repose.binding`, or
    /// for a deck `NAME.binding.json` beside `NAME.k`; with where it came from.
    pub binding: Option<(serde_json::Value, String)>,
    /// A blend table cached in the FE-glTF (`repose prepare`), used when it fits.
    pub prepared: Option<Vec<u8>>,
}

/// The FE-glTF blob holding a cached blend table.
pub const PREPARED_BLOB: &str = "prepared";

/// The binding file beside a deck: `model.k` -> `model.binding.json`.
pub fn sidecar_binding_path(deck: &Path) -> PathBuf {
    deck.with_extension("binding.json")
}

/// Read a binding file as JSON (parsed into a `Binding` by the caller).
pub fn read_binding_file(path: &Path) -> Result<serde_json::Value> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_slice(&bytes).with_context(|| format!("{}: not valid JSON", path.display()))
}

#[derive(Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    Keyword,
    Glb,
}

pub fn file_kind(path: &Path) -> Result<FileKind> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "k" | "key" | "dyn" => Ok(FileKind::Keyword),
        "glb" => Ok(FileKind::Glb),
        _ => bail!(
            "{}: unknown model format (expected .k, .key, .dyn or .glb)",
            path.display()
        ),
    }
}

pub fn load(path: &Path) -> Result<Loaded> {
    load_with(path, true)
}

pub fn load_with(path: &Path, follow_includes: bool) -> Result<Loaded> {
    let kind = file_kind(path)?;
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    match kind {
        FileKind::Keyword => {
            let mut loader = |p: &str| std::fs::read(p).ok();
            let deck = keyword::read_deck(
                &path.to_string_lossy(),
                bytes,
                &mut loader,
                &ReadOptions { follow_includes },
            )?;
            let sidecar = sidecar_binding_path(path);
            let binding = if sidecar.is_file() {
                Some((read_binding_file(&sidecar)?, sidecar.display().to_string()))
            } else {
                None
            };
            Ok(Loaded {
                model: deck.model.clone(),
                warnings: deck.warnings.clone(),
                deck: Some(deck),
                binding,
                prepared: None,
            })
        }
        FileKind::Glb => {
            let (model, attachments, mut blobs) = repose::io::fegltf::read_glb_full(&bytes)
                .with_context(|| format!("{}", path.display()))?;
            let binding = attachments.get("binding").cloned();
            Ok(Loaded {
                model,
                deck: None,
                warnings: Vec::new(),
                binding: binding
                    .map(|b| (b, format!("{} (extras.repose.binding)", path.display()))),
                prepared: blobs.remove(PREPARED_BLOB),
            })
        }
    }
}

/// Write `files` (name relative to the output folder, bytes), refusing to overwrite any input file.
fn write_files(out_dir: &Path, files: &[(PathBuf, Vec<u8>)], inputs: &[PathBuf]) -> Result<()> {
    let inputs: Vec<PathBuf> = inputs
        .iter()
        .filter_map(|p| std::fs::canonicalize(p).ok())
        .collect();
    for (rel, _) in files {
        let path = out_dir.join(rel);
        if let Ok(c) = std::fs::canonicalize(&path) {
            if inputs.contains(&c) {
                bail!(
                    "{} is one of the input files; write to another folder or name",
                    path.display()
                );
            }
        }
    }
    for (rel, bytes) in files {
        let path = out_dir.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("cannot create {}", parent.display()))?;
        }
        std::fs::write(&path, bytes).with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}

/// Write one file, refusing to overwrite any input file.
pub fn write_one(output: &Path, bytes: &[u8], inputs: &[PathBuf]) -> Result<()> {
    let out_dir = output.parent().map(Path::to_path_buf).unwrap_or_default();
    let name = PathBuf::from(output.file_name().context("the output has no file name")?);
    write_files(&out_dir, &[(name, bytes.to_vec())], inputs)
}

/// Write a model to `output`, choosing the format by extension. A deck read from a keyword file is
/// written back file by file with only node coordinates changed, unless `single` asks for one file.
pub fn save(
    loaded: &Loaded,
    positions: &[[f64; 3]],
    output: &Path,
    single: bool,
    nodes_only: bool,
) -> Result<Vec<PathBuf>> {
    let out_dir = output.parent().map(Path::to_path_buf).unwrap_or_default();
    let out_name = PathBuf::from(output.file_name().context("the output has no file name")?);
    let inputs: Vec<PathBuf> = loaded
        .deck
        .as_ref()
        .map(|d| d.files.iter().map(|f| PathBuf::from(&f.path)).collect())
        .unwrap_or_default();
    let files: Vec<(PathBuf, Vec<u8>)> = match file_kind(output)? {
        FileKind::Glb => {
            let mut model = loaded.model.clone();
            for (n, p) in model.nodes.iter_mut().zip(positions) {
                n.pos = *p;
            }
            let attachments: repose::io::fegltf::Attachments = loaded
                .binding
                .iter()
                .map(|(b, _)| ("binding".to_string(), b.clone()))
                .collect();
            vec![(
                out_name,
                repose::io::fegltf::write_glb_with(&model, &attachments)?,
            )]
        }
        FileKind::Keyword if nodes_only => vec![(
            out_name,
            keyword::write_node_include(&loaded.model, Some(positions))?,
        )],
        FileKind::Keyword => match (&loaded.deck, single) {
            (Some(deck), false) => {
                let written = deck.write_with_positions(positions)?;
                let mut files = Vec::with_capacity(written.len());
                for (i, (name, bytes)) in written.into_iter().enumerate() {
                    let rel = if i == 0 {
                        out_name.clone()
                    } else {
                        include_target(&name)?
                    };
                    files.push((rel, bytes));
                }
                files
            }
            _ => vec![(
                out_name,
                keyword::write_deck(&loaded.model, Some(positions))?,
            )],
        },
    };
    write_files(&out_dir, &files, &inputs)?;
    Ok(files.into_iter().map(|(p, _)| out_dir.join(p)).collect())
}

/// Where an include is written beside the main output: its include name, which must stay inside
/// the output folder.
fn include_target(name: &str) -> Result<PathBuf> {
    let p = PathBuf::from(name);
    let inside = p
        .components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
    if !inside {
        bail!("include '{name}' lies outside the main file's folder; write the deck with --single instead");
    }
    Ok(p)
}

pub fn convert(input: &Path, output: &Path, single: bool, nodes_only: bool) -> Result<()> {
    let loaded = load(input)?;
    for w in &loaded.warnings {
        eprintln!("warning: {}:{}: {}", w.file, w.line, w.message);
    }
    let positions = loaded.model.positions();
    let written = save(&loaded, &positions, output, single, nodes_only)?;
    for p in written {
        println!("wrote {}", p.display());
    }
    Ok(())
}

#[derive(serde::Serialize)]
struct Info<'a> {
    file: String,
    title: Option<&'a str>,
    nodes: usize,
    elements: BTreeMap<&'static str, usize>,
    parts: BTreeMap<&'static str, usize>,
    materials: usize,
    sections: usize,
    node_sets: usize,
    part_sets: usize,
    verbatim_blocks: usize,
    bounding_box: Option<([f64; 3], [f64; 3])>,
    files: Vec<String>,
    warnings: &'a [Warning],
    findings: repose::model::ValidationReport,
    /// The binding carried in an FE-glTF file or found beside a deck (`model.binding.json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    binding: Option<BindingSummary>,
}

#[derive(serde::Serialize)]
struct BindingSummary {
    segments: Vec<String>,
    landmarks: Vec<String>,
}

/// Segment and landmark names of a model's binding (inside its FE-glTF, or beside its deck).
fn binding_summary(value: &serde_json::Value) -> BindingSummary {
    let names = |key: &str| -> Vec<String> {
        value
            .get(key)
            .and_then(|v| v.as_object())
            .map(|o| o.keys().cloned().collect())
            .unwrap_or_default()
    };
    BindingSummary {
        segments: names("segments"),
        landmarks: names("landmarks"),
    }
}

pub fn info(path: &Path, json: bool, follow_includes: bool) -> Result<()> {
    let loaded = load_with(path, follow_includes)?;
    let m = &loaded.model;
    let elements: BTreeMap<_, _> = ElementKind::ALL
        .iter()
        .map(|&k| (k.name(), m.count(k)))
        .collect();
    let parts: BTreeMap<_, _> = PartKind::ALL
        .iter()
        .map(|&k| (k.name(), m.parts.iter().filter(|p| p.kind == k).count()))
        .collect();
    let info = Info {
        file: path.display().to_string(),
        title: m.title.as_deref(),
        nodes: m.nodes.len(),
        elements,
        parts,
        materials: m.materials.len(),
        sections: m.sections.len(),
        node_sets: m.node_sets.len(),
        part_sets: m.part_sets.len(),
        verbatim_blocks: m.verbatim.len(),
        bounding_box: m.bounding_box(),
        files: loaded
            .deck
            .as_ref()
            .map(|d| d.files.iter().map(|f| f.path.clone()).collect())
            .unwrap_or_default(),
        warnings: &loaded.warnings,
        findings: m.validate(),
        binding: loaded.binding.as_ref().map(|(v, _)| binding_summary(v)),
    };
    if json {
        println!("{}", serde_json::to_string_pretty(&info)?);
        return Ok(());
    }
    println!("{}", info.file);
    if let Some(t) = info.title {
        println!("  title      {t}");
    }
    if info.files.len() > 1 {
        println!(
            "  files      {} ({})",
            info.files.len(),
            info.files.join(", ")
        );
    }
    println!("  nodes      {}", info.nodes);
    let total: usize = info.elements.values().sum();
    let by_kind: Vec<String> = ElementKind::ALL
        .iter()
        .map(|k| format!("{} {}", k.name(), info.elements[k.name()]))
        .collect();
    let solids: usize = ElementKind::ALL
        .iter()
        .filter(|k| k.is_solid())
        .map(|k| info.elements[k.name()])
        .sum();
    let shells: usize = ElementKind::ALL
        .iter()
        .filter(|k| k.is_shell())
        .map(|k| info.elements[k.name()])
        .sum();
    println!(
        "  elements   {total}: {solids} solids, {shells} shells ({})",
        by_kind.join(", ")
    );
    let by_part: Vec<String> = PartKind::ALL
        .iter()
        .map(|k| format!("{} {}", k.name(), info.parts[k.name()]))
        .collect();
    println!("  parts      {} ({})", m.parts.len(), by_part.join(", "));
    println!(
        "  materials  {}, sections {}, node sets {}, part sets {}, other keyword blocks kept {}",
        info.materials, info.sections, info.node_sets, info.part_sets, info.verbatim_blocks
    );
    match info.bounding_box {
        Some((lo, hi)) => println!(
            "  bounding box  x {:.3} .. {:.3}, y {:.3} .. {:.3}, z {:.3} .. {:.3} (mm)",
            lo[0], hi[0], lo[1], hi[1], lo[2], hi[2]
        ),
        None => println!("  bounding box  none (no nodes)"),
    }
    if let Some(b) = &info.binding {
        println!(
            "  binding    {} segments: {}",
            b.segments.len(),
            b.segments.join(", ")
        );
        println!(
            "             {} landmarks: {}",
            b.landmarks.len(),
            b.landmarks.join(", ")
        );
    }
    for w in info.warnings {
        println!("  warning    {}:{}: {}", w.file, w.line, w.message);
    }
    let f = &info.findings.findings;
    if f.is_empty() {
        println!("  validation clean");
    } else {
        println!("  validation {} findings", f.len());
        for x in f.iter().take(50) {
            println!("    {}", x.message);
        }
        if f.len() > 50 {
            println!("    ... and {} more (use --json for all)", f.len() - 50);
        }
    }
    Ok(())
}
