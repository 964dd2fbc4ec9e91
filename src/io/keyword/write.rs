//! Keyword writers: a `*NODE` include, the deck as read with only node coordinates changed, and a
//! model as one self-contained deck.

use std::fmt::Write as _;

use super::degenerate::solid_card;
use super::fields::format_real;
use super::read::Deck;
use super::{KeywordError, KeywordErrorKind};
use crate::model::{ElementKind, FeModel, Node};

/// Standard-column `*NODE` lines (I8, 3 x E16, TC, RC), or long 20-column lines when an id needs more
/// than 8 digits. The coordinates read back within 1e-9 relative.
fn node_cards(out: &mut String, nodes: &[Node]) {
    let long = nodes.iter().any(|n| n.id > 99_999_999);
    if long {
        out.push_str("*NODE +\n$#                 nid                   x                   y                   z\n");
    } else {
        out.push_str(
            "*NODE\n$#   nid               x               y               z      tc      rc\n",
        );
    }
    let (iw, cw) = if long { (20, 20) } else { (8, 16) };
    for n in nodes {
        let _ = write!(out, "{:>iw$}", n.id);
        for c in n.pos {
            out.push_str(&format_real(c, cw));
        }
        out.push('\n');
    }
}

/// A `*NODE` include with the model's node ids and positions (`positions` aligned with
/// `model.nodes`; the model's own positions when `None`).
pub fn write_node_include(
    model: &FeModel,
    positions: Option<&[[f64; 3]]>,
) -> Result<Vec<u8>, KeywordError> {
    let nodes = posed_nodes(model, positions)?;
    let mut out = String::from("*KEYWORD\n");
    node_cards(&mut out, &nodes);
    out.push_str("*END\n");
    Ok(out.into_bytes())
}

fn posed_nodes(model: &FeModel, positions: Option<&[[f64; 3]]>) -> Result<Vec<Node>, KeywordError> {
    match positions {
        None => Ok(model.nodes.clone()),
        Some(p) if p.len() == model.nodes.len() => Ok(model
            .nodes
            .iter()
            .zip(p)
            .map(|(n, &pos)| Node { id: n.id, pos })
            .collect()),
        Some(p) => Err(write_error(format!(
            "{} positions given for a model of {} nodes",
            p.len(),
            model.nodes.len()
        ))),
    }
}

fn write_error(what: String) -> KeywordError {
    KeywordError {
        file: String::new(),
        line: 0,
        kind: KeywordErrorKind::Write { what },
    }
}

fn id_cards(out: &mut String, ids: &[u64]) {
    for chunk in ids.chunks(8) {
        for id in chunk {
            let _ = write!(out, "{id:>10}");
        }
        out.push('\n');
    }
}

fn title_card(out: &mut String, title: &Option<String>) {
    if let Some(t) = title {
        out.push_str(t);
        out.push('\n');
    }
}

/// The whole model as one deck in standard columns: nodes, elements, parts, and the sections,
/// materials and other blocks as they were read.
pub fn write_deck(
    model: &FeModel,
    positions: Option<&[[f64; 3]]>,
) -> Result<Vec<u8>, KeywordError> {
    let nodes = posed_nodes(model, positions)?;
    let mut out = String::from("*KEYWORD\n");
    if let Some(t) = &model.title {
        let _ = writeln!(out, "*TITLE\n{t}");
    }
    // Parameters first: other cards may refer to them.
    let (params, rest): (Vec<_>, Vec<_>) = model
        .verbatim
        .iter()
        .partition(|b| b.keyword.starts_with("*PARAMETER"));
    for b in &params {
        out.push_str(&b.text);
        out.push('\n');
    }
    if !nodes.is_empty() {
        node_cards(&mut out, &nodes);
    }
    let long_ids = model.elements.iter().any(|e| {
        e.id > 99_999_999 || e.part > 99_999_999 || e.nodes.iter().any(|&n| n > 99_999_999)
    });
    let (w, suffix) = if long_ids { (20, " +") } else { (8, "") };
    let section = |kw: &str, out: &mut String, filter: &dyn Fn(ElementKind) -> bool| {
        let mut first = true;
        for e in model.elements.iter().filter(|e| filter(e.kind)) {
            if first {
                let _ = writeln!(out, "{kw}{suffix}");
                first = false;
            }
            let _ = write!(out, "{:>w$}{:>w$}", e.id, e.part);
            let nodes: Vec<u64> = match e.kind {
                ElementKind::Hex8 | ElementKind::Penta6 | ElementKind::Tet4 => {
                    solid_card(e.kind, &e.nodes).to_vec()
                }
                ElementKind::Quad4 => e.nodes[..4].to_vec(),
                ElementKind::Tri3 => vec![e.nodes[0], e.nodes[1], e.nodes[2], e.nodes[2]],
                ElementKind::Beam2 => e.nodes[..3].to_vec(),
            };
            for n in nodes {
                let _ = write!(out, "{n:>w$}");
            }
            out.push('\n');
        }
    };
    section("*ELEMENT_SOLID", &mut out, &|k| k.is_solid());
    section("*ELEMENT_SHELL", &mut out, &|k| k.is_shell());
    section("*ELEMENT_BEAM", &mut out, &|k| k == ElementKind::Beam2);
    for p in &model.parts {
        let _ = writeln!(
            out,
            "*PART\n{}\n{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}{:>10}",
            p.title, p.id, p.section, p.material, p.eosid, p.hgid, p.grav, p.adpopt, p.tmid
        );
    }
    for s in &model.sections {
        out.push_str(&s.text);
        out.push('\n');
    }
    for m in &model.materials {
        out.push_str(&m.text);
        out.push('\n');
    }
    for (kw, id, title, attributes, ids) in model
        .node_sets
        .iter()
        .map(|s| ("*SET_NODE_LIST", s.id, &s.title, s.attributes, &s.nodes))
        .chain(
            model
                .part_sets
                .iter()
                .map(|s| ("*SET_PART_LIST", s.id, &s.title, s.attributes, &s.parts)),
        )
    {
        let _ = writeln!(out, "{kw}{}", if title.is_some() { "_TITLE" } else { "" });
        title_card(&mut out, title);
        let _ = write!(out, "{id:>10}");
        for a in attributes {
            out.push_str(&format_real(a, 10));
        }
        out.push('\n');
        id_cards(&mut out, ids);
    }
    for b in rest {
        out.push_str(&b.text);
        out.push('\n');
    }
    out.push_str("*END\n");
    Ok(out.into_bytes())
}

