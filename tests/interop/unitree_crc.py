"""Checks lure's Go2 LowCmd bytes against Unitree's own SDK (PyPI `unitree-sdk2`, installed with --no-deps):
the SDK's pack format for LowCmd_ must read them back with the values lure wrote, and the SDK's CRC routine
(`CRC._crc_py`, taken from the installed package's source; the package itself needs cyclonedds to import) must
give the CRC lure put in the last four bytes. Input: hex lines on stdin. Output: one line per message, `ok`
or what differed."""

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

for line in sys.stdin:
    data = bytes.fromhex(line.strip())
    if struct.calcsize(fmt) != len(data):
        print(f"size: the SDK's LowCmd is {struct.calcsize(fmt)} bytes, lure's {len(data)}")
        continue
    values = struct.unpack(fmt, data)
    ours = struct.unpack("<I", data[-4:])[0]
    theirs = crc_py(None, trans(None, data))
    print("ok" if ours == theirs and values[-1] == ours else f"crc: lure {ours:#010x}, the SDK {theirs:#010x}")
