//! The keyword reader: files are cut into keyword blocks; the blocks the model needs are parsed, the
//! rest are kept verbatim. Every file's bytes are kept too, with the place of every `*NODE` card, so
//! the deck can be written again with only coordinates changed.

use std::collections::HashMap;

use super::degenerate::classify_solid;
use super::fields::{Card, FieldProblem, Format, Params};
use super::{KeywordError, KeywordErrorKind};
use crate::model::{
    Element, ElementKind, FeModel, Material, Node, NodeSet, Part, PartKind, PartSet, Section,
    SectionKind, VerbatimBlock,
};

/// Supplies the bytes of included files. `path` is the include name joined to the main file's
/// folder or to an `*INCLUDE_PATH` folder, with `/` separators; `None` when there is no such file.
pub trait Loader {
    fn load(&mut self, path: &str) -> Option<Vec<u8>>;
}

impl<F: FnMut(&str) -> Option<Vec<u8>>> Loader for F {
    fn load(&mut self, path: &str) -> Option<Vec<u8>> {
        self(path)
    }
}

#[derive(Clone, Debug)]
pub struct ReadOptions {
    /// Read `*INCLUDE` files through the loader (otherwise the include cards are kept verbatim).
    pub follow_includes: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            follow_includes: true,
        }
    }
}

/// Something read but not modelled, or modelled with a gap, that a user should know about.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Warning {
    pub file: String,
    pub line: usize,
    pub message: String,
}

/// One file of a deck: its name as the deck refers to it (the main file's own name, or the
/// `*INCLUDE` name), where it was loaded from, and its bytes.
#[derive(Clone, Debug)]
pub struct DeckFile {
    pub name: String,
    pub path: String,
    pub bytes: Vec<u8>,
}

/// Where a node card is, so the writer can replace just its coordinates.
#[derive(Clone, Copy, Debug)]
pub(super) struct NodeLine {
    pub file: usize,
    /// Byte range of the line's content (without its line end).
    pub start: usize,
    pub end: usize,
    /// `Some(id width, coordinate width)` for fixed columns, `None` for comma-separated.
    pub fixed: Option<(usize, usize)>,
}

/// A deck as read: the model, every file's bytes, and the place of every node card.
#[derive(Clone, Debug)]
pub struct Deck {
    pub model: FeModel,
    pub files: Vec<DeckFile>,
    pub warnings: Vec<Warning>,
    pub(super) node_lines: Vec<NodeLine>,
}

/// Read a deck from its main file. `path` names the main file (its folder is where includes are
/// looked up first); `loader` supplies included files.
pub fn read_deck(
    path: &str,
    bytes: Vec<u8>,
    loader: &mut dyn Loader,
    options: &ReadOptions,
) -> Result<Deck, KeywordError> {
    let path = path.replace('\\', "/");
    let main_dir = match path.rfind('/') {
        Some(i) => path.get(..=i).unwrap_or("").to_string(),
        None => String::new(),
    };
    let name = path.rsplit('/').next().unwrap_or(&path).to_string();
    let mut r = Reader {
        loader,
        options: options.clone(),
        main_dir,
        include_paths: Vec::new(),
        files: Vec::new(),
        model: FeModel::default(),
        node_lines: Vec::new(),
        warnings: Vec::new(),
        params: Params::default(),
        format: Format::Standard,
        stack: Vec::new(),
    };
    r.read_file(name, path, bytes)?;
    let mut model = r.model;
    let mat_keyword: HashMap<u64, String> = model
        .materials
        .iter()
        .map(|m| (m.id, m.keyword.clone()))
        .collect();
    for p in &mut model.parts {
        p.kind = PartKind::guess(&p.title, mat_keyword.get(&p.material).map(String::as_str));
    }
    Ok(Deck {
        model,
        files: r.files,
        warnings: r.warnings,
        node_lines: r.node_lines,
    })
}

/// Read a deck and keep only its model.
pub fn read_model(
    path: &str,
    bytes: Vec<u8>,
    loader: &mut dyn Loader,
) -> Result<FeModel, KeywordError> {
    read_deck(path, bytes, loader, &ReadOptions::default()).map(|d| d.model)
}

struct Reader<'l> {
    loader: &'l mut dyn Loader,
    options: ReadOptions,
    main_dir: String,
    include_paths: Vec<String>,
    files: Vec<DeckFile>,
    model: FeModel,
    node_lines: Vec<NodeLine>,
    warnings: Vec<Warning>,
    params: Params,
    format: Format,
    stack: Vec<String>,
}

/// A data line: its 1-based line number, its text, and its byte range in the file.
#[derive(Clone, Copy)]
struct Line<'a> {
    no: usize,
    text: &'a str,
    start: usize,
    end: usize,
}

/// A keyword block: the keyword line and the data lines up to the next keyword.
struct Block<'a> {
    /// Upper-case keyword without format suffix (`*ELEMENT_SOLID`).
    keyword: String,
    line: usize,
    format: Format,
    data: Vec<Line<'a>>,
    /// The block as written, from the keyword line to its last data line, `\n` line ends.
    text: String,
}