impl Deck {
    /// Every file of the deck, with the node cards of moved nodes rewritten and every other byte as
    /// read. `positions` is aligned with `self.model.nodes`. A node whose position equals the one
    /// read keeps its card byte for byte, so with no change the files come back identical.
    pub fn write_with_positions(
        &self,
        positions: &[[f64; 3]],
    ) -> Result<Vec<(String, Vec<u8>)>, KeywordError> {
        if positions.len() != self.model.nodes.len() {
            return Err(write_error(format!(
                "{} positions given for a deck of {} nodes",
                positions.len(),
                self.model.nodes.len()
            )));
        }
        let mut edits: Vec<Vec<(usize, usize, String)>> = vec![Vec::new(); self.files.len()];
        for ((line, node), pos) in self.node_lines.iter().zip(&self.model.nodes).zip(positions) {
            if node
                .pos
                .iter()
                .zip(pos)
                .all(|(a, b)| a.to_bits() == b.to_bits())
            {
                continue;
            }
            if !pos.iter().all(|c| c.is_finite()) {
                return Err(write_error(format!(
                    "node {} has a non-finite position {pos:?}",
                    node.id
                )));
            }
            let old = self
                .files
                .get(line.file)
                .and_then(|f| f.bytes.get(line.start..line.end));
            let (Some(old), Some(edits)) = (old, edits.get_mut(line.file)) else {
                return Err(write_error(format!(
                    "node {}: its card lies outside the deck",
                    node.id
                )));
            };
            let new = rewrite_node_line(&String::from_utf8_lossy(old), line.fixed, pos);
            edits.push((line.start, line.end, new));
        }
        let mut out = Vec::with_capacity(self.files.len());
        for (f, mut edits) in self.files.iter().zip(edits) {
            edits.sort_unstable_by_key(|e| e.0);
            let mut bytes = Vec::with_capacity(f.bytes.len());
            let mut at = 0;
            for (start, end, text) in edits {
                bytes.extend_from_slice(f.bytes.get(at..start).unwrap_or(&[]));
                bytes.extend_from_slice(text.as_bytes());
                at = end;
            }
            bytes.extend_from_slice(f.bytes.get(at..).unwrap_or(&[]));
            out.push((f.name.clone(), bytes));
        }
        Ok(out)
    }
}

/// A node card with new coordinates: fixed columns keep the id and the TC/RC columns as they were;
/// free format keeps every other field.
fn rewrite_node_line(old: &str, fixed: Option<(usize, usize)>, pos: &[f64; 3]) -> String {
    match fixed {
        Some((iw, cw)) => {
            let mut s: String = old.chars().take(iw).collect();
            while s.len() < iw {
                s.push(' ');
            }
            for &c in pos {
                s.push_str(&format_real(c, cw));
            }
            if let Some(rest) = old.get(iw + 3 * cw..) {
                s.push_str(rest);
            }
            s
        }
        None => {
            let mut fields: Vec<String> = old.split(',').map(str::to_string).collect();
            while fields.len() < 4 {
                fields.push(String::new());
            }
            for (a, &c) in pos.iter().enumerate() {
                fields[a + 1] = format_real(c, 20).trim().to_string();
            }
            fields.join(",")
        }
    }
}
