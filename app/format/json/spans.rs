//! Byte ranges of every value in an already-validated JSON text, mirroring the value's shape, so that
//! import errors and node spans can point into the source.

/// The range of one JSON value and, for arrays and objects, of its members.
pub struct SpanNode {
    pub start: usize,
    pub end: usize,
    kids: Kids,
}

enum Kids {
    None,
    Array(Vec<SpanNode>),
    Object(Vec<(String, SpanNode)>),
}

/// The element `i` of an array span.
pub fn elem(s: Option<&SpanNode>, i: usize) -> Option<&SpanNode> {
    match &s?.kids {
        Kids::Array(items) => items.get(i),
        _ => None,
    }
}

/// The value of property `key` of an object span (the last one when a key repeats, as serde_json keeps).
pub fn prop<'a>(s: Option<&'a SpanNode>, key: &str) -> Option<&'a SpanNode> {
    match &s?.kids {
        Kids::Object(members) => members.iter().rev().find(|(k, _)| k == key).map(|(_, v)| v),
        _ => None,
    }
}

/// Scans the text; `None` if it is not the JSON serde_json accepted (should not happen).
pub fn scan(text: &str) -> Option<SpanNode> {
    let mut p = Scanner {
        b: text.as_bytes(),
        text,
        i: 0,
    };
    p.ws();
    let v = p.value(0)?;
    Some(v)
}

struct Scanner<'a> {
    b: &'a [u8],
    text: &'a str,
    i: usize,
}

impl Scanner<'_> {
    fn ws(&mut self) {
        while self.i < self.b.len() && matches!(self.b[self.i], b' ' | b'\t' | b'\n' | b'\r') {
            self.i += 1;
        }
    }

    fn value(&mut self, depth: usize) -> Option<SpanNode> {
        if depth > 1000 {
            return None;
        }
        let start = self.i;
        match *self.b.get(self.i)? {
            b'{' => {
                self.i += 1;
                let mut members = Vec::new();
                loop {
                    self.ws();
                    match *self.b.get(self.i)? {
                        b'}' => {
                            self.i += 1;
                            break;
                        }
                        b',' => {
                            self.i += 1;
                            continue;
                        }
                        b'"' => {
                            let ks = self.i;
                            self.string()?;
                            let key: String = serde_json::from_str(&self.text[ks..self.i]).ok()?;
                            self.ws();
                            if *self.b.get(self.i)? != b':' {
                                return None;
                            }
                            self.i += 1;
                            self.ws();
                            let v = self.value(depth + 1)?;
                            members.push((key, v));
                        }
                        _ => return None,
                    }
                }
                Some(SpanNode {
                    start,
                    end: self.i,
                    kids: Kids::Object(members),
                })
            }
            b'[' => {
                self.i += 1;
                let mut items = Vec::new();
                loop {
                    self.ws();
                    match *self.b.get(self.i)? {
                        b']' => {
                            self.i += 1;
                            break;
                        }
                        b',' => {
                            self.i += 1;
                            continue;
                        }
                        _ => items.push(self.value(depth + 1)?),
                    }
                }
                Some(SpanNode {
                    start,
                    end: self.i,
                    kids: Kids::Array(items),
                })
            }
            b'"' => {
                self.string()?;
                Some(SpanNode {
                    start,
                    end: self.i,
                    kids: Kids::None,
                })
            }
            _ => {
                while self.i < self.b.len()
                    && !matches!(
                        self.b[self.i],
                        b',' | b']' | b'}' | b' ' | b'\t' | b'\n' | b'\r'
                    )
                {
                    self.i += 1;
                }
                (self.i > start).then_some(SpanNode {
                    start,
                    end: self.i,
                    kids: Kids::None,
                })
            }
        }
    }

    fn string(&mut self) -> Option<()> {
        self.i += 1;
        loop {
            match *self.b.get(self.i)? {
                b'\\' => self.i += 2,
                b'"' => {
                    self.i += 1;
                    return Some(());
                }
                _ => self.i += 1,
            }
        }
    }
}