fn split_lines(text: &str) -> Vec<Line<'_>> {
    let mut out = Vec::new();
    let mut start = 0;
    let bytes = text.as_bytes();
    let mut no = 1;
    while start < bytes.len() {
        let nl = bytes[start..]
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |p| start + p);
        let mut end = nl;
        if end > start && bytes[end - 1] == b'\r' {
            end -= 1;
        }
        out.push(Line {
            no,
            text: text.get(start..end).unwrap_or(""),
            start,
            end,
        });
        no += 1;
        start = nl + 1;
    }
    out
}

impl Block<'_> {
    /// The data lines that are not blank (blank cards carry nothing in node, element and set lists).
    fn cards(&self) -> Vec<Line<'_>> {
        self.data
            .iter()
            .filter(|l| !l.text.trim().is_empty())
            .copied()
            .collect()
    }
}

impl<'l> Reader<'l> {
    fn read_file(
        &mut self,
        name: String,
        path: String,
        bytes: Vec<u8>,
    ) -> Result<(), KeywordError> {
        if self.stack.contains(&path) {
            return Err(KeywordError {
                file: self.stack.last().cloned().unwrap_or_default(),
                line: 0,
                kind: KeywordErrorKind::IncludeCycle { name },
            });
        }
        let index = self.files.len();
        // Keyword files are ASCII; other bytes (in comments, say) are read as U+FFFD but kept
        // byte-exact in `DeckFile::bytes`. Byte offsets must match, so decode per byte.
        let text: String = match std::str::from_utf8(&bytes) {
            Ok(s) => s.to_string(),
            Err(_) => bytes
                .iter()
                .map(|&b| if b.is_ascii() { b as char } else { '?' })
                .collect(),
        };
        self.files.push(DeckFile {
            name,
            path: path.clone(),
            bytes,
        });
        self.stack.push(path.clone());
        let lines = split_lines(&text);
        let mut blocks: Vec<Block> = Vec::new();
        let mut ended = false;
        for line in &lines {
            if ended {
                break;
            }
            let t = line.text;
            if let Some(rest) = t.strip_prefix('*') {
                let head: String = rest
                    .split(|c: char| c.is_whitespace() || c == ',')
                    .next()
                    .unwrap_or("")
                    .to_ascii_uppercase();
                // The format mark may follow the name directly (`*NODE+`) or after a space (`*NODE %`).
                let mark = rest
                    .split_whitespace()
                    .nth(1)
                    .filter(|m| matches!(*m, "+" | "-" | "%"));
                let head = match mark {
                    Some(m) => format!("{head}{m}"),
                    None => head,
                };
                let (head, format) = if let Some(h) = head.strip_suffix('+') {
                    (h.to_string(), Format::Long)
                } else if let Some(h) = head.strip_suffix('-') {
                    (h.to_string(), Format::Standard)
                } else if let Some(h) = head.strip_suffix('%') {
                    (h.to_string(), Format::I10)
                } else {
                    (head, self.format)
                };
                let keyword = format!("*{head}");
                if keyword == "*KEYWORD" {
                    let upper = t.to_ascii_uppercase().replace(' ', "");
                    if upper.contains("LONG=Y") {
                        self.format = Format::Long;
                    } else if upper.contains("LONG=S") {
                        self.format = Format::Standard;
                    } else if upper.contains("I10=Y") {
                        self.format = Format::I10;
                    }
                }
                if keyword == "*END" {
                    ended = true;
                }
                blocks.push(Block {
                    keyword,
                    line: line.no,
                    format,
                    data: Vec::new(),
                    text: t.to_string(),
                });
            } else if let Some(b) = blocks.last_mut() {
                if !t.starts_with('$') {
                    b.data.push(*line);
                }
            }
        }
        // Block text: the keyword line through the last data line, comments in between included.
        for b in &mut blocks {
            if let (Some(first), Some(last)) = (lines.get(b.line - 1), b.data.last()) {
                b.text = text
                    .get(first.start..last.end)
                    .unwrap_or("")
                    .replace("\r\n", "\n");
            }
        }
        let file = self.files[index].name.clone();
        for b in &blocks {
            self.block(index, &file, b)?;
        }
        self.stack.pop();
        Ok(())
    }

    fn err(file: &str, line: usize, kind: KeywordErrorKind) -> KeywordError {
        KeywordError {
            file: file.to_string(),
            line,
            kind,
        }
    }

    fn warn(&mut self, file: &str, line: usize, message: String) {
        self.warnings.push(Warning {
            file: file.to_string(),
            line,
            message,
        });
    }

    fn verbatim(&mut self, b: &Block) {
        self.model.verbatim.push(VerbatimBlock {
            keyword: b.keyword.clone(),
            text: b.text.clone(),
        });
    }

