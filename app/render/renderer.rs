//! [`Renderer`]: pipelines and unit meshes created once, and the passes that draw a frame (sun shadow
//! map, then scene, outline, background and translucent primitives) into colour + depth views.

use wgpu::util::DeviceExt;

use super::camera::Camera;
use super::frame::{self, Batch, Instance};
use super::mesh::{unit_mesh, MeshKind};
use super::pipeline::Pipelines;
use super::scene::RenderScene;
use super::target::RenderTarget;

/// One unit mesh on the GPU.
struct GpuMesh {
    kind: MeshKind,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

/// Draws [`RenderScene`]s. Holds the pipelines, the unit meshes and a handle to the device; create it once
/// per device and colour format and keep it (in egui, in `callback_resources`).
pub struct Renderer {
    device: wgpu::Device,
    color_format: wgpu::TextureFormat,
    sample_count: u32,
    pipelines: Pipelines,
    meshes: Vec<GpuMesh>,
}

impl Renderer {
    /// Creates the pipelines for colour targets of `color_format` (normally `Rgba8Unorm`; with an sRGB format
    /// the shader leaves encoding to the hardware) and depth targets of [`super::DEPTH_FORMAT`], and uploads the
    /// unit meshes. Everything fits WebGL2's downlevel limits. Draws single-sampled; see
    /// [`Renderer::with_sample_count`] for anti-aliasing.
    pub fn new(device: &wgpu::Device, color_format: wgpu::TextureFormat) -> Self {
        Self::with_sample_count(device, color_format, 1)
    }

