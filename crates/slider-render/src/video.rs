//! Writing rendered frames out: numbered PNG files, one animated PNG, or an H.264 MP4.
//!
//! All three take tightly packed RGBA8 frames, top row first, as
//! [`super::OffscreenTarget::render`] gives them, through the [`FrameSink`] trait.
//! - [`PngSequence`]: `<prefix>_000000.png`, `<prefix>_000001.png`, ... (png crate, fast
//!   compression).
//! - [`ApngWriter`]: an animated PNG written natively with the png crate; APNG states its
//!   frame count up front, so it is given when the file is created, and
//!   [`ApngWriter::finish`] checks that exactly that many frames came.
//! - [`Mp4Writer`]: pipes raw frames into the `ffmpeg` program
//!   (`-f rawvideo -pix_fmt rgba -s WxH -r FPS -i - -c:v libx264 -preset veryfast
//!   -pix_fmt yuv420p`); [`VideoError::FfmpegNotFound`] when it is not on `PATH`
//!   (Debian: `apt-get install ffmpeg`). H.264 in yuv420p needs an even width and height.

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc;
use std::thread::JoinHandle;
use thiserror::Error;

/// Why frames could not be written.
#[derive(Debug, Error)]
pub enum VideoError {
    /// Creating or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// Encoding a PNG or an APNG frame failed.
    #[error("{path}: PNG encoding failed: {source}")]
    Png {
        /// The file.
        path: PathBuf,
        /// The encoder's error.
        source: png::EncodingError,
    },
    /// A frame's byte count is not `width * height * 4`.
    #[error("a frame has {got} bytes, but {width}x{height} RGBA8 needs {expected}")]
    FrameSize {
        /// Frame width (px).
        width: u32,
        /// Frame height (px).
        height: u32,
        /// Bytes an RGBA8 frame of that size has.
        expected: usize,
        /// Bytes given.
        got: usize,
    },
    /// An animated PNG got a different number of frames than announced (or zero announced).
    #[error("{path}: {expected} frames were announced but {got} were written")]
    FrameCount {
        /// The file.
        path: PathBuf,
        /// Frames announced.
        expected: u32,
        /// Frames written.
        got: u32,
    },
    /// The frame rate is not positive and finite; its value.
    #[error("frames per second must be positive and finite, not {0}")]
    BadFps(f64),
    /// The frame size cannot be written in this format.
    #[error("frame size {width}x{height}: {why}")]
    BadSize {
        /// Frame width (px).
        width: u32,
        /// Frame height (px).
        height: u32,
        /// What is wrong (empty, or odd for H.264).
        why: &'static str,
    },
    /// The `ffmpeg` program is not on `PATH`.
    #[error(
        "the program {program:?} was not found on PATH; install ffmpeg (Debian: \
         `apt-get install ffmpeg`) or write PNG frames or an animated PNG instead"
    )]
    FfmpegNotFound {
        /// The program looked for.
        program: String,
    },
    /// A [`BackgroundSink`]'s encoder thread ended before all frames were written.
    #[error("the background encoder stopped before all frames were written")]
    WorkerStopped,
    /// ffmpeg exited with an error.
    #[error("ffmpeg writing {path} failed ({status}): {stderr}")]
    FfmpegFailed {
        /// The MP4 file.
        path: PathBuf,
        /// Its exit status.
        status: String,
        /// What it printed on stderr.
        stderr: String,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> VideoError + '_ {
    move |source| VideoError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn png_err(path: &Path) -> impl FnOnce(png::EncodingError) -> VideoError + '_ {
    move |source| VideoError::Png {
        path: path.to_path_buf(),
        source,
    }
}

fn check_frame(width: u32, height: u32, rgba: &[u8]) -> Result<(), VideoError> {
    let expected = width as usize * height as usize * 4;
    if rgba.len() == expected {
        Ok(())
    } else {
        Err(VideoError::FrameSize {
            width,
            height,
            expected,
            got: rgba.len(),
        })
    }
}

fn check_size(width: u32, height: u32) -> Result<(), VideoError> {
    if width == 0 || height == 0 {
        return Err(VideoError::BadSize {
            width,
            height,
            why: "must not be empty",
        });
    }
    Ok(())
}

fn check_fps(fps: f64) -> Result<(), VideoError> {
    if fps.is_finite() && fps > 0.0 {
        Ok(())
    } else {
        Err(VideoError::BadFps(fps))
    }
}