    fn block(&mut self, fi: usize, file: &str, b: &Block) -> Result<(), KeywordError> {
        let kw = b.keyword.as_str();
        match kw {
            "*KEYWORD" | "*END" => Ok(()),
            "*TITLE" => {
                self.model.title = b.data.first().map(|l| l.text.trim().to_string());
                Ok(())
            }
            "*INCLUDE_PATH" | "*INCLUDE_PATH_RELATIVE" => {
                for l in &b.data {
                    let p = l.text.trim().replace('\\', "/");
                    if !p.is_empty() {
                        self.include_paths
                            .push(if p.ends_with('/') { p } else { format!("{p}/") });
                    }
                }
                if !self.options.follow_includes {
                    self.verbatim(b);
                }
                Ok(())
            }
            "*INCLUDE" => {
                if !self.options.follow_includes {
                    self.verbatim(b);
                    return Ok(());
                }
                for (line, name) in include_names(&b.data) {
                    self.include(file, line, &name)?;
                }
                Ok(())
            }
            "*NODE" => self.nodes(fi, file, b),
            "*PARAMETER" => {
                self.parameters(file, b)?;
                self.verbatim(b);
                Ok(())
            }
            "*PARAMETER_EXPRESSION" => {
                for l in &b.data {
                    let name = l.text.get(1..10.min(l.text.len())).unwrap_or("").trim();
                    let expr = l.text.get(10.min(l.text.len())..).unwrap_or("").trim();
                    if name.is_empty() {
                        continue;
                    }
                    match super::expr::evaluate(expr, &self.params) {
                        Some(v) => self.params.set(name, v),
                        None => {
                            self.warn(
                                file,
                                l.no,
                                format!("parameter {name} = {expr}: cannot evaluate"),
                            );
                            self.params.set_unresolved(name, expr);
                        }
                    }
                }
                self.verbatim(b);
                Ok(())
            }
            "*PART" => self.parts(file, b),
            _ if kw.starts_with("*INCLUDE") => {
                self.warn(
                    file,
                    b.line,
                    format!("{kw} is not followed; its contents are not in the model"),
                );
                self.verbatim(b);
                Ok(())
            }
            _ if kw.starts_with("*ELEMENT_SOLID") => self.solids(file, b),
            _ if kw.starts_with("*ELEMENT_SHELL") => self.shells(file, b),
            _ if kw.starts_with("*ELEMENT_BEAM") => self.beams(file, b),
            _ if kw.starts_with("*SECTION_SHELL")
                || kw.starts_with("*SECTION_SOLID")
                || kw.starts_with("*SECTION_BEAM") =>
            {
                self.sections(file, b)
            }
            _ if is_material(kw) => self.material(file, b),
            "*SET_NODE" | "*SET_NODE_LIST" | "*SET_NODE_TITLE" | "*SET_NODE_LIST_TITLE" => {
                let (id, title, attributes, nodes) = self.set(file, b)?;
                self.model.node_sets.push(NodeSet {
                    id,
                    title,
                    attributes,
                    nodes,
                });
                Ok(())
            }
            "*SET_PART" | "*SET_PART_LIST" | "*SET_PART_TITLE" | "*SET_PART_LIST_TITLE" => {
                let (id, title, attributes, parts) = self.set(file, b)?;
                self.model.part_sets.push(PartSet {
                    id,
                    title,
                    attributes,
                    parts,
                });
                Ok(())
            }
            _ => {
                if kw.starts_with("*PART") {
                    self.warn(
                        file,
                        b.line,
                        format!("{kw} is kept verbatim; its parts are not in the model"),
                    );
                }
                self.verbatim(b);
                Ok(())
            }
        }
    }

    fn include(&mut self, file: &str, line: usize, name: &str) -> Result<(), KeywordError> {
        let name = name.replace('\\', "/");
        let absolute = name.starts_with('/') || name.get(1..2) == Some(":");
        let mut tried = Vec::new();
        if absolute {
            tried.push(name.clone());
        } else {
            tried.push(format!("{}{name}", self.main_dir));
            for p in &self.include_paths {
                let p_abs = p.starts_with('/') || p.get(1..2) == Some(":");
                tried.push(if p_abs {
                    format!("{p}{name}")
                } else {
                    format!("{}{p}{name}", self.main_dir)
                });
            }
        }
        let mut seen = std::collections::HashSet::new();
        tried.retain(|t| seen.insert(t.clone()));
        for candidate in &tried {
            if let Some(bytes) = self.loader.load(candidate) {
                return self.read_file(name.clone(), candidate.clone(), bytes);
            }
        }
        Err(Self::err(
            file,
            line,
            KeywordErrorKind::IncludeNotFound { name, tried },
        ))
    }

