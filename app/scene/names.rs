//! Ordered name-keyed maps and "valid or kept as written" entries, the two containers of the scene model.

use serde_json::Value;

/// A map from names to values that keeps the order the names were written in, like the JSON objects it
/// models. Inserting an existing name replaces its value in place.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedMap<T>(Vec<(String, T)>);

impl<T> Default for NamedMap<T> {
    fn default() -> Self {
        NamedMap(Vec::new())
    }
}

impl<T> NamedMap<T> {
    /// An empty map.
    pub fn new() -> Self {
        NamedMap(Vec::new())
    }

    /// The value under `name`.
    pub fn get(&self, name: &str) -> Option<&T> {
        self.0.iter().find(|(k, _)| k == name).map(|(_, v)| v)
    }

    /// The value under `name`, mutably.
    pub fn get_mut(&mut self, name: &str) -> Option<&mut T> {
        self.0.iter_mut().find(|(k, _)| k == name).map(|(_, v)| v)
    }

    /// Whether `name` is present.
    pub fn contains_key(&self, name: &str) -> bool {
        self.0.iter().any(|(k, _)| k == name)
    }

    /// Sets `name` to `value`: in place when present, at the end otherwise. Returns the old value.
    pub fn insert(&mut self, name: impl Into<String>, value: T) -> Option<T> {
        let name = name.into();
        match self.get_mut(&name) {
            Some(slot) => Some(std::mem::replace(slot, value)),
            None => {
                self.0.push((name, value));
                None
            }
        }
    }

    /// Removes `name` and returns its value.
    pub fn remove(&mut self, name: &str) -> Option<T> {
        let i = self.0.iter().position(|(k, _)| k == name)?;
        Some(self.0.remove(i).1)
    }

    /// The entries in order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &T)> {
        self.0.iter().map(|(k, v)| (k.as_str(), v))
    }

    /// The entries in order, values mutable.
    pub fn iter_mut(&mut self) -> impl Iterator<Item = (&str, &mut T)> {
        self.0.iter_mut().map(|(k, v)| (k.as_str(), v))
    }

    /// The names in order.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.0.iter().map(|(k, _)| k.as_str())
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether the map is empty.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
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
