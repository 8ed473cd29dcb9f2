//! The C ABI's entry points called as a host calls them: bad input gets an
//! error code and a message, never a crash; a panic inside comes back as a
//! code; a tick at the same time repeats itself; an earlier time restarts.
//! No test here installs the controller in `mjcb_control`, which is
//! process-wide (tests/capi_hosts.rs does, in processes of its own).

use std::ffi::{c_char, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use stepstack::capi::*;
use stepstack::sim::{Data, Model};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn c_path(path: impl AsRef<Path>) -> CString {
    CString::new(path.as_ref().to_str().unwrap()).unwrap()
}

fn description() -> CString {
    c_path(root().join("mjcf/hrp2_like.toml"))
}

fn hrp2_model() -> Arc<Model> {
    Arc::new(Model::from_xml_file(root().join("mjcf/hrp2_like.xml")).unwrap())
}

/// A file of the test's own, removed at the end.
struct TempFile(PathBuf);

impl TempFile {
    fn new(name: &str, text: &str) -> TempFile {
        let path = std::env::temp_dir().join(format!("stepstack-capi-{}-{name}", std::process::id()));
        std::fs::write(&path, text).unwrap();
        TempFile(path)
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

/// stepstack_new's outcome: the controller, or the message it wrote.
fn new_with(model: *const stepstack::sim::mjModel, robot: &CStr, stack: Option<&CStr>) -> Result<*mut StepstackController, String> {
    let mut error = [0 as c_char; 512];
    let stack = stack.map_or(std::ptr::null(), CStr::as_ptr);
    // SAFETY: a valid model or NULL, NUL-terminated strings, a 512-byte buffer.
    let c = unsafe { stepstack_new(model, robot.as_ptr(), stack, error.as_mut_ptr(), error.len()) };
    // SAFETY: stepstack_new NUL-terminates the buffer.
    let message = unsafe { CStr::from_ptr(error.as_ptr()) }.to_string_lossy().into_owned();
    if c.is_null() { Err(message) } else { Ok(c) }
}

fn last_error(c: *const StepstackController) -> String {
    // SAFETY: c is NULL or live; the string is NUL-terminated.
    unsafe { CStr::from_ptr(stepstack_last_error(c)) }.to_string_lossy().into_owned()
}

fn balance(c: *const StepstackController) -> StepstackBalance {
    let mut out = StepstackBalance::default();
    // SAFETY: a live controller and a writable struct.
    assert_eq!(unsafe { stepstack_balance(c, &mut out) }, STEPSTACK_OK);
    out
}

/// The HRP-2-like robot at its keyframe in a host's data, with a controller
/// for it made from the host's model.
struct Host {
    model: Arc<Model>,
    data: Data,
    c: *mut StepstackController,
}

impl Host {
    fn new() -> Host {
        let model = hrp2_model();
        let mut data = Data::new(&model).unwrap();
        data.reset_to_keyframe(model.key("half_sitting").unwrap()).unwrap();
        data.forward().unwrap();
        let c = new_with(model.as_raw(), &description(), None).unwrap();
        Host { model, data, c }
    }

    /// One tick through stepstack_compute, between mj_step1 and mj_step2.
    fn tick(&mut self) -> i32 {
        self.data.step1().unwrap();
        // SAFETY: a live controller, the model and its data.
        let code = unsafe { stepstack_compute(self.c, self.model.as_raw(), self.data.as_raw_mut()) };
        self.data.step2().unwrap();
        code
    }

    fn compute_state(&self, time: f64, qpos: &[f64], tau: &mut [f64]) -> i32 {
        // SAFETY: arrays of the model's sizes.
        unsafe { stepstack_compute_state(self.c, time, qpos.as_ptr(), self.data.qvel().as_ptr(), self.data.sensordata().as_ptr(), tau.as_mut_ptr()) }
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        // SAFETY: made by stepstack_new, freed once.
        unsafe { stepstack_free(self.c) };
    }
}

#[test]
fn a_null_model_is_refused_with_a_message() {
    let message = new_with(std::ptr::null(), &description(), None).unwrap_err();
    assert!(message.contains("NULL"), "{message}");
}

#[test]
fn a_missing_or_malformed_robot_description_is_refused_with_a_message() {
    let model = hrp2_model();
    let missing = new_with(model.as_raw(), &c_path("/nonexistent/robot.toml"), None).unwrap_err();
    assert!(missing.contains("cannot read robot description /nonexistent/robot.toml"), "{missing}");
    let garbage = TempFile::new("robot.toml", "name = \"x\"\nsoles = [ this is not TOML\n");
    let malformed = new_with(model.as_raw(), &c_path(&garbage.0), None).unwrap_err();
    assert!(malformed.contains("is invalid") && malformed.contains("line 2"), "{malformed}");
    // SAFETY: a NULL description with a valid model and no error buffer.
    let c = unsafe { stepstack_new(model.as_raw(), std::ptr::null(), std::ptr::null(), std::ptr::null_mut(), 0) };
    assert!(c.is_null());
}

#[test]
fn a_model_of_another_robot_is_refused_with_the_name_it_lacks() {
    let ball = Model::from_xml_string(r#"<mujoco><worldbody><body name="ball"><freejoint/><geom size="0.1"/></body></worldbody></mujoco>"#).unwrap();
    let message = new_with(ball.as_raw(), &description(), None).unwrap_err();
    assert!(message.contains("does not fit the robot description") && message.contains("\"pelvis\""), "{message}");
}

#[test]
fn a_stack_file_with_a_typo_is_refused_with_its_line() {
    let model = hrp2_model();
    let stack = TempFile::new("stack.toml", "[[levels]]\ntasks = [{ kind = \"com\", axes = \"xyz\", kp = 100.0 }]\n\n[[levels]]\ntasks = [{ kind = \"postur\", kp = 50.0 }]\n");
    let message = new_with(model.as_raw(), &description(), Some(&c_path(&stack.0))).unwrap_err();
    assert!(message.contains("postur") && message.contains("line 5"), "{message}");
    let missing = new_with(model.as_raw(), &description(), Some(&c_path("/nonexistent/stack.toml"))).unwrap_err();
    assert!(missing.contains("/nonexistent/stack.toml"), "{missing}");
}

#[test]
fn the_error_buffer_is_cut_to_its_size_and_terminated() {
    let mut error = [b'x' as c_char; 8];
    // SAFETY: a NULL model, NUL-terminated description, an 8-byte buffer.
    let c = unsafe { stepstack_new(std::ptr::null(), description().as_ptr(), std::ptr::null(), error.as_mut_ptr(), error.len()) };
    assert!(c.is_null());
    // SAFETY: the buffer is NUL-terminated within its 8 bytes.
    let message = unsafe { CStr::from_ptr(error.as_ptr()) }.to_bytes().len();
    assert_eq!(message, 7);
}

#[test]
fn compute_with_a_model_of_other_sizes_is_refused_and_leaves_ctrl_alone() {
    let mut host = Host::new();
    assert_eq!(host.tick(), STEPSTACK_OK);
    let ball = Arc::new(Model::from_xml_string(r#"<mujoco><worldbody><body name="ball"><freejoint/><geom size="0.1"/></body><body name="ball2"><freejoint/><geom size="0.1"/></body></worldbody><actuator/></mujoco>"#).unwrap());
    let mut data = Data::new(&ball).unwrap();
    // SAFETY: a live controller, a valid model and its data.
    let code = unsafe { stepstack_compute(host.c, ball.as_raw(), data.as_raw_mut()) };
    assert_eq!(code, STEPSTACK_ERROR_MODEL);
    let message = last_error(host.c);
    assert!(message.contains("nq is 14"), "the first difference is named: {message}");
    // The controller goes on with its own model afterwards.
    assert_eq!(host.tick(), STEPSTACK_OK);
    assert_eq!(last_error(host.c), "");
}

#[test]
fn compute_with_a_model_of_the_same_sizes_and_other_names_names_the_first_difference() {
    let mut host = Host::new();
    let xml = std::fs::read_to_string(root().join("mjcf/hrp2_like.xml")).unwrap();
    let renamed = Arc::new(Model::from_xml_string(&xml.replace("\"RARM_JOINT3\"", "\"RARM_ELBOW\"")).unwrap());
    assert_eq!((renamed.nq(), renamed.nv(), renamed.nu()), (host.model.nq(), host.model.nv(), host.model.nu()));
    let mut data = Data::new(&renamed).unwrap();
    data.reset_to_keyframe(renamed.key("half_sitting").unwrap()).unwrap();
    data.forward().unwrap();
    // SAFETY: a live controller, a valid model and its data.
    let code = unsafe { stepstack_compute(host.c, renamed.as_raw(), data.as_raw_mut()) };
    assert_eq!(code, STEPSTACK_ERROR_MODEL);
    let message = last_error(host.c);
    assert!(message.contains("\"RARM_ELBOW\"") && message.contains("\"RARM_JOINT3\""), "{message}");
    assert_eq!(host.tick(), STEPSTACK_OK);
}

#[test]
fn an_unknown_hand_and_a_non_finite_target_are_refused() {
    let host = Host::new();
    let xyz = [1.0, 0.0, 1.0];
    // SAFETY: a live controller, a NUL-terminated name, 3 doubles.
    let code = unsafe { stepstack_set_hand_target(host.c, c"tail".as_ptr(), xyz.as_ptr()) };
    assert_eq!(code, STEPSTACK_ERROR_ARGUMENT);
    let message = last_error(host.c);
    assert!(message.contains("no hand \"tail\"") && message.contains("right, left"), "{message}");
    let nan = [f64::NAN, 0.0, 1.0];
    // SAFETY: as above.
    assert_eq!(unsafe { stepstack_set_hand_target(host.c, c"right".as_ptr(), nan.as_ptr()) }, STEPSTACK_ERROR_ARGUMENT);
    // SAFETY: as above; NULL stops the hand.
    assert_eq!(unsafe { stepstack_set_hand_target(host.c, c"right".as_ptr(), std::ptr::null()) }, STEPSTACK_OK);
}

#[test]
fn nan_in_qpos_gives_a_code_a_message_and_finite_torques() {
    let host = Host::new();
    let mut tau = vec![0.0; host.model.nu()];
    let mut qpos = host.data.qpos().to_vec();
    qpos[10] = f64::NAN;
    // At the first tick the controller cannot start from such a state.
    assert_eq!(host.compute_state(0.0, &qpos, &mut tau), STEPSTACK_ERROR_STATE);
    assert!(last_error(host.c).contains("qpos[10] is not finite"), "{}", last_error(host.c));
    assert!(tau.iter().all(|t| *t == 0.0), "an error leaves tau untouched");
    // Once running, it holds the last torques, damped, and says why.
    let good = host.data.qpos().to_vec();
    assert_eq!(host.compute_state(0.0, &good, &mut tau), STEPSTACK_OK);
    assert_eq!(host.compute_state(0.001, &qpos, &mut tau), STEPSTACK_NON_FINITE_STATE);
    assert!(last_error(host.c).contains("qpos[10] is not finite"), "{}", last_error(host.c));
    assert!(tau.iter().all(|t| t.is_finite()));
    assert_eq!(balance(host.c).fallback_count, 1);
}

#[test]
fn null_arguments_get_an_error_code() {
    let mut host = Host::new();
    let mut tau = vec![0.0; host.model.nu()];
    // SAFETY: every pointer is NULL or valid; NULLs must be refused.
    unsafe {
        assert_eq!(stepstack_compute(std::ptr::null_mut(), host.model.as_raw(), host.data.as_raw_mut()), STEPSTACK_ERROR_NULL);
        assert_eq!(stepstack_compute(host.c, std::ptr::null(), host.data.as_raw_mut()), STEPSTACK_ERROR_NULL);
        assert_eq!(stepstack_compute(host.c, host.model.as_raw(), std::ptr::null_mut()), STEPSTACK_ERROR_NULL);
        assert_eq!(stepstack_compute_state(host.c, 0.0, std::ptr::null(), std::ptr::null(), std::ptr::null(), tau.as_mut_ptr()), STEPSTACK_ERROR_NULL);
        assert_eq!(stepstack_set_hand_target(host.c, std::ptr::null(), std::ptr::null()), STEPSTACK_ERROR_NULL);
        assert_eq!(stepstack_balance(host.c, std::ptr::null_mut()), STEPSTACK_ERROR_NULL);
        assert_eq!(stepstack_install(std::ptr::null_mut()), STEPSTACK_ERROR_NULL);
        assert!(!stepstack_last_error(std::ptr::null()).is_null());
        stepstack_free(std::ptr::null_mut());
    }
    assert!(last_error(std::ptr::null()).contains("NULL"));
}

#[test]
fn a_panic_inside_comes_back_as_an_error_code_and_the_controller_stays_refused() {
    let mut host = Host::new();
    assert_eq!(host.tick(), STEPSTACK_OK);
    // SAFETY: a live controller.
    assert_eq!(unsafe { testing_panic_on_next_compute(host.c) }, STEPSTACK_OK);
    assert_eq!(host.tick(), STEPSTACK_ERROR_PANIC);
    let message = last_error(host.c);
    assert!(message.contains("panicked") && message.contains("free it"), "{message}");
    assert_eq!(host.tick(), STEPSTACK_ERROR_PANIC, "a controller a panic went through is not used again");
    assert_eq!(last_error(host.c), message);
}

#[test]
fn a_tick_at_the_time_of_the_last_one_repeats_its_torques_and_advances_nothing() {
    let mut host = Host::new();
    for _ in 0..300 {
        assert_eq!(host.tick(), STEPSTACK_OK);
    }
    // A paused viewer: mj_forward again and again at the data's time (the
    // first call is the tick of that time), while the user drags the robot.
    let forward = |host: &mut Host| {
        host.data.forward().unwrap();
        // SAFETY: a live controller, the model and its data.
        unsafe { stepstack_compute(host.c, host.model.as_raw(), host.data.as_raw_mut()) }
    };
    assert_eq!(forward(&mut host), STEPSTACK_OK);
    let before = balance(host.c);
    assert_eq!(before.time, host.data.time());
    let ctrl = host.data.ctrl().to_vec();
    for nudge in 1..=3 {
        host.data.qpos_mut()[0] += 0.01;
        host.data.ctrl_mut().fill(0.0);
        assert_eq!(forward(&mut host), STEPSTACK_OK);
        assert_eq!(host.data.ctrl(), &ctrl[..], "repeat {nudge}: the same time gives the same torques");
    }
    let mut tau = vec![0.0; host.model.nu()];
    let qpos = host.data.qpos().to_vec();
    assert_eq!(host.compute_state(before.time, &qpos, &mut tau), STEPSTACK_OK);
    assert_eq!(tau, ctrl, "stepstack_compute_state follows the same rule");
    let after = balance(host.c);
    assert_eq!((after.ticks, after.time, after.com, after.capture_point), (before.ticks, before.time, before.com, before.capture_point), "nothing advanced");
}

#[test]
fn an_earlier_time_restarts_the_controller_from_the_hosts_state() {
    // One controller runs a reach for 1.5 s (it steps), then the host resets
    // to the keyframe at t = 0; another is fresh. After the reset both must
    // tick alike: the restart rebuilt the first from the host's state.
    let mut running = Host::new();
    let ball = [1.18, -0.25, 1.0];
    // SAFETY: a live controller, a NUL-terminated name, 3 doubles.
    assert_eq!(unsafe { stepstack_set_hand_target(running.c, c"right".as_ptr(), ball.as_ptr()) }, STEPSTACK_OK);
    while running.data.time() < 1.5 {
        assert!(running.tick() >= 0);
    }
    assert_eq!(balance(running.c).steps, 1, "the reach stepped before the reset");
    let mut fresh = Host::new();
    // SAFETY: as above.
    assert_eq!(unsafe { stepstack_set_hand_target(fresh.c, c"right".as_ptr(), ball.as_ptr()) }, STEPSTACK_OK);
    running.data.reset_to_keyframe(running.model.key("half_sitting").unwrap()).unwrap();
    running.data.forward().unwrap();
    for tick in 0..200 {
        let (a, b) = (running.tick(), fresh.tick());
        assert_eq!(a, b);
        let gap = running.data.ctrl().iter().zip(fresh.data.ctrl()).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        assert!(gap < 1e-9, "tick {tick} after the reset: torques differ by {gap} N·m");
    }
    let (a, b) = (balance(running.c), balance(fresh.c));
    assert_eq!((a.steps, a.phase), (b.steps, b.phase));
}

#[test]
fn the_sizes_are_those_of_the_robots_model() {
    let host = Host::new();
    let mut sizes = StepstackSizes::default();
    // SAFETY: a live controller and a writable struct.
    assert_eq!(unsafe { stepstack_sizes(host.c, &mut sizes) }, STEPSTACK_OK);
    assert_eq!((sizes.nq, sizes.nv, sizes.nu, sizes.nsensordata, sizes.timestep), (37, 36, 30, 14, 0.001));
    // SAFETY: a static NUL-terminated string.
    let version = unsafe { CStr::from_ptr(stepstack_version()) }.to_string_lossy().into_owned();
    assert!(version.starts_with("stepstack ") && version.ends_with("(MuJoCo 2.2.2 ABI)"), "{version}");
}

#[test]
fn a_push_like_the_viewers_perturbation_makes_the_robot_step_and_stay_up() {
    // mujoco-simulate's mouse perturbation writes xfrc_applied on the
    // selected body; here a push on the chest toward the robot's left (+y)
    // for 0.1 s from 1 s. Measured with the balance stack, 0.1 s pushes:
    // toward +y 20 N·s is held without a step, 25 to 35 N·s take one step
    // and the robot stands, 40 N·s fall; forward, 40 N·s is held without a
    // step and 43 N·s or more fall after steps. 30 N·s is the middle of the
    // window where a step saves it.
    let mut host = Host::new();
    let chest = host.model.body("chest").unwrap().index();
    let mut lowest = f64::INFINITY;
    while host.data.time() < 4.0 {
        let pushing = (1.0..1.1).contains(&host.data.time());
        host.data.xfrc_applied_mut()[6 * chest + 4] = if pushing { PUSH_FORCE } else { 0.0 };
        assert!(host.tick() >= 0, "{}", last_error(host.c));
        lowest = lowest.min(host.data.qpos()[2]);
    }
    let after = balance(host.c);
    let speed = after.com_velocity.iter().map(|v| v * v).sum::<f64>().sqrt();
    println!("push of {} N·s: {} step(s), lowest pelvis {lowest:.3} m, CoM speed at the end {speed:.3} m/s", PUSH_FORCE * 0.1, after.steps);
    assert!(after.steps >= 1, "a push of {} N·s must make the robot step", PUSH_FORCE * 0.1);
    assert!(lowest > 0.4, "the robot fell: pelvis down to {lowest:.3} m");
    assert!(speed < 0.05, "the robot is not at rest 2.9 s after the push: CoM at {speed:.3} m/s");
    assert_eq!(after.fallback_count, 0);
}

/// Sideways force of the push, N (for 0.1 s: 30 N·s).
const PUSH_FORCE: f64 = 300.0;
