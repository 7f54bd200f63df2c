"""Parity fixtures: fixed inputs through PyTorch and onnxruntime, saved for the Rust test.

    python parity.py [--out models/fixtures/tiny]

Builds the `tiny` configuration with seed 0, exports both layouts, draws fixed inputs and
diffusion noise, and computes in PyTorch the context, the 8 candidates after the 10-step
DDPM loop (the diffusers DDPMScheduler formulas, see semgeonav_core::semantic::schedule)
and the distance. onnxruntime must agree with PyTorch on the exported graphs; the Rust
test (`core/tests/semantic_parity.rs` in `semgeonav-core`) then checks tract against the
saved numbers.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib

import numpy as np
import onnxruntime as ort
import torch

from export import config_named, export_dir
from nomad import NoMaD

SAMPLES = 8
STEPS = 10
ACTION_MIN = np.array([-2.5, -4.0])
ACTION_MAX = np.array([5.0, 4.0])
SPACING_M = 0.05


def schedule(train_steps: int = STEPS):
    abar_fn = lambda t: math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2  # noqa: E731
    betas = [min(1 - abar_fn((i + 1) / train_steps) / abar_fn(i / train_steps), 0.999) for i in range(train_steps)]
    out, abar = [], 1.0
    for i, beta in enumerate(betas):
        prev = abar
        abar *= 1 - beta
        alpha_t = abar / prev
        cur_beta = 1 - alpha_t
        var = max((1 - prev) / (1 - abar) * cur_beta, 1e-20)
        out.append(
            dict(
                abar=abar,
                c0=math.sqrt(prev) * cur_beta / (1 - abar),
                ct=math.sqrt(alpha_t) * (1 - prev) / (1 - abar),
                sigma=math.sqrt(var) if i > 0 else 0.0,
            )
        )
    return out


def ddpm(noise_fn, x: np.ndarray, zs: np.ndarray) -> np.ndarray:
    """Eq. 4 for all K steps, from w^K = x; zs are the eta draws of steps K-1 .. 1."""
    sch = schedule()
    x = x.astype(np.float64)
    for t in reversed(range(STEPS)):
        k = sch[t]
        eps = noise_fn(x.astype(np.float32), t).astype(np.float64)
        x0 = np.clip((x - math.sqrt(1 - k["abar"]) * eps) / math.sqrt(k["abar"]), -1, 1)
        x = k["c0"] * x0 + k["ct"] * x
        if t > 0:
            x = x + k["sigma"] * zs[STEPS - 1 - t]
        # The Rust sampler keeps x in f32 between steps; do the same.
        x = x.astype(np.float32).astype(np.float64)
    return x.astype(np.float32)


def decode(normalized: np.ndarray) -> np.ndarray:
    deltas = (normalized.astype(np.float64) + 1) / 2 * (ACTION_MAX - ACTION_MIN) + ACTION_MIN
    return np.cumsum(deltas, axis=1) * SPACING_M


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=pathlib.Path, default=pathlib.Path(__file__).resolve().parents[1] / "fixtures" / "tiny")
    a = ap.parse_args()
    torch.manual_seed(0)
    torch.backends.mha.set_fastpath_enabled(False)
    model = NoMaD(config_named("tiny")).eval()
    cfg = model.cfg
    size = 32
    for layout in ("nomad3", "split"):
        export_dir(model, a.out / layout, layout, size)

    rng = np.random.default_rng(0)
    p1 = cfg.context_size + 1
    obs = rng.standard_normal((1, 3 * p1, size, size)).astype(np.float32)
    goal = rng.standard_normal((1, 3, size, size)).astype(np.float32)
    mask = np.zeros((1,), dtype=np.int64)
    x_init = rng.standard_normal((SAMPLES, cfg.trajectory_length, 2)).astype(np.float32)
    zs = rng.standard_normal((STEPS - 1, SAMPLES, cfg.trajectory_length, 2)).astype(np.float32)

    with torch.no_grad():
        ctx_t = model.vision_encoder(torch.from_numpy(obs), torch.from_numpy(goal), torch.from_numpy(mask))
        dist_t = model.dist_pred_net(ctx_t).numpy()
        cond = ctx_t.expand(SAMPLES, -1)

        def torch_noise(x, t):
            ts = torch.full((SAMPLES,), t, dtype=torch.long)
            return model.noise_pred_net(torch.from_numpy(x), ts, cond).numpy()

        norm_t = ddpm(torch_noise, x_init, zs)
    ctx = ctx_t.numpy()

    d3 = a.out / "nomad3"
    enc = ort.InferenceSession(str(d3 / "encoder.onnx"))
    noise = ort.InferenceSession(str(d3 / "noise_pred.onnx"))
    dist = ort.InferenceSession(str(d3 / "distance.onnx"))
    ctx_o = enc.run(None, {"obs_img": obs, "goal_img": goal, "input_goal_mask": mask})[0]

    def ort_noise(x, t):
        return noise.run(
            None,
            {"sample": x, "timestep": np.full((SAMPLES,), t, dtype=np.int64), "global_cond": np.repeat(ctx_o, SAMPLES, 0)},
        )[0]

    norm_o = ddpm(ort_noise, x_init, zs)
    dist_o = dist.run(None, {"obsgoal_cond": ctx_o})[0]
    print("max |torch - onnxruntime|: context", float(np.abs(ctx - ctx_o).max()),
          "normalized actions", float(np.abs(norm_t - norm_o).max()),
          "distance", float(np.abs(dist_t - dist_o).max()))
    assert np.abs(ctx - ctx_o).max() < 1e-4
    assert np.abs(norm_t - norm_o).max() < 1e-3

    fixture = {
        "image_size": size,
        "context_size": cfg.context_size,
        "samples": SAMPLES,
        "steps": STEPS,
        "obs_img": obs.ravel().tolist(),
        "goal_img": goal.ravel().tolist(),
        "noise_init": x_init.ravel().tolist(),
        "noise_steps": zs.ravel().tolist(),
        "context": ctx.ravel().tolist(),
        "normalized_actions": norm_t.ravel().tolist(),
        "candidates_m": decode(norm_t).ravel().tolist(),
        "distance": float(dist_t.ravel()[0]),
    }
    (a.out / "parity.json").write_text(json.dumps(fixture))
    print(f"wrote {a.out / 'parity.json'}")


if __name__ == "__main__":
    main()
