"""The HRP-2-like robot simulated by the PyPI `mujoco` wheel, controlled by
stepstack through its C ABI: ctypes and numpy, no build step.

The wheel bundles a newer MuJoCo than the 2.2.2 whose headers stepstack is
built on, so its mjModel and mjData cannot be handed over. The controller
loads the MJCF itself (stepstack_new_from_file, with Debian's libmujoco
2.2.2, which loads beside the wheel's in this process) and is ticked from
plain arrays (stepstack_compute_state) between the wheel's mj_step1 and
mj_step2. The robot stands 3 s, then its right hand reaches for a ball 1.1 m
ahead, which needs a step.

    .venv/bin/python examples/python/mujoco_wheel_host.py [path/to/libstepstack.so]

Prints what happened; exits 0 when the robot stood, stepped and reached
within 2 cm, 1 otherwise, 2 when something could not be set up.
"""

import ctypes
import os
import sys

import mujoco
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MJCF = os.path.join(ROOT, "mjcf", "hrp2_like.xml")
ROBOT = os.path.join(ROOT, "mjcf", "hrp2_like.toml")


class Sizes(ctypes.Structure):
    _fields_ = [("nq", ctypes.c_int), ("nv", ctypes.c_int), ("nu", ctypes.c_int),
                ("nsensordata", ctypes.c_int), ("timestep", ctypes.c_double)]


class Balance(ctypes.Structure):
    _fields_ = [("time", ctypes.c_double), ("com", ctypes.c_double * 3), ("com_velocity", ctypes.c_double * 3),
                ("capture_point", ctypes.c_double * 2), ("omega", ctypes.c_double), ("phase", ctypes.c_int),
                ("swing_sole", ctypes.c_int), ("in_contact", ctypes.c_int * 2), ("sole_forces", ctypes.c_double * 2),
                ("steps", ctypes.c_uint64), ("fallback_count", ctypes.c_uint64), ("ticks", ctypes.c_uint64),
                ("last_code", ctypes.c_int)]


def load_stepstack(path):
    lib = ctypes.CDLL(path, mode=os.RTLD_LOCAL)
    double_p = ctypes.POINTER(ctypes.c_double)
    lib.stepstack_new_from_file.restype = ctypes.c_void_p
    lib.stepstack_new_from_file.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_size_t]
    lib.stepstack_compute_state.restype = ctypes.c_int
    lib.stepstack_compute_state.argtypes = [ctypes.c_void_p, ctypes.c_double, double_p, double_p, double_p, double_p]
    lib.stepstack_set_hand_target.argtypes = [ctypes.c_void_p, ctypes.c_char_p, double_p]
    lib.stepstack_sizes.argtypes = [ctypes.c_void_p, ctypes.POINTER(Sizes)]
    lib.stepstack_balance.argtypes = [ctypes.c_void_p, ctypes.POINTER(Balance)]
    lib.stepstack_last_error.restype = ctypes.c_char_p
    lib.stepstack_last_error.argtypes = [ctypes.c_void_p]
    lib.stepstack_free.argtypes = [ctypes.c_void_p]
    lib.stepstack_version.restype = ctypes.c_char_p
    return lib


def main():
    lib_path = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, "target", "release", "libstepstack.so")
    lib = load_stepstack(lib_path)
    # The same process now holds the wheel's MuJoCo and Debian's 2.2.2.
    old = ctypes.CDLL("libmujoco.so.2.2.2", mode=os.RTLD_LOCAL)
    old.mj_versionString.restype = ctypes.c_char_p
    model = mujoco.MjModel.from_xml_path(MJCF)
    data = mujoco.MjData(model)
    print(f"plant: mujoco wheel {mujoco.__version__}, nq {model.nq}, nv {model.nv}, nu {model.nu}, "
          f"nsensordata {model.nsensordata}; controller: {lib.stepstack_version().decode()} on libmujoco "
          f"{old.mj_versionString().decode()}")

    error = ctypes.create_string_buffer(1024)
    c = lib.stepstack_new_from_file(ROBOT.encode(), None, error, len(error))
    if not c:
        print(f"stepstack_new_from_file: {error.value.decode()}")
        return 2
    sizes = Sizes()
    lib.stepstack_sizes(c, ctypes.byref(sizes))
    wheel_sizes = (model.nq, model.nv, model.nu, model.nsensordata)
    if (sizes.nq, sizes.nv, sizes.nu, sizes.nsensordata) != wheel_sizes:
        print(f"the controller's model has sizes {(sizes.nq, sizes.nv, sizes.nu, sizes.nsensordata)}, the wheel's {wheel_sizes}")
        return 2

    mujoco.mj_resetDataKeyframe(model, data, model.key("half_sitting").id)
    mujoco.mj_forward(model, data)
    tau = np.zeros(model.nu)
    pointer = lambda array: array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
    qpos, qvel, sensordata, tau_p = pointer(data.qpos), pointer(data.qvel), pointer(data.sensordata), pointer(tau)
    codes = {}

    def run(until):
        lowest = data.qpos[2]
        while data.time < until:
            mujoco.mj_step1(model, data)
            code = lib.stepstack_compute_state(c, data.time, qpos, qvel, sensordata, tau_p)
            codes[code] = codes.get(code, 0) + 1
            if code < 0:
                raise RuntimeError(lib.stepstack_last_error(c).decode())
            data.ctrl[:] = tau
            mujoco.mj_step2(model, data)
            lowest = min(lowest, data.qpos[2])
        return lowest

    hand = data.site("r_hand")
    stood = run(3.0)
    ball = np.array([hand.xpos[0] + 1.1, -0.25, 1.0])
    lib.stepstack_set_hand_target(c, b"right", pointer(ball))
    reached = run(8.0)
    miss = float(np.linalg.norm(hand.xpos - ball))
    balance = Balance()
    lib.stepstack_balance(c, ctypes.byref(balance))
    lib.stepstack_free(c)
    print(f"stood: 3.0 s, lowest pelvis {stood:.3f} m")
    print(f"reached: {balance.steps} step(s), hand {1e3 * miss:.1f} mm from the ball, lowest pelvis {reached:.3f} m, "
          f"fallback ticks {balance.fallback_count}, codes {dict(sorted(codes.items()))}")
    return 0 if stood > 0.6 and reached > 0.4 and balance.steps >= 1 and miss < 0.02 else 1


if __name__ == "__main__":
    sys.exit(main())
