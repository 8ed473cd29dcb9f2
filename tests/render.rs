//! Off-screen rendering (OSMesa) and video encoding (ffmpeg), checked on the
//! HRP-2-like model. Needs libosmesa6 and ffmpeg installed.
//!
//! The per-frame cost is printed, not asserted:
//! `cargo test --release --test render -- --ignored --nocapture render_cost`.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Arc;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

use stepstack::sim::{Data, Marker, Model, OffscreenRenderer, RenderError};
use stepstack::app::video::{write_png, VideoError, VideoWriter};

const MODEL: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/mjcf/hrp2_like.xml");

/// A frame whose luminance varies less than this (grey levels, 0..255) is blank.
const MIN_LUMA_STDDEV: f64 = 15.0;
/// A pixel "differs" when its luminance changes by more than this.
const DIFF_LEVELS: f64 = 10.0;

fn half_sitting() -> (Arc<Model>, Data) {
    let model = Arc::new(Model::from_xml_file(MODEL).expect("model loads"));
    let mut data = Data::new(&model).expect("data");
    data.reset_to_keyframe(model.key("half_sitting").expect("keyframe")).expect("reset");
    data.forward().expect("forward");
    (model, data)
}

fn luma(rgb: &[u8]) -> Vec<f64> {
    rgb.chunks_exact(3).map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64).collect()
}

fn stddev(values: &[f64]) -> f64 {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt()
}

/// Fraction of pixels whose luminance differs by more than DIFF_LEVELS.
fn differing_fraction(a: &[u8], b: &[u8]) -> f64 {
    let (la, lb) = (luma(a), luma(b));
    la.iter().zip(&lb).filter(|(x, y)| (*x - *y).abs() > DIFF_LEVELS).count() as f64 / la.len() as f64
}

