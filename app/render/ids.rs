//! Object ids: which primitive each pixel of an image shows, from the renderer itself.
//!
//! Every [`super::Primitive`] carries an [`ObjectId`] (none by default). The id pass
//! ([`super::Renderer::render_ids`], natively [`super::OffscreenRenderer::render_ids`]) draws the same
//! geometry through the same camera as the colour pass, writing ids instead of colours, so an [`IdImage`]
//! lines up pixel for pixel with the picture. Tests use it to measure what an image shows (how much of a
//! held cup is visible, where its liquid or stain is); the ids are packed into 24 bits so they survive an
//! `Rgba8Unorm` target, which every WebGL2 device can render to.

/// What group of things an id belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Group {
    /// A movable object (a cup, a cookie, a cloth), by index into the world's objects.
    Object,
    /// A fixed asset (a table, a bucket), by index into the world's assets.
    Asset,
    /// A part of the robot, by link index.
    Robot,
    /// Floors and other scenery.
    Scenery,
}

/// Which part of a thing a pixel shows: the thing itself, the liquid surface in it, or a stain on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Part {
    /// The thing's own surfaces.
    Body,
    /// The surface of the liquid it holds.
    Liquid,
    /// A stain or dirt film on it.
    Stain,
}

const PART_BITS: u32 = 4;
const INDEX_BITS: u32 = 16;
const GROUP_SHIFT: u32 = PART_BITS + INDEX_BITS;
/// Set on every real id, so 0 always means "nothing" (the background).
const VALID: u32 = 1 << 23;

/// A pixel's object id: group, index and part packed into 24 bits (0 = nothing drawn).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ObjectId(u32);

impl ObjectId {
    /// No id: the background, and primitives nobody tagged.
    pub const NONE: ObjectId = ObjectId(0);

    /// The id of `part` of thing `index` (clamped to 16 bits) of `group`.
    pub fn new(group: Group, index: usize, part: Part) -> ObjectId {
        let g = match group {
            Group::Object => 0,
            Group::Asset => 1,
            Group::Robot => 2,
            Group::Scenery => 3,
        };
        let p = match part {
            Part::Body => 0,
            Part::Liquid => 1,
            Part::Stain => 2,
        };
        let index = index.min((1 << INDEX_BITS) - 1) as u32;
        ObjectId(VALID | (g << GROUP_SHIFT) | (index << PART_BITS) | p)
    }

    /// The body of world object `index`.
    pub fn object(index: usize) -> ObjectId {
        Self::new(Group::Object, index, Part::Body)
    }

    /// The same thing with a different part.
    pub fn with_part(self, part: Part) -> ObjectId {
        match self.split() {
            Some((g, i, _)) => Self::new(g, i, part),
            None => self,
        }
    }

    /// The packed 24-bit value (0 for [`ObjectId::NONE`]), as the id pass writes it.
    pub fn raw(self) -> u32 {
        self.0
    }

    /// The id a packed value stands for; values that no [`ObjectId::new`] makes read as `NONE`.
    pub fn from_raw(raw: u32) -> ObjectId {
        let id = ObjectId(raw & 0x00ff_ffff);
        if id.split().is_some() {
            id
        } else {
            ObjectId::NONE
        }
    }

    /// Group, index and part; `None` for [`ObjectId::NONE`].
    pub fn split(self) -> Option<(Group, usize, Part)> {
        if self.0 & VALID == 0 {
            return None;
        }
        let group = match (self.0 >> GROUP_SHIFT) & 3 {
            0 => Group::Object,
            1 => Group::Asset,
            2 => Group::Robot,
            _ => Group::Scenery,
        };
        let part = match self.0 & ((1 << PART_BITS) - 1) {
            0 => Part::Body,
            1 => Part::Liquid,
            2 => Part::Stain,
            _ => return None,
        };
        let index = ((self.0 >> PART_BITS) & ((1 << INDEX_BITS) - 1)) as usize;
        Some((group, index, part))
    }

    /// True when this id is some part of the same thing as `other` (same group and index).
    pub fn same_thing(self, other: ObjectId) -> bool {
        match (self.split(), other.split()) {
            (Some((g, i, _)), Some((h, j, _))) => g == h && i == j,
            _ => false,
        }
    }

    /// The part, if this is an id at all.
    pub fn part(self) -> Option<Part> {
        self.split().map(|(_, _, p)| p)
    }
}

