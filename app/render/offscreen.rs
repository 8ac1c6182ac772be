//! [`OffscreenRenderer`] (native only): its own device, queue and [`Renderer`], rendering scenes to RGBA8
//! bytes without a window, for tests, screenshots and the robot's egocentric camera image.

use super::camera::Camera;
use super::ids::IdImage;
use super::readback::Readback;
use super::renderer::Renderer;
use super::scene::RenderScene;
use super::target::RenderTarget;
use super::RenderError;

/// The colour format offscreen renders use: the shader encodes sRGB itself, so bytes are PNG-ready.
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// Samples per pixel of offscreen renders: 4x MSAA, supported for the formats used on every device.
pub const OFFSCREEN_SAMPLES: u32 = 4;

/// A headless renderer that keeps its device, queue, pipelines and last render target, so repeated renders
/// (one per visual check) cost only the drawing. Renders are anti-aliased ([`OFFSCREEN_SAMPLES`]).
/// Creating one is slow (device start-up): share it.
pub struct OffscreenRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    renderer: Renderer,
    target: Option<RenderTarget>,
    id_target: Option<RenderTarget>,
    adapter_info: wgpu::AdapterInfo,
}

impl OffscreenRenderer {
    /// Opens any adapter wgpu can find (a GPU, or lavapipe on a machine without one), honouring
    /// `WGPU_BACKEND` and the other `WGPU_*` instance variables, with a device held to WebGL2 limits so what
    /// works here works on the web. Fails with [`RenderError::NoAdapter`] when there is no adapter at all.
    pub fn new() -> Result<Self, RenderError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self, RenderError> {
        let desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        let backends = desc.backends;
        let instance = wgpu::Instance::new(desc);
        let adapter = match instance
            .request_adapter(&wgpu::RequestAdapterOptions::default())
            .await
        {
            Ok(adapter) => adapter,
            Err(first) => match instance
                .enumerate_adapters(backends)
                .await
                .into_iter()
                .next()
            {
                Some(adapter) => adapter,
                None => return Err(RenderError::NoAdapter(first.to_string())),
            },
        };
        let limits = wgpu::Limits::downlevel_webgl2_defaults().using_resolution(adapter.limits());
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("bt-builder offscreen"),
                required_limits: limits,
                ..Default::default()
            })
            .await
            .map_err(|e| RenderError::Device(e.to_string()))?;
        let renderer = Renderer::with_sample_count(&device, OFFSCREEN_FORMAT, OFFSCREEN_SAMPLES);
        Ok(Self {
            adapter_info: adapter.get_info(),
            device,
            queue,
            renderer,
            target: None,
            id_target: None,
        })
    }

    /// Which adapter is in use (name, backend, device type), e.g. to log that lavapipe was picked.
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.adapter_info
    }

    /// The device, to share with other GPU work.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue of [`OffscreenRenderer::device`].
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// Renders `scene` through `camera` at `width` x `height` and returns the pixels as sRGB RGBA8, rows top
    /// to bottom, `width * height * 4` bytes. Blocks until the GPU is done.
    pub fn render(
        &mut self,
        scene: &RenderScene,
        camera: &Camera,
        width: u32,
        height: u32,
    ) -> Result<Vec<u8>, RenderError> {
        self.check_size(width, height)?;
        let size = (width, height);
        let target = match &mut self.target {
            Some(t) => {
                t.ensure_size(&self.device, size);
                t
            }
            None => self.target.insert(RenderTarget::for_renderer(
                &self.device,
                &self.renderer,
                size,
            )),
        };
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("offscreen render"),
            });
        self.renderer.render_to(&mut encoder, target, scene, camera);
        let readback = Readback::copy(&self.device, &mut encoder, &target.color)?;
        self.queue.submit([encoder.finish()]);
        readback.wait(&self.device)
    }

    /// Renders the id pass of `scene` through `camera` at `width` x `height`: which primitive's
    /// [`super::ObjectId`] each pixel of [`OffscreenRenderer::render`]'s image (same arguments) shows.
    /// Blocks until the GPU is done.
    pub fn render_ids(
        &mut self,
        scene: &RenderScene,
        camera: &Camera,
        width: u32,
        height: u32,
    ) -> Result<IdImage, RenderError> {
        self.check_size(width, height)?;
        let size = (width, height);
        let target = match &mut self.id_target {
            Some(t) => {
                t.ensure_size(&self.device, size);
                t
            }
            None => self
                .id_target
                .insert(RenderTarget::for_ids(&self.device, size)),
        };
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("offscreen ids"),
            });
        self.renderer
            .render_ids(&mut encoder, target, scene, camera);
        let readback = Readback::copy(&self.device, &mut encoder, &target.color)?;
        self.queue.submit([encoder.finish()]);
        let rgba = readback.wait(&self.device)?;
        Ok(IdImage::from_rgba(width, height, &rgba))
    }

    fn check_size(&self, width: u32, height: u32) -> Result<(), RenderError> {
        let max = self.device.limits().max_texture_dimension_2d;
        if width == 0 || height == 0 || width > max || height > max {
            return Err(RenderError::BadImage(format!(
                "cannot render {width}x{height}: each side must be 1..={max}"
            )));
        }
        Ok(())
    }
}

/// One-shot headless render: opens a device, renders `scene` through `camera` at `width` x `height`, and
/// returns sRGB RGBA8 bytes. Slow to start; keep an [`OffscreenRenderer`] for repeated renders.
pub fn render_to_rgba(
    scene: &RenderScene,
    camera: &Camera,
    width: u32,
    height: u32,
) -> Result<Vec<u8>, RenderError> {
    OffscreenRenderer::new()?.render(scene, camera, width, height)
}
