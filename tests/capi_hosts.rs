//! The C ABI from real hosts, in their own processes: `examples/c/host.c`
//! built by the system C compiler against `include/stepstack.h`,
//! `libstepstack.so` and libmujoco, run alone and under valgrind; the
//! Python script on the PyPI `mujoco` wheel; Debian's `mujoco-simulate`
//! with the library preloaded, under Xvfb. The tools come from
//! `scripts/setup-debian.sh`. The hosts run one at a time: they compete for
//! the same cores, and the viewer runs in real time.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

const SETUP: &str = "run `bash scripts/setup-debian.sh`";

static ONE_HOST_AT_A_TIME: Mutex<()> = Mutex::new(());

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The folder of this test's build (`target/release` under `cargo test
/// --release`), for the hosts' binaries and files.
fn build_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().and_then(Path::parent).expect("the test runs from target/<profile>/deps").to_path_buf()
}

/// The cdylib cargo built with the tests: `cargo test` leaves it beside the
/// test binaries (`target/release/deps`); `cargo build` puts it one up.
fn library() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let deps = exe.parent().unwrap();
    let library = [deps.join("libstepstack.so"), build_dir().join("libstepstack.so")].into_iter().find(|p| p.is_file());
    library.unwrap_or_else(|| panic!("libstepstack.so is not in {}: cargo builds it with the tests (crate-type cdylib)", deps.display()))
}

/// Compiles a C host of the library with the README's command.
fn compile(source: &str, name: &str) -> PathBuf {
    let out = build_dir().join("capi-host");
    std::fs::create_dir_all(&out).unwrap();
    let binary = out.join(name);
    let library_dir = library().parent().unwrap().to_path_buf();
    let output = Command::new("cc")
        .current_dir(root())
        .args([source, "-Iinclude", "-I/usr/include/mujoco", "-Wall", "-Wextra", "-Werror"])
        .arg(format!("-L{}", library_dir.display()))
        .arg(format!("-Wl,-rpath,{}", library_dir.display()))
        .args(["-lstepstack", "-lmujoco", "-lm", "-o"])
        .arg(&binary)
        .output()
        .unwrap_or_else(|e| panic!("cannot run cc ({e}): {SETUP}"));
    assert!(output.status.success(), "{source} does not build:\n{}", String::from_utf8_lossy(&output.stderr));
    binary
}

/// examples/c/host.c, compiled once.
fn host() -> &'static Path {
    static HOST: OnceLock<PathBuf> = OnceLock::new();
    HOST.get_or_init(|| compile("examples/c/host.c", "host"))
}

fn model_and_robot() -> [PathBuf; 2] {
    [root().join("mjcf/hrp2_like.xml"), root().join("mjcf/hrp2_like.toml")]
}

fn text(output: &Output) -> (String, String) {
    (String::from_utf8_lossy(&output.stdout).into_owned(), String::from_utf8_lossy(&output.stderr).into_owned())
}

/// The number after `label` on the line of `text` that starts with `line`.
fn value(text: &str, line: &str, label: &str) -> f64 {
    let found = text.lines().find(|l| l.starts_with(line)).unwrap_or_else(|| panic!("no line {line:?} in:\n{text}"));
    let rest = &found[found.find(label).unwrap_or_else(|| panic!("no {label:?} in {found:?}")) + label.len()..];
    let token = rest.split_whitespace().next().unwrap_or("");
    token.trim_end_matches(',').parse().unwrap_or_else(|_| panic!("{token:?} after {label:?} is not a number in {found:?}"))
}

/// The figures both reaching hosts print: the robot stood 3 s, stepped,
/// reached within 2 cm and stayed up.
fn check_reach(stdout: &str) {
    assert!(value(stdout, "stood:", "lowest pelvis ") > 0.6, "the robot sagged while standing:\n{stdout}");
    assert!(value(stdout, "reached:", "reached: ") >= 1.0, "a ball 1.1 m ahead needs a step:\n{stdout}");
    assert!(value(stdout, "reached:", "hand ") < 20.0, "the hand ended more than 20 mm from the ball:\n{stdout}");
    assert!(value(stdout, "reached:", "lowest pelvis ") > 0.4, "the robot fell while reaching:\n{stdout}");
    assert_eq!(value(stdout, "reached:", "fallback ticks "), 0.0, "{stdout}");
}

