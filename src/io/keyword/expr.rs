//! Arithmetic of `*PARAMETER_EXPRESSION`: numbers, parameter names, + - * / and ** (or ^),
//! parentheses, unary minus, and the common functions.

use super::fields::{parse_real, Params};

/// Evaluate `src` with the parameters defined so far; `None` when it does not parse or names an
/// unknown parameter or function.
pub fn evaluate(src: &str, params: &Params) -> Option<f64> {
    let tokens: Vec<char> = src.chars().filter(|c| !c.is_whitespace()).collect();
    let mut p = Parser {
        t: &tokens,
        i: 0,
        params,
    };
    let v = p.sum()?;
    (p.i == tokens.len() && v.is_finite()).then_some(v)
}

struct Parser<'a> {
    t: &'a [char],
    i: usize,
    params: &'a Params,
}

impl Parser<'_> {
    fn peek(&self) -> Option<char> {
        self.t.get(self.i).copied()
    }

    fn eat(&mut self, c: char) -> bool {
        if self.peek() == Some(c) {
            self.i += 1;
            true
        } else {
            false
        }
    }

    fn sum(&mut self) -> Option<f64> {
        let mut v = self.product()?;
        loop {
            if self.eat('+') {
                v += self.product()?;
            } else if self.eat('-') {
                v -= self.product()?;
            } else {
                return Some(v);
            }
        }
    }

    fn product(&mut self) -> Option<f64> {
        let mut v = self.power()?;
        loop {
            if self.peek() == Some('*') && self.t.get(self.i + 1) != Some(&'*') {
                self.i += 1;
                v *= self.power()?;
            } else if self.eat('/') {
                v /= self.power()?;
            } else {
                return Some(v);
            }
        }
    }

    fn power(&mut self) -> Option<f64> {
        let base = self.unary()?;
        if self.eat('^')
            || (self.peek() == Some('*') && self.t.get(self.i + 1) == Some(&'*') && {
                self.i += 2;
                true
            })
        {
            return Some(base.powf(self.power()?));
        }
        Some(base)
    }

    fn unary(&mut self) -> Option<f64> {
        if self.eat('-') {
            return Some(-self.unary()?);
        }
        if self.eat('+') {
            return self.unary();
        }
        self.atom()
    }

    fn atom(&mut self) -> Option<f64> {
        if self.eat('(') {
            let v = self.sum()?;
            return self.eat(')').then_some(v);
        }
        let start = self.i;
        let c = self.peek()?;
        if c.is_ascii_digit() || c == '.' {
            while let Some(c) = self.peek() {
                let exp_sign = (c == '+' || c == '-')
                    && matches!(self.t.get(self.i - 1), Some('e' | 'E' | 'd' | 'D'));
                if c.is_ascii_digit() || c == '.' || matches!(c, 'e' | 'E' | 'd' | 'D') || exp_sign
                {
                    self.i += 1;
                } else {
                    break;
                }
            }
            let s: String = self.t.get(start..self.i)?.iter().collect();
            return parse_real(&s);
        }
        if c.is_alphabetic() || c == '_' || c == '&' {
            if c == '&' {
                self.i += 1;
            }
            let name_start = self.i;
            while self.peek().is_some_and(|c| c.is_alphanumeric() || c == '_') {
                self.i += 1;
            }
            let name: String = self.t.get(name_start..self.i)?.iter().collect();
            if self.eat('(') {
                let mut args = vec![self.sum()?];
                while self.eat(',') {
                    args.push(self.sum()?);
                }
                if !self.eat(')') {
                    return None;
                }
                return call(&name.to_ascii_lowercase(), &args);
            }
            return self.params.lookup(&format!("&{name}")).ok().flatten();
        }
        None
    }
}

fn call(name: &str, a: &[f64]) -> Option<f64> {
    let x = *a.first()?;
    Some(match (name, a.len()) {
        ("sin", 1) => x.sin(),
        ("cos", 1) => x.cos(),
        ("tan", 1) => x.tan(),
        ("asin", 1) => x.asin(),
        ("acos", 1) => x.acos(),
        ("atan", 1) => x.atan(),
        ("atan2", 2) => x.atan2(a[1]),
        ("sqrt", 1) => x.sqrt(),
        ("exp", 1) => x.exp(),
        ("log", 1) => x.ln(),
        ("log10", 1) => x.log10(),
        ("abs", 1) => x.abs(),
        ("min", 2) => x.min(a[1]),
        ("max", 2) => x.max(a[1]),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn expressions() {
        let mut p = Params::default();
        p.set("SEX", 1.0);
        assert_eq!(evaluate("1.0e-6+SEX*0.1e-6", &p), Some(1.0e-6 + 0.1e-6));
        assert_eq!(evaluate("364.2+SEX*49.", &p), Some(413.2));
        assert_eq!(evaluate("-(2+3)*4", &p), Some(-20.0));
        assert_eq!(evaluate("2**3**2", &p), Some(512.0));
        assert_eq!(evaluate("2^3", &p), Some(8.0));
        assert_eq!(evaluate("sqrt(16)+max(1,2)", &p), Some(6.0));
        assert_eq!(evaluate("1/(SEX-1)", &p), None);
        assert_eq!(evaluate("NOPE+1", &p), None);
        assert_eq!(evaluate("(1", &p), None);
        assert_eq!(evaluate("", &p), None);
    }
}
