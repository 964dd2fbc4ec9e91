//! Cards and fields: fixed columns, comma-separated free format, numbers and `&parameter` references.

use std::collections::HashMap;

/// Column layout of a deck or block: standard (8/10/16-character fields), `I10` (10-character
/// integers), or long (20-character fields).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Standard,
    I10,
    Long,
}

impl Format {
    /// Width of an integer id field on node and element cards.
    pub fn id_width(self) -> usize {
        match self {
            Format::Standard => 8,
            Format::I10 => 10,
            Format::Long => 20,
        }
    }

    /// Width of a coordinate field on node cards.
    pub fn coord_width(self) -> usize {
        match self {
            Format::Standard | Format::I10 => 16,
            Format::Long => 20,
        }
    }

    /// Width of the generic 10-character fields of part, section, material and set cards.
    pub fn wide(self) -> usize {
        match self {
            Format::Standard | Format::I10 => 10,
            Format::Long => 20,
        }
    }
}

/// Why a field could not be read.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum FieldProblem {
    Missing,
    NotInteger(String),
    NotNumber(String),
    UnknownParameter(String),
}

/// One data line cut into fields, either by commas or by fixed column widths.
#[derive(Debug)]
pub struct Card<'a> {
    fields: Vec<&'a str>,
    /// Start column (0-based) of each field, for error messages; `None` in free format.
    columns: Option<Vec<usize>>,
}

impl<'a> Card<'a> {
    /// Cut `line` (without its line end) into fields of the given widths, or by commas when the
    /// line has any. Fields past the end of the line are blank.
    pub fn new(line: &'a str, widths: &[usize]) -> Card<'a> {
        if line.contains(',') {
            return Card {
                fields: line.split(',').map(str::trim).collect(),
                columns: None,
            };
        }
        let mut fields = Vec::with_capacity(widths.len());
        let mut columns = Vec::with_capacity(widths.len());
        let mut start = 0;
        for &w in widths {
            columns.push(start);
            let end = (start + w).min(line.len());
            fields.push(if start < line.len() {
                line.get(start..end).unwrap_or("").trim()
            } else {
                ""
            });
            start += w;
        }
        Card {
            fields,
            columns: Some(columns),
        }
    }

    /// Cut a line into `count` fields of width `w`.
    pub fn uniform(line: &'a str, w: usize, count: usize) -> Card<'a> {
        Card::new(line, &vec![w; count])
    }

    pub fn len(&self) -> usize {
        self.fields.len()
    }

    pub fn is_free(&self) -> bool {
        self.columns.is_none()
    }

    pub fn raw(&self, i: usize) -> &'a str {
        self.fields.get(i).copied().unwrap_or("")
    }

    /// Number of non-blank fields.
    pub fn filled(&self) -> usize {
        self.fields.iter().filter(|f| !f.is_empty()).count()
    }

    /// Human description of field `i` ("field 3, columns 17-32").
    pub fn where_(&self, i: usize, widths_hint: usize) -> String {
        match &self.columns {
            Some(c) => {
                let s = c.get(i).copied().unwrap_or(i * widths_hint);
                let next = c.get(i + 1).copied().unwrap_or(s + widths_hint);
                format!("field {}, columns {}-{}", i + 1, s + 1, next)
            }
            None => format!("field {} (comma-separated)", i + 1),
        }
    }

    pub fn int(&self, i: usize, params: &Params) -> Result<Option<i64>, FieldProblem> {
        let s = self.raw(i);
        if s.is_empty() {
            return Ok(None);
        }
        if let Some(v) = params.lookup(s)? {
            return Ok(Some(v.round() as i64));
        }
        parse_int(s)
            .map(Some)
            .ok_or_else(|| FieldProblem::NotInteger(s.to_string()))
    }

    pub fn real(&self, i: usize, params: &Params) -> Result<Option<f64>, FieldProblem> {
        let s = self.raw(i);
        if s.is_empty() {
            return Ok(None);
        }
        if let Some(v) = params.lookup(s)? {
            return Ok(Some(v));
        }
        parse_real(s)
            .map(Some)
            .ok_or_else(|| FieldProblem::NotNumber(s.to_string()))
    }
}

/// An integer as LS-DYNA accepts it: digits with an optional sign, or a real with no fraction
/// (`12.`, `1.0e3`).
pub fn parse_int(s: &str) -> Option<i64> {
    if let Ok(v) = s.parse::<i64>() {
        return Some(v);
    }
    let v = parse_real(s)?;
    (v.fract() == 0.0 && v.abs() < 9.0e18).then_some(v as i64)
}

/// A real as Fortran-style decks write it: `1.`, `.5`, `2.3E-6`, `1.0D-3`, and the exponent without
/// a letter, `1.5-3` = 1.5e-3.
pub fn parse_real(s: &str) -> Option<f64> {
    if let Ok(v) = s.parse::<f64>() {
        return (!s.eq_ignore_ascii_case("nan") && !s.to_ascii_lowercase().contains("inf"))
            .then_some(v);
    }
    let t = s.replace(['d', 'D'], "e");
    if let Ok(v) = t.parse::<f64>() {
        return Some(v);
    }
    // A sign after a digit (not at the start, not after an exponent letter) starts an exponent.
    let b = t.as_bytes();
    let k = (1..b.len()).find(|&k| {
        matches!(b[k], b'+' | b'-') && (b[k - 1].is_ascii_digit() || b[k - 1] == b'.')
    })?;
    let mut u = String::with_capacity(t.len() + 1);
    u.push_str(t.get(..k)?);
    u.push('e');
    u.push_str(t.get(k..)?);
    u.parse::<f64>().ok()
}

/// `*PARAMETER` values, for `&NAME` and `-&NAME` fields.
#[derive(Clone, Debug, Default)]
pub struct Params {
    values: HashMap<String, f64>,
    /// Names defined by expressions this reader does not evaluate.
    unresolved: HashMap<String, String>,
}

impl Params {
    pub fn set(&mut self, name: &str, v: f64) {
        self.values.insert(name.to_ascii_uppercase(), v);
    }