/// A fresh folder under the system's temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> TempDir {
        let nanos = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
        let path = std::env::temp_dir().join(format!("stepstack-{tag}-{}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&path).expect("temp dir");
        TempDir(path)
    }
    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A free camera on the robot's standing place (it stays put if the robot moves).
fn look_at_start(renderer: &mut OffscreenRenderer) {
    renderer.set_free_camera([0.0, 0.0, 0.7], 3.0, 135.0, -15.0);
}

#[test]
fn tracking_camera_frame_of_the_robot_is_not_blank() {
    let (model, mut data) = half_sitting();
    let mut renderer = OffscreenRenderer::new(&model, 640, 480).expect("renderer");
    renderer.set_tracking_camera("track").expect("camera");
    let mut rgb = Vec::new();
    renderer.render(&mut data, &[], &mut rgb).expect("render");
    assert_eq!(rgb.len(), 640 * 480 * 3);
    let sd = stddev(&luma(&rgb));
    println!("tracking view: luminance std-dev {sd:.1} grey levels ({})", renderer.gl_renderer());
    assert!(sd > MIN_LUMA_STDDEV, "frame looks blank: luminance std-dev {sd:.1} <= {MIN_LUMA_STDDEV}");
    // An unknown camera name is an error naming the known ones.
    let error = renderer.set_tracking_camera("nope").unwrap_err().to_string();
    assert!(error.contains("track"), "{error}");
}

#[test]
fn moving_the_robot_away_changes_the_picture() {
    let (model, mut data) = half_sitting();
    let mut renderer = OffscreenRenderer::new(&model, 640, 480).expect("renderer");
    look_at_start(&mut renderer);
    let (mut with_robot, mut without_robot) = (Vec::new(), Vec::new());
    renderer.render(&mut data, &[], &mut with_robot).expect("render");
    data.qpos_mut()[0] += 50.0;
    data.forward().expect("forward");
    renderer.render(&mut data, &[], &mut without_robot).expect("render");
    let fraction = differing_fraction(&with_robot, &without_robot);
    println!("robot moved 50 m away: {:.1} % of pixels changed by more than {DIFF_LEVELS} levels", 100.0 * fraction);
    // The robot covers roughly a tenth of this view.
    assert!(fraction > 0.03, "only {:.2} % of pixels changed", 100.0 * fraction);
    // Same state rendered twice gives the same picture.
    let mut again = Vec::new();
    renderer.render(&mut data, &[], &mut again).expect("render");
    assert!(differing_fraction(&without_robot, &again) < 1e-3);
}

#[test]
fn markers_are_drawn_where_they_are() {
    let (model, mut data) = half_sitting();
    let (w, h) = (320usize, 240usize);
    let mut renderer = OffscreenRenderer::new(&model, w as u32, h as u32).expect("renderer");
    // Look along +x at an empty patch of floor 2 m to the robot's left
    // (MuJoCo's azimuth 0: the camera sits at -x of the point it looks at).
    let spot = [0.0, 2.0, 0.3];
    renderer.set_free_camera(spot, 2.0, 0.0, -20.0);
    let (mut plain, mut marked) = (Vec::new(), Vec::new());
    renderer.render(&mut data, &[], &mut plain).expect("render");
    let red = [1.0, 0.0, 0.0, 1.0];
    renderer.render(&mut data, &[Marker::Sphere { position: spot, radius: 0.3, rgba: red }], &mut marked).expect("render");
    // The sphere fills the image centre: a 40 x 40 window there must change and turn red.
    let (mut changed, mut reddish, mut total) = (0, 0, 0);
    for y in h / 2 - 20..h / 2 + 20 {
        for x in w / 2 - 20..w / 2 + 20 {
            let i = 3 * (y * w + x);
            let (a, b) = (&plain[i..i + 3], &marked[i..i + 3]);
            let la = 0.299 * a[0] as f64 + 0.587 * a[1] as f64 + 0.114 * a[2] as f64;
            let lb = 0.299 * b[0] as f64 + 0.587 * b[1] as f64 + 0.114 * b[2] as f64;
            changed += usize::from((la - lb).abs() > DIFF_LEVELS || (a[0] as i32 - b[0] as i32).abs() > 30);
            reddish += usize::from(b[0] as i32 > b[1] as i32 + 60 && b[0] as i32 > b[2] as i32 + 60);
            total += 1;
        }
    }
    println!("sphere marker: {changed}/{total} centre pixels changed, {reddish} red");
    assert!(changed as f64 >= 0.95 * total as f64, "{changed}/{total} centre pixels changed");
    assert!(reddish as f64 >= 0.95 * total as f64, "{reddish}/{total} centre pixels are red");
    // Far from the sphere (the top-left corner) nothing changes.
    let corner: Vec<u8> = (0..20).flat_map(|y| plain[3 * y * w..3 * (y * w + 20)].to_vec()).collect();
    let corner_marked: Vec<u8> = (0..20).flat_map(|y| marked[3 * y * w..3 * (y * w + 20)].to_vec()).collect();
    assert!(differing_fraction(&corner, &corner_marked) < 0.01);

    // A green segment across the view, on the floor, shows too (1 m long,
    // radius 3 cm: about 160 x 6 pixels here).
    let green = [0.0, 1.0, 0.0, 1.0];
    let segment = Marker::Segment { from: [0.0, 1.5, 0.02], to: [0.0, 2.5, 0.02], width: 0.03, rgba: green };
    let mut with_segment = Vec::new();
    renderer.render(&mut data, &[segment], &mut with_segment).expect("render");
    let greenish = with_segment.chunks_exact(3).filter(|p| p[1] as i32 > p[0] as i32 + 60 && p[1] as i32 > p[2] as i32 + 60).count();
    let changed = differing_fraction(&plain, &with_segment);
    println!("segment marker: {greenish} green pixels, {:.2} % changed", 100.0 * changed);
    assert!(greenish > 500, "only {greenish} green pixels");
}

#[test]
fn short_video_has_every_frame_in_yuv420p() {
    let (model, mut data) = half_sitting();
    let (w, h, frames) = (320u32, 240u32, 15u32);
    let dir = TempDir::new("video");
    let path = dir.path().join("clip.mp4");
    let mut renderer = OffscreenRenderer::new(&model, w, h).expect("renderer");
    let mut video = VideoWriter::create(&path, w, h, 30).expect("ffmpeg starts");
    let mut rgb = Vec::new();
    for k in 0..frames {
        renderer.set_free_camera([0.0, 0.0, 0.7], 3.0, 90.0 + 6.0 * k as f64, -15.0);
        renderer.render(&mut data, &[], &mut rgb).expect("render");
        video.write_frame(&rgb).expect("frame");
    }
    assert_eq!(video.frames(), frames as u64);
    video.finish().expect("ffmpeg finishes");
    let output = Command::new("ffprobe")
        .args(["-v", "error", "-count_frames", "-select_streams", "v:0"])
        .args(["-show_entries", "stream=nb_read_frames,pix_fmt", "-of", "csv=p=0"])
        .arg(&path)
        .output()
        .expect("ffprobe runs");
    let text = String::from_utf8_lossy(&output.stdout).trim().to_string();
    println!("ffprobe: {text}");
    let fields: Vec<&str> = text.split(',').collect();
    assert!(fields.contains(&"yuv420p"), "pix_fmt not yuv420p: {text}");
    assert!(fields.contains(&frames.to_string().as_str()), "not {frames} frames: {text}");

    // And one frame as a PNG that decodes back to the same pixels.
    let png_path = dir.path().join("frame.png");
    write_png(&png_path, w, h, &rgb).expect("png");
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&png_path).expect("open")));
    let mut reader = decoder.read_info().expect("png header");
    let mut pixels = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut pixels).expect("png data");
    assert_eq!((info.width, info.height), (w, h));
    assert_eq!(&pixels[..info.buffer_size()], &rgb[..]);
}

