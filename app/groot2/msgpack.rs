//! The part of MessagePack that BehaviorTree.CPP's blackboard dumps use (`nlohmann::json::to_msgpack`),
//! read into and written from JSON values.
//!
//! Reading is defensive: lengths are checked against the bytes left before anything is allocated, nesting is
//! bounded, trailing bytes are an error, and map keys must be strings (a JSON object has no other keys).
//! Binary strings become arrays of byte values; extension types are refused.

use serde_json::{Map, Number, Value};

/// How deep arrays and maps may nest.
pub const MAX_DEPTH: usize = 128;

/// Reads one MessagePack value covering all of `data`.
pub fn decode(data: &[u8]) -> Result<Value, String> {
    let mut r = Reader { data, pos: 0 };
    let v = r.value(0)?;
    if r.pos != data.len() {
        return Err(format!(
            "{} bytes after the value at byte {}",
            data.len() - r.pos,
            r.pos
        ));
    }
    Ok(v)
}

struct Reader<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self
            .pos
            .checked_add(n)
            .filter(|&e| e <= self.data.len())
            .ok_or_else(|| {
                format!(
                    "truncated: {n} bytes needed at byte {}, {} left",
                    self.pos,
                    self.data.len() - self.pos
                )
            })?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn byte(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }

    fn uint(&mut self, n: usize) -> Result<u64, String> {
        let b = self.take(n)?;
        Ok(b.iter().fold(0u64, |acc, &x| (acc << 8) | u64::from(x)))
    }

    fn len(&mut self, n: usize) -> Result<usize, String> {
        let v = self.uint(n)?;
        usize::try_from(v).map_err(|_| format!("length {v} too large"))
    }

    fn string(&mut self, n: usize) -> Result<String, String> {
        let at = self.pos;
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).map_err(|_| format!("string at byte {at} is not UTF-8"))
    }

    fn float(v: f64) -> Result<Value, String> {
        Number::from_f64(v)
            .map(Value::Number)
            .ok_or_else(|| format!("the number {v} has no JSON form"))
    }

    fn array(&mut self, n: usize, depth: usize) -> Result<Value, String> {
        // Every element takes at least one byte: a count beyond the bytes left is a lie.
        if n > self.data.len() - self.pos {
            return Err(format!(
                "array of {n} elements at byte {} but only {} bytes left",
                self.pos,
                self.data.len() - self.pos
            ));
        }
        let mut out = Vec::new();
        for _ in 0..n {
            out.push(self.value(depth + 1)?);
        }
        Ok(Value::Array(out))
    }

    fn map(&mut self, n: usize, depth: usize) -> Result<Value, String> {
        if n > (self.data.len() - self.pos) / 2 {
            return Err(format!(
                "map of {n} entries at byte {} but only {} bytes left",
                self.pos,
                self.data.len() - self.pos
            ));
        }
        let mut out = Map::new();
        for _ in 0..n {
            let at = self.pos;
            let key = match self.value(depth + 1)? {
                Value::String(s) => s,
                other => return Err(format!("map key at byte {at} is not a string: {other}")),
            };
            let v = self.value(depth + 1)?;
            out.insert(key, v);
        }
        Ok(Value::Object(out))
    }

    fn bin(&mut self, n: usize) -> Result<Value, String> {
        let b = self.take(n)?;
        Ok(Value::Array(
            b.iter().map(|&x| Value::Number(x.into())).collect(),
        ))
    }

    fn value(&mut self, depth: usize) -> Result<Value, String> {
        if depth > MAX_DEPTH {
            return Err(format!("nested deeper than {MAX_DEPTH}"));
        }
        let at = self.pos;
        let b = self.byte()?;
        Ok(match b {
            0x00..=0x7f => Value::Number(u64::from(b).into()),
            0x80..=0x8f => return self.map(usize::from(b & 0x0f), depth),
            0x90..=0x9f => return self.array(usize::from(b & 0x0f), depth),
            0xa0..=0xbf => Value::String(self.string(usize::from(b & 0x1f))?),
            0xc0 => Value::Null,
            0xc2 => Value::Bool(false),
            0xc3 => Value::Bool(true),
            0xc4 => {
                let n = self.len(1)?;
                return self.bin(n);
            }
            0xc5 => {
                let n = self.len(2)?;
                return self.bin(n);
            }
            0xc6 => {
                let n = self.len(4)?;
                return self.bin(n);
            }
            0xca => {
                let bits = self.uint(4)? as u32;
                return Self::float(f64::from(f32::from_bits(bits)));
            }
            0xcb => return Self::float(f64::from_bits(self.uint(8)?)),
            0xcc => Value::Number(self.uint(1)?.into()),
            0xcd => Value::Number(self.uint(2)?.into()),
            0xce => Value::Number(self.uint(4)?.into()),
            0xcf => Value::Number(self.uint(8)?.into()),
            0xd0 => Value::Number(i64::from(self.uint(1)? as u8 as i8).into()),
            0xd1 => Value::Number(i64::from(self.uint(2)? as u16 as i16).into()),
            0xd2 => Value::Number(i64::from(self.uint(4)? as u32 as i32).into()),
            0xd3 => Value::Number((self.uint(8)? as i64).into()),
            0xd9 => {
                let n = self.len(1)?;
                Value::String(self.string(n)?)
            }
            0xda => {
                let n = self.len(2)?;
                Value::String(self.string(n)?)
            }
            0xdb => {
                let n = self.len(4)?;
                Value::String(self.string(n)?)
            }
            0xdc => {
                let n = self.len(2)?;
                return self.array(n, depth);
            }
            0xdd => {
                let n = self.len(4)?;
                return self.array(n, depth);
            }
            0xde => {
                let n = self.len(2)?;
                return self.map(n, depth);
            }
            0xdf => {
                let n = self.len(4)?;
                return self.map(n, depth);
            }
            0xe0..=0xff => Value::Number(i64::from(b as i8).into()),
            0xc1 => return Err(format!("byte 0xc1 at {at} is never used in MessagePack")),
            0xc7..=0xc9 | 0xd4..=0xd8 => {
                return Err(format!(
                    "extension type 0x{b:02x} at byte {at} is not supported"
                ))
            }
        })
    }
}