    fn parameters(&mut self, file: &str, b: &Block) -> Result<(), KeywordError> {
        for l in &b.data {
            let card = Card::uniform(l.text, 10, 8);
            for pair in 0..card.len() / 2 {
                let head = card.raw(2 * pair);
                if head.is_empty() {
                    continue;
                }
                let (kind, name) = head.split_at(1);
                let value = card.raw(2 * pair + 1);
                match kind.to_ascii_uppercase().as_str() {
                    "R" | "I" => {
                        let v = super::fields::parse_real(value).ok_or_else(|| {
                            Self::err(
                                file,
                                l.no,
                                KeywordErrorKind::NotNumber {
                                    keyword: b.keyword.clone(),
                                    field: "VAL",
                                    place: card.where_(2 * pair + 1, 10),
                                    text: value.to_string(),
                                },
                            )
                        })?;
                        self.params.set(name.trim(), v);
                    }
                    _ => self.params.set_unresolved(name.trim(), value),
                }
            }
        }
        Ok(())
    }

    fn nodes(&mut self, fi: usize, file: &str, b: &Block) -> Result<(), KeywordError> {
        let (iw, cw) = (b.format.id_width(), b.format.coord_width());
        let widths = [iw, cw, cw, cw, iw, iw];
        for l in &b.cards() {
            let card = Card::new(l.text, &widths);
            let f = Field {
                file,
                line: l.no,
                keyword: &b.keyword,
                card: &card,
                width: cw,
            };
            let id = f.id(0, "NID", &self.params)?;
            let mut pos = [0.0; 3];
            for (a, name) in ["X", "Y", "Z"].into_iter().enumerate() {
                pos[a] = f.real(a + 1, name, &self.params)?.unwrap_or(0.0);
            }
            self.model.nodes.push(Node { id, pos });
            self.node_lines.push(NodeLine {
                file: fi,
                start: l.start,
                end: l.end,
                fixed: (!card.is_free()).then_some((iw, cw)),
            });
        }
        Ok(())
    }

    fn options(keyword: &str, base: &str) -> Vec<String> {
        keyword
            .strip_prefix(base)
            .unwrap_or("")
            .split('_')
            .filter(|s| !s.is_empty())
            .map(str::to_string)
            .collect()
    }

    /// Extra cards per element for element-keyword options, or `None` for options not modelled.
    fn extra_cards(options: &[String], table: &[(&str, usize)]) -> Option<usize> {
        let mut n = 0;
        let mut thickness_card = false;
        for o in options {
            let (_, k) = table.iter().find(|(name, _)| name == o)?;
            // THICKNESS, BETA and MCID share one card on shells.
            if matches!(o.as_str(), "THICKNESS" | "BETA" | "MCID") {
                if !thickness_card {
                    n += k;
                }
                thickness_card = true;
            } else {
                n += k;
            }
        }
        Some(n)
    }

    fn unsupported_elements(&mut self, file: &str, b: &Block) -> Result<(), KeywordError> {
        self.warn(
            file,
            b.line,
            format!(
                "{} is not modelled; its {} cards are kept verbatim",
                b.keyword,
                b.data.len()
            ),
        );
        self.verbatim(b);
        Ok(())
    }

    fn solids(&mut self, file: &str, b: &Block) -> Result<(), KeywordError> {
        let opts = Self::options(&b.keyword, "*ELEMENT_SOLID");
        let Some(extra) = Self::extra_cards(&opts, &[("ORTHO", 2), ("DOF", 1)]) else {
            return self.unsupported_elements(file, b);
        };
        let w = b.format.id_width();
        let data = b.cards();
        let mut i = 0;
        while i < data.len() {
            let l = data[i];
            let card = Card::uniform(l.text, w, 10);
            let f = Field {
                file,
                line: l.no,
                keyword: &b.keyword,
                card: &card,
                width: w,
            };
            let id = f.id(0, "EID", &self.params)?;
            let part = f.id(1, "PID", &self.params)?;
            // Two-card form: EID PID on the first card, N1..N10 on the second.
            let (ncard, nline, first) = if card.filled() <= 2 && !card.is_free() {
                i += 1;
                let Some(nl) = data.get(i).copied() else {
                    return Err(Self::err(
                        file,
                        l.no,
                        KeywordErrorKind::Truncated {
                            keyword: b.keyword.clone(),
                            what: format!("element {id} has no node card"),
                        },
                    ));
                };
                (Card::uniform(nl.text, w, 10), nl.no, 0)
            } else {
                (card, l.no, 2)
            };
            let f = Field {
                file,
                line: nline,
                keyword: &b.keyword,
                card: &ncard,
                width: w,
            };
            let mut n = [0u64; 8];
            for (k, slot) in n.iter_mut().enumerate() {
                *slot = f.opt_id(first + k, NODE_FIELDS[k], &self.params)?;
            }
            for k in 8..10 {
                if f.opt_id(first + k, "N9/N10", &self.params)? != 0 {
                    return Err(Self::err(
                        file,
                        nline,
                        KeywordErrorKind::Unsupported {
                            keyword: b.keyword.clone(),
                            what: format!("element {id} has more than 8 nodes (10-node tetrahedra are not supported)"),
                        },
                    ));
                }
            }
            if n[4..].iter().all(|&x| x == 0) && n[..4].iter().all(|&x| x != 0) {
                let last = n[3];
                n[4..].fill(last);
            }
            if let Some(k) = n.iter().position(|&x| x == 0) {
                return Err(Self::err(
                    file,
                    nline,
                    KeywordErrorKind::Missing {
                        keyword: b.keyword.clone(),
                        field: NODE_FIELDS[k],
                        place: format!("element {id}"),
                    },
                ));
            }
            let (kind, nodes) = classify_solid(n);
            self.model.elements.push(Element {
                id,
                part,
                kind,
                nodes,
            });
            i += 1 + extra;
        }
        if i > data.len() {
            return Err(self.truncated(
                file,
                b,
                "the option cards of the last element are missing",
            ));
        }
        Ok(())
    }