#[test]
fn too_large_or_empty_viewport_is_an_error() {
    let (model, _) = half_sitting();
    let error = OffscreenRenderer::new(&model, 1920, 1080).err().expect("too large is refused");
    assert!(matches!(error, RenderError::TooLarge { requested: (1920, 1080), available: (1280, 720) }), "{error:?}");
    let message = error.to_string();
    assert!(message.contains("1920x1080") && message.contains("1280x720") && message.contains("offwidth"), "{message}");
    assert!(OffscreenRenderer::new(&model, 1280, 721).is_err());
    assert!(matches!(OffscreenRenderer::new(&model, 0, 10), Err(RenderError::BadSize { .. })));
    // The largest allowed size works.
    assert!(OffscreenRenderer::new(&model, 1280, 720).is_ok());
}

#[test]
fn data_of_another_model_is_refused() {
    let (model, _) = half_sitting();
    let (_, mut other) = half_sitting();
    let mut renderer = OffscreenRenderer::new(&model, 64, 48).expect("renderer");
    let mut rgb = Vec::new();
    assert!(matches!(renderer.render(&mut other, &[], &mut rgb), Err(RenderError::WrongModel)));
    let bad = Marker::Sphere { position: [f64::NAN, 0.0, 0.0], radius: 0.1, rgba: [1.0; 4] };
    let (_, mut data) = (0, Data::new(&model).expect("data"));
    assert!(matches!(renderer.render(&mut data, &[bad], &mut rgb), Err(RenderError::BadMarker { index: 0 })));
}

#[test]
fn odd_video_size_or_wrong_frame_is_an_error() {
    let dir = TempDir::new("odd");
    let path = dir.path().join("odd.mp4");
    assert!(matches!(VideoWriter::create(&path, 321, 240, 30), Err(VideoError::OddSize { .. })));
    assert!(matches!(VideoWriter::create(&path, 320, 241, 30), Err(VideoError::OddSize { .. })));
    assert!(matches!(VideoWriter::create(&path, 320, 240, 0), Err(VideoError::BadFps)));
    let mut video = VideoWriter::create(&path, 320, 240, 30).expect("ffmpeg starts");
    assert!(matches!(video.write_frame(&[0; 10]), Err(VideoError::BadFrame { .. })));
    video.write_frame(&vec![128; 320 * 240 * 3]).expect("frame");
    video.finish().expect("finish");
    assert!(matches!(write_png(&dir.path().join("x.png"), 4, 4, &[0; 5]), Err(VideoError::BadFrame { .. })));
}

#[test]
#[ignore = "timing, run with --ignored --nocapture"]
fn render_cost() {
    let (model, mut data) = half_sitting();
    for (w, h, effects) in [(640, 480, true), (1280, 720, true), (640, 480, false), (1280, 720, false)] {
        let mut renderer = OffscreenRenderer::new(&model, w, h).expect("renderer");
        renderer.set_shadows_and_reflections(effects);
        renderer.set_tracking_camera("track").expect("camera");
        let markers = [
            Marker::Sphere { position: [0.0, 0.0, 0.01], radius: 0.03, rgba: [1.0, 0.0, 0.0, 1.0] },
            Marker::Segment { from: [0.1, 0.1, 0.01], to: [0.1, -0.1, 0.01], width: 0.005, rgba: [0.0, 1.0, 0.0, 1.0] },
        ];
        let mut rgb = Vec::new();
        renderer.render(&mut data, &markers, &mut rgb).expect("warm-up");
        let frames = 30;
        let start = Instant::now();
        for _ in 0..frames {
            renderer.render(&mut data, &markers, &mut rgb).expect("render");
        }
        let per_frame = start.elapsed().as_secs_f64() * 1000.0 / frames as f64;
        let what = if effects { "with" } else { "without" };
        println!("render {w}x{h} {what} shadows and reflections: {per_frame:.1} ms per frame (mean of {frames}) on {}", renderer.gl_renderer());
    }
}

