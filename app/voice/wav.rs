//! WAV in memory with hound: 16-bit PCM mono for uploads, any PCM or float WAV (any channel count) read
//! back to a mono [`AudioClip`] for playback. Also a small resampler, so uploads can go at 16 kHz.

use super::{AudioClip, VoiceError};
use std::borrow::Cow;
use std::io::Cursor;

/// The sample rate of transcription uploads. Whisper-style models work at 16 kHz internally, so sending
/// more only makes the upload bigger: a 60 s recording at 16 kHz, 16-bit mono is about 1.9 MB (at a
/// device's 48 kHz it would be 5.8 MB), well below the usual 25 MB upload limit.
pub const TRANSCRIBE_SAMPLE_RATE: u32 = 16_000;

/// Encodes a clip as a 16-bit PCM mono WAV file at the clip's own sample rate. Samples are clamped to
/// `-1.0..=1.0`; non-finite samples become silence.
pub fn encode_wav(clip: &AudioClip) -> Result<Vec<u8>, VoiceError> {
    if clip.sample_rate == 0 {
        return Err(VoiceError::Wav("the sample rate is 0".into()));
    }
    // A WAV file's data length is a 32-bit byte count (and far longer than any recording kept here).
    if clip.samples.len() > (u32::MAX as usize - 64) / 2 {
        return Err(VoiceError::Wav(format!(
            "{} samples are too many for one WAV file",
            clip.samples.len()
        )));
    }
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: clip.sample_rate,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut cursor = Cursor::new(Vec::with_capacity(44 + clip.samples.len() * 2));
    {
        let mut w = hound::WavWriter::new(&mut cursor, spec)
            .map_err(|e| VoiceError::Wav(format!("cannot write the WAV header: {e}")))?;
        let mut i16w = w.get_i16_writer(clip.samples.len() as u32);
        for &s in &clip.samples {
            let s = if s.is_finite() {
                s.clamp(-1.0, 1.0)
            } else {
                0.0
            };
            i16w.write_sample((s * f32::from(i16::MAX)).round() as i16);
        }
        i16w.flush()
            .map_err(|e| VoiceError::Wav(format!("cannot write the samples: {e}")))?;
        w.finalize()
            .map_err(|e| VoiceError::Wav(format!("cannot finish the WAV file: {e}")))?;
    }
    Ok(cursor.into_inner())
}

/// The WAV file sent for transcription: the clip resampled down to [`TRANSCRIBE_SAMPLE_RATE`] when it is
/// recorded faster (a slower clip keeps its rate), then [`encode_wav`].
pub fn transcription_wav(clip: &AudioClip) -> Result<Vec<u8>, VoiceError> {
    if clip.sample_rate > TRANSCRIBE_SAMPLE_RATE {
        let samples = resample(&clip.samples, clip.sample_rate, TRANSCRIBE_SAMPLE_RATE);
        encode_wav(&AudioClip::new(samples, TRANSCRIBE_SAMPLE_RATE))
    } else {
        encode_wav(clip)
    }
}

/// Resamples mono audio from `from` Hz to `to` Hz. Going down, each output sample is the mean of the input
/// samples it covers (a box filter: enough against aliasing for speech); going up, linear interpolation.
/// A rate of 0 or equal rates return the samples unchanged.
pub fn resample(samples: &[f32], from: u32, to: u32) -> Vec<f32> {
    if from == 0 || to == 0 || from == to || samples.is_empty() {
        return samples.to_vec();
    }
    let ratio = f64::from(from) / f64::from(to);
    let out_len = ((samples.len() as f64) / ratio).floor().max(1.0) as usize;
    let mut out = Vec::with_capacity(out_len);
    let last = samples.len() - 1;
    if from > to {
        for i in 0..out_len {
            let a = (((i as f64) * ratio) as usize).min(last);
            let b = ((((i + 1) as f64) * ratio) as usize).clamp(a + 1, samples.len());
            let block = &samples[a..b];
            let sum: f32 = block.iter().filter(|s| s.is_finite()).sum();
            out.push(sum / block.len() as f32);
        }
    } else {
        for i in 0..out_len {
            let x = (i as f64) * ratio;
            let a = (x.floor() as usize).min(last);
            let b = (a + 1).min(last);
            let t = (x - a as f64) as f32;
            out.push(samples[a] * (1.0 - t) + samples[b] * t);
        }
    }
    out
}

