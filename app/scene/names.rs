//! Ordered name-keyed maps and "valid or kept as written" entries, the two containers of the scene model.

use serde_json::Value;
use std::collections::HashMap;
use std::fmt;

/// A map from names to values that keeps the order the names were written in, like the JSON objects it
/// models. Inserting an existing name replaces its value in place. Lookups by name take constant time (an
/// index beside the ordered entries), so reading or checking a scene stays linear in its size.
#[derive(Clone)]
pub struct NamedMap<T> {
    entries: Vec<(String, T)>,
    /// Each name's position in `entries`.
    index: HashMap<String, usize>,
}

impl<T: fmt::Debug> fmt::Debug for NamedMap<T> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple("NamedMap").field(&self.entries).finish()
    }
}

impl<T: PartialEq> PartialEq for NamedMap<T> {
    fn eq(&self, other: &Self) -> bool {
        self.entries == other.entries
    }
}

impl<T> Default for NamedMap<T> {
    fn default() -> Self {
        NamedMap::new()
    }
}

impl<T> NamedMap<T> {
    /// An empty map.
    pub fn new() -> Self {
        NamedMap {
            entries: Vec::new(),
            index: HashMap::new(),
        }
    }

    /// The value under `name`.
    pub fn get(&self, name: &str) -> Option<&T> {
        self.index.get(name).map(|&i| &self.entries[i].1)
    }

    /// The value under `name`, mutably.
    pub fn get_mut(&mut self, name: &str) -> Option<&mut T> {
        self.index.get(name).map(|&i| &mut self.entries[i].1)
    }

    /// Whether `name` is present.
    pub fn contains_key(&self, name: &str) -> bool {
        self.index.contains_key(name)
    }

    /// Sets `name` to `value`: in place when present, at the end otherwise. Returns the old value.
    pub fn insert(&mut self, name: impl Into<String>, value: T) -> Option<T> {
        let name = name.into();
        match self.index.get(&name) {
            Some(&i) => Some(std::mem::replace(&mut self.entries[i].1, value)),
            None => {
                self.index.insert(name.clone(), self.entries.len());
                self.entries.push((name, value));
                None
            }
        }
    }

    /// Removes `name` and returns its value.
    pub fn remove(&mut self, name: &str) -> Option<T> {
        let i = self.index.remove(name)?;
        let (_, v) = self.entries.remove(i);
        for (k, _) in &self.entries[i..] {
            if let Some(j) = self.index.get_mut(k.as_str()) {
                *j -= 1;
            }
        }
        Some(v)
    }

    /// The entries in order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &T)> {
        self.entries.iter().map(|(k, v)| (k.as_str(), v))
    }

    /// The entries in order, values mutable.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = (&str, &mut T)> {
        self.entries.iter_mut().map(|(k, v)| (k.as_str(), v))
    }

    /// The names in order.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.entries.iter().map(|(k, _)| k.as_str())
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether the map is empty.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

impl<T> FromIterator<(String, T)> for NamedMap<T> {
    fn from_iter<I: IntoIterator<Item = (String, T)>>(iter: I) -> Self {
        let mut m = NamedMap::new();
        for (k, v) in iter {
            m.insert(k, v);
        }
        m
    }
}

/// One value of a modelled place in the file: either understood, or kept exactly as written because it has
/// the wrong type. Invalid entries are written back unchanged on save and reported by validation.
#[derive(Debug, Clone, PartialEq)]
pub enum Entry<T> {
    /// The value was understood.
    Valid(T),
    /// The value has the wrong type; it is kept as it was written.
    Invalid(Value),
}

impl<T> Entry<T> {
    /// The understood value, if any.
    pub fn valid(&self) -> Option<&T> {
        match self {
            Entry::Valid(v) => Some(v),
            Entry::Invalid(_) => None,
        }
    }

    /// The understood value, mutably.
    pub fn valid_mut(&mut self) -> Option<&mut T> {
        match self {
            Entry::Valid(v) => Some(v),
            Entry::Invalid(_) => None,
        }
    }
}
