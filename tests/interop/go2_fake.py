"""A fake Unitree Go2 for lure's DDS bridge, built on Unitree's own Python SDK (PyPI `unitree-sdk2`) over
CycloneDDS 0.10 (the robot's DDS): it answers the motion switcher (CheckMode 1001, ReleaseMode 1003) with
the SDK's RPC server, reads `rt/lowcmd` with the SDK's LowCmd_ type and checks every CRC with the SDK's
routine, and publishes `rt/lowstate` at 500 Hz, its motors at the positions last commanded (a robot whose
joints follow their targets), its CRC by the SDK's routine.

The SDK's Python LowState_ type lacks two fields (temperature_ntc1, temperature_ntc2) that the robot's
C++ IDL and the SDK's own CRC layout have; the robot sends them, so this fake publishes the robot's type.

Prints one JSON line on exit (after --seconds, or at SIGTERM): what it received."""

import argparse
import json
import signal
import sys
import threading
import time
import types
from dataclasses import dataclass

# The package's __init__ imports a submodule its wheel does not ship.
sys.modules.setdefault("unitree_sdk2py.b2", types.ModuleType("unitree_sdk2py.b2"))

try:
    import cyclonedds.idl as idl
    import cyclonedds.idl.annotations as annotate
    import cyclonedds.idl.types as t
    from cyclonedds.qos import Policy, Qos
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic
    from cyclonedds.util import duration
    from unitree_sdk2py.core.channel import ChannelFactory, ChannelFactoryInitialize, ChannelPublisher
    from unitree_sdk2py.idl.unitree_go.msg.dds_ import LowCmd_
    from unitree_sdk2py.idl.unitree_go.msg.dds_ import IMUState_, MotorState_, BmsState_
    from unitree_sdk2py.rpc.server import Server
    from unitree_sdk2py.utils.crc import CRC
except ImportError as e:
    print(f"unitree_sdk2py or cyclonedds not installed: {e}")
    sys.exit(3)


def sdk_crc():
    """The SDK's CRC object on its pure-Python routine: on Linux it loads a compiled library that the PyPI
    wheel does not ship, elsewhere it uses `_crc_py`, the same CRC32."""
    import platform

    system = platform.system
    platform.system = lambda: "lure-fake"
    try:
        return CRC()
    finally:
        platform.system = system


@dataclass
@annotate.final
@annotate.autoid("sequential")
class LowState_(idl.IdlStruct, typename="unitree_go.msg.dds_.LowState_"):
    head: t.array[t.uint8, 2]
    level_flag: t.uint8
    frame_reserve: t.uint8
    sn: t.array[t.uint32, 2]
    version: t.array[t.uint32, 2]
    bandwidth: t.uint16
    imu_state: IMUState_
    motor_state: t.array[MotorState_, 20]
    bms_state: BmsState_
    foot_force: t.array[t.int16, 4]
    foot_force_est: t.array[t.int16, 4]
    tick: t.uint32
    wireless_remote: t.array[t.uint8, 40]
    bit_flag: t.uint8
    adc_reel: t.float32
    temperature_ntc1: t.uint8
    temperature_ntc2: t.uint8
    power_v: t.float32
    power_a: t.float32
    fan_frequency: t.array[t.uint16, 4]
    reserve: t.uint32
    crc: t.uint32


class MotionSwitcher(Server):
    """The robot's motion switcher: one mode in force until released."""

    def __init__(self, mode):
        super().__init__("motion_switcher")
        self.mode = mode
        self.checks = 0
        self.releases = 0

    def Init(self):
        self._SetApiVersion("1.0.0.1")
        self._RegistHandler(1001, self.check_mode, False)
        self._RegistHandler(1003, self.release_mode, False)

    def check_mode(self, parameter):
        self.checks += 1
        return 0, json.dumps({"form": "0", "name": self.mode})

    def release_mode(self, parameter):
        self.releases += 1
        self.mode = ""
        return 0, ""