    fn truncated(&self, file: &str, b: &Block, what: &str) -> KeywordError {
        let line = b.data.last().map_or(b.line, |l| l.no);
        Self::err(
            file,
            line,
            KeywordErrorKind::Truncated {
                keyword: b.keyword.clone(),
                what: what.to_string(),
            },
        )
    }

    fn shells(&mut self, file: &str, b: &Block) -> Result<(), KeywordError> {
        let opts = Self::options(&b.keyword, "*ELEMENT_SHELL");
        let Some(extra) = Self::extra_cards(
            &opts,
            &[("THICKNESS", 1), ("BETA", 1), ("MCID", 1), ("OFFSET", 1)],
        ) else {
            return self.unsupported_elements(file, b);
        };
        let w = b.format.id_width();
        let data = b.cards();
        let mut i = 0;
        while i < data.len() {
            let l = data[i];
            let card = Card::uniform(l.text, w, 10);
            let f = Field {
                file,
                line: l.no,
                keyword: &b.keyword,
                card: &card,
                width: w,
            };
            let id = f.id(0, "EID", &self.params)?;
            let part = f.id(1, "PID", &self.params)?;
            let mut n = [0u64; 4];
            for (k, slot) in n.iter_mut().enumerate() {
                *slot = f.opt_id(2 + k, NODE_FIELDS[k], &self.params)?;
            }
            for (k, name) in NODE_FIELDS.iter().enumerate().skip(4) {
                if f.opt_id(2 + k, name, &self.params)? != 0 {
                    return Err(Self::err(
                        file,
                        l.no,
                        KeywordErrorKind::Unsupported {
                            keyword: b.keyword.clone(),
                            what: format!("shell {id} has more than 4 nodes (8-node shells are not supported)"),
                        },
                    ));
                }
            }
            if n[3] == 0 {
                n[3] = n[2];
            }
            if let Some(k) = n.iter().position(|&x| x == 0) {
                return Err(Self::err(
                    file,
                    l.no,
                    KeywordErrorKind::Missing {
                        keyword: b.keyword.clone(),
                        field: NODE_FIELDS[k],
                        place: card.where_(2 + k, w),
                    },
                ));
            }
            // Drop cyclically repeated corners: n1 n2 n3 n3 is a triangle.
            let mut corners: Vec<u64> = Vec::with_capacity(4);
            for k in 0..4 {
                if n[k] != n[(k + 1) % 4] {
                    corners.push(n[k]);
                }
            }
            let (kind, nodes) = if corners.len() == 3 {
                (
                    ElementKind::Tri3,
                    [corners[0], corners[1], corners[2], 0, 0, 0, 0, 0],
                )
            } else {
                (ElementKind::Quad4, [n[0], n[1], n[2], n[3], 0, 0, 0, 0])
            };
            self.model.elements.push(Element {
                id,
                part,
                kind,
                nodes,
            });
            i += 1 + extra;
        }
        if i > data.len() {
            return Err(self.truncated(
                file,
                b,
                "the option cards of the last element are missing",
            ));
        }
        Ok(())
    }

    fn beams(&mut self, file: &str, b: &Block) -> Result<(), KeywordError> {
        let opts = Self::options(&b.keyword, "*ELEMENT_BEAM");
        let table = [
            ("THICKNESS", 1),
            ("SCALAR", 1),
            ("SCALR", 1),
            ("SECTION", 1),
            ("PID", 1),
            ("OFFSET", 1),
            ("ORIENTATION", 1),
            ("WARPAGE", 1),
        ];
        let Some(extra) = Self::extra_cards(&opts, &table) else {
            return self.unsupported_elements(file, b);
        };
        let w = b.format.id_width();
        let data = b.cards();
        let mut i = 0;
        while i < data.len() {
            let l = data[i];
            let card = Card::uniform(l.text, w, 10);
            let f = Field {
                file,
                line: l.no,
                keyword: &b.keyword,
                card: &card,
                width: w,
            };
            let id = f.id(0, "EID", &self.params)?;
            let part = f.id(1, "PID", &self.params)?;
            let n1 = f.id(2, "N1", &self.params)?;
            let n2 = f.id(3, "N2", &self.params)?;
            let n3 = f.opt_id(4, "N3", &self.params)?;
            self.model.elements.push(Element {
                id,
                part,
                kind: ElementKind::Beam2,
                nodes: [n1, n2, n3, 0, 0, 0, 0, 0],
            });
            i += 1 + extra;
        }
        if i > data.len() {
            return Err(self.truncated(
                file,
                b,
                "the option cards of the last element are missing",
            ));
        }
        Ok(())
    }

