//! Writes pictures as a video: a GIF with the `image` crate, an MP4 (H.264) through an ffmpeg
//! program (`IMAGEIO_FFMPEG_EXE`, else `ffmpeg` on PATH), fed raw RGB frames on its standard input.

use super::Picture;
use image::codecs::gif::{GifEncoder, Repeat};
use image::{Delay, Frame, RgbaImage};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};

/// The GIF quantizer's speed (1 best .. 30 fastest): 10 keeps the colours of the marks.
const GIF_SPEED: i32 = 10;

/// The encoder behind a video file, chosen by its extension.
pub enum VideoWriter {
    Gif {
        encoder: Box<GifEncoder<BufWriter<File>>>,
        delay: Delay,
        size: (u32, u32),
    },
    Mp4 {
        child: Child,
        stdin: Option<ChildStdin>,
        size: (u32, u32),
        path: PathBuf,
    },
}

/// The ffmpeg program to use: `IMAGEIO_FFMPEG_EXE` (what imageio-ffmpeg also reads), else `ffmpeg`.
fn ffmpeg_program() -> PathBuf {
    std::env::var_os("IMAGEIO_FFMPEG_EXE")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("ffmpeg"))
}

impl VideoWriter {
    /// Opens `path` (`.gif` or `.mp4`) for `size` pictures at `fps` frames per second.
    pub fn create(path: &Path, size: (u32, u32), fps: f64) -> Result<VideoWriter, String> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(format!("video fps must be positive, got {fps}"));
        }
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("gif") => {
                let file = File::create(path)
                    .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
                let mut encoder = GifEncoder::new_with_speed(BufWriter::new(file), GIF_SPEED);
                encoder
                    .set_repeat(Repeat::Infinite)
                    .map_err(|e| e.to_string())?;
                Ok(VideoWriter::Gif {
                    encoder: Box::new(encoder),
                    delay: Delay::from_numer_denom_ms((1000.0 * 1000.0 / fps).round() as u32, 1000),
                    size,
                })
            }
            Some("mp4") => {
                let program = ffmpeg_program();
                let mut child = Command::new(&program)
                    .args(["-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24"])
                    .args(["-s", &format!("{}x{}", size.0, size.1)])
                    .args(["-r", &format!("{fps}"), "-i", "-"])
                    .args(["-c:v", "libx264", "-pix_fmt", "yuv420p", "-preset", "fast"])
                    .args(["-crf", "23", "-movflags", "+faststart"])
                    .arg(path)
                    .stdin(Stdio::piped())
                    .stdout(Stdio::null())
                    .stderr(Stdio::piped())
                    .spawn()
                    .map_err(|e| {
                        format!(
                            "an MP4 video needs ffmpeg: cannot run `{}` ({e}); install ffmpeg (or set IMAGEIO_FFMPEG_EXE to an ffmpeg program), or write a .gif",
                            program.display()
                        )
                    })?;
                let stdin = child.stdin.take();
                Ok(VideoWriter::Mp4 {
                    child,
                    stdin,
                    size,
                    path: path.to_path_buf(),
                })
            }
            _ => Err(format!(
                "video: {} must end in .mp4 or .gif",
                path.display()
            )),
        }
    }

    /// Appends one picture (of the size the writer was opened for).
    pub fn push(&mut self, picture: &Picture) -> Result<(), String> {
        let (VideoWriter::Gif { size, .. } | VideoWriter::Mp4 { size, .. }) = self;
        if (picture.width, picture.height) != *size {
            return Err(format!(
                "video: a {}×{} picture in a {}×{} video",
                picture.width, picture.height, size.0, size.1
            ));
        }
        match self {
            VideoWriter::Gif { encoder, delay, .. } => {
                let mut rgba = Vec::with_capacity(picture.rgb.len() / 3 * 4);
                for px in picture.rgb.chunks_exact(3) {
                    rgba.extend_from_slice(&[px[0], px[1], px[2], 255]);
                }
                let image = RgbaImage::from_raw(picture.width, picture.height, rgba)
                    .expect("the buffer has the picture's size");
                encoder
                    .encode_frame(Frame::from_parts(image, 0, 0, *delay))
                    .map_err(|e| format!("video: {e}"))
            }
            VideoWriter::Mp4 { stdin, .. } => stdin
                .as_mut()
                .expect("open until finish")
                .write_all(&picture.rgb)
                .map_err(|e| format!("video: ffmpeg stopped taking frames: {e}")),
        }
    }

    /// Closes the file (waits for ffmpeg).
    pub fn finish(self) -> Result<(), String> {
        match self {
            VideoWriter::Gif { encoder, .. } => {
                drop(encoder);
                Ok(())
            }
            VideoWriter::Mp4 {
                child, stdin, path, ..
            } => {
                drop(stdin);
                let out = child
                    .wait_with_output()
                    .map_err(|e| format!("video: {e}"))?;
                if out.status.success() {
                    Ok(())
                } else {
                    Err(format!(
                        "video: ffmpeg could not write {}: {}",
                        path.display(),
                        String::from_utf8_lossy(&out.stderr).trim()
                    ))
                }
            }
        }
    }
}

/// The video of a closed-loop run (`sim-server run --video`): env 0's picture at every state,
/// at the control rate. The writer opens on the first picture (its size is known then); the
/// first error is kept and reported by [`RunVideo::finish`].
pub struct RunVideo {
    path: PathBuf,
    seed: u64,
    width: u32,
    writer: Option<VideoWriter>,
    error: Option<String>,
    frames: usize,
}

impl RunVideo {
    /// Checks the path's extension now, so a bad name fails before the run.
    pub fn new(path: &Path, seed: u64, width: u32) -> Result<RunVideo, String> {
        super::check_width(width).map_err(|e| e.to_string())?;
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase)
            .as_deref()
        {
            Some("gif" | "mp4") => Ok(RunVideo {
                path: path.to_path_buf(),
                seed,
                width,
                writer: None,
                error: None,
                frames: 0,
            }),
            _ => Err(format!(
                "--video: {} must end in .mp4 or .gif",
                path.display()
            )),
        }
    }

    /// Draws env 0 of `batch` and appends it.
    pub fn record(&mut self, batch: &crate::env::OwnedBatch) {
        if self.error.is_some() {
            return;
        }
        if let Err(e) = self.try_record(batch) {
            self.error = Some(e);
        }
    }

    fn try_record(&mut self, batch: &crate::env::OwnedBatch) -> Result<(), String> {
        let env = &batch.env;
        let (index, track_seed) = env.track_of(0);
        let name = super::track_name(env.config(), index, track_seed);
        let shown = super::Shown {
            frame: batch.frame(0),
            record: &batch.records[0],
            seed: Some(self.seed),
            track_name: &name,
        };
        let picture = super::draw(
            env.config(),
            &env.watch(0),
            &shown,
            self.width,
            super::Framing::Follow,
        )
        .map_err(|e| e.to_string())?;
        if self.writer.is_none() {
            let fps = 1.0 / env.config().dt;
            self.writer = Some(VideoWriter::create(
                &self.path,
                (picture.width, picture.height),
                fps,
            )?);
        }
        self.writer.as_mut().expect("opened above").push(&picture)?;
        self.frames += 1;
        Ok(())
    }

    /// Closes the file; the number of frames written, or the first error.
    pub fn finish(self) -> Result<usize, String> {
        if let Some(e) = self.error {
            return Err(e);
        }
        if let Some(w) = self.writer {
            w.finish()?;
        }
        Ok(self.frames)
    }
}
