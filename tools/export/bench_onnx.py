"""Microseconds per action of an exported ONNX model under ONNX Runtime, batch 1, one thread,
called from Python as a user would: tools/bench_export.sh.

python tools/export/bench_onnx.py MODEL.onnx [CALLS]"""
import sys
import time

import numpy as np
import onnxruntime as ort

options = ort.SessionOptions()
options.intra_op_num_threads = 1
options.inter_op_num_threads = 1
session = ort.InferenceSession(sys.argv[1], options, providers=["CPUExecutionProvider"])
calls = int(sys.argv[2]) if len(sys.argv) > 2 else 20000
dim = session.get_inputs()[0].shape[1]
obs = np.zeros((1, dim), dtype=np.float32)
for _ in range(calls // 10):
    session.run(None, {"obs": obs})
started = time.perf_counter()
for k in range(calls):
    obs[0, 0] = (k % 1000) * 1e-3
    session.run(None, {"obs": obs})
print(f"{(time.perf_counter() - started) * 1e9 / calls:.1f} ns per action")