    fn parts(&mut self, file: &str, b: &Block) -> Result<(), KeywordError> {
        let w = b.format.wide();
        if !b.data.len().is_multiple_of(2) {
            return Err(self.truncated(file, b, "every part needs a title card and a PID card"));
        }
        for chunk in b.data.chunks(2) {
            let title = chunk[0].text.trim().to_string();
            let l = chunk[1];
            let card = Card::uniform(l.text, w, 8);
            let f = Field {
                file,
                line: l.no,
                keyword: &b.keyword,
                card: &card,
                width: w,
            };
            let id = f.id(0, "PID", &self.params)?;
            let section = f.opt_id(1, "SECID", &self.params)?;
            let material = f.opt_id(2, "MID", &self.params)?;
            let part = Part {
                id,
                title,
                kind: PartKind::Other,
                section,
                material,
                eosid: f.opt_id(3, "EOSID", &self.params)?,
                hgid: f.opt_id(4, "HGID", &self.params)?,
                grav: f.opt_id(5, "GRAV", &self.params)?,
                adpopt: f.opt_id(6, "ADPOPT", &self.params)?,
                tmid: f.opt_id(7, "TMID", &self.params)?,
            };
            self.model.parts.push(part);
        }
        Ok(())
    }

    fn sections(&mut self, file: &str, b: &Block) -> Result<(), KeywordError> {
        let kw = b.keyword.as_str();
        let titled = kw.ends_with("_TITLE");
        let kind = if kw.starts_with("*SECTION_SHELL") {
            SectionKind::Shell
        } else if kw.starts_with("*SECTION_SOLID") {
            SectionKind::Solid
        } else {
            SectionKind::Beam
        };
        let w = b.format.wide();
        let mut i = 0;
        let mut entries = Vec::new();
        while i < b.data.len() {
            let start = i;
            let title = if titled {
                i += 1;
                b.data.get(start).map(|l| l.text.trim().to_string())
            } else {
                None
            };
            let Some(l) = b.data.get(i).copied() else {
                return Err(self.truncated(file, b, "a section title without its card"));
            };
            let card = Card::uniform(l.text, w, 8);
            let f = Field {
                file,
                line: l.no,
                keyword: &b.keyword,
                card: &card,
                width: w,
            };
            let id = f.id(0, "SECID", &self.params)?;
            let elform = f.int(1, "ELFORM", &self.params)?;
            i += 1;
            let mut thickness = None;
            let mut cards = match kind {
                SectionKind::Shell => 1,
                SectionKind::Beam => 1,
                SectionKind::Solid => 0,
            };
            if kind == SectionKind::Shell {
                if let Some(l2) = b.data.get(i) {
                    let c2 = Card::uniform(l2.text, w, 8);
                    let f2 = Field {
                        file,
                        line: l2.no,
                        keyword: &b.keyword,
                        card: &c2,
                        width: w,
                    };
                    thickness = f2.real(0, "T1", &self.params)?;
                }
                let icomp = f.int(6, "ICOMP", &self.params)?.unwrap_or(0);
                let nip = f.real(3, "NIP", &self.params)?.unwrap_or(2.0).max(0.0) as usize;
                if icomp == 1 {
                    cards += nip.max(1).div_ceil(8);
                }
            }
            i += cards;
            entries.push((start, id, title, elform, thickness));
        }
        // A block of one section keeps all its cards, whatever its form.
        let single = entries.len() == 1;
        for (k, (start, id, title, elform, thickness)) in entries.iter().enumerate() {
            let text = if single {
                b.text.clone()
            } else {
                let end = entries.get(k + 1).map_or(b.data.len(), |e| e.0);
                let mut t = b.text.lines().next().unwrap_or("").to_string();
                for l in b.data.get(*start..end).unwrap_or(&[]) {
                    t.push('\n');
                    t.push_str(l.text);
                }
                t
            };
            self.model.sections.push(Section {
                id: *id,
                kind,
                title: title.clone(),
                elform: *elform,
                thickness: *thickness,
                text,
            });
        }
        Ok(())
    }