def state_message(q, tick):
    imu = IMUState_([1.0, 0.0, 0.0, 0.0], [0.01, 0.02, 0.03], [0.0, 0.0, 9.81], [0.0, 0.0, 0.0], 30)
    motors = [MotorState_(1, q[k], -0.02 * k, 0.0, 0.0, q[k], 0.0, 0.0, 25, 0, [0, 0]) for k in range(20)]
    bms = BmsState_(0, 0, 0, 90, 0, 0, [0, 0], [0, 0], [0] * 15)
    msg = LowState_(
        [0xFE, 0xEF], 0xFF, 0, [0, 0], [0, 0], 0, imu, motors, bms,
        [10, 40, 60, 5], [0, 0, 0, 0], tick, [0] * 40, 0, 0.0, 0, 0, 28.0, 1.0, [0, 0, 0, 0], 0, 0,
    )
    msg.crc = sdk_crc().Crc(msg)
    return msg


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--mode", default="normal", help="the mode in force at start ('' for none)")
    ap.add_argument("--state-hz", type=float, default=500.0)
    ap.add_argument("--interface", default=None)
    ap.add_argument("--domain", type=int, default=0, help="the DDS domain (tests run side by side on their own)")
    a = ap.parse_args()

    ChannelFactoryInitialize(a.domain, a.interface)
    switcher = MotionSwitcher(a.mode)
    switcher.Init()
    switcher.Start()

    lock = threading.Lock()
    # Commands as they arrive, each with its writer's timestamp: a reliable reader that keeps every sample
    # (the SDK's CRC routine is pure Python, too slow to check 500 commands a second as they come, so each
    # one is checked after the run; the rate is the writer's, measured on the source timestamps).
    received = []
    target = {"q": [0.0] * 20, "kp": [0.0] * 20}
    done = threading.Event()
    participant = ChannelFactory()._ChannelFactory__participant
    qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.History.KeepAll)
    reader = DataReader(participant, Topic(participant, "rt/lowcmd", LowCmd_), qos)

    def take_commands():
        while not done.is_set():
            batch = reader.take(N=256)
            with lock:
                for msg in batch:
                    if not hasattr(msg, "motor_cmd"):
                        continue
                    received.append((msg.sample_info.source_timestamp, msg, bool(switcher.mode)))
                    for k in range(20):
                        target["q"][k], target["kp"][k] = msg.motor_cmd[k].q, msg.motor_cmd[k].kp
            if not batch:
                time.sleep(0.002)

    taker = threading.Thread(target=take_commands, daemon=True)
    taker.start()
    pub = ChannelPublisher("rt/lowstate", LowState_)
    pub.Init()

    signal.signal(signal.SIGTERM, lambda *_: done.set())
    start = time.monotonic()
    period = 1.0 / a.state_hz
    next_at = start
    tick = 0
    # The joints start folded; once commanded with stiffness they follow their targets.
    q = [0.0, 1.2, -2.7] * 4 + [0.0] * 8
    while not done.is_set() and time.monotonic() - start < a.seconds:
        with lock:
            for k in range(20):
                if target["kp"][k] > 0:
                    q[k] = target["q"][k]
        pub.Write(state_message(q, tick))
        tick += 1
        next_at += period
        delay = next_at - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        else:
            next_at = time.monotonic()

    time.sleep(0.1)
    done.set()
    taker.join()
    with lock:
        cmds = list(received)
    crc = sdk_crc()
    bad = sum(1 for _, m, _ in cmds if crc.Crc(m) != m.crc)
    stamps = [ts * 1e-9 for ts, _, _ in cmds]
    # The command rate after the first second of commands (discovery and start-up).
    steady = [x for x in stamps if x - stamps[0] >= 1.0]
    rate = (len(steady) - 1) / (steady[-1] - steady[0]) if len(steady) > 2 else 0.0
    gaps = [b - a for a, b in zip(steady, steady[1:])]
    last = cmds[-1][1] if cmds else None
    got = {
        "lowcmd": len(cmds),
        "crc_bad": bad,
        "before_release": sum(1 for _, _, early in cmds if early),
        "rate_hz": rate,
        "max_gap_s": max(gaps) if gaps else None,
        "head": [last.head[0], last.head[1], last.level_flag] if last else None,
        "q": [m.q for m in last.motor_cmd] if last else None,
        "kp": [m.kp for m in last.motor_cmd] if last else None,
        "kd": [m.kd for m in last.motor_cmd] if last else None,
        "mode": [m.mode for m in last.motor_cmd] if last else None,
        "states_sent": tick,
        "checks": switcher.checks,
        "releases": switcher.releases,
        "mode_at_end": switcher.mode,
    }
    print(json.dumps(got), flush=True)


if __name__ == "__main__":
    main()
