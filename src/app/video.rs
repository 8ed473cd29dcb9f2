//! Video files from rendered frames: an H.264 MP4 through an `ffmpeg`
//! child process fed raw RGB on its stdin, or single PNG images.

use std::fs::File;
use std::io::{self, BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::thread::JoinHandle;

const FFMPEG_HINT: &str = "video encoding needs ffmpeg: install the Debian package ffmpeg (sudo apt-get install ffmpeg), or pass --frames to write PNG frames instead";

/// Every way writing a video or an image can fail.
#[derive(Debug, thiserror::Error)]
pub enum VideoError {
    #[error("{FFMPEG_HINT}")]
    FfmpegMissing,
    #[error("video size {width}x{height} is invalid: H.264 in yuv420p needs a non-zero, even width and height")]
    OddSize { width: u32, height: u32 },
    #[error("frame rate must be at least 1 frame per second")]
    BadFps,
    #[error("frame has {got} bytes, expected {expected} ({width}x{height} RGB)")]
    BadFrame { got: usize, expected: usize, width: u32, height: u32 },
    #[error("ffmpeg failed writing {path} ({status}): {stderr}")]
    Ffmpeg { path: PathBuf, status: String, stderr: String },
    #[error("cannot start ffmpeg: {0}")]
    Spawn(io::Error),
    #[error("cannot write {path}: {message}")]
    Png { path: PathBuf, message: String },
}

/// An MP4 being encoded by ffmpeg. Frames go in with [`VideoWriter::write_frame`];
/// [`VideoWriter::finish`] closes the file and reports ffmpeg's errors.
/// Dropping it without `finish` still closes the file, silently.
pub struct VideoWriter {
    child: Child,
    stdin: Option<ChildStdin>,
    stderr: Option<JoinHandle<String>>,
    path: PathBuf,
    width: u32,
    height: u32,
    frames: u64,
}

impl VideoWriter {
    /// Starts ffmpeg writing `path` (overwritten) at `fps` frames per second.
    pub fn create(path: &Path, width: u32, height: u32, fps: u32) -> Result<Self, VideoError> {
        if width == 0 || height == 0 || !width.is_multiple_of(2) || !height.is_multiple_of(2) {
            return Err(VideoError::OddSize { width, height });
        }
        if fps == 0 {
            return Err(VideoError::BadFps);
        }
        let mut child = Command::new("ffmpeg")
            .args(["-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24"])
            .arg("-s")
            .arg(format!("{width}x{height}"))
            .arg("-r")
            .arg(fps.to_string())
            .args(["-i", "-", "-c:v", "libx264", "-pix_fmt", "yuv420p", "-preset", "veryfast", "-crf", "23"])
            .args(["-movflags", "+faststart"])
            .arg(path)
            .stdin(Stdio::piped())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|error| match error.kind() {
                io::ErrorKind::NotFound => VideoError::FfmpegMissing,
                _ => VideoError::Spawn(error),
            })?;
        let stdin = child.stdin.take();
        // Drain stderr on a thread so a chatty ffmpeg can never block on a full pipe.
        let stderr = child.stderr.take().map(|mut pipe| {
            std::thread::spawn(move || {
                let mut text = String::new();
                let _ = pipe.read_to_string(&mut text);
                text
            })
        });
        Ok(VideoWriter { child, stdin, stderr, path: path.to_path_buf(), width, height, frames: 0 })
    }

    /// Frames written so far.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// Appends one frame: width × height × 3 bytes, RGB, rows top-down.
    pub fn write_frame(&mut self, rgb: &[u8]) -> Result<(), VideoError> {
        let expected = self.width as usize * self.height as usize * 3;
        if rgb.len() != expected {
            return Err(VideoError::BadFrame { got: rgb.len(), expected, width: self.width, height: self.height });
        }
        let Some(stdin) = self.stdin.as_mut() else {
            return Err(self.failure("ffmpeg's input is closed".into()));
        };
        if let Err(error) = stdin.write_all(rgb) {
            // Usually a broken pipe: ffmpeg exited; its stderr says why.
            self.stdin = None;
            let status = self.child.wait().map(|s| s.to_string()).unwrap_or_else(|e| e.to_string());
            return Err(self.failure(format!("{status}; writing the frame: {error}")));
        }
        self.frames += 1;
        Ok(())
    }

    /// Closes ffmpeg's input, waits for it to finish the file, and reports
    /// its error output when it fails.
    pub fn finish(mut self) -> Result<(), VideoError> {
        drop(self.stdin.take());
        let status: io::Result<ExitStatus> = self.child.wait();
        match status {
            Ok(status) if status.success() => Ok(()),
            Ok(status) => Err(self.failure(status.to_string())),
            Err(error) => Err(self.failure(error.to_string())),
        }
    }

    fn failure(&mut self, status: String) -> VideoError {
        let stderr = self.stderr.take().and_then(|handle| handle.join().ok()).unwrap_or_default();
        VideoError::Ffmpeg { path: self.path.clone(), status, stderr: stderr.trim().to_string() }
    }
}

impl Drop for VideoWriter {
    fn drop(&mut self) {
        drop(self.stdin.take());
        let _ = self.child.wait();
    }
}

/// Writes one RGB image (width × height × 3 bytes, rows top-down) as a PNG.
pub fn write_png(path: &Path, width: u32, height: u32, rgb: &[u8]) -> Result<(), VideoError> {
    let expected = width as usize * height as usize * 3;
    if rgb.len() != expected {
        return Err(VideoError::BadFrame { got: rgb.len(), expected, width, height });
    }
    let fail = |message: String| VideoError::Png { path: path.to_path_buf(), message };
    let file = File::create(path).map_err(|e| fail(e.to_string()))?;
    let mut encoder = png::Encoder::new(BufWriter::new(file), width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().map_err(|e| fail(e.to_string()))?;
    writer.write_image_data(rgb).map_err(|e| fail(e.to_string()))?;
    writer.finish().map_err(|e| fail(e.to_string()))
}

/// Checks that ffmpeg can be started, before a long run that needs it.
pub fn ffmpeg_available() -> Result<(), VideoError> {
    match Command::new("ffmpeg").arg("-version").stdout(Stdio::null()).stderr(Stdio::null()).status() {
        Ok(_) => Ok(()),
        Err(error) if error.kind() == io::ErrorKind::NotFound => Err(VideoError::FfmpegMissing),
        Err(error) => Err(VideoError::Spawn(error)),
    }
}
