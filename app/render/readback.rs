//! [`Readback`]: copies a rendered colour texture back to the CPU as tightly packed RGBA8 rows, blocking
//! (native) or polled without blocking (web).

use std::sync::mpsc;

use super::RenderError;

/// A colour texture copy on its way to the CPU. Record it with [`Readback::copy`], submit the encoder, then
/// take the pixels with [`Readback::wait`] (native) or poll [`Readback::try_take`] on later frames (web).
pub struct Readback {
    buffer: wgpu::Buffer,
    size: (u32, u32),
    padded_row: u32,
    swap_red_blue: bool,
    mapped: Option<mpsc::Receiver<Result<(), wgpu::BufferAsyncError>>>,
}

impl Readback {
    /// Records into `encoder` a copy of mip 0 of `texture` (4-byte RGBA or BGRA, 8 bits per channel, with
    /// `COPY_SRC` usage) into a fresh buffer whose rows are padded to `COPY_BYTES_PER_ROW_ALIGNMENT`.
    pub fn copy(
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        texture: &wgpu::Texture,
    ) -> Result<Self, RenderError> {
        use wgpu::TextureFormat as F;
        let swap_red_blue = match texture.format() {
            F::Rgba8Unorm | F::Rgba8UnormSrgb => false,
            F::Bgra8Unorm | F::Bgra8UnormSrgb => true,
            other => return Err(RenderError::UnsupportedFormat(format!("{other:?}"))),
        };
        let size = (texture.width(), texture.height());
        let padded_row = padded_bytes_per_row(size.0);
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("render readback"),
            size: padded_row as u64 * size.1 as u64,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture,
                mip_level: 0,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded_row),
                    rows_per_image: Some(size.1),
                },
            },
            wgpu::Extent3d {
                width: size.0,
                height: size.1,
                depth_or_array_layers: 1,
            },
        );
        Ok(Self {
            buffer,
            size,
            padded_row,
            swap_red_blue,
            mapped: None,
        })
    }

    /// Width and height of the image in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// Asks for the buffer to be mapped. Call it only after the encoder holding the copy was submitted;
    /// [`Readback::try_take`] and [`Readback::wait`] call it themselves if needed.
    pub fn start_map(&mut self) {
        if self.mapped.is_none() {
            let (tx, rx) = mpsc::channel();
            self.buffer
                .slice(..)
                .map_async(wgpu::MapMode::Read, move |result| {
                    let _ = tx.send(result);
                });
            self.mapped = Some(rx);
        }
    }

    /// Without blocking: the RGBA8 pixels (rows top to bottom, `4 * width` bytes each) once the copy has
    /// landed, `None` while it has not. Call on later frames after the submit (e.g. once per egui frame);
    /// once it has returned `Some`, drop the readback.
    pub fn try_take(&mut self, device: &wgpu::Device) -> Option<Result<Vec<u8>, RenderError>> {
        self.start_map();
        let _ = device.poll(wgpu::PollType::Poll);
        let rx = self.mapped.as_ref()?;
        match rx.try_recv() {
            Ok(Ok(())) => Some(self.unpad()),
            Ok(Err(e)) => Some(Err(RenderError::Readback(e.to_string()))),
            Err(mpsc::TryRecvError::Empty) => None,
            Err(mpsc::TryRecvError::Disconnected) => Some(Err(RenderError::Readback(
                "the map request was dropped".into(),
            ))),
        }
    }

    /// Blocks until the copy has landed and returns the RGBA8 pixels (rows top to bottom). Native only: the
    /// web cannot block, use [`Readback::try_take`] there.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn wait(mut self, device: &wgpu::Device) -> Result<Vec<u8>, RenderError> {
        self.start_map();
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let received = self.mapped.take().map(|rx| rx.recv());
        match received {
            None => Err(RenderError::Readback("the buffer was never mapped".into())),
            Some(Ok(Ok(()))) => self.unpad(),
            Some(Ok(Err(e))) => Err(RenderError::Readback(e.to_string())),
            Some(Err(_)) => Err(RenderError::Readback("the map request was dropped".into())),
        }
    }

    /// Copies the mapped rows into a tight buffer and unmaps.
    fn unpad(&self) -> Result<Vec<u8>, RenderError> {
        let row = self.size.0 as usize * 4;
        let mut out = Vec::with_capacity(row * self.size.1 as usize);
        {
            let view = self
                .buffer
                .slice(..)
                .get_mapped_range()
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            for chunk in view.chunks(self.padded_row as usize) {
                out.extend_from_slice(&chunk[..row]);
            }
        }
        self.buffer.unmap();
        if self.swap_red_blue {
            for px in out.chunks_exact_mut(4) {
                px.swap(0, 2);
            }
        }
        Ok(out)
    }
}

/// Bytes per row of a `width`-pixel RGBA8 image padded to `COPY_BYTES_PER_ROW_ALIGNMENT`.
pub fn padded_bytes_per_row(width: u32) -> u32 {
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    (width * 4).div_ceil(align) * align
}
