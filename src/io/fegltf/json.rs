//! Reading JSON values with their path, so that every error names the field at fault.

use serde_json::Value;

use super::FeGltfError;

/// A JSON value and the path that led to it.
#[derive(Clone, Debug)]
pub(crate) struct At<'a> {
    pub v: &'a Value,
    pub path: String,
}

fn type_err(path: &str, expected: &'static str) -> FeGltfError {
    FeGltfError::Type {
        path: path.to_owned(),
        expected,
    }
}

fn join(path: &str, key: &str) -> String {
    if path.is_empty() {
        key.to_owned()
    } else {
        format!("{path}.{key}")
    }
}

impl<'a> At<'a> {
    pub fn root(v: &'a Value) -> Self {
        At {
            v,
            path: String::new(),
        }
    }

    /// A member that may be absent (`null` counts as absent).
    pub fn opt(&self, key: &str) -> Result<Option<At<'a>>, FeGltfError> {
        let obj = self
            .v
            .as_object()
            .ok_or_else(|| type_err(&self.path, "an object"))?;
        Ok(obj.get(key).filter(|v| !v.is_null()).map(|v| At {
            v,
            path: join(&self.path, key),
        }))
    }

    /// A member that must be present.
    pub fn get(&self, key: &str) -> Result<At<'a>, FeGltfError> {
        self.opt(key)?.ok_or_else(|| FeGltfError::Missing {
            path: join(&self.path, key),
        })
    }

    pub fn u64(&self) -> Result<u64, FeGltfError> {
        self.v
            .as_u64()
            .ok_or_else(|| type_err(&self.path, "a non-negative integer"))
    }

    pub fn usize(&self) -> Result<usize, FeGltfError> {
        usize::try_from(self.u64()?)
            .map_err(|_| type_err(&self.path, "an integer this machine can address"))
    }

    pub fn i64(&self) -> Result<i64, FeGltfError> {
        self.v
            .as_i64()
            .ok_or_else(|| type_err(&self.path, "an integer"))
    }

    pub fn str(&self) -> Result<&'a str, FeGltfError> {
        self.v
            .as_str()
            .ok_or_else(|| type_err(&self.path, "a string"))
    }

    /// A number, or one of the strings `"NaN"`, `"Infinity"`, `"-Infinity"` (JSON has no such numbers).
    pub fn f64(&self) -> Result<f64, FeGltfError> {
        match self.v {
            Value::Number(n) => n.as_f64().ok_or_else(|| type_err(&self.path, "a number")),
            Value::String(s) if s == "NaN" => Ok(f64::NAN),
            Value::String(s) if s == "Infinity" => Ok(f64::INFINITY),
            Value::String(s) if s == "-Infinity" => Ok(f64::NEG_INFINITY),
            _ => Err(type_err(
                &self.path,
                "a number or \"NaN\", \"Infinity\", \"-Infinity\"",
            )),
        }
    }

    pub fn array(&self) -> Result<Vec<At<'a>>, FeGltfError> {
        let a = self
            .v
            .as_array()
            .ok_or_else(|| type_err(&self.path, "an array"))?;
        Ok(a.iter()
            .enumerate()
            .map(|(i, v)| At {
                v,
                path: format!("{}[{i}]", self.path),
            })
            .collect())
    }

    /// Item `i` of an array, `None` when there is no such item.
    pub fn item(&self, i: u64) -> Result<Option<At<'a>>, FeGltfError> {
        let a = self
            .v
            .as_array()
            .ok_or_else(|| type_err(&self.path, "an array"))?;
        Ok(usize::try_from(i).ok().and_then(|k| a.get(k)).map(|v| At {
            v,
            path: format!("{}[{i}]", self.path),
        }))
    }

    /// An array of non-negative integers (built without a path per item).
    pub fn u64_array(&self) -> Result<Vec<u64>, FeGltfError> {
        let a = self
            .v
            .as_array()
            .ok_or_else(|| type_err(&self.path, "an array"))?;
        a.iter()
            .enumerate()
            .map(|(i, v)| {
                v.as_u64().ok_or_else(|| {
                    type_err(&format!("{}[{i}]", self.path), "a non-negative integer")
                })
            })
            .collect()
    }

    pub fn opt_str(&self, key: &str) -> Result<Option<String>, FeGltfError> {
        self.opt(key)?
            .map(|v| v.str().map(str::to_owned))
            .transpose()
    }

    pub fn opt_f64(&self, key: &str) -> Result<Option<f64>, FeGltfError> {
        self.opt(key)?.map(|v| v.f64()).transpose()
    }

    /// A member that defaults to 0 when absent.
    pub fn u64_or_0(&self, key: &str) -> Result<u64, FeGltfError> {
        self.opt(key)?.map_or(Ok(0), |v| v.u64())
    }
}

/// A float as JSON: a number when finite (serde_json writes the shortest text that reads back to
/// the same bits), otherwise one of the strings `"NaN"`, `"Infinity"`, `"-Infinity"`.
pub(crate) fn f64_value(x: f64) -> Value {
    if x.is_nan() {
        Value::from("NaN")
    } else if x == f64::INFINITY {
        Value::from("Infinity")
    } else if x == f64::NEG_INFINITY {
        Value::from("-Infinity")
    } else {
        Value::from(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn floats_round_trip_through_json_text() {
        for x in [
            0.1,
            -0.0,
            1e-310,
            f64::MAX,
            f64::MIN_POSITIVE,
            2.0f64.sqrt(),
            7.85e-6,
            210.0,
        ] {
            let text = serde_json::to_string(&f64_value(x)).expect("serialises");
            let v: Value = serde_json::from_str(&text).expect("parses");
            assert_eq!(
                At::root(&v).f64().expect("number").to_bits(),
                x.to_bits(),
                "{x} -> {text}"
            );
        }
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let y = At::root(&f64_value(x)).f64().expect("string");
            assert!(y.is_nan() == x.is_nan() && (x.is_nan() || x == y));
        }
    }

    #[test]
    fn errors_name_the_path() {
        let v: Value = serde_json::from_str(r#"{"a":{"b":[1,"x"]}}"#).expect("json");
        let e = At::root(&v)
            .get("a")
            .and_then(|a| a.get("b"))
            .and_then(|b| b.u64_array())
            .expect_err("should fail");
        assert_eq!(e.to_string(), "a.b[1] should be a non-negative integer");
        let e = At::root(&v)
            .get("a")
            .and_then(|a| a.get("c"))
            .expect_err("should fail");
        assert_eq!(e.to_string(), "a.c is missing");
    }
}
