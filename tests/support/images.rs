//! Reading the head-camera images the program sends to the model, and a pixel classifier that answers the
//! cafe scene's visual checks from them (the stand-in for a VLM in the full-loop tests).
//!
//! The images are real renders of `scenes/cafe` (512x384 RGBA PNG). Measured on them (8-bit sRGB values):
//!
//! - table top, lit: about (205,165,129) (B/R 0.63, G/R 0.80); its shadows and the front face keep the
//!   table's hue while getting darker: cup shadows down to (59,43,28) (B/R 0.47, G/R 0.73), the front face
//!   (90,60,40)-ish at B/R 0.48, G/R 0.74;
//! - coffee in a cup: (54,34,18), (52,33,17) (B/R 0.33, G/R 0.63), far more saturated than any table shadow:
//!   across all renders of a run no table pixel has B/R below 0.47 or G/R below 0.72;
//! - cups [0.85,0.85,0.82] lit and shaded: neutral greys, the inside (92,93,96), the body (128,129,133),
//!   the rim (249,248,246);
//! - the gripper fingers: saturated blue (117,189,235); the wrist dark grey (68,72,72);
//! - the floor: beige and white tiles, never between two table pixels of the same row.
//!
//! Classifier evidence on one run (see `tests/vlm_loop.rs`): the table view before anything was taken has
//! two grey blobs of 2919 and 2722 pixels inside the table, one blob of 2809 after the first cup, and only
//! specks of at most 5 pixels (along the gripper at the image edge) once both are gone; the held cup with
//! coffee shows 48 coffee pixels next to the gripper (the finger hides part of the surface), the held empty
//! (stained) cup 0.

use std::io::Cursor;

/// An 8-bit RGB image.
#[derive(Debug, Clone, PartialEq)]
pub struct Image {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Row-major pixels.
    pub px: Vec<[u8; 3]>,
}

impl Image {
    /// The pixel at column `x`, row `y`.
    pub fn at(&self, x: usize, y: usize) -> [u8; 3] {
        self.px[y * self.width + x]
    }
}

