//! The command line: bad input gets one clear line and a non-zero exit
//! before anything is simulated, and nothing is written.

use std::path::PathBuf;
use std::process::Command;

fn unique_folder(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("stepstack-cli-{name}-{}", std::process::id()))
}

/// Runs `stepstack reach` with `args` into a fresh output folder; returns
/// (exit success, stderr, whether the folder exists afterwards).
fn reach(name: &str, args: &[&str]) -> (bool, String, bool) {
    let out = unique_folder(name);
    let _ = std::fs::remove_dir_all(&out);
    let output = Command::new(env!("CARGO_BIN_EXE_stepstack"))
        .arg("reach")
        .args(args)
        .arg("--out")
        .arg(&out)
        .output()
        .expect("the binary runs");
    let written = out.exists();
    let _ = std::fs::remove_dir_all(&out);
    (output.status.success(), String::from_utf8_lossy(&output.stderr).into_owned(), written)
}

fn assert_refused(name: &str, args: &[&str], expected: &str) {
    let (ok, stderr, written) = reach(name, args);
    assert!(!ok, "{args:?} must fail");
    assert!(stderr.contains(expected), "{args:?}: the message should mention {expected:?}, got:\n{stderr}");
    assert!(!written, "{args:?}: nothing may be written");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn an_unparsable_number_is_refused() {
    assert_refused("number", &["--duration", "four"], "four");
}

#[test]
fn an_unknown_mode_is_refused_with_the_known_ones() {
    assert_refused("mode", &["--mode", "fly"], "cp-step");
}

#[test]
fn a_ball_inside_the_floor_is_refused() {
    assert_refused("floor", &["--ball=0.9,-0.25,-0.1"], "inside the floor");
}

#[test]
fn a_malformed_ball_is_refused() {
    assert_refused("ball", &["--ball", "0.9,-0.25"], "X,Y,Z");
}

#[test]
fn an_unknown_hand_is_refused() {
    assert_refused("hand", &["--hand", "middle"], "middle");
}

#[test]
fn a_config_key_that_does_not_exist_is_refused_with_its_line() {
    let config = unique_folder("config").with_extension("toml");
    std::fs::write(&config, "[hard]\nfriction_coefficient = 0.7\nfrictoin = 0.5\n").unwrap();
    assert_refused("config-key", &["--config", config.to_str().unwrap()], "line 3");
    std::fs::write(&config, "[[levels]]\ntasks = [{ kind = \"hand\", hand = \"right\", kp = -4.0 }]\n").unwrap();
    assert_refused("config-gain", &["--config", config.to_str().unwrap()], "kp must be positive");
    let _ = std::fs::remove_file(&config);
}

#[test]
fn a_missing_config_file_is_refused() {
    assert_refused("config-missing", &["--config", "/nonexistent/stack.toml"], "/nonexistent/stack.toml");
}

#[test]
fn help_explains_the_reach_command() {
    let output = Command::new(env!("CARGO_BIN_EXE_stepstack")).args(["reach", "--help"]).output().unwrap();
    let text = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success());
    for flag in ["--mode", "--hand", "--ball", "--duration", "--step-height", "--out", "--config", "--video", "--frames"] {
        assert!(text.contains(flag), "--help must document {flag}");
    }
}