    pub fn set_unresolved(&mut self, name: &str, expr: &str) {
        self.unresolved
            .insert(name.to_ascii_uppercase(), expr.to_string());
    }

    /// `Ok(None)` when `s` is not a parameter reference.
    pub fn lookup(&self, s: &str) -> Result<Option<f64>, FieldProblem> {
        let (sign, name) = match s.strip_prefix("-&") {
            Some(n) => (-1.0, n),
            None => match s.strip_prefix('&') {
                Some(n) => (1.0, n),
                None => return Ok(None),
            },
        };
        let key = name.trim().to_ascii_uppercase();
        self.values
            .get(&key)
            .map(|v| Some(sign * v))
            .ok_or_else(|| FieldProblem::UnknownParameter(name.trim().to_string()))
    }
}

/// Format `v` right-aligned in `w` characters with as many significant digits as fit, so that it
/// reads back as close to `v` as the width allows (exactly when the shortest round-trip form fits).
pub fn format_real(v: f64, w: usize) -> String {
    let shortest = format!("{v:?}");
    let shortest = if shortest.contains(['.', 'e', 'E']) {
        shortest
    } else {
        format!("{shortest}.")
    };
    if shortest.len() <= w {
        return format!("{shortest:>w$}");
    }
    let int_digits = format!("{:.0}", v.abs()).len();
    let sign = usize::from(v.is_sign_negative());
    if int_digits + sign + 2 <= w {
        let decimals = w - int_digits - sign - 1;
        let s = format!("{v:.decimals$}");
        if s.len() <= w {
            return format!("{s:>w$}");
        }
    }
    for p in (0..w).rev() {
        let s = format!("{v:.p$e}");
        if s.len() <= w {
            return format!("{s:>w$}");
        }
    }
    format!("{v:>w$e}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fortran_reals() {
        assert_eq!(parse_real("1."), Some(1.0));
        assert_eq!(parse_real(".5"), Some(0.5));
        assert_eq!(parse_real("2.3E-6"), Some(2.3e-6));
        assert_eq!(parse_real("1.0D-3"), Some(1.0e-3));
        assert_eq!(parse_real("1.5-3"), Some(1.5e-3));
        assert_eq!(parse_real("-1.5+2"), Some(-150.0));
        assert_eq!(parse_real("abc"), None);
        assert_eq!(parse_real("nan"), None);
        assert_eq!(parse_real("inf"), None);
        assert_eq!(parse_int("12"), Some(12));
        assert_eq!(parse_int("12."), Some(12));
        assert_eq!(parse_int("1.5"), None);
    }

    #[test]
    fn fixed_and_free_cards() {
        let c = Card::new("       1       81.375626       56.960377", &[8, 16, 16, 16]);
        assert_eq!(c.raw(0), "1");
        assert_eq!(c.raw(1), "81.375626");
        assert_eq!(c.raw(2), "56.960377");
        assert_eq!(c.raw(3), "");
        let f = Card::new("1, 2.5 ,3", &[8, 16, 16]);
        assert!(f.is_free());
        assert_eq!(f.raw(1), "2.5");
    }

    #[test]
    fn parameters() {
        let mut p = Params::default();
        p.set("tx_dens", 1.0e-6);
        let c = Card::new("&TX_DENS,-&tx_dens,&NOPE", &[10]);
        assert_eq!(c.real(0, &p), Ok(Some(1.0e-6)));
        assert_eq!(c.real(1, &p), Ok(Some(-1.0e-6)));
        assert_eq!(
            c.real(2, &p),
            Err(FieldProblem::UnknownParameter("NOPE".into()))
        );
    }

    #[test]
    fn reals_fit_their_width_and_read_back() {
        for &v in &[
            0.0,
            1.0,
            -1.0,
            81.375626,
            -1234.567890123456,
            1.0e-9,
            6.02e23,
            -3.3e-300,
            1.0 / 3.0,
        ] {
            for w in [16, 20] {
                let s = format_real(v, w);
                assert_eq!(s.len(), w, "{s:?}");
                let back = parse_real(s.trim()).expect("parses");
                assert!(
                    (back - v).abs() <= 1e-9 * v.abs().max(1e-3),
                    "{v} -> {s:?} -> {back}"
                );
            }
        }
    }
}