/// APNG frame delay `(numerator, denominator)` seconds for `fps` frames per second:
/// exactly `1/fps` for whole rates, else rounded to milliseconds.
pub fn apng_delay(fps: f64) -> (u16, u16) {
    if fps.fract() == 0.0 && (1.0..=65535.0).contains(&fps) {
        (1, fps as u16)
    } else {
        let ms = (1000.0 / fps).round().clamp(1.0, 65535.0);
        (ms as u16, 1000)
    }
}

/// Where frames go, whatever the format.
pub trait FrameSink {
    /// Appends one RGBA8 frame (`width * height * 4` bytes, top row first).
    fn write_frame(&mut self, rgba: &[u8]) -> Result<(), VideoError>;
    /// The same for a frame the caller gives away; returns a buffer to reuse for the next
    /// frame (empty or holding old bytes). A sink that keeps frames ([`BackgroundSink`])
    /// takes this one instead of copying it.
    fn write_frame_owned(&mut self, rgba: Vec<u8>) -> Result<Vec<u8>, VideoError> {
        self.write_frame(&rgba)?;
        Ok(rgba)
    }
    /// Completes the output; returns the number of frames written.
    fn finish(self: Box<Self>) -> Result<u32, VideoError>;
}

/// Output formats [`open_sink`] knows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VideoFormat {
    /// Numbered PNG files in a directory.
    PngSequence,
    /// One animated PNG file.
    Apng,
    /// One H.264 MP4 file (needs ffmpeg).
    Mp4,
}

/// Opens a sink: for [`VideoFormat::PngSequence`] `path` is the directory and the files
/// are `frame_000000.png` ...; `frame_count` is needed by APNG only. Wrap it in a
/// [`BackgroundSink`] to encode while the next frame renders.
pub fn open_sink(
    format: VideoFormat,
    path: &Path,
    width: u32,
    height: u32,
    fps: f64,
    frame_count: u32,
) -> Result<Box<dyn FrameSink + Send>, VideoError> {
    Ok(match format {
        VideoFormat::PngSequence => Box::new(PngSequence::new(path, "frame", width, height)?),
        VideoFormat::Apng => Box::new(ApngWriter::create(path, width, height, fps, frame_count)?),
        VideoFormat::Mp4 => Box::new(Mp4Writer::create(path, width, height, fps)?),
    })
}

/// Runs another sink on a thread of its own, so encoding (PNG compression, the pipe to
/// ffmpeg) overlaps with rendering the next frame. Frames are copied into recycled
/// buffers; at most `depth` frames wait in between. An error of the inner sink comes
/// back from the next [`FrameSink::write_frame`] or from [`FrameSink::finish`].
pub struct BackgroundSink {
    frames: Option<mpsc::SyncSender<Vec<u8>>>,
    recycled: mpsc::Receiver<Vec<u8>>,
    worker: Option<JoinHandle<Result<u32, VideoError>>>,
}

impl BackgroundSink {
    /// Starts `inner` on its own thread, with at most `depth` frames (at least one) waiting.
    pub fn new(mut inner: Box<dyn FrameSink + Send>, depth: usize) -> Self {
        let (tx, rx) = mpsc::sync_channel::<Vec<u8>>(depth.max(1));
        let (back_tx, back_rx) = mpsc::channel();
        let worker = std::thread::spawn(move || {
            for frame in rx {
                inner.write_frame(&frame)?;
                // The render side may be gone already; then the buffer is just dropped.
                let _ = back_tx.send(frame);
            }
            inner.finish()
        });
        Self {
            frames: Some(tx),
            recycled: back_rx,
            worker: Some(worker),
        }
    }

    fn join(&mut self) -> Result<u32, VideoError> {
        self.frames = None;
        match self.worker.take() {
            Some(w) => w.join().unwrap_or_else(|p| std::panic::resume_unwind(p)),
            None => Ok(0),
        }
    }
}

impl BackgroundSink {
    fn send(&mut self, buf: Vec<u8>) -> Result<(), VideoError> {
        let sent = match &self.frames {
            Some(tx) => tx.send(buf).is_ok(),
            None => false,
        };
        if sent {
            Ok(())
        } else {
            // The worker stopped: it failed, so its error is the answer.
            self.join().and(Err(VideoError::WorkerStopped))
        }
    }
}

impl FrameSink for BackgroundSink {
    fn write_frame(&mut self, rgba: &[u8]) -> Result<(), VideoError> {
        let mut buf = self.recycled.try_recv().unwrap_or_default();
        buf.clear();
        buf.extend_from_slice(rgba);
        self.send(buf)
    }

    fn write_frame_owned(&mut self, rgba: Vec<u8>) -> Result<Vec<u8>, VideoError> {
        self.send(rgba)?;
        Ok(self.recycled.try_recv().unwrap_or_default())
    }

    fn finish(mut self: Box<Self>) -> Result<u32, VideoError> {
        self.join()
    }
}

