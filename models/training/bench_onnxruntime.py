"""Times a nomad3 model directory in onnxruntime, like `semgeonav-hil bench-model`.

    python bench_onnxruntime.py --model DIR [--threads 2] [--samples 8] [--runs 20]

Medians over the runs of: the encoder (batch 1), one noise step (N samples) and the whole
cycle (encoder + K steps, the DDPM update in numpy).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np
import onnxruntime as ort

from parity import schedule


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, type=pathlib.Path)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--runs", type=int, default=20)
    a = ap.parse_args()
    toml = (a.model / "model.toml").read_text()
    get = lambda k: int(next(l for l in toml.splitlines() if l.startswith(k)).split("=")[1])  # noqa: E731
    p1, t, d = get("context_size") + 1, get("trajectory_length"), get("encoding_size")
    size = int(next(l for l in toml.splitlines() if l.startswith("image_size")).split("[")[1].split(",")[0])
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = a.threads
    opts.inter_op_num_threads = 1
    enc = ort.InferenceSession(str(a.model / "encoder.onnx"), opts)
    noise = ort.InferenceSession(str(a.model / "noise_pred.onnx"), opts)
    rng = np.random.default_rng(0)
    obs = rng.standard_normal((1, 3 * p1, size, size)).astype(np.float32)
    goal = rng.standard_normal((1, 3, size, size)).astype(np.float32)
    mask = np.zeros((1,), dtype=np.int64)
    sch = schedule()

    def cycle():
        t0 = time.perf_counter()
        ctx = enc.run(None, {"obs_img": obs, "goal_img": goal, "input_goal_mask": mask})[0]
        t1 = time.perf_counter()
        x = rng.standard_normal((a.samples, t, 2)).astype(np.float32)
        cond = np.repeat(ctx, a.samples, 0)
        for step in reversed(range(len(sch))):
            k = sch[step]
            eps = noise.run(None, {"sample": x, "timestep": np.full((a.samples,), step, np.int64), "global_cond": cond})[0]
            x0 = np.clip((x - np.sqrt(1 - k["abar"]) * eps) / np.sqrt(k["abar"]), -1, 1)
            x = (k["c0"] * x0 + k["ct"] * x).astype(np.float32)
            if step > 0:
                x += (k["sigma"] * rng.standard_normal(x.shape)).astype(np.float32)
        return (t1 - t0) * 1000, (time.perf_counter() - t0) * 1000

    cycle()
    encs, cycles = zip(*(cycle() for _ in range(a.runs)))
    e, c = float(np.median(encs)), float(np.median(cycles))
    print(json.dumps({"runtime": "onnxruntime", "threads": a.threads, "samples": a.samples,
                      "encoder_ms": e, "step_ms": (c - e) / len(sch), "cycle_ms": c}))


if __name__ == "__main__":
    main()
