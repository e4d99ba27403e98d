"""Silero VAD's speech probabilities as its own ONNX model gives them (the PyPI package `silero-vad`'s
silero_vad.onnx, run by onnxruntime the way the package's OnnxWrapper does: 512-sample chunks at 16 kHz,
each with the 64 samples before it as context, the recurrent state carried), for lure's Rust VAD to match.
Input: a 16 kHz mono 16-bit WAV. Output: a JSON list, one probability per chunk. Exit 3: not installed."""

import importlib.util
import json
import sys
import wave

try:
    import numpy as np
    import onnxruntime as ort
except ImportError as e:
    print(f"onnxruntime not installed: {e}")
    sys.exit(3)
spec = importlib.util.find_spec("silero_vad")
if spec is None:
    print("silero-vad not installed")
    sys.exit(3)
model = spec.submodule_search_locations[0] + "/data/silero_vad.onnx"

with wave.open(sys.argv[1], "rb") as w:
    assert w.getframerate() == 16000 and w.getnchannels() == 1 and w.getsampwidth() == 2
    x = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2").astype(np.float32) / 32768.0

opts = ort.SessionOptions()
opts.inter_op_num_threads = 1
opts.intra_op_num_threads = 1
session = ort.InferenceSession(model, sess_options=opts, providers=["CPUExecutionProvider"])
state = np.zeros((2, 1, 128), dtype=np.float32)
context = np.zeros((1, 64), dtype=np.float32)
sr = np.array(16000, dtype=np.int64)
probs = []
for start in range(0, len(x) - len(x) % 512, 512):
    chunk = np.concatenate([context, x[None, start:start + 512]], axis=1)
    out, state = session.run(None, {"input": chunk, "state": state, "sr": sr})
    context = chunk[:, -64:]
    probs.append(float(out[0][0]))
print(json.dumps(probs))