/// A rendered id image: one [`ObjectId`] per pixel, rows top to bottom, aligned with the colour image of
/// the same scene, camera and size.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct IdImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height` ids.
    pub ids: Vec<ObjectId>,
}

impl IdImage {
    /// Decodes the RGBA8 bytes the id pass read back (red = low byte, blue = high byte of the id).
    pub fn from_rgba(width: u32, height: u32, rgba: &[u8]) -> IdImage {
        let ids = rgba
            .chunks_exact(4)
            .map(|p| ObjectId::from_raw(p[0] as u32 | (p[1] as u32) << 8 | (p[2] as u32) << 16))
            .collect();
        IdImage { width, height, ids }
    }

    /// The id at pixel `(x, y)`, `NONE` outside the image.
    pub fn at(&self, x: u32, y: u32) -> ObjectId {
        if x >= self.width || y >= self.height {
            return ObjectId::NONE;
        }
        self.ids
            .get((y * self.width + x) as usize)
            .copied()
            .unwrap_or_default()
    }

    /// How many pixels satisfy `keep`.
    pub fn count(&self, keep: impl Fn(ObjectId) -> bool) -> usize {
        self.ids.iter().filter(|&&id| keep(id)).count()
    }

    /// How many pixels show any part of the thing `id` belongs to.
    pub fn count_thing(&self, id: ObjectId) -> usize {
        self.count(|p| p.same_thing(id))
    }

    /// The pixel bounding box `(x0, y0, x1, y1)` (inclusive) of the pixels satisfying `keep`, if any.
    pub fn bounds(&self, keep: impl Fn(ObjectId) -> bool) -> Option<(u32, u32, u32, u32)> {
        let mut b: Option<(u32, u32, u32, u32)> = None;
        for (i, &id) in self.ids.iter().enumerate() {
            if keep(id) {
                let (x, y) = (i as u32 % self.width.max(1), i as u32 / self.width.max(1));
                b = Some(match b {
                    None => (x, y, x, y),
                    Some((x0, y0, x1, y1)) => (x0.min(x), y0.min(y), x1.max(x), y1.max(y)),
                });
            }
        }
        b
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_round_trip_through_their_packed_form() {
        for group in [Group::Object, Group::Asset, Group::Robot, Group::Scenery] {
            for part in [Part::Body, Part::Liquid, Part::Stain] {
                for index in [0, 1, 7, 65535] {
                    let id = ObjectId::new(group, index, part);
                    assert_ne!(id, ObjectId::NONE);
                    assert!(id.raw() < 1 << 24);
                    assert_eq!(ObjectId::from_raw(id.raw()), id);
                    assert_eq!(id.split(), Some((group, index, part)));
                }
            }
        }
        assert_eq!(ObjectId::from_raw(0), ObjectId::NONE);
        assert_eq!(ObjectId::NONE.split(), None);
        // A part number no id uses reads as nothing rather than as a wrong part.
        assert_eq!(ObjectId::from_raw(VALID | 9), ObjectId::NONE);
    }

    #[test]
    fn parts_of_one_thing_are_the_same_thing_and_others_are_not() {
        let cup = ObjectId::object(3);
        assert!(cup.with_part(Part::Liquid).same_thing(cup));
        assert!(!cup.same_thing(ObjectId::object(4)));
        assert!(!cup.same_thing(ObjectId::new(Group::Asset, 3, Part::Body)));
        assert!(!ObjectId::NONE.same_thing(ObjectId::NONE));
    }

    #[test]
    fn an_id_image_decodes_bytes_and_counts_pixels() {
        let a = ObjectId::object(1).raw();
        let bytes: Vec<u8> = [a, 0, a, 0]
            .iter()
            .flat_map(|v| [*v as u8, (*v >> 8) as u8, (*v >> 16) as u8, 255])
            .collect();
        let img = IdImage::from_rgba(2, 2, &bytes);
        assert_eq!(img.count_thing(ObjectId::object(1)), 2);
        assert_eq!(img.at(0, 1), ObjectId::object(1));
        assert_eq!(img.at(1, 1), ObjectId::NONE);
        assert_eq!(img.at(5, 5), ObjectId::NONE);
        assert_eq!(img.bounds(|id| id != ObjectId::NONE), Some((0, 0, 0, 1)));
    }
}