/// Decodes standard base64 (with or without `=` padding); whitespace is not allowed.
pub fn base64_decode(s: &str) -> Result<Vec<u8>, String> {
    fn value(c: u8) -> Option<u32> {
        match c {
            b'A'..=b'Z' => Some(u32::from(c - b'A')),
            b'a'..=b'z' => Some(u32::from(c - b'a') + 26),
            b'0'..=b'9' => Some(u32::from(c - b'0') + 52),
            b'+' => Some(62),
            b'/' => Some(63),
            _ => None,
        }
    }
    let body = s.trim_end_matches('=');
    if s.len() - body.len() > 2 {
        return Err("too much padding".into());
    }
    let mut out = Vec::with_capacity(body.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for (i, c) in body.bytes().enumerate() {
        let v = value(c).ok_or_else(|| format!("not base64 at byte {i}: {:?}", c as char))?;
        acc = (acc << 6) | v;
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    if bits >= 6 {
        return Err("truncated base64".into());
    }
    Ok(out)
}

/// Decodes a PNG (8-bit RGB or RGBA; alpha dropped).
pub fn decode_png(bytes: &[u8]) -> Result<Image, String> {
    if !bytes.starts_with(b"\x89PNG\r\n\x1a\n") {
        return Err("not a PNG (no signature)".into());
    }
    let mut decoder = png::Decoder::new(Cursor::new(bytes));
    decoder.set_transformations(png::Transformations::EXPAND | png::Transformations::STRIP_16);
    let mut reader = decoder.read_info().map_err(|e| e.to_string())?;
    let size = reader
        .output_buffer_size()
        .ok_or("the PNG is too large to decode")?;
    let mut buf = vec![0; size];
    let info = reader.next_frame(&mut buf).map_err(|e| e.to_string())?;
    let channels = match info.color_type {
        png::ColorType::Rgb => 3,
        png::ColorType::Rgba => 4,
        other => return Err(format!("unexpected PNG colour type {other:?}")),
    };
    let (w, h) = (info.width as usize, info.height as usize);
    let mut px = Vec::with_capacity(w * h);
    for y in 0..h {
        let row = &buf[y * info.line_size..y * info.line_size + w * channels];
        px.extend(row.chunks_exact(channels).map(|c| [c[0], c[1], c[2]]));
    }
    Ok(Image {
        width: w,
        height: h,
        px,
    })
}

/// Decodes a `data:image/png;base64,...` URL to its PNG bytes.
pub fn png_of_data_url(url: &str) -> Result<Vec<u8>, String> {
    let payload = url
        .strip_prefix("data:image/png;base64,")
        .ok_or_else(|| format!("not a PNG data URL: {}", &url[..url.len().min(40)]))?;
    base64_decode(payload)
}

/// Table top, its shadows and its front face: a warm brown whose blue and green stay in the table's
/// proportions to red (see the module docs).
pub fn is_table(p: [u8; 3]) -> bool {
    let [r, g, b] = p.map(u32::from);
    r >= 40
        && r > g
        && g > b
        && b * 100 >= 42 * r
        && b * 100 <= 75 * r
        && g * 100 >= 68 * r
        && g * 100 <= 88 * r
}

/// Coffee: very dark and much more saturated than any table shadow (B/R at most 0.40, G/R at most 0.70).
pub fn is_coffee(p: [u8; 3]) -> bool {
    let [r, g, b] = p.map(u32::from);
    (30..=100).contains(&r) && r > g && g > b && b * 100 <= 40 * r && g * 100 <= 70 * r
}

/// A cup's grey-white: neutral (channels within 16 of each other) and not dark (at least 80).
pub fn is_cup_grey(p: [u8; 3]) -> bool {
    let lo = p.iter().min().copied().unwrap_or(0);
    let hi = p.iter().max().copied().unwrap_or(0);
    hi - lo <= 16 && lo >= 80
}

/// The gripper's fingers: saturated blue.
pub fn is_gripper(p: [u8; 3]) -> bool {
    let [r, g, b] = p.map(u32::from);
    b >= 150 && b >= r + 60 && b > g
}

/// A connected group of pixels: how many and their bounding box (inclusive).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Blob {
    /// Pixel count.
    pub pixels: usize,
    /// Leftmost column.
    pub x0: usize,
    /// Rightmost column.
    pub x1: usize,
    /// Top row.
    pub y0: usize,
    /// Bottom row.
    pub y1: usize,
}

/// Blobs at least this large inside the table are cups (a cup covers about 2700-2900 pixels in the table
/// view; the largest speck that is not a cup has 5).
pub const MIN_CUP_BLOB: usize = 300;

/// A grey pixel counts as on the table when table pixels lie within this many columns on both its sides.
pub const ENCLOSURE: usize = 120;

/// What the table view shows: the table pixels and the grey-white blobs enclosed by the table, largest
/// first.
#[derive(Debug, Clone, PartialEq)]
pub struct TableView {
    /// Pixels of the table's colour (with shadows and front face).
    pub table_pixels: usize,
    /// Connected groups of cup-grey pixels with table on both sides in their rows, largest first.
    pub blobs: Vec<Blob>,
}

impl TableView {
    /// The blobs large enough to be cups.
    pub fn cups(&self) -> Vec<Blob> {
        self.blobs
            .iter()
            .copied()
            .filter(|b| b.pixels >= MIN_CUP_BLOB)
            .collect()
    }
}

/// Finds grey-white blobs inside the table region: in every row where the table spans at least a quarter
/// of the width, a cup-grey pixel is inside when table pixels lie within [`ENCLOSURE`] columns to its left
/// and to its right; inside pixels are grouped 4-connected.
pub fn table_view(img: &Image) -> TableView {
    let (w, h) = (img.width, img.height);
    let mut inside = vec![false; w * h];
    let mut table_pixels = 0;
    for y in 0..h {
        let table: Vec<bool> = (0..w).map(|x| is_table(img.at(x, y))).collect();
        let n = table.iter().filter(|&&t| t).count();
        table_pixels += n;
        if n < w / 4 {
            continue;
        }
        // Nearest table pixel at or left of x, and at or right of x.
        let mut left = vec![None; w];
        let mut last = None;
        for x in 0..w {
            if table[x] {
                last = Some(x);
            }
            left[x] = last;
        }
        let mut right = vec![None; w];
        let mut next = None;
        for x in (0..w).rev() {
            if table[x] {
                next = Some(x);
            }
            right[x] = next;
        }
        for x in 1..w.saturating_sub(1) {
            if !is_cup_grey(img.at(x, y)) {
                continue;
            }
            let l = left[x - 1].is_some_and(|l| x - l <= ENCLOSURE);
            let r = right[x + 1].is_some_and(|r| r - x <= ENCLOSURE);
            inside[y * w + x] = l && r;
        }
    }
    let mut seen = vec![false; w * h];
    let mut blobs = Vec::new();
    for start in 0..w * h {
        if !inside[start] || seen[start] {
            continue;
        }
        seen[start] = true;
        let mut stack = vec![start];
        let mut b = Blob {
            pixels: 0,
            x0: usize::MAX,
            x1: 0,
            y0: usize::MAX,
            y1: 0,
        };
        while let Some(i) = stack.pop() {
            let (x, y) = (i % w, i / w);
            b.pixels += 1;
            b.x0 = b.x0.min(x);
            b.x1 = b.x1.max(x);
            b.y0 = b.y0.min(y);
            b.y1 = b.y1.max(y);
            let mut push = |j: usize| {
                if inside[j] && !seen[j] {
                    seen[j] = true;
                    stack.push(j);
                }
            };
            if x > 0 {
                push(i - 1);
            }
            if x + 1 < w {
                push(i + 1);
            }
            if y > 0 {
                push(i - w);
            }
            if y + 1 < h {
                push(i + w);
            }
        }
        blobs.push(b);
    }
    blobs.sort_by_key(|b| std::cmp::Reverse(b.pixels));
    TableView {
        table_pixels,
        blobs,
    }
}

/// The held cup is looked for within this many pixels around the gripper's fingers.
pub const HELD_MARGIN: usize = 60;

/// At least this many coffee pixels in the held-cup region mean the cup holds liquid (measured: 48 with
/// coffee, 0 without).
pub const MIN_COFFEE: usize = 12;

/// What the view around the gripper shows.
#[derive(Debug, Clone, PartialEq)]
pub struct HeldView {
    /// The region searched: the fingers' bounding box grown by [`HELD_MARGIN`] (x0, x1, y0, y1), if the
    /// fingers are in view.
    pub region: Option<(usize, usize, usize, usize)>,
    /// Gripper-blue pixels in the image.
    pub gripper_pixels: usize,
    /// Cup-grey pixels in the region.
    pub cup_pixels: usize,
    /// Coffee pixels in the region.
    pub coffee_pixels: usize,
}

/// Looks at the cup in the gripper: counts cup-grey and coffee pixels around the gripper's fingers.
pub fn held_view(img: &Image) -> HeldView {
    let (w, h) = (img.width, img.height);
    let mut bbox: Option<(usize, usize, usize, usize)> = None;
    let mut gripper_pixels = 0;
    for y in 0..h {
        for x in 0..w {
            if is_gripper(img.at(x, y)) {
                gripper_pixels += 1;
                bbox = Some(match bbox {
                    None => (x, x, y, y),
                    Some((a, b, c, d)) => (a.min(x), b.max(x), c.min(y), d.max(y)),
                });
            }
        }
    }
    let region = bbox.map(|(x0, x1, y0, y1)| {
        (
            x0.saturating_sub(HELD_MARGIN),
            (x1 + HELD_MARGIN).min(w - 1),
            y0.saturating_sub(HELD_MARGIN),
            (y1 + HELD_MARGIN).min(h - 1),
        )
    });
    let (mut cup_pixels, mut coffee_pixels) = (0, 0);
    if let Some((x0, x1, y0, y1)) = region {
        for y in y0..=y1 {
            for x in x0..=x1 {
                let p = img.at(x, y);
                cup_pixels += usize::from(is_cup_grey(p));
                coffee_pixels += usize::from(is_coffee(p));
            }
        }
    }
    HeldView {
        region,
        gripper_pixels,
        cup_pixels,
        coffee_pixels,
    }
}