    fn material(&mut self, file: &str, b: &Block) -> Result<(), KeywordError> {
        let titled = b.keyword.ends_with("_TITLE");
        let title = if titled {
            b.data.first().map(|l| l.text.trim().to_string())
        } else {
            None
        };
        let Some(l) = b.data.get(usize::from(titled)).copied() else {
            return Err(self.truncated(file, b, "no material card"));
        };
        let w = b.format.wide();
        let card = Card::uniform(l.text, w, 8);
        let f = Field {
            file,
            line: l.no,
            keyword: &b.keyword,
            card: &card,
            width: w,
        };
        let id = f.id(0, "MID", &self.params)?;
        // Optional properties: a parameter this reader cannot resolve leaves the property unknown.
        let mut unresolved = Vec::new();
        let mut prop =
            |i: usize, name: &'static str, params: &Params| -> Result<Option<f64>, KeywordError> {
                match card.real(i, params) {
                    Err(FieldProblem::UnknownParameter(p)) => {
                        unresolved.push(format!("{name} = &{p}"));
                        Ok(None)
                    }
                    _ => f.real(i, name, params),
                }
            };
        // Spring and damper materials have no density field.
        let springy = ["*MAT_SPRING", "*MAT_DAMPER", "*MAT_S0", "*MAT_S1"]
            .iter()
            .any(|p| b.keyword.starts_with(p));
        let density = if springy {
            None
        } else {
            prop(1, "RO", &self.params)?
        };
        let (youngs_modulus, poisson_ratio) = match elastic_fields(&b.keyword) {
            Elastic::EandNu(e, nu) => (prop(e, "E", &self.params)?, prop(nu, "PR", &self.params)?),
            Elastic::E(e) => (prop(e, "E", &self.params)?, None),
            Elastic::Nu(nu) => (None, prop(nu, "PR", &self.params)?),
            Elastic::BulkShear(k, g) => {
                let (k, g) = (prop(k, "BULK", &self.params)?, prop(g, "G0", &self.params)?);
                match (k, g) {
                    (Some(k), Some(g)) if 3.0 * k + g > 0.0 => (
                        Some(9.0 * k * g / (3.0 * k + g)),
                        Some((3.0 * k - 2.0 * g) / (2.0 * (3.0 * k + g))),
                    ),
                    _ => (None, None),
                }
            }
            Elastic::MooneyRivlin => {
                let nu = prop(2, "PR", &self.params)?;
                let (a, bb) = (prop(3, "A", &self.params)?, prop(4, "B", &self.params)?);
                let e = match (a, bb, nu) {
                    (Some(a), Some(bb), Some(nu)) => Some(4.0 * (a + bb) * (1.0 + nu)),
                    _ => None,
                };
                (e, nu)
            }
            Elastic::None => (None, None),
        };
        if !unresolved.is_empty() {
            self.warn(
                file,
                l.no,
                format!(
                    "material {id}: {} not resolved (parameter not defined)",
                    unresolved.join(", ")
                ),
            );
        }
        let keyword = b.keyword.clone();
        self.model.materials.push(Material {
            id,
            keyword,
            title,
            density,
            youngs_modulus,
            poisson_ratio,
            text: b.text.clone(),
        });
        Ok(())
    }

    #[allow(clippy::type_complexity)]
    fn set(
        &mut self,
        file: &str,
        b: &Block,
    ) -> Result<(u64, Option<String>, [f64; 4], Vec<u64>), KeywordError> {
        let titled = b.keyword.ends_with("_TITLE");
        let title = if titled {
            b.data.first().map(|l| l.text.trim().to_string())
        } else {
            None
        };
        let data: Vec<Line> = b
            .data
            .iter()
            .skip(usize::from(titled))
            .filter(|l| !l.text.trim().is_empty())
            .copied()
            .collect();
        let mut rest = data.iter();
        let Some(head) = rest.next() else {
            return Err(self.truncated(file, b, "no set card"));
        };
        let w = b.format.wide();
        let card = Card::uniform(head.text, w, 6);
        let f = Field {
            file,
            line: head.no,
            keyword: &b.keyword,
            card: &card,
            width: w,
        };
        let id = f.id(0, "SID", &self.params)?;
        let mut attributes = [0.0; 4];
        for (k, a) in attributes.iter_mut().enumerate() {
            *a = f
                .real(1 + k, ["DA1", "DA2", "DA3", "DA4"][k], &self.params)?
                .unwrap_or(0.0);
        }
        let mut ids = Vec::new();
        for l in rest {
            let card = Card::uniform(l.text, w, 8);
            let f = Field {
                file,
                line: l.no,
                keyword: &b.keyword,
                card: &card,
                width: w,
            };
            for k in 0..card.len() {
                let v = f.opt_id(k, "ID", &self.params)?;
                if v != 0 {
                    ids.push(v);
                }
            }
        }
        Ok((id, title, attributes, ids))
    }
}

const NODE_FIELDS: [&str; 8] = ["N1", "N2", "N3", "N4", "N5", "N6", "N7", "N8"];

fn is_material(kw: &str) -> bool {
    kw.starts_with("*MAT_")
        && ![
            "*MAT_ADD_",
            "*MAT_THERMAL_",
            "*MAT_NONLOCAL",
            "*MAT_PROPERTIES",
        ]
        .iter()
        .any(|p| kw.starts_with(p))
}

