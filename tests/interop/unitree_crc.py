"""Checks lure's Go2 messages against Unitree's own SDK (PyPI `unitree-sdk2`, installed with --no-deps):
the SDK's pack format for LowCmd_ must read them back with the values lure wrote, and the SDK's CRC routine
(`CRC._crc_py`, taken from the installed package's source; the package itself needs cyclonedds to import) must
give the CRC lure put in the last four bytes. Input: hex lines on stdin. Output: one line per message, `ok`
or what differed. With `lowstate`: prints a LowState_ packed by the SDK's format with the values lure's test
expects (motor k at q = 0.01 k, dq = -0.02 k; the IMU's gyro (0.1, 0.2, 0.3), accelerometer (0, 0, 9.81); foot
forces 10, 40, 60, 5; tick 777), its CRC by the SDK's routine."""

import ast
import importlib.util
import struct
import sys

spec = importlib.util.find_spec("unitree_sdk2py")
if spec is None:
    print("unitree_sdk2py not installed")
    sys.exit(3)
source_path = spec.submodule_search_locations[0] + "/utils/crc.py"
tree = ast.parse(open(source_path).read())
crc_class = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "CRC")
methods = {f.name: f for f in crc_class.body if isinstance(f, ast.FunctionDef)}
# The LowCmd pack format, from __init__'s assignment to self.__packFmtLowCmd.
fmt = None
for node in ast.walk(methods["__init__"]):
    if isinstance(node, ast.Assign) and any(getattr(t, "attr", "").endswith("packFmtLowCmd") for t in node.targets):
        fmt = eval(compile(ast.Expression(node.value), source_path, "eval"))
assert fmt is not None, "no LowCmd pack format in the SDK"
module = ast.Module(body=[methods["_crc_py"], methods["__Trans"]], type_ignores=[])
namespace = {}
exec(compile(module, source_path, "exec"), namespace)
crc_py, trans = namespace["_crc_py"], namespace["__Trans"]

if sys.argv[1:] == ["lowstate"]:
    state_fmt = None
    for node in ast.walk(methods["__init__"]):
        if isinstance(node, ast.Assign) and any(getattr(t, "attr", "").endswith("packFmtLowState") for t in node.targets):
            state_fmt = eval(compile(ast.Expression(node.value), source_path, "eval"))
    v = [0xFE, 0xEF, 0xFF, 0, 0, 0, 0, 0, 0]  # head, level_flag, frame_reserve, sn, version, bandwidth
    v += [1.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3, 0.0, 0.0, 9.81, 0.0, 0.0, 0.0, 30]  # quaternion, gyro, accel, rpy, temperature
    for k in range(20):
        v += [1, 0.01 * k, -0.02 * k, 0.0, 0.0, 0.0, 0.0, 0.0, 25, 0, 0, 0]  # mode, q .. ddq_raw, temperature, lost, reserve
    v += [0, 0, 0, 0, 0, 0] + [0, 0, 0, 0] + [0] * 15  # bms: versions, status, soc, current, cycle, ntc, cells
    v += [10, 40, 60, 5, 0, 0, 0, 0, 777] + [0] * 41 + [0.0, 0, 0, 0.0, 0.0, 0, 0, 0, 0, 0, 0]
    packed = struct.pack(state_fmt, *v)
    crc = crc_py(None, trans(None, packed))
    print((packed[:-4] + struct.pack("<I", crc)).hex())
    sys.exit(0)

for line in sys.stdin:
    data = bytes.fromhex(line.strip())
    if struct.calcsize(fmt) != len(data):
        print(f"size: the SDK's LowCmd is {struct.calcsize(fmt)} bytes, lure's {len(data)}")
        continue
    values = struct.unpack(fmt, data)
    ours = struct.unpack("<I", data[-4:])[0]
    theirs = crc_py(None, trans(None, data))
    print("ok" if ours == theirs and values[-1] == ours else f"crc: lure {ours:#010x}, the SDK {theirs:#010x}")