    /// Like [`Renderer::new`], drawing with `sample_count` samples per pixel (1, or 4 for MSAA, which every
    /// WebGPU and WebGL2 device supports for `Rgba8Unorm` and `Depth32Float`). With more than one sample,
    /// draw through [`Renderer::render_to`] with a matching [`RenderTarget`], or [`Renderer::render_resolved`].
    pub fn with_sample_count(
        device: &wgpu::Device,
        color_format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Self {
        let sample_count = sample_count.max(1);
        let pipelines = Pipelines::new(device, color_format, sample_count);
        let meshes = MeshKind::ALL
            .iter()
            .map(|&kind| {
                let data = unit_mesh(kind);
                GpuMesh {
                    kind,
                    vertices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("render mesh vertices"),
                        contents: bytemuck::cast_slice(&data.vertices),
                        usage: wgpu::BufferUsages::VERTEX,
                    }),
                    indices: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("render mesh indices"),
                        contents: bytemuck::cast_slice(&data.indices),
                        usage: wgpu::BufferUsages::INDEX,
                    }),
                    index_count: data.indices.len() as u32,
                }
            })
            .collect();
        Self {
            device: device.clone(),
            color_format,
            sample_count,
            pipelines,
            meshes,
        }
    }

    /// The colour format the pipelines were built for; targets must have it.
    pub fn color_format(&self) -> wgpu::TextureFormat {
        self.color_format
    }

    /// Samples per pixel the pipelines were built for; colour and depth views must have it.
    pub fn sample_count(&self) -> u32 {
        self.sample_count
    }

    /// Records into `encoder` the passes that clear `target` (colour) and `depth` and draw `scene` through
    /// `camera` (the first pass redraws the renderer's own sun shadow map). `size` is the pixel size of both
    /// views and sets the aspect ratio; the whole views are drawn. Both views must
    /// be single-sampled (a renderer from [`Renderer::new`]). The frame's data goes into fresh buffers, so
    /// several renders may share one encoder (e.g. several views in one egui frame); nothing is visible
    /// until the encoder is submitted.
    pub fn render(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        size: (u32, u32),
        scene: &RenderScene,
        camera: &Camera,
    ) {
        self.render_resolved(encoder, target, None, depth, size, scene, camera);
    }

    /// Renders into `target`, which must have been made with this renderer's colour format and sample
    /// count (see [`RenderTarget::for_renderer`]).
    pub fn render_to(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        scene: &RenderScene,
        camera: &Camera,
    ) {
        let (color, resolve) = match &target.multisampled {
            Some(ms) => (&ms.1, Some(&target.color_view)),
            None => (&target.color_view, None),
        };
        let depth = &target.depth_view;
        self.render_resolved(encoder, color, resolve, depth, target.size, scene, camera);
    }

    /// The general form of [`Renderer::render`]: draws into `color` (with this renderer's sample count)
    /// and, when `resolve` is given, resolves the multisampled result into that single-sampled view.
    #[allow(clippy::too_many_arguments)]
    pub fn render_resolved(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        color: &wgpu::TextureView,
        resolve: Option<&wgpu::TextureView>,
        depth: &wgpu::TextureView,
        size: (u32, u32),
        scene: &RenderScene,
        camera: &Camera,
    ) {
        let frame = frame::build(scene, camera, size, !self.color_format.is_srgb());
        let globals = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("render globals"),
                contents: bytemuck::bytes_of(&frame.globals),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("render globals"),
            layout: &self.pipelines.globals_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: globals.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(&self.pipelines.shadow.view),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: wgpu::BindingResource::Sampler(&self.pipelines.shadow.sampler),
                },
            ],
        });
        let instances = (!frame.instances.is_empty()).then(|| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("render instances"),
                    contents: bytemuck::cast_slice(&frame.instances),
                    usage: wgpu::BufferUsages::VERTEX,
                })
        });
        // The shadow pass always runs (clearing the map even when nothing casts) so the main pass never
        // samples stale or uninitialised depth.
        {
            let uniforms = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("render shadow uniforms"),
                layout: &self.pipelines.uniform_layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: globals.as_entire_binding(),
                }],
            });
            let mut pass = self.pipelines.shadow.begin_pass(encoder);
            if let (Some(instances), true) = (&instances, frame.shadows) {
                pass.set_pipeline(&self.pipelines.shadow.pipeline);
                pass.set_bind_group(0, &uniforms, &[]);
                self.draw_batches(&mut pass, instances, &frame.opaque);
            }
        }
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("render scene"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color,
                depth_slice: None,
                resolve_target: resolve,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    // Once resolved, the multisampled colour is not needed any more.
                    store: if resolve.is_some() {
                        wgpu::StoreOp::Discard
                    } else {
                        wgpu::StoreOp::Store
                    },
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &bind_group, &[]);
        if let Some(instances) = &instances {
            pass.set_pipeline(&self.pipelines.opaque);
            self.draw_batches(&mut pass, instances, &frame.opaque);
            pass.set_pipeline(&self.pipelines.outline);
            self.draw_batches(&mut pass, instances, &frame.outline);
        }
        pass.set_pipeline(&self.pipelines.sky);
        pass.draw(0..3, 0..1);
        if let Some(instances) = &instances {
            pass.set_pipeline(&self.pipelines.translucent);
            self.draw_batches(&mut pass, instances, &frame.translucent);
        }
    }

    /// Records the id pass: clears `target` (made with [`RenderTarget::for_ids`]) and draws `scene`
    /// through `camera` writing each primitive's [`super::ObjectId`] instead of a colour, depth-tested, so
    /// every pixel holds the id of the nearest primitive there (0 where only background shows). The
    /// geometry, camera and image size are those of the colour pass, so the ids line up with the picture.
    /// Translucent primitives and stains take their pixels only where they cover at least 30%.
    pub fn render_ids(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        scene: &RenderScene,
        camera: &Camera,
    ) {
        let frame = frame::build(scene, camera, target.size, false);
        let globals = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("render ids globals"),
                contents: bytemuck::bytes_of(&frame.globals),
                usage: wgpu::BufferUsages::UNIFORM,
            });
        let uniforms = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("render ids uniforms"),
            layout: &self.pipelines.uniform_layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: globals.as_entire_binding(),
            }],
        });
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("render ids"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target.color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth_view,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if frame.instances.is_empty() {
            return;
        }
        let instances = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("render ids instances"),
                contents: bytemuck::cast_slice(&frame.instances),
                usage: wgpu::BufferUsages::VERTEX,
            });
        pass.set_pipeline(&self.pipelines.ids);
        pass.set_bind_group(0, &uniforms, &[]);
        self.draw_batches(&mut pass, &instances, &frame.opaque);
        self.draw_batches(&mut pass, &instances, &frame.translucent);
    }

    /// Draws each batch, binding the instance buffer at the batch's offset, so no draw relies on a nonzero
    /// first instance (which downlevel backends support unevenly).
    fn draw_batches(
        &self,
        pass: &mut wgpu::RenderPass<'_>,
        instances: &wgpu::Buffer,
        batches: &[Batch],
    ) {
        let stride = std::mem::size_of::<Instance>() as u64;
        for batch in batches {
            let Some(mesh) = self.meshes.iter().find(|m| m.kind == batch.mesh) else {
                continue;
            };
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            let start = batch.first as u64 * stride;
            pass.set_vertex_buffer(
                1,
                instances.slice(start..start + batch.count as u64 * stride),
            );
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.index_count, 0, 0..batch.count);
        }
    }
}
