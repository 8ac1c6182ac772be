//! Lenient readers for the JSON shapes the scene uses, JSON paths for findings, and quaternion helpers.
//!
//! Each reader returns `Err(what was expected)` instead of failing the load: the caller keeps the value as
//! written and validation reports it, so a file with one wrong field still loads and saves unchanged.

use serde_json::{Map, Number, Value};

/// How far a quaternion's squared length may be from 1 before validation reports it. The paper's
/// `[0, 0, -0.04, 1.0]` (squared length 1.0016) is reported; quaternions rounded to a few digits are not.
pub const UNIT_TOLERANCE: f64 = 1e-3;

/// Reads `[x, y, z]`.
pub fn vec3(v: &Value) -> Result<[f64; 3], String> {
    numbers::<3>(v).ok_or_else(|| "expected [x, y, z]: an array of 3 numbers".to_string())
}

/// Reads a quaternion `[x, y, z, w]` (any length; validation checks it is a unit quaternion).
pub fn quat(v: &Value) -> Result<[f64; 4], String> {
    numbers::<4>(v)
        .ok_or_else(|| "expected a quaternion [x, y, z, w]: an array of 4 numbers".to_string())
}

/// Reads a string.
pub fn string(v: &Value) -> Result<String, String> {
    v.as_str()
        .map(str::to_string)
        .ok_or_else(|| format!("expected a string, found {}", type_name(v)))
}

/// Reads a boolean.
pub fn boolean(v: &Value) -> Result<bool, String> {
    v.as_bool()
        .ok_or_else(|| format!("expected true or false, found {}", type_name(v)))
}

/// Reads an object.
pub fn object(v: &Value) -> Result<&Map<String, Value>, String> {
    v.as_object()
        .ok_or_else(|| format!("expected an object, found {}", type_name(v)))
}

fn numbers<const N: usize>(v: &Value) -> Option<[f64; N]> {
    let a = v.as_array()?;
    if a.len() != N {
        return None;
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a) {
        *o = x.as_f64()?;
    }
    Some(out)
}

/// The JSON type of a value, for messages ("a string", "an array", ...).
pub fn type_name(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

/// A JSON value for a list of numbers. Whole numbers are written without a fraction (`0`, not `0.0`; JSON
/// does not tell them apart), non-finite numbers (which JSON cannot hold) become null.
pub fn numbers_value(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| number_value(x)).collect())
}

/// A JSON value for one number, written as [`numbers_value`] writes them.
pub fn number_value(x: f64) -> Value {
    if x.fract() == 0.0 && x.abs() < 9.0e15 {
        Value::from(x as i64)
    } else {
        Number::from_f64(x)
            .map(Value::Number)
            .unwrap_or(Value::Null)
    }
}

/// Whether two JSON values mean the same: equal, with numbers compared by value (`1` equals `1.0`) and
/// object members in any order.
pub fn same_meaning(a: &Value, b: &Value) -> bool {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => x.as_f64() == y.as_f64(),
        (Value::Array(x), Value::Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(a, b)| same_meaning(a, b))
        }
        (Value::Object(x), Value::Object(y)) => {
            x.len() == y.len()
                && x.iter()
                    .all(|(k, v)| y.get(k).is_some_and(|w| same_meaning(v, w)))
        }
        _ => a == b,
    }
}

/// The length of a quaternion.
pub fn quat_norm(q: [f64; 4]) -> f64 {
    q.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Whether a quaternion has unit length: its squared length within [`UNIT_TOLERANCE`] of 1.
pub fn is_unit(q: [f64; 4]) -> bool {
    let n2: f64 = q.iter().map(|x| x * x).sum();
    (n2 - 1.0).abs() <= UNIT_TOLERANCE
}

/// The quaternion scaled to unit length; the identity when it has zero length.
pub fn normalize(q: [f64; 4]) -> [f64; 4] {
    let n = quat_norm(q);
    if n == 0.0 || !n.is_finite() {
        return [0.0, 0.0, 0.0, 1.0];
    }
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

/// A JSON path such as `$.asset_object_relations.table[0]`, built one step at a time.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JsonPath(String);

impl JsonPath {
    /// The document root, `$`.
    pub fn root() -> Self {
        JsonPath("$".into())
    }

    /// The path to member `key`: `.key`, or `["key"]` when the key is not a plain identifier.
    pub fn key(&self, key: &str) -> Self {
        let plain = !key.is_empty()
            && key.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
            && !key.starts_with(|c: char| c.is_ascii_digit());
        if plain {
            JsonPath(format!("{}.{key}", self.0))
        } else {
            JsonPath(format!("{}[{}]", self.0, Value::String(key.to_string())))
        }
    }

    /// The path to element `i` of an array: `[i]`.
    pub fn index(&self, i: usize) -> Self {
        JsonPath(format!("{}[{i}]", self.0))
    }

    /// The path as text.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Display for JsonPath {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Reads member `key` of `obj` with `read`; on success removes it from `extra`, so only unmodelled or
/// wrongly typed members stay there. A `null` member stays in `extra` too (kept as written, not an error).
pub fn take<T>(
    extra: &mut Map<String, Value>,
    key: &str,
    read: impl Fn(&Value) -> Result<T, String>,
) -> Option<T> {
    let v = extra.get(key)?;
    if v.is_null() {
        return None;
    }
    let out = read(v).ok()?;
    extra.shift_remove(key);
    Some(out)
}

/// Writes the modelled members of an object followed by the members kept in `extra`; a kept member with the
/// same name as a modelled one is dropped (the modelled value wins).
pub fn write_object(fields: Vec<(&str, Option<Value>)>, extra: &Map<String, Value>) -> Value {
    let mut m = Map::new();
    for (k, v) in fields {
        if let Some(v) = v {
            m.insert(k.to_string(), v);
        }
    }
    for (k, v) in extra {
        if !m.contains_key(k) {
            m.insert(k.clone(), v.clone());
        }
    }
    Value::Object(m)
}
