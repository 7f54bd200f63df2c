"""Retrains the temporal-distance head of a `split` model directory on its frozen features.

    python distance_head.py --model ../sim-nomad --data DATA --out RUN --export DIR
                            [--init RUN/head.pt] [--samples 60000] [--steps 4000]

Why: NoMaD's sampling (train.py) never shows the head a goal at offset 0 (offset 0 draws a
negative from another trajectory), so the shortest distance it was trained on is one unit.
Near its goal the shipped head levels off at about 3 units (0.6 m), the value the arrival
threshold sits on, and reads the same from 1 m away and from the goal itself. This script
keeps everything but the head (obs encoder, goal encoder, fusion: the candidates do not
change) and fits the head again on contexts computed by onnxruntime from the model's own
graphs, with labels in frames / waypoint spacing, offset 0 included (the current frame as
its own goal) and odd frame offsets as half units.

Samples: for a context ending at frame t of a trajectory, a goal frame t + f with f uniform
in 0..2 * max_dist frames (label f / 2 units), or, with probability `--near-fraction`,
f uniform in 0..2 * near_units frames, or with probability `--negative-fraction` a frame of
another trajectory (label max_dist, as in training). The goal is shown as its clear view
(datagen's `clear/`) with probability `--clear-goal-prob`, as a route recorded before the
obstacles were placed shows it. Trajectories are split into training and validation by
name (the last `--val-fraction`).

The head starts from the shipped head's weights (read from distance.onnx) or from
`--init` (a head.pt written by an earlier run), so a run can be continued. Writes
RUN/head.pt, RUN/metrics.json (validation error of the old and the new head by distance
band) and, with --export, a copy of the model directory with the new distance.onnx (and the
new head in its weights.pt, where it has one).
"""

from __future__ import annotations

import argparse
import json
import pathlib
import shutil
import time
import types

import numpy as np

FRAMES_PER_UNIT = 2
BANDS = [(0.0, 1.0), (1.0, 3.0), (3.0, 6.0), (6.0, 15.0), (15.0, 30.0), (30.0, 59.0), (59.0, 61.0)]


def model_toml(path: pathlib.Path) -> dict:
    import tomllib

    with open(path / "model.toml", "rb") as f:
        return tomllib.load(f)


def sessions(model: pathlib.Path, threads: int):
    import onnxruntime as ort

    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    return {
        name: ort.InferenceSession(str(model / f"{name}.onnx"), opts, providers=["CPUExecutionProvider"])
        for name in ["obs_encoder", "goal_encoder", "fusion", "distance"]
    }


def load_data(root: pathlib.Path, names: list[str], size: int, resize: str):
    """Frames and clear views as normalized float32 [N, 3, S, S] (train.py's loading and
    normalization), with each trajectory's first index and length."""
    from train import load_trajectory, normalize

    frames, clears, offsets, lengths = [], [], [], []
    total = 0
    for name in names:
        x, clear, pos, _ = load_trajectory(root / name, size, resize)
        frames.append(normalize(x).numpy())
        clears.append(frames[-1] if clear is None else normalize(clear).numpy())
        offsets.append(total)
        lengths.append(len(pos))
        total += len(pos)
    return np.concatenate(frames), np.concatenate(clears), np.array(offsets), np.array(lengths)


def draw(rng, offsets, lengths, n: int, args):
    """(trajectory, t, goal index into the frame arrays, use clear view, label) per sample."""
    rows = []
    k_count = len(lengths)
    max_f = FRAMES_PER_UNIT * args.max_dist
    near_f = FRAMES_PER_UNIT * args.near_units
    for _ in range(n):
        k = int(rng.integers(0, k_count))
        t = int(rng.integers(0, lengths[k]))
        u = rng.random()
        if u < args.negative_fraction and k_count > 1:
            k2 = int(rng.integers(0, k_count - 1))
            k2 += k2 >= k
            goal = offsets[k2] + int(rng.integers(0, lengths[k2]))
            label = float(args.max_dist)
        else:
            left = lengths[k] - 1 - t
            cap = min(near_f if u < args.negative_fraction + args.near_fraction else max_f, left)
            f = int(rng.integers(0, cap + 1))
            goal = offsets[k] + t + f
            label = f / FRAMES_PER_UNIT
        rows.append((k, t, goal, bool(rng.random() < args.clear_goal_prob), label))
    return rows


