"""Anchor for the runtime forward: onnxruntime, batch 1, one thread, on the
ONNX export of a policy (`bk-train export --policy P --onnx F`).

Usage: python3 bench/ort_forward.py MODEL.onnx [N]
Prints one line: `onnxruntime forward: p50 X us, p99 Y us` (N timed runs,
after 500 warm-up runs), timing `session.run` as a user calls it.
"""
import sys
import time

import numpy as np
import onnxruntime as ort


def main():
    model = sys.argv[1]
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 5000
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    s = ort.InferenceSession(model, opts, providers=["CPUExecutionProvider"])
    x = np.sin(np.arange(105, dtype=np.float32) * 0.1).reshape(1, 105)
    feed = {"obs": x}
    for _ in range(500):
        s.run(None, feed)
    t = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter_ns()
        s.run(None, feed)
        t[i] = (time.perf_counter_ns() - t0) / 1e3
    t.sort()
    p50, p99 = t[n // 2], t[int(0.99 * (n - 1))]
    print(f"onnxruntime {ort.__version__} forward (1 thread, batch 1): p50 {p50:.2f} us, p99 {p99:.2f} us")


if __name__ == "__main__":
    main()
