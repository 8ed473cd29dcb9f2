/*
 * stepstack: a whole-body controller for humanoids (capture point,
 * strict-priority hierarchical QP, automatic stepping) as a MuJoCo 2.2
 * control plugin. Generated from src/capi by cbindgen; do not edit.
 *
 * ABI: built on MuJoCo 2.2.2's headers. stepstack_new and stepstack_compute
 * take that version's mjModel and mjData; a host on another MuJoCo (e.g.
 * Python's `mujoco` wheels) uses stepstack_new_from_file and
 * stepstack_compute_state with plain arrays.
 *
 * Ownership: a StepstackController is made by stepstack_new* and freed by
 * stepstack_free; it copies what it needs from the host's model. Strings
 * it returns belong to it (stepstack_last_error) or are static.
 *
 * Threads: one call at a time per controller (another thread's call gets
 * STEPSTACK_ERROR_BUSY); mjcb_control is process-wide, so one controller
 * at a time is installed.
 *
 * Errors: no call exits, aborts or lets a panic out; each returns a code
 * and leaves a message. MuJoCo errors raised inside stepstack's calls
 * become messages; the host's own MuJoCo errors still go to the handler it
 * set (mju_user_error), or to MuJoCo's default (print, exit(1)).
 *
 * Units: SI (s, m, N, N·m, rad); arrays in MuJoCo's layouts.
 */

#ifndef STEPSTACK_H
#define STEPSTACK_H

#include <stddef.h>
#include <stdint.h>
#include <mujoco/mujoco.h>
#if !defined(mjVERSION_HEADER) || mjVERSION_HEADER != 222
#error "stepstack's C ABI is built on MuJoCo 2.2.2's headers (mjVERSION_HEADER 222)"
#endif

// The tick solved every level; `ctrl` holds its torques.
#define STEPSTACK_OK 0

// Solved, but some level only inaccurately.
#define STEPSTACK_INACCURATE 1

// A task level failed numerically and was skipped; the hard level holds.
#define STEPSTACK_DEGRADED 2

// The hard level was met only up to a small least-squares slack.
#define STEPSTACK_HARD_RELAXED 3

// No solution: the fallback torque (the last torques, damped) was written.
#define STEPSTACK_FALLBACK 4

// The state held a NaN or an infinity: the fallback torque was written.
#define STEPSTACK_NON_FINITE_STATE 5

// A required pointer argument was NULL.
#define STEPSTACK_ERROR_NULL -1

// The host's model is not the controller's (sizes or names differ).
#define STEPSTACK_ERROR_MODEL -2

// An argument was refused: an unknown hand, a non-finite target, a
// string that is not UTF-8.
#define STEPSTACK_ERROR_ARGUMENT -3

// The state cannot start the controller (a NaN at the first tick or
// after a reset, a non-finite time).
#define STEPSTACK_ERROR_STATE -4

// Another thread is inside a call on the same controller.
#define STEPSTACK_ERROR_BUSY -5

// stepstack panicked inside the call; the controller is unusable: free it.
#define STEPSTACK_ERROR_PANIC -6

// The robot description or its model could not be used (stepstack_new*).
#define STEPSTACK_ERROR_ROBOT -7

// The stack file could not be used (stepstack_new*).
#define STEPSTACK_ERROR_STACK -8

// Both soles on the ground.
#define STEPSTACK_PHASE_DOUBLE_SUPPORT 0

// A foot has lifted off and rises to the step height.
#define STEPSTACK_PHASE_LIFTING 1

// A foot descends toward the capture point.
#define STEPSTACK_PHASE_LANDING 2

// A controller owned by a C host (opaque). Made by `stepstack_new` or
// `stepstack_new_from_file`, freed by `stepstack_free`.
typedef struct StepstackController StepstackController;