#[test]
fn the_c_host_stands_steps_reaches_and_falls_once_uninstalled() {
    let _one = ONE_HOST_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let output = Command::new(host()).args(model_and_robot()).output().unwrap();
    let (stdout, stderr) = text(&output);
    println!("{stdout}{stderr}");
    check_reach(&stdout);
    let limp = value(&stdout, "uninstalled:", "pelvis at ");
    assert!(limp < 0.4, "with the controller uninstalled and zero torques the robot must fall (pelvis at {limp} m)");
    assert!(output.status.success(), "the host reports failure: {:?}\n{stdout}{stderr}", output.status);
}

#[test]
fn valgrind_finds_no_leak_and_no_invalid_access_in_the_c_host() {
    let _one = ONE_HOST_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let output = Command::new("valgrind")
        .args(["--leak-check=full", "--error-exitcode=99"])
        .arg(host())
        .args(model_and_robot())
        .arg("500")
        .output()
        .unwrap_or_else(|e| panic!("cannot run valgrind ({e}): {SETUP}"));
    let (stdout, stderr) = text(&output);
    println!("{stdout}{}", stderr.lines().filter(|l| l.contains("lost") || l.contains("SUMMARY") || l.contains("freed")).collect::<Vec<_>>().join("\n"));
    assert!(stdout.contains("ticks: 500"), "the host did not run its 500 ticks:\n{stdout}{stderr}");
    let no_leak = stderr.contains("definitely lost: 0 bytes") || stderr.contains("All heap blocks were freed -- no leaks are possible");
    assert!(no_leak, "valgrind reports a leak:\n{stderr}");
    assert!(stderr.contains("ERROR SUMMARY: 0 errors"), "valgrind reports invalid accesses:\n{stderr}");
    assert!(output.status.success(), "{:?}\n{stderr}", output.status);
}

#[test]
fn a_python_loop_on_the_mujoco_wheel_stands_steps_and_reaches() {
    let _one = ONE_HOST_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let python = root().join(".venv/bin/python");
    assert!(python.is_file(), "{} is missing (a venv with the PyPI mujoco wheel): {SETUP}", python.display());
    let output = Command::new(&python).arg(root().join("examples/python/mujoco_wheel_host.py")).arg(library()).output().unwrap();
    let (stdout, stderr) = text(&output);
    println!("{stdout}{stderr}");
    assert!(stdout.contains("nq 37, nv 36, nu 30"), "the wheel must load the HRP-2-like MJCF:\n{stdout}{stderr}");
    assert!(stdout.contains("on libmujoco 2.2.2"), "Debian's libmujoco must load beside the wheel:\n{stdout}{stderr}");
    check_reach(&stdout);
    assert!(output.status.success(), "{:?}\n{stdout}{stderr}", output.status);
}

#[test]
fn the_hosts_own_mujoco_errors_still_reach_its_handler_or_mujocos_default() {
    let _one = ONE_HOST_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    let binary = compile("tests/c/error_hooks.c", "error_hooks");
    let handled = Command::new(&binary).args(model_and_robot()).arg("handler").output().unwrap();
    let (stdout, stderr) = text(&handled);
    assert!(stdout.contains("host handler: an error of the host's own"), "{stdout}{stderr}");
    assert!(stdout.contains("host errors: 1, compute after it: 0"), "{stdout}{stderr}");
    assert!(handled.status.success(), "{:?}\n{stdout}{stderr}", handled.status);
    let default = Command::new(&binary).args(model_and_robot()).arg("default").output().unwrap();
    let (stdout, stderr) = text(&default);
    assert_eq!(default.status.code(), Some(1), "MuJoCo's default ends the process with exit(1):\n{stdout}{stderr}");
    assert!(stderr.contains("ERROR: an error of the host's own"), "{stdout}{stderr}");
}

/// Child processes killed when the test ends, passed or not.
struct Processes(Vec<Child>);