impl Drop for BackgroundSink {
    fn drop(&mut self) {
        let _ = self.join();
    }
}

/// Writes one RGBA8 picture as a PNG file with fast compression.
pub fn write_png(path: &Path, width: u32, height: u32, rgba: &[u8]) -> Result<(), VideoError> {
    check_size(width, height)?;
    check_frame(width, height, rgba)?;
    let file = File::create(path).map_err(io_err(path))?;
    let mut enc = png::Encoder::new(BufWriter::new(file), width, height);
    enc.set_color(png::ColorType::Rgba);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_compression(png::Compression::Fast);
    let mut w = enc.write_header().map_err(png_err(path))?;
    w.write_image_data(rgba).map_err(png_err(path))?;
    w.finish().map_err(png_err(path))
}

/// Numbered PNG files `<dir>/<prefix>_NNNNNN.png`, counting from 0.
#[derive(Debug)]
pub struct PngSequence {
    dir: PathBuf,
    prefix: String,
    width: u32,
    height: u32,
    written: u32,
}

impl PngSequence {
    /// Creates `dir` if needed.
    pub fn new(dir: &Path, prefix: &str, width: u32, height: u32) -> Result<Self, VideoError> {
        check_size(width, height)?;
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            prefix: prefix.to_string(),
            width,
            height,
            written: 0,
        })
    }

    /// Path of frame `index`.
    pub fn frame_path(&self, index: u32) -> PathBuf {
        self.dir.join(format!("{}_{index:06}.png", self.prefix))
    }

    /// Writes the next frame; returns its path.
    pub fn write(&mut self, rgba: &[u8]) -> Result<PathBuf, VideoError> {
        let path = self.frame_path(self.written);
        write_png(&path, self.width, self.height, rgba)?;
        self.written += 1;
        Ok(path)
    }

    /// Frames written so far.
    pub fn frames_written(&self) -> u32 {
        self.written
    }
}

impl FrameSink for PngSequence {
    fn write_frame(&mut self, rgba: &[u8]) -> Result<(), VideoError> {
        self.write(rgba).map(|_| ())
    }
    fn finish(self: Box<Self>) -> Result<u32, VideoError> {
        Ok(self.written)
    }
}

/// An animated PNG whose frame count is fixed at creation; it loops forever.
pub struct ApngWriter {
    path: PathBuf,
    writer: png::Writer<BufWriter<File>>,
    width: u32,
    height: u32,
    expected: u32,
    written: u32,
}

impl ApngWriter {
    /// Creates `path` for `frame_count` frames of `width` x `height` shown at `fps`,
    /// looping forever.
    pub fn create(
        path: &Path,
        width: u32,
        height: u32,
        fps: f64,
        frame_count: u32,
    ) -> Result<Self, VideoError> {
        check_size(width, height)?;
        check_fps(fps)?;
        if frame_count == 0 {
            return Err(VideoError::FrameCount {
                path: path.to_path_buf(),
                expected: 0,
                got: 0,
            });
        }
        let file = File::create(path).map_err(io_err(path))?;
        let mut enc = png::Encoder::new(BufWriter::new(file), width, height);
        enc.set_color(png::ColorType::Rgba);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fast);
        enc.set_animated(frame_count, 0).map_err(png_err(path))?;
        let (num, den) = apng_delay(fps);
        enc.set_frame_delay(num, den).map_err(png_err(path))?;
        let writer = enc.write_header().map_err(png_err(path))?;
        Ok(Self {
            path: path.to_path_buf(),
            writer,
            width,
            height,
            expected: frame_count,
            written: 0,
        })
    }

    /// Appends one frame.
    pub fn write(&mut self, rgba: &[u8]) -> Result<(), VideoError> {
        check_frame(self.width, self.height, rgba)?;
        if self.written >= self.expected {
            return Err(VideoError::FrameCount {
                path: self.path.clone(),
                expected: self.expected,
                got: self.written + 1,
            });
        }
        self.writer
            .write_image_data(rgba)
            .map_err(png_err(&self.path))?;
        self.written += 1;
        Ok(())
    }

    /// Closes the file; an error when fewer frames came than were announced.
    pub fn finish(self) -> Result<u32, VideoError> {
        if self.written != self.expected {
            return Err(VideoError::FrameCount {
                path: self.path,
                expected: self.expected,
                got: self.written,
            });
        }
        self.writer.finish().map_err(png_err(&self.path))?;
        Ok(self.written)
    }
}

impl FrameSink for ApngWriter {
    fn write_frame(&mut self, rgba: &[u8]) -> Result<(), VideoError> {
        self.write(rgba)
    }
    fn finish(self: Box<Self>) -> Result<u32, VideoError> {
        ApngWriter::finish(*self)
    }
}