/// Decodes a WAV file (8/16/24/32-bit integer PCM or 32-bit float, any channel count) into a mono clip at
/// the file's sample rate; channels are averaged. Streamed WAV whose header gives an unknown or too large
/// data length (servers that write the header before they know the length) is read up to the end of the
/// bytes; a file cut off mid-sample keeps the whole samples before the cut.
pub fn decode_wav(bytes: &[u8]) -> Result<AudioClip, VoiceError> {
    let fixed = repair_lengths(bytes);
    let reader = hound::WavReader::new(Cursor::new(fixed.as_ref()))
        .map_err(|e| VoiceError::Wav(e.to_string()))?;
    let spec = reader.spec();
    if spec.channels == 0 || spec.sample_rate == 0 {
        return Err(VoiceError::Wav(format!(
            "{} channels at {} Hz",
            spec.channels, spec.sample_rate
        )));
    }
    let interleaved: Vec<f32> = match (spec.sample_format, spec.bits_per_sample) {
        (hound::SampleFormat::Float, 32) => collect(reader.into_samples::<f32>(), |s| s)?,
        (hound::SampleFormat::Int, bits @ 1..=32) => {
            let scale = 1.0 / (1u64 << (bits - 1)) as f64;
            collect(reader.into_samples::<i32>(), |s| {
                (f64::from(s) * scale) as f32
            })?
        }
        (format, bits) => {
            return Err(VoiceError::Wav(format!(
                "unsupported sample format: {bits}-bit {}",
                match format {
                    hound::SampleFormat::Float => "float",
                    hound::SampleFormat::Int => "integer",
                }
            )))
        }
    };
    let channels = usize::from(spec.channels);
    let samples = interleaved
        .chunks_exact(channels)
        .map(|frame| frame.iter().sum::<f32>() / channels as f32)
        .collect();
    Ok(AudioClip::new(samples, spec.sample_rate))
}

/// Reads samples until the data ends; an error before the first sample is an error, a cut-off tail is
/// not (streamed replies may end mid-sample).
fn collect<S, I>(samples: I, convert: impl Fn(S) -> f32) -> Result<Vec<f32>, VoiceError>
where
    I: Iterator<Item = hound::Result<S>>,
{
    let mut out = Vec::new();
    for s in samples {
        match s {
            Ok(v) => {
                let v = convert(v);
                out.push(if v.is_finite() {
                    v.clamp(-1.0, 1.0)
                } else {
                    0.0
                });
            }
            Err(e) if out.is_empty() => return Err(VoiceError::Wav(e.to_string())),
            Err(_) => break,
        }
    }
    Ok(out)
}

fn le_u16(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes([*b.get(at)?, *b.get(at + 1)?]))
}

fn le_u32(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes([
        *b.get(at)?,
        *b.get(at + 1)?,
        *b.get(at + 2)?,
        *b.get(at + 3)?,
    ]))
}

/// Fixes the RIFF and `data` lengths of a streamed WAV file (written as `0xFFFFFFFF` or 0 before the
/// length was known, or longer than the bytes that arrived) so hound reads what is there. Anything that
/// does not look like RIFF/WAVE is returned unchanged for hound to reject with its own message.
fn repair_lengths(bytes: &[u8]) -> Cow<'_, [u8]> {
    if bytes.len() < 12 || &bytes[0..4] != b"RIFF" || &bytes[8..12] != b"WAVE" {
        return Cow::Borrowed(bytes);
    }
    let mut pos = 12usize;
    let mut block_align = 1usize;
    while pos + 8 <= bytes.len() {
        let id = &bytes[pos..pos + 4];
        let Some(len) = le_u32(bytes, pos + 4) else {
            break;
        };
        let body = pos + 8;
        if id == b"fmt " {
            block_align = usize::from(le_u16(bytes, body + 12).unwrap_or(1)).max(1);
        }
        if id == b"data" {
            let available = bytes.len() - body;
            let want = if len == 0 || u64::from(len) > available as u64 {
                available
            } else {
                len as usize
            };
            let new_len = want - want % block_align;
            if u64::from(len) == new_len as u64 {
                return Cow::Borrowed(bytes);
            }
            let mut fixed = bytes[..body + new_len].to_vec();
            let data_len = u32::try_from(new_len).unwrap_or(u32::MAX);
            fixed[pos + 4..pos + 8].copy_from_slice(&data_len.to_le_bytes());
            let riff = u32::try_from(fixed.len() - 8).unwrap_or(u32::MAX);
            fixed[4..8].copy_from_slice(&riff.to_le_bytes());
            return Cow::Owned(fixed);
        }
        // Chunks are padded to an even length.
        let next = body
            .saturating_add(len as usize)
            .saturating_add(len as usize & 1);
        if next <= pos {
            break;
        }
        pos = next;
    }
    Cow::Borrowed(bytes)
}