impl Drop for Processes {
    fn drop(&mut self) {
        for child in self.0.iter_mut().rev() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// The status file's `key value` lines.
fn status_value(status: &str, key: &str) -> Option<f64> {
    status.lines().find_map(|l| l.strip_prefix(key).and_then(|rest| rest.strip_prefix(' '))).and_then(|v| v.trim().parse().ok())
}

/// Runs `mujoco-simulate` on `model` under Xvfb with the library
/// preloaded until its status file shows `until` s simulated (at most 120 s
/// of wall time); returns the status and the viewer's stderr.
fn run_viewer(model: &Path, until: f64, name: &str) -> (String, String) {
    let mut processes = Processes(Vec::new());
    let mut xvfb = Command::new("Xvfb")
        .args(["-displayfd", "1", "-screen", "0", "1280x800x24", "-nolisten", "tcp"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start Xvfb ({e}): {SETUP}"));
    let mut display = String::new();
    BufReader::new(xvfb.stdout.take().unwrap()).read_line(&mut display).unwrap();
    processes.0.push(xvfb);
    let display = format!(":{}", display.trim());

    let out = build_dir().join("capi-host");
    std::fs::create_dir_all(&out).unwrap();
    let status_file = out.join(format!("{name}_status.txt"));
    let _ = std::fs::remove_file(&status_file);
    let log = out.join(format!("{name}.log"));
    let simulate = Command::new("mujoco-simulate")
        .arg(model)
        .env("DISPLAY", &display)
        .env("LD_PRELOAD", library())
        .env("STEPSTACK_ROBOT", root().join("mjcf/hrp2_like.toml"))
        .env("STEPSTACK_STATUS", &status_file)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start mujoco-simulate ({e}): {SETUP}"));
    processes.0.push(simulate);

    // The viewer steps in real time when it can; on a busy machine slower.
    let start = Instant::now();
    let mut status = String::new();
    while start.elapsed() < Duration::from_secs(120) {
        std::thread::sleep(Duration::from_millis(250));
        status = std::fs::read_to_string(&status_file).unwrap_or_default();
        if status_value(&status, "time").is_some_and(|t| t >= until) {
            break;
        }
        if let Ok(Some(exit)) = processes.0[1].try_wait() {
            panic!("mujoco-simulate exited ({exit}):\n{}", std::fs::read_to_string(&log).unwrap_or_default());
        }
    }
    drop(processes);
    let stderr = std::fs::read_to_string(&log).unwrap_or_default();
    println!("{name} after {:.1} s:\n{status}{stderr}", start.elapsed().as_secs_f64());
    let time = status_value(&status, "time").unwrap_or_else(|| panic!("the plugin wrote no status:\n{stderr}"));
    assert!(time >= until, "only {time} s simulated in 120 s");
    (status, stderr)
}

/// The robot is up, was controlled every step, never fell back, and its
/// hand is on the target ball.
fn check_viewer_status(status: &str, stderr: &str, seconds: f64) {
    assert_eq!(status_value(status, "up"), Some(1.0), "the robot is not up:\n{status}");
    assert!(status_value(status, "ticks").is_some_and(|t| t >= 1000.0 * seconds), "the controller ran fewer ticks than {seconds} s of steps:\n{status}");
    assert_eq!(status_value(status, "fallback_ticks"), Some(0.0), "{status}");
    assert!(status_value(status, "last_code").is_some_and(|c| c >= 0.0), "{status}\n{stderr}");
    assert!(status_value(status, "hand_error").is_some_and(|e| e < 0.02), "the hand is not on the target ball:\n{status}");
}

#[test]
fn mujoco_simulate_runs_the_preloaded_controller_under_xvfb() {
    let _one = ONE_HOST_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    // The shipped model: its target ball is within reach.
    let (status, stderr) = run_viewer(&model_and_robot()[0], 2.0, "simulate");
    check_viewer_status(&status, &stderr, 2.0);
}

#[test]
fn in_mujoco_simulate_the_hand_follows_a_far_ball_with_a_step() {
    let _one = ONE_HOST_AT_A_TIME.lock().unwrap_or_else(|p| p.into_inner());
    // The same model with the target ball where a drag would put it, 1.1 m
    // ahead of the right hand: the hand follows it, which takes a step.
    let xml = std::fs::read_to_string(&model_and_robot()[0]).unwrap();
    let moved = xml.replace(r#"<body name="target" mocap="true" pos="0.58 -0.36 1.18">"#, r#"<body name="target" mocap="true" pos="1.18 -0.25 1.0">"#);
    assert_ne!(moved, xml, "the model's target body is not where this test expects it");
    let model = build_dir().join("capi-host").join("hrp2_like_far_ball.xml");
    std::fs::create_dir_all(model.parent().unwrap()).unwrap();
    std::fs::write(&model, moved).unwrap();
    let (status, stderr) = run_viewer(&model, 4.0, "simulate_far_ball");
    check_viewer_status(&status, &stderr, 4.0);
    assert!(status_value(&status, "steps").is_some_and(|s| s >= 1.0), "a ball 1.1 m ahead needs a step:\n{status}");
}