// The controller's balance after its last tick (`stepstack_balance`).
typedef struct {
  // Time of the last tick, s.
  double time;
  // Whole-robot centre of mass, world frame, m.
  double com[3];
  // Its velocity, m/s.
  double com_velocity[3];
  // Horizontal capture point ξ = c + ċ/ω, world frame, m.
  double capture_point[2];
  // Linear-inverted-pendulum frequency ω = √(g / z_c), 1/s.
  double omega;
  // One of `STEPSTACK_PHASE_*`.
  int phase;
  // The swinging sole (0: the description's first sole, 1: the second), or -1.
  int swing_sole;
  // 1 for each sole the controller holds in contact, else 0.
  int in_contact[2];
  // Normal force each sole's sensor measures, N.
  double sole_forces[2];
  // Lift-offs since the controller (re)started.
  uint64_t steps;
  // Ticks that wrote the fallback torque since the controller (re)started.
  uint64_t fallback_count;
  // Ticks computed (repeated same-time calls not counted).
  uint64_t ticks;
  // The code the last tick returned.
  int last_code;
} StepstackBalance;

// The sizes of the controller's model (`stepstack_sizes`): those of the
// arrays `stepstack_compute_state` takes.
typedef struct {
  // Generalised positions (qpos).
  int nq;
  // Degrees of freedom (qvel).
  int nv;
  // Actuators (tau, ctrl).
  int nu;
  // Sensor outputs (sensordata).
  int nsensordata;
  // The model's timestep, which is the control period, s.
  double timestep;
} StepstackSizes;