/// True when `ffmpeg` can be started from `PATH`.
pub fn ffmpeg_available() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// An H.264 MP4 written by an `ffmpeg` child process fed raw RGBA frames on its stdin.
pub struct Mp4Writer {
    path: PathBuf,
    child: Child,
    stdin: Option<BufWriter<ChildStdin>>,
    stderr: Option<JoinHandle<String>>,
    width: u32,
    height: u32,
    written: u32,
}

impl Mp4Writer {
    /// Starts `ffmpeg` writing `path` (overwritten) at `fps` frames per second.
    pub fn create(path: &Path, width: u32, height: u32, fps: f64) -> Result<Self, VideoError> {
        Self::with_program("ffmpeg", path, width, height, fps)
    }

    /// The same with another ffmpeg executable (a path or a name on `PATH`).
    pub fn with_program(
        program: &str,
        path: &Path,
        width: u32,
        height: u32,
        fps: f64,
    ) -> Result<Self, VideoError> {
        check_size(width, height)?;
        check_fps(fps)?;
        if !width.is_multiple_of(2) || !height.is_multiple_of(2) {
            return Err(VideoError::BadSize {
                width,
                height,
                why: "H.264 with yuv420p needs an even width and height",
            });
        }
        let mut child = Command::new(program)
            .args(["-hide_banner", "-loglevel", "error", "-y"])
            .args(["-f", "rawvideo", "-pix_fmt", "rgba"])
            .args(["-s", &format!("{width}x{height}")])
            .args(["-r", &format!("{fps}")])
            .args(["-i", "-"])
            .args([
                "-c:v", "libx264", "-preset", "veryfast", "-pix_fmt", "yuv420p",
            ])
            .args(["-movflags", "+faststart"])
            .arg(path)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::NotFound {
                    VideoError::FfmpegNotFound {
                        program: program.to_string(),
                    }
                } else {
                    VideoError::Io {
                        path: PathBuf::from(program),
                        source: e,
                    }
                }
            })?;
        let stdin = child
            .stdin
            .take()
            .map(|s| BufWriter::with_capacity(1 << 20, s));
        // Drain stderr on a thread so a chatty ffmpeg never blocks on a full pipe.
        let stderr = child.stderr.take().map(|mut e| {
            std::thread::spawn(move || {
                let mut s = String::new();
                let _ = e.read_to_string(&mut s);
                s
            })
        });
        Ok(Self {
            path: path.to_path_buf(),
            child,
            stdin,
            stderr,
            width,
            height,
            written: 0,
        })
    }

    /// Sends one frame to ffmpeg.
    pub fn write(&mut self, rgba: &[u8]) -> Result<(), VideoError> {
        check_frame(self.width, self.height, rgba)?;
        let Some(stdin) = self.stdin.as_mut() else {
            return Err(self.failure("stdin already closed".into()));
        };
        if let Err(e) = stdin.write_all(rgba) {
            // ffmpeg died: report what it said rather than a bare broken pipe.
            self.stdin = None;
            let _ = self.child.wait();
            return Err(self.failure(format!("writing a frame: {e}")));
        }
        self.written += 1;
        Ok(())
    }

    fn failure(&mut self, status: String) -> VideoError {
        let stderr = self
            .stderr
            .take()
            .and_then(|h| h.join().ok())
            .unwrap_or_default();
        VideoError::FfmpegFailed {
            path: self.path.clone(),
            status,
            stderr: stderr.trim().to_string(),
        }
    }

    /// Closes ffmpeg's input and waits for it to write the file.
    pub fn finish(mut self) -> Result<u32, VideoError> {
        if let Some(mut stdin) = self.stdin.take()
            && let Err(e) = stdin.flush()
        {
            let _ = self.child.wait();
            return Err(self.failure(format!("flushing frames: {e}")));
        }
        let status = self.child.wait().map_err(io_err(&self.path))?;
        if status.success() {
            Ok(self.written)
        } else {
            Err(self.failure(status.to_string()))
        }
    }
}

impl FrameSink for Mp4Writer {
    fn write_frame(&mut self, rgba: &[u8]) -> Result<(), VideoError> {
        self.write(rgba)
    }
    fn finish(self: Box<Self>) -> Result<u32, VideoError> {
        Mp4Writer::finish(*self)
    }
}

impl Drop for Mp4Writer {
    fn drop(&mut self) {
        // Closing stdin lets an unfinished ffmpeg exit; then reap it.
        self.stdin = None;
        let _ = self.child.wait();
    }
}
