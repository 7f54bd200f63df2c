"""Times a model directory in onnxruntime as `semgeonav-hil bench-model` times it in tract.

    python bench_onnxruntime.py --model DIR [--threads 1] [--samples 8] [--runs 20]
                                [--window N]

Medians over the runs, on the same graphs and the same work per cycle as bench-model:
- `encoder_ms`: the context of a new frame. nomad3: the encoder on the P + 1 stacked
  frames and the goal. split: the observation encoder on the newest frame only (the
  other P encodings are cached, as the runtime caches them), the goal encoder on the
  newest frame and the goal, and the fusion.
- `step_ms`: one noise-prediction step over N samples (with the DDPM update in numpy);
  `cycle_ms`: the context and K steps.
- `route_cycle_ms` (with --window N): a route cycle, the context and distance of the new
  frame against each of N nodes, and K steps on one of them. split: the observation
  encoder once, the goal encoder, fusion and distance head as one batch of N (the
  runtime's batched window); nomad3: the encoder and distance head once per node.

Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import time

import numpy as np
import onnxruntime as ort

from parity import schedule


def toml_value(text: str, key: str) -> str:
    line = next(l for l in text.splitlines() if l.split("=")[0].strip() == key)
    return line.split("=", 1)[1].strip()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, type=pathlib.Path)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--samples", type=int, default=8)
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--window", type=int, default=0)
    a = ap.parse_args()
    toml = (a.model / "model.toml").read_text()
    layout = toml_value(toml, "layout").strip('"')
    p1 = int(toml_value(toml, "context_size")) + 1
    t = int(toml_value(toml, "trajectory_length"))
    size = int(toml_value(toml, "image_size").strip("[]").split(",")[0])
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = a.threads
    opts.inter_op_num_threads = 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL

    def session(name):
        return ort.InferenceSession(str(a.model / name), opts, providers=["CPUExecutionProvider"])

    noise = session("noise_pred.onnx")
    dist = session("distance.onnx")
    rng = np.random.default_rng(0)
    frame = lambda n=1: rng.standard_normal((n, 3, size, size)).astype(np.float32)  # noqa: E731
    goal = frame()
    sch = schedule()

    if layout == "nomad3":
        enc = session("encoder.onnx")

        def contexts(goals):
            obs = rng.standard_normal((1, 3 * p1, size, size)).astype(np.float32)
            out = []
            for g in goals:
                c = enc.run(None, {"obs_img": obs, "goal_img": g, "input_goal_mask": np.zeros((1,), np.int64)})[0]
                dist.run(None, {"obsgoal_cond": c})
                out.append(c)
            return out
    else:
        obs_enc = session("obs_encoder.onnx")
        goal_enc = session("goal_encoder.onnx")
        fusion = session("fusion.onnx")
        cache = [obs_enc.run(None, {"frame": frame()})[0] for _ in range(p1)]

        def contexts(goals):
            newest = frame()
            token = obs_enc.run(None, {"frame": newest})[0]
            cache.pop(0)
            cache.append(token)
            n = len(goals)
            tokens = np.concatenate(cache, 0)[None]  # [1, P + 1, D]
            g = goal_enc.run(None, {"current_img": np.repeat(newest, n, 0), "goal_img": np.concatenate(goals, 0)})[0]
            c = fusion.run(None, {
                "obs_tokens": np.repeat(tokens, n, 0),
                "goal_token": g,
                "input_goal_mask": np.zeros((n,), np.int64),
            })[0]
            dist.run(None, {"obsgoal_cond": c})
            return [c[i:i + 1] for i in range(n)]

    def candidates(ctx):
        x = rng.standard_normal((a.samples, t, 2)).astype(np.float32)
        cond = np.repeat(ctx, a.samples, 0)
        for step in reversed(range(len(sch))):
            k = sch[step]
            eps = noise.run(None, {"sample": x, "timestep": np.full((a.samples,), step, np.int64), "global_cond": cond})[0]
            x0 = np.clip((x - np.sqrt(1 - k["abar"]) * eps) / np.sqrt(k["abar"]), -1, 1)
            x = (k["c0"] * x0 + k["ct"] * x).astype(np.float32)
            if step > 0:
                x += (k["sigma"] * rng.standard_normal(x.shape)).astype(np.float32)

    def cycle(goals):
        t0 = time.perf_counter()
        ctxs = contexts(goals)
        t1 = time.perf_counter()
        candidates(ctxs[0])
        return (t1 - t0) * 1000, (time.perf_counter() - t0) * 1000

    cycle([goal])
    encs, cycles = zip(*(cycle([goal]) for _ in range(a.runs)))
    e, c = float(np.median(encs)), float(np.median(cycles))
    result = {"runtime": "onnxruntime", "version": ort.__version__, "layout": layout,
              "threads": a.threads, "samples": a.samples, "encoder_ms": e,
              "step_ms": (c - e) / len(sch), "cycle_ms": c}
    if a.window:
        nodes = [frame() for _ in range(a.window)]
        cycle(nodes)
        result["route_cycle_ms"] = float(np.median([cycle(nodes)[1] for _ in range(a.runs)]))
        result["window"] = a.window
    print(json.dumps(result))


if __name__ == "__main__":
    main()