#ifdef __cplusplus
extern "C" {
#endif // __cplusplus

// Makes a controller for the host's model `m`, of the robot described by
// `robot_description` (the TOML file beside the MJCF: soles, hands,
// posture; its `mjcf` entry is not read, the host's model is used), with
// the stack of `stack_file` (TOML, see `examples/stacks/`) or, when it is
// NULL, the built-in balance stack: the capture point in the extended
// polygon with stepping, the swing foot, the trunk upright with the CoM
// height, one task per hand (idle until `stepstack_set_hand_target`), the
// CoM brought to rest, the posture.
//
// The controller keeps a copy of `m`; later ticks check the host's model
// against it. It is built at the robot's nominal keyframe and restarts
// from the host's state at its first tick.
//
// Returns NULL on failure, with a NUL-terminated message in `error` (cut
// to `error_size` bytes; `error` may be NULL). Free the controller with
// `stepstack_free`.
//
// # Safety
// `m` is NULL or a valid `mjModel` of MuJoCo 2.2.2; the strings are NULL
// or NUL-terminated; `error` is NULL or writable for `error_size` bytes.
StepstackController *stepstack_new(const mjModel *m, const char *robot_description, const char *stack_file, char *error, size_t error_size);

// As `stepstack_new`, for hosts that are not MuJoCo 2.2.2 (a newer
// MuJoCo, another simulator, a robot): the controller loads the MJCF its
// description names (relative to the description's folder). Tick it with
// `stepstack_compute_state`.
//
// # Safety
// As `stepstack_new`.
StepstackController *stepstack_new_from_file(const char *robot_description, const char *stack_file, char *error, size_t error_size);

// One control tick on the host's data: reads what a robot measures from
// `d` (time, qpos, qvel, sensordata), writes the actuator torques into
// `d->ctrl` (N·m). Call it where `mjcb_control` is called (after the
// position and velocity stages, e.g. between `mj_step1` and `mj_step2`).
//
// A call at the same `d->time` as the last tick (a paused viewer's
// `mj_forward`) writes the same torques and advances nothing; an earlier
// time (a reset) restarts the controller from `d`'s state, keeping the
// hand targets. The control period is the model's timestep when the
// controller was made: tick once per physics step.
//
// Returns 0 when solved, a code above 0 when the torques written are
// degraded (`STEPSTACK_DEGRADED` … `STEPSTACK_NON_FINITE_STATE`), below 0
// on an error, when `ctrl` is left untouched (`stepstack_last_error` says
// why). `m` must be the model the controller was made for, or one equal
// to it (same sizes and joint, actuator and body names); the first call
// with a new `m` compares it whole, later ones its sizes.
//
// # Safety
// `c` is NULL or a live controller; `m` and `d` are NULL or a valid model
// and its data of MuJoCo 2.2.2, not used by another thread meanwhile.
int stepstack_compute(StepstackController *c, const mjModel *m, mjData *d);

// One control tick from plain arrays in MuJoCo's conventions, for hosts
// that are not MuJoCo 2.2.2: `time` (s), `qpos` (nq: base position m,
// base quaternion w x y z, joints rad), `qvel` (nv: base linear velocity
// in the world frame m/s, base angular velocity in the base frame rad/s,
// joints rad/s), `sensordata` (nsensordata, the model's sensors in
// order), `tau` (nu, written, N·m, actuator order). The sizes are those of
// `stepstack_sizes`. Returns and time rules as `stepstack_compute`; on an
// error `tau` is left untouched.
//
// # Safety
// `c` is NULL or a live controller; each array is NULL or holds its size
// of doubles (`tau` writable).
int stepstack_compute_state(StepstackController *c, double time, const double *qpos, const double *qvel, const double *sensordata, double *tau);

// Puts `c` in MuJoCo's `mjcb_control`: every `mj_step` and `mj_forward`
// of the process (with the Euler integrator, once per step) then calls
// `stepstack_compute(c, m, d)` after the velocity stage. One controller at
// a time: installing another replaces it. Read each tick's code with
// `stepstack_balance` (`last_code`) and its message with
// `stepstack_last_error`. Returns 0, or `STEPSTACK_ERROR_NULL`.
//
// # Safety
// `c` is NULL or a live controller; it must stay live until
// `stepstack_uninstall` or `stepstack_free`.
int stepstack_install(StepstackController *c);

// Takes stepstack's callback out of `mjcb_control` (a callback the host
// set since is left alone) and stops a preloaded viewer controller; the
// controller is not freed.
void stepstack_uninstall(void);

// Sends the hand of role name `hand` (the robot description's, e.g.
// "right") toward the world point `xyz` (3 doubles, m), from the next
// tick on; NULL `xyz` stops it (its task idles, the posture holds the
// arm). Targets stay through restarts until changed. Returns 0, or
// `STEPSTACK_ERROR_ARGUMENT` for an unknown hand or a non-finite point.
//
// # Safety
// `c` is NULL or a live controller; `hand` is NULL or NUL-terminated;
// `xyz` is NULL or holds 3 doubles.
int stepstack_set_hand_target(StepstackController *c, const char *hand, const double *xyz);

// The controller's balance after its last tick, into `out`. Returns 0, or
// an error code (`out` untouched).
//
// # Safety
// `c` is NULL or a live controller; `out` is NULL or writable.
int stepstack_balance(const StepstackController *c, StepstackBalance *out);

// The sizes of the controller's model, into `out`. Returns 0, or an error
// code (`out` untouched).
//
// # Safety
// `c` is NULL or a live controller; `out` is NULL or writable.
int stepstack_sizes(const StepstackController *c, StepstackSizes *out);

// The message of the controller's last call that did not return 0 (""
// after a call that did), NUL-terminated. The string belongs to the
// controller and stays valid until its next call or `stepstack_free`.
//
// # Safety
// `c` is NULL or a live controller.
const char *stepstack_last_error(const StepstackController *c);

// Frees a controller (NULL does nothing). An installed controller is
// uninstalled first. Do not free it while another thread ticks it.
//
// # Safety
// `c` is NULL or a live controller of `stepstack_new*`, not used after.
void stepstack_free(StepstackController *c);

// The library's version and the MuJoCo version of the headers it was
// built on, e.g. "stepstack 0.1.0 (MuJoCo 2.2.2 ABI)"; a static string.
const char *stepstack_version(void);

#ifdef __cplusplus
}  // extern "C"
#endif  // __cplusplus

#endif  /* STEPSTACK_H */
