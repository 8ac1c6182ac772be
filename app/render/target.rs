//! [`RenderTarget`]: a renderer-owned colour + depth texture pair of one size (plus a multisampled colour
//! texture when anti-aliasing), recreated when the size changes. The single-sampled colour texture can be
//! sampled (egui paint callback) and copied out (readback).

use super::pipeline::DEPTH_FORMAT;
use super::renderer::Renderer;

/// The textures one frame is rendered into: a single-sampled colour texture holding the finished image,
/// a [`DEPTH_FORMAT`] depth texture, and with MSAA a multisampled colour texture resolved into `color`.
pub struct RenderTarget {
    /// The finished image: render attachment (or resolve target), sampleable, copyable to a buffer.
    pub color: wgpu::Texture,
    /// A view of the whole colour texture.
    pub color_view: wgpu::TextureView,
    /// The depth texture, with the target's sample count (render attachment only).
    pub depth: wgpu::Texture,
    /// A view of the whole depth texture.
    pub depth_view: wgpu::TextureView,
    /// With more than one sample: the multisampled colour texture and its view, drawn into then resolved.
    pub multisampled: Option<(wgpu::Texture, wgpu::TextureView)>,
    /// Width and height in pixels.
    pub size: (u32, u32),
    /// Samples per pixel (1 without anti-aliasing).
    pub sample_count: u32,
}

impl RenderTarget {
    /// Creates a single-sampled target of `size` pixels (each side at least 1) with colour format `format`.
    pub fn new(device: &wgpu::Device, size: (u32, u32), format: wgpu::TextureFormat) -> Self {
        Self::with_sample_count(device, size, format, 1)
    }

    /// Creates a target for the id pass ([`Renderer::render_ids`]): [`super::ID_FORMAT`], single-sampled.
    pub fn for_ids(device: &wgpu::Device, size: (u32, u32)) -> Self {
        Self::with_sample_count(device, size, super::ID_FORMAT, 1)
    }

    /// Creates a target matching `renderer`'s colour format and sample count.
    pub fn for_renderer(device: &wgpu::Device, renderer: &Renderer, size: (u32, u32)) -> Self {
        Self::with_sample_count(
            device,
            size,
            renderer.color_format(),
            renderer.sample_count(),
        )
    }

    /// Creates a target of `size` pixels with `sample_count` samples per pixel (1 or 4).
    pub fn with_sample_count(
        device: &wgpu::Device,
        size: (u32, u32),
        format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Self {
        let size = (size.0.max(1), size.1.max(1));
        let sample_count = sample_count.max(1);
        let texture = |label, format, samples, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: size.0,
                    height: size.1,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: samples,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT;
        let color = texture(
            "render colour",
            format,
            1,
            attachment | wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC,
        );
        let depth = texture("render depth", DEPTH_FORMAT, sample_count, attachment);
        let multisampled = (sample_count > 1).then(|| {
            let t = texture("render colour msaa", format, sample_count, attachment);
            let view = t.create_view(&Default::default());
            (t, view)
        });
        Self {
            color_view: color.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            color,
            depth,
            multisampled,
            size,
            sample_count,
        }
    }

    /// Recreates the textures if `size` (clamped to at least 1x1) differs from the current one; returns true
    /// when it did, so a caller holding a bind group of the colour view knows to rebuild it.
    pub fn ensure_size(&mut self, device: &wgpu::Device, size: (u32, u32)) -> bool {
        let size = (size.0.max(1), size.1.max(1));
        if size == self.size {
            return false;
        }
        *self = Self::with_sample_count(device, size, self.color.format(), self.sample_count);
        true
    }
}
