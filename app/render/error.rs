//! [`RenderError`]: everything that can go wrong creating a device, reading pixels back or writing PNGs.

use std::fmt;

/// Why a render, readback or PNG operation failed.
#[derive(Debug)]
pub enum RenderError {
    /// No adapter at all: neither a GPU nor a software renderer (install mesa-vulkan-drivers for lavapipe).
    NoAdapter(String),
    /// An adapter was found but refused to create a device.
    Device(String),
    /// The texture's format cannot be read back as RGBA8.
    UnsupportedFormat(String),
    /// Mapping the readback buffer failed.
    Readback(String),
    /// An image size of zero, or pixel data whose length does not match the size.
    BadImage(String),
    /// PNG encoding failed.
    Png(String),
    /// Writing a file failed.
    Io(std::io::Error),
}

impl fmt::Display for RenderError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RenderError::NoAdapter(detail) => write!(
                f,
                "no GPU or software renderer found: install mesa-vulkan-drivers ({detail})"
            ),
            RenderError::Device(e) => write!(f, "could not create a wgpu device: {e}"),
            RenderError::UnsupportedFormat(format) => {
                write!(f, "cannot read back a texture of format {format} as RGBA8")
            }
            RenderError::Readback(e) => write!(f, "reading the rendered image back failed: {e}"),
            RenderError::BadImage(e) => write!(f, "bad image: {e}"),
            RenderError::Png(e) => write!(f, "PNG encoding failed: {e}"),
            RenderError::Io(e) => write!(f, "writing the image failed: {e}"),
        }
    }
}

impl std::error::Error for RenderError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RenderError::Io(e) => Some(e),
            _ => None,
        }
    }
}

impl From<std::io::Error> for RenderError {
    fn from(e: std::io::Error) -> Self {
        RenderError::Io(e)
    }
}