def features(rows, frames, clears, offsets, sess, context_size: int, batch: int = 256):
    """The fused context (obs_cond) of each sample, from the model's own graphs."""
    p1 = context_size + 1
    tokens = np.concatenate(
        [sess["obs_encoder"].run(None, {"frame": frames[i : i + batch]})[0] for i in range(0, len(frames), batch)]
    )
    out = []
    for i in range(0, len(rows), batch):
        chunk = rows[i : i + batch]
        ctx = np.array([[offsets[k] + max(t - j, 0) for j in range(context_size, -1, -1)] for k, t, *_ in chunk])
        current = frames[ctx[:, -1]]
        goal = np.stack([clears[g] if clear else frames[g] for _, _, g, clear, _ in chunk])
        goal_token = sess["goal_encoder"].run(None, {"current_img": current, "goal_img": goal})[0]
        obs_tokens = tokens[ctx.reshape(-1)].reshape(len(chunk), p1, -1)
        cond = sess["fusion"].run(
            None,
            {"obs_tokens": obs_tokens, "goal_token": goal_token, "input_goal_mask": np.zeros(len(chunk), np.int64)},
        )[0]
        out.append(cond.astype(np.float32))
    return np.concatenate(out)


def head_from_onnx(path: pathlib.Path, dim: int):
    """DenseNetwork(dim) with the weights of a distance.onnx exported from one: export.py
    names them `d.network.N.weight` / `.bias`, a bare head `network.N.*`."""
    import onnx
    import torch
    from onnx import numpy_helper

    from nomad import DenseNetwork

    head = DenseNetwork(dim)
    inits = {i.name: numpy_helper.to_array(i) for i in onnx.load(str(path)).graph.initializer}
    for name, param in head.named_parameters():
        found = [v for k, v in inits.items() if k == name or k.endswith("." + name)]
        if len(found) != 1 or found[0].shape != tuple(param.shape):
            raise SystemExit(f"{path}: no single initializer {name} of shape {tuple(param.shape)}")
        param.data = torch.from_numpy(np.array(found[0], np.float32))
    return head