/// Writes a JSON value as MessagePack (the smallest encoding of each integer and length, floats as 64 bits).
pub fn encode(v: &Value) -> Vec<u8> {
    let mut out = Vec::new();
    write(v, &mut out);
    out
}

fn write_len(out: &mut Vec<u8>, n: usize, fix: Option<(u8, usize)>, tags: [u8; 3]) {
    match fix {
        Some((base, max)) if n <= max => out.push(base | n as u8),
        _ if tags[0] != 0 && n <= 0xff => {
            out.push(tags[0]);
            out.push(n as u8);
        }
        _ if n <= 0xffff => {
            out.push(tags[1]);
            out.extend_from_slice(&(n as u16).to_be_bytes());
        }
        _ => {
            out.push(tags[2]);
            out.extend_from_slice(&(n.min(u32::MAX as usize) as u32).to_be_bytes());
        }
    }
}

fn write(v: &Value, out: &mut Vec<u8>) {
    match v {
        Value::Null => out.push(0xc0),
        Value::Bool(false) => out.push(0xc2),
        Value::Bool(true) => out.push(0xc3),
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                if u <= 0x7f {
                    out.push(u as u8);
                } else if u <= 0xff {
                    out.extend_from_slice(&[0xcc, u as u8]);
                } else if u <= 0xffff {
                    out.push(0xcd);
                    out.extend_from_slice(&(u as u16).to_be_bytes());
                } else if u <= 0xffff_ffff {
                    out.push(0xce);
                    out.extend_from_slice(&(u as u32).to_be_bytes());
                } else {
                    out.push(0xcf);
                    out.extend_from_slice(&u.to_be_bytes());
                }
            } else if let Some(i) = n.as_i64() {
                if i >= -32 {
                    out.push(i as i8 as u8);
                } else if i >= i64::from(i8::MIN) {
                    out.extend_from_slice(&[0xd0, i as i8 as u8]);
                } else if i >= i64::from(i16::MIN) {
                    out.push(0xd1);
                    out.extend_from_slice(&(i as i16).to_be_bytes());
                } else if i >= i64::from(i32::MIN) {
                    out.push(0xd2);
                    out.extend_from_slice(&(i as i32).to_be_bytes());
                } else {
                    out.push(0xd3);
                    out.extend_from_slice(&i.to_be_bytes());
                }
            } else {
                out.push(0xcb);
                out.extend_from_slice(&n.as_f64().unwrap_or(0.0).to_be_bytes());
            }
        }
        Value::String(s) => {
            write_len(out, s.len(), Some((0xa0, 31)), [0xd9, 0xda, 0xdb]);
            out.extend_from_slice(s.as_bytes());
        }
        Value::Array(a) => {
            write_len(out, a.len(), Some((0x90, 15)), [0, 0xdc, 0xdd]);
            for x in a {
                write(x, out);
            }
        }
        Value::Object(m) => {
            write_len(out, m.len(), Some((0x80, 15)), [0, 0xde, 0xdf]);
            for (k, x) in m {
                write(&Value::String(k.clone()), out);
                write(x, out);
            }
        }
    }
}