#[test]
fn a_short_run_writes_its_log_and_plots() {
    let out = unique_folder("short");
    let _ = std::fs::remove_dir_all(&out);
    let output = Command::new(env!("CARGO_BIN_EXE_stepstack"))
        .args(["reach", "--mode", "com", "--duration", "0.3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("outcome:") && stdout.contains("timeline:"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("reach_com.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("time_s,com_x_m"));
    // One row per 1 ms control tick over 0.3 s.
    assert_eq!(lines.len() - 1, 300);
    for plot in ["forward_com.png", "forward_com.svg", "top_com.png", "top_com.svg"] {
        assert!(std::fs::metadata(out.join(plot)).map(|m| m.len() > 1000).unwrap_or(false), "{plot} missing or empty");
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// Runs `stepstack ARGS --out FOLDER`; returns (exit code, stderr, whether the folder exists after).
fn run(name: &str, args: &[&str]) -> (Option<i32>, String, bool) {
    let out = unique_folder(name);
    let _ = std::fs::remove_dir_all(&out);
    let output = Command::new(env!("CARGO_BIN_EXE_stepstack")).args(args).arg("--out").arg(&out).output().expect("the binary runs");
    let written = out.exists();
    let _ = std::fs::remove_dir_all(&out);
    (output.status.code(), String::from_utf8_lossy(&output.stderr).into_owned(), written)
}

#[test]
fn bad_push_map_and_soak_flags_are_refused_before_anything_runs() {
    let cases: [(&str, &[&str], &str); 9] = [
        ("shard-range", &["push-map", "--shard", "3/2"], "3/2"),
        ("shard-zero", &["push-map", "--shard", "0/0"], "at least one slice"),
        ("shard-syntax", &["push-map", "--shard", "2"], "I/N"),
        ("push-negative", &["push", "--direction", "0", "--impulse", "-5"], "zero or positive"),
        ("push-body", &["push", "--direction", "0", "--impulse", "5", "--body", "nose"], "no body \"nose\""),
        ("push-mode", &["push", "--direction", "0", "--impulse", "5", "--mode", "com"], "cp-step"),
        ("map-mode", &["push-map", "--mode", "fly"], "cp-step"),
        ("soak-range", &["soak", "--min-impulse", "10", "--max-impulse", "5"], "--min-impulse"),
        ("push-plant", &["push", "--direction", "0", "--impulse", "5", "--plant", "/nonexistent/robot.xml"], "/nonexistent/robot.xml"),
    ];
    for (name, args, expected) in cases {
        let (code, stderr, written) = run(name, args);
        assert_eq!(code, Some(2), "{args:?} must exit with 2; stderr:\n{stderr}");
        assert!(stderr.contains(expected), "{args:?}: the message should mention {expected:?}, got:\n{stderr}");
        assert!(!written, "{args:?}: nothing may be written");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
}

#[test]
fn push_and_reach_exit_with_1_when_the_robot_falls_and_0_when_it_stands() {
    let (code, stderr, _) = run("push-fall", &["push", "--direction", "0", "--impulse", "70", "--mode", "cp", "--duration", "2", "--no-plots"]);
    assert_eq!(code, Some(1), "a 70 N·s push without a step topples the robot; stderr:\n{stderr}");
    let (code, stderr, _) = run("push-stand", &["push", "--direction", "0", "--impulse", "5", "--duration", "1.5", "--no-plots"]);
    assert_eq!(code, Some(0), "{stderr}");
    let (code, stderr, _) = run("reach-fall", &["reach", "--mode", "none", "--duration", "2", "--no-plots"]);
    assert_eq!(code, Some(1), "without CoM or CP control the reach falls (the paper's Fig. 5); stderr:\n{stderr}");
}

#[test]
fn a_soak_writes_one_line_per_seed_and_the_timeline_of_every_seed() {
    // Two seeds of 4 s: pushes at 1 s and 3.5 s each, 5 to 10 N·s, which
    // the robot stands without a step from its initial stance.
    let out = unique_folder("soak-timeline");
    let _ = std::fs::remove_dir_all(&out);
    let output = Command::new(env!("CARGO_BIN_EXE_stepstack"))
        .args(["soak", "--duration", "4", "--seeds", "2", "--seed", "7", "--min-impulse", "5", "--max-impulse", "10", "--jobs", "1", "--out"])
        .arg(&out)
        .output()
        .expect("the binary runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");
    let summary = std::fs::read_to_string(out.join("soak_cp-step.csv")).expect("the summary is written");
    assert_eq!(summary.lines().count(), 3, "a header and one line per seed:\n{summary}");
    let timeline = std::fs::read_to_string(out.join("soak_cp-step_timeline.csv")).expect("the timeline is written");
    for seed in ["7", "8"] {
        let pushes: Vec<&str> = timeline.lines().filter(|l| l.starts_with(&format!("{seed},")) && l.contains(",push,")).collect();
        assert_eq!(pushes.len(), 2, "seed {seed}: two pushes in 4 s:\n{timeline}");
        for line in pushes {
            let impulse: f64 = line.rsplit(',').next().unwrap().parse().expect("an impulse");
            assert!((5.0..=10.0).contains(&impulse), "{line}");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}