def band_errors(pred: np.ndarray, label: np.ndarray) -> list[dict]:
    rows = []
    for lo, hi in BANDS:
        m = (label >= lo) & (label < hi)
        if m.any():
            e = pred[m] - label[m]
            rows.append(
                {
                    "band_units": [lo, hi],
                    "samples": int(m.sum()),
                    "mean_error": float(e.mean()),
                    "mean_abs_error": float(np.abs(e).mean()),
                    "mean_prediction": float(pred[m].mean()),
                }
            )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", required=True, type=pathlib.Path, help="a split-layout model directory")
    ap.add_argument("--data", required=True, type=pathlib.Path, help="dataset folder (semgeonav-hil datagen)")
    ap.add_argument("--out", required=True, type=pathlib.Path, help="run folder")
    ap.add_argument("--export", type=pathlib.Path, help="write the model with the new head here")
    ap.add_argument("--init", type=pathlib.Path, help="continue from this head.pt")
    ap.add_argument("--samples", type=int, default=60000)
    ap.add_argument("--val-samples", type=int, default=8000)
    ap.add_argument("--val-fraction", type=float, default=0.1)
    ap.add_argument("--max-dist", type=int, default=60, help="goal offsets and the negatives' label, units")
    ap.add_argument("--near-units", type=int, default=8, help="the near band, units")
    ap.add_argument("--near-fraction", type=float, default=0.25)
    ap.add_argument("--negative-fraction", type=float, default=0.1)
    ap.add_argument("--clear-goal-prob", type=float, default=0.5)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--batch", type=int, default=512)
    ap.add_argument("--lr", type=float, default=1e-3)
    ap.add_argument("--weight-decay", type=float, default=1e-4)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    import torch

    from export import Distance, export

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = np.random.default_rng(args.seed)
    cfg = model_toml(args.model)
    if cfg.get("layout") != "split":
        raise SystemExit(f"{args.model}: layout {cfg.get('layout')!r}, this needs a split model")
    size = int(cfg["image_size"][0])
    resize = cfg.get("resize", "pillow-bicubic")
    dim = int(cfg["encoding_size"])
    args.out.mkdir(parents=True, exist_ok=True)
    sess = sessions(args.model, args.threads)

    names = sorted(p.name for p in args.data.iterdir() if (p / "traj_data.pkl").is_file())
    n_val = max(1, round(len(names) * args.val_fraction))
    split = {"train": names[:-n_val], "val": names[-n_val:]}
    data = {}
    t0 = time.time()
    for part, want in [("train", args.samples), ("val", args.val_samples)]:
        frames, clears, offsets, lengths = load_data(args.data, split[part], size, resize)
        rows = draw(rng, offsets, lengths, want, args)
        x = features(rows, frames, clears, offsets, sess, int(cfg["context_size"]))
        y = np.array([r[4] for r in rows], np.float32)
        data[part] = (x, y)
        print(f"{part}: {len(split[part])} trajectories, {len(frames)} frames, {len(rows)} samples "
              f"({time.time() - t0:.0f} s)", flush=True)
        del frames, clears

    x_val, y_val = data["val"]
    old = sess["distance"].run(None, {"obsgoal_cond": x_val})[0].reshape(-1)

    head = head_from_onnx(args.model / "distance.onnx", dim)
    if args.init:
        head.load_state_dict(torch.load(args.init, map_location="cpu"))
    else:
        check = head(torch.from_numpy(x_val[:256])).detach().numpy().reshape(-1)
        worst = float(np.max(np.abs(check - old[:256]) / (1.0 + np.abs(old[:256]))))
        if worst > 1e-4:
            raise SystemExit(f"the head read from distance.onnx does not reproduce it (relative error {worst:.2e})")

    x_tr, y_tr = (torch.from_numpy(a) for a in data["train"])
    opt = torch.optim.AdamW(head.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, args.steps, eta_min=args.lr * 0.05)
    curve = []
    xv = torch.from_numpy(x_val)
    for step in range(1, args.steps + 1):
        idx = torch.randint(0, len(x_tr), (args.batch,))
        loss = torch.nn.functional.mse_loss(head(x_tr[idx]).reshape(-1), y_tr[idx])
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
        if step % 500 == 0 or step == args.steps:
            with torch.no_grad():
                val = float(torch.nn.functional.mse_loss(head(xv).reshape(-1), torch.from_numpy(y_val)))
            curve.append({"step": step, "train_mse": float(loss), "val_mse": val})
            print(f"step {step}: train MSE {float(loss):.2f}, val MSE {val:.2f}", flush=True)
    torch.save(head.state_dict(), args.out / "head.pt")
    with torch.no_grad():
        new = head(xv).numpy().reshape(-1)
    metrics = {
        "model": str(args.model),
        "args": {k: str(v) if isinstance(v, pathlib.Path) else v for k, v in vars(args).items()},
        "train_trajectories": len(split["train"]),
        "val_trajectories": len(split["val"]),
        "val_mse_old": float(np.mean((old - y_val) ** 2)),
        "val_mse_new": float(np.mean((new - y_val) ** 2)),
        "bands_old": band_errors(old, y_val),
        "bands_new": band_errors(new, y_val),
        "curve": curve,
    }
    (args.out / "metrics.json").write_text(json.dumps(metrics, indent=1))
    print(f"val MSE: old head {metrics['val_mse_old']:.2f}, new head {metrics['val_mse_new']:.2f}")
    for o, n in zip(metrics["bands_old"], metrics["bands_new"]):
        print(f"  {o['band_units']}: mean prediction old {o['mean_prediction']:.2f} new {n['mean_prediction']:.2f}, "
              f"MAE old {o['mean_abs_error']:.2f} new {n['mean_abs_error']:.2f} ({o['samples']} samples)")

    if args.export:
        if args.export.resolve() != args.model.resolve():
            shutil.copytree(args.model, args.export, dirs_exist_ok=True)
        # export.py's wrapper and settings, so the graph is named as the others.
        export(
            Distance(types.SimpleNamespace(dist_pred_net=head)),
            (torch.randn(1, dim),),
            args.export / "distance.onnx",
            ["obsgoal_cond"],
            ["dist"],
            {"obsgoal_cond": {0: "batch"}, "dist": {0: "batch"}},
        )
        weights = args.export / "weights.pt"
        if weights.exists():
            # The model's state dict (train.py's --init) carries the new head too.
            state = torch.load(weights, map_location="cpu", weights_only=True)
            for k, v in head.state_dict().items():
                if f"dist_pred_net.{k}" not in state:
                    raise SystemExit(f"{weights}: no dist_pred_net.{k} to replace")
                state[f"dist_pred_net.{k}"] = v.detach().clone()
            torch.save(state, weights)
        print(f"exported to {args.export}")


if __name__ == "__main__":
    main()