/// Where a material card's first line keeps its elastic constants (0-based field indices).
enum Elastic {
    EandNu(usize, usize),
    E(usize),
    Nu(usize),
    BulkShear(usize, usize),
    MooneyRivlin,
    None,
}

fn elastic_fields(keyword: &str) -> Elastic {
    let name = keyword.strip_prefix("*MAT_").unwrap_or("");
    let name = name.strip_suffix("_TITLE").unwrap_or(name);
    match name {
        "ELASTIC"
        | "001"
        | "RIGID"
        | "020"
        | "PLASTIC_KINEMATIC"
        | "003"
        | "PIECEWISE_LINEAR_PLASTICITY"
        | "024"
        | "PLASTICITY_COMPRESSION_TENSION"
        | "124"
        | "ELASTIC_PLASTIC_THERMAL"
        | "004"
        | "SIMPLIFIED_JOHNSON_COOK"
        | "098"
        | "JOHNSON_COOK"
        | "015"
        | "CABLE_DISCRETE_BEAM"
        | "071" => Elastic::EandNu(2, 3),
        "NULL" | "009" => Elastic::EandNu(6, 7),
        "FABRIC" | "034" => Elastic::EandNu(2, 5),
        "FU_CHANG_FOAM" | "083" | "LOW_DENSITY_FOAM" | "057" => Elastic::E(2),
        "OGDEN_RUBBER" | "077_O" | "HYPERELASTIC_RUBBER" | "077_H" => Elastic::Nu(2),
        "VISCOELASTIC" | "006" => Elastic::BulkShear(2, 3),
        "MOONEY-RIVLIN_RUBBER" | "027" => Elastic::MooneyRivlin,
        _ => Elastic::None,
    }
}

/// Include names of an `*INCLUDE` block with their line numbers: one per card, a trailing ` +`
/// continues a name on the next card.
fn include_names(data: &[Line]) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut first = 0;
    for l in data {
        if cur.is_empty() {
            first = l.no;
        }
        let t = l.text.trim_end();
        if let Some(part) = t.strip_suffix(" +") {
            cur.push_str(part.trim_start());
            continue;
        }
        cur.push_str(t.trim_start());
        if !cur.is_empty() {
            out.push((first, std::mem::take(&mut cur)));
        }
    }
    if !cur.is_empty() {
        out.push((first, cur));
    }
    out
}

/// Reading fields of one card with errors that name file, line, keyword, field and columns.
struct Field<'a> {
    file: &'a str,
    line: usize,
    keyword: &'a str,
    card: &'a Card<'a>,
    width: usize,
}

impl Field<'_> {
    fn problem(&self, i: usize, field: &'static str, p: FieldProblem) -> KeywordError {
        let keyword = self.keyword.to_string();
        let place = self.card.where_(i, self.width);
        let kind = match p {
            FieldProblem::Missing => KeywordErrorKind::Missing {
                keyword,
                field,
                place,
            },
            FieldProblem::NotInteger(text) => KeywordErrorKind::NotInteger {
                keyword,
                field,
                place,
                text,
            },
            FieldProblem::NotNumber(text) => KeywordErrorKind::NotNumber {
                keyword,
                field,
                place,
                text,
            },
            FieldProblem::UnknownParameter(name) => KeywordErrorKind::UnknownParameter {
                keyword,
                field,
                place,
                name,
            },
        };
        KeywordError {
            file: self.file.to_string(),
            line: self.line,
            kind,
        }
    }

    /// A required positive id.
    fn id(&self, i: usize, field: &'static str, params: &Params) -> Result<u64, KeywordError> {
        match self.card.int(i, params) {
            Ok(Some(v)) if v > 0 => Ok(v as u64),
            Ok(Some(v)) => Err(self.problem(
                i,
                field,
                FieldProblem::NotInteger(format!("{v} (ids are positive)")),
            )),
            Ok(None) => Err(self.problem(i, field, FieldProblem::Missing)),
            Err(p) => Err(self.problem(i, field, p)),
        }
    }

    /// An optional id: blank or 0 give 0.
    fn opt_id(&self, i: usize, field: &'static str, params: &Params) -> Result<u64, KeywordError> {
        match self.card.int(i, params) {
            Ok(Some(v)) if v >= 0 => Ok(v as u64),
            Ok(Some(v)) => Err(self.problem(
                i,
                field,
                FieldProblem::NotInteger(format!("{v} (ids are not negative)")),
            )),
            Ok(None) => Ok(0),
            Err(p) => Err(self.problem(i, field, p)),
        }
    }

    fn int(
        &self,
        i: usize,
        field: &'static str,
        params: &Params,
    ) -> Result<Option<i64>, KeywordError> {
        self.card
            .int(i, params)
            .map_err(|p| self.problem(i, field, p))
    }

    fn real(
        &self,
        i: usize,
        field: &'static str,
        params: &Params,
    ) -> Result<Option<f64>, KeywordError> {
        self.card
            .real(i, params)
            .map_err(|p| self.problem(i, field, p))
    }
}
