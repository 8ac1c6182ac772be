//! The render pipelines and bind group layouts of a [`super::Renderer`], built once per colour format and
//! sample count, and the vertex layouts they share.

use super::frame::{Globals, Instance};
use super::mesh::Vertex;
use super::shadow::ShadowMap;

/// The depth format every target of this renderer uses.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// The colour format of id-pass targets: the 24-bit [`super::ObjectId`] in red (low byte), green and blue,
/// single-sampled (ids must not be blended at edges).
pub const ID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Everything a renderer draws with.
pub(crate) struct Pipelines {
    /// Binds the uniform block alone (the shadow pass).
    pub uniform_layout: wgpu::BindGroupLayout,
    /// Binds the uniform block, the shadow map and its comparison sampler (the main pass).
    pub globals_layout: wgpu::BindGroupLayout,
    pub shadow: ShadowMap,
    pub opaque: wgpu::RenderPipeline,
    pub translucent: wgpu::RenderPipeline,
    pub outline: wgpu::RenderPipeline,
    pub sky: wgpu::RenderPipeline,
    /// The id pass: every primitive (translucent ones too, where they cover enough) writes its object id
    /// into an [`ID_FORMAT`] target, depth-tested, single-sampled.
    pub ids: wgpu::RenderPipeline,
}

impl Pipelines {
    /// Compiles the shader and builds every pipeline for `color_format` with `sample_count` samples.
    pub fn new(
        device: &wgpu::Device,
        color_format: wgpu::TextureFormat,
        sample_count: u32,
    ) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("render scene shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("shader.wgsl").into()),
        });
        let uniform_entry = wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: false,
                min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<Globals>() as u64),
            },
            count: None,
        };
        let uniform_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render uniforms"),
            entries: &[uniform_entry],
        });
        let globals_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("render globals"),
            entries: &[
                uniform_entry,
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
            ],
        });
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("render layout"),
            bind_group_layouts: &[Some(&globals_layout)],
            immediate_size: 0,
        });
        let target = Target {
            layout: &layout,
            shader: &shader,
            format: color_format,
            samples: sample_count,
        };
        let opaque = mesh_pipeline(device, &target, Kind::Opaque);
        let translucent = mesh_pipeline(device, &target, Kind::Translucent);
        let outline = mesh_pipeline(device, &target, Kind::Outline);
        let sky = sky_pipeline(device, &target);
        let shadow = ShadowMap::new(device, &shader, &uniform_layout);
        let ids = id_pipeline(device, &shader, &uniform_layout);
        Self {
            uniform_layout,
            globals_layout,
            shadow,
            opaque,
            translucent,
            outline,
            sky,
            ids,
        }
    }
}

const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32];
const INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 10] = wgpu::vertex_attr_array![
    3 => Float32x4, 4 => Float32x4, 5 => Float32x4, 6 => Float32x4,
    7 => Float32x4, 8 => Float32x4, 9 => Float32x4,
    10 => Float32x4, 11 => Float32x4, 12 => Float32x4,
];

/// The two vertex buffers of every mesh draw: unit mesh vertices, then per-instance records.
pub(crate) fn vertex_buffers() -> [Option<wgpu::VertexBufferLayout<'static>>; 2] {
    [
        Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Vertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &VERTEX_ATTRIBUTES,
        }),
        Some(wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<Instance>() as u64,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &INSTANCE_ATTRIBUTES,
        }),
    ]
}

/// What every pipeline of one renderer shares.
struct Target<'a> {
    layout: &'a wgpu::PipelineLayout,
    shader: &'a wgpu::ShaderModule,
    format: wgpu::TextureFormat,
    samples: u32,
}

impl Target<'_> {
    fn multisample(&self) -> wgpu::MultisampleState {
        wgpu::MultisampleState {
            count: self.samples,
            ..Default::default()
        }
    }
}

/// The three ways instances are drawn.
#[derive(Clone, Copy, PartialEq)]
enum Kind {
    /// Lit, depth-tested and written, back faces culled.
    Opaque,
    /// Lit, alpha-blended, depth-tested but not written.
    Translucent,
    /// The highlight rim: front faces culled, pushed outwards, flat colour.
    Outline,
}

fn mesh_pipeline(device: &wgpu::Device, t: &Target, kind: Kind) -> wgpu::RenderPipeline {
    let shader = t.shader;
    let (label, vs, fs) = match kind {
        Kind::Opaque => ("render opaque", "vs_main", "fs_main"),
        Kind::Translucent => ("render translucent", "vs_main", "fs_main"),
        Kind::Outline => ("render outline", "vs_outline", "fs_outline"),
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(t.layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some(vs),
            compilation_options: Default::default(),
            buffers: &vertex_buffers(),
        },
        // Back faces are culled for translucent primitives too: one blended layer each, in sorted order.
        primitive: wgpu::PrimitiveState {
            cull_mode: Some(if kind == Kind::Outline {
                wgpu::Face::Front
            } else {
                wgpu::Face::Back
            }),
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(kind != Kind::Translucent),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: t.multisample(),
        fragment: Some(wgpu::FragmentState {
            module: shader,
            entry_point: Some(fs),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: t.format,
                blend: (kind == Kind::Translucent).then_some(wgpu::BlendState::ALPHA_BLENDING),
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

fn sky_pipeline(device: &wgpu::Device, t: &Target) -> wgpu::RenderPipeline {
    let shader = t.shader;
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("render background"),
        layout: Some(t.layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some("vs_sky"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(false),
            depth_compare: Some(wgpu::CompareFunction::LessEqual),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: t.multisample(),
        fragment: Some(wgpu::FragmentState {
            module: shader,
            entry_point: Some("fs_sky"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: t.format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}

fn id_pipeline(
    device: &wgpu::Device,
    shader: &wgpu::ShaderModule,
    uniform_layout: &wgpu::BindGroupLayout,
) -> wgpu::RenderPipeline {
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("render ids layout"),
        bind_group_layouts: &[Some(uniform_layout)],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("render ids"),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some("vs_id"),
            compilation_options: Default::default(),
            buffers: &vertex_buffers(),
        },
        primitive: wgpu::PrimitiveState {
            cull_mode: Some(wgpu::Face::Back),
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: shader,
            entry_point: Some("fs_id"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: ID_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}
