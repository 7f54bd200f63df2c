"""Trains the NoMaD-style policy on a visualnav-transformer dataset and exports it.

    python train.py --data DIR --out RUN_DIR [--config sim] [--steps N] [--max-minutes M]
                    [--batch 128] [--image-size 64] [--threads 2] [--export MODEL_DIR]
                    [--resume]
    python train.py --out RUN_DIR --export MODEL_DIR --export-only   # from RUN_DIR/last.pt

Objective (the paper's L_sem, eq. 5): epsilon-prediction DDPM loss on normalized waypoint
deltas plus lambda_d times the MSE of the temporal distance head. As NoMaD, a share of the
samples (`--goal-mask-prob`) is trained with the goal masked (exploration: the expert's
actions, no distance label); of the others, a share (`--clear-goal-prob`) sees its goal as
the clear view datagen renders from the same pose without the obstacles, as a route
recorded before the obstacles were placed shows it.

Data pipeline (NoMaD's ViNT dataset sampling):
- a sample is a trajectory and a current frame t; the context is frames t - P*s .. t
  (s = context spacing, clamped at the trajectory's start, as the runtime's queue does);
- the goal offset d is drawn uniformly from 0..min(max_dist, frames left / waypoint
  spacing); d = 0 draws a negative instead: a frame of another trajectory, distance label
  max_dist, no action loss;
- action labels: the next 8 positions every `waypoint_spacing` frames (padded with the last
  pose at the end of a trajectory), in the current robot frame, divided by the metric
  spacing, turned into deltas and normalized with NoMaD's ACTION_STATS to [-1, 1];
- the action loss is kept where min_action_dist < d <= max_dist and the goal is positive.

Frames are decoded once, centre-cropped to 4:3 and resized with Pillow's bicubic filter
(upstream's `transform_images`; the runtime's `resize = "pillow-bicubic"`), then kept as
uint8 in memory.

Training: AdamW, linear warmup then cosine decay, EMA weights (the exported ones), gradient
clipping, a held-out validation split by trajectory, checkpoints every `--save-every` steps
and on exit (resume with `--resume`), loss curves as `losses.png` and `losses.csv`.
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
import math
import pathlib
import pickle
import random
import signal
import sys
import time

import numpy as np
import torch
import torch.nn.functional as F

HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from export import config_named, export_dir  # noqa: E402
from nomad import NoMaD  # noqa: E402

ACTION_MIN = np.array([-2.5, -4.0])
ACTION_MAX = np.array([5.0, 4.0])
MEAN = torch.tensor([0.485, 0.456, 0.406]).view(1, 3, 1, 1)
STD = torch.tensor([0.229, 0.224, 0.225]).view(1, 3, 1, 1)
DIFFUSION_STEPS = 10


def alphas_cumprod(steps: int = DIFFUSION_STEPS) -> torch.Tensor:
    """squaredcos_cap_v2 (diffusers' betas_for_alpha_bar, beta capped at 0.999): abar_k of
    the forward process behind eq. 4-5."""

    def abar(t: float) -> float:
        return math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2

    betas = [min(1 - abar((i + 1) / steps) / abar(i / steps), 0.999) for i in range(steps)]
    return torch.cumprod(1 - torch.tensor(betas, dtype=torch.float64), 0).float()


RESIZES = ("pillow-bicubic", "bilinear")


def load_frames(path: pathlib.Path, count: int, size: int, resize: str = "pillow-bicubic") -> torch.Tensor:
    """Frames 0..count-1 of a trajectory folder as uint8 [count, 3, size, size]: centre
    crop to 4:3 as the runtime does (a no-op for 4:3 cameras), then the resize the runtime
    is told in model.toml: `pillow-bicubic`, Pillow's bicubic filter (its support widens
    with the downscale factor; upstream's `transform_images`), or `bilinear`, PyTorch's
    bilinear sampling without antialiasing (the first simulator model's)."""
    from PIL import Image

    if resize not in RESIZES:
        raise ValueError(f"resize {resize!r} is not one of {RESIZES}")
    frames = []
    for i in range(count):
        img = Image.open(path / f"{i}.jpg").convert("RGB")
        w, h = img.size
        if w / h > 4 / 3:
            cw = round(h * 4 / 3)
            img = img.crop(((w - cw) // 2, 0, (w - cw) // 2 + cw, h))
        elif w / h < 4 / 3:
            ch = round(w * 3 / 4)
            img = img.crop((0, (h - ch) // 2, w, (h - ch) // 2 + ch))
        x = torch.from_numpy(np.asarray(img).copy()).permute(2, 0, 1)
        if resize == "pillow-bicubic":
            x = torch.from_numpy(np.asarray(img.resize((size, size), Image.BICUBIC)).copy()).permute(2, 0, 1)
        else:
            x = F.interpolate(x[None].float(), size=(size, size), mode="bilinear", align_corners=False, antialias=False)[0]
            x = x.round().clamp(0, 255).to(torch.uint8)
        frames.append(x)
    return torch.stack(frames)


def load_trajectory(path: pathlib.Path, size: int, resize: str = "pillow-bicubic"):
    """(frames, clear views or None, positions, yaws) of one trajectory folder. The clear
    views (`clear/`, written by datagen) show the same poses without the obstacles."""
    with open(path / "traj_data.pkl", "rb") as f:
        data = pickle.load(f)
    pos = np.asarray(data["position"], dtype=np.float64)
    yaw = np.asarray(data["yaw"], dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2 or yaw.shape != (pos.shape[0],):
        raise ValueError(f"{path}: position {pos.shape} / yaw {yaw.shape}")
    x = load_frames(path, len(pos), size, resize)
    clear = None
    if (path / "clear" / "traj_data.pkl").is_file():
        clear = load_frames(path / "clear", len(pos), size, resize)
    return x, clear, pos, yaw


class Dataset:
    """All trajectories in memory and NoMaD's sampling of (context, goal, actions, distance)."""

    def __init__(self, root: pathlib.Path, names: list[str], args, rng: np.random.Generator):
        from tqdm import tqdm

        self.args = args
        self.rng = rng
        frames, clears, self.pos, self.yaw, self.offsets = [], [], [], [], []
        total = 0
        for name in tqdm(names, desc=f"loading {len(names)} trajectories", leave=False):
            x, clear, p, y = load_trajectory(root / name, args.image_size, args.resize)
            frames.append(x)
            clears.append(x if clear is None else clear)
            self.pos.append(p)
            self.yaw.append(y)
            self.offsets.append(total)
            total += len(p)
        self.images = torch.cat(frames)  # [N, 3, S, S] uint8
        self.clear = torch.cat(clears)  # the same frames without obstacles where recorded
        self.lengths = np.array([len(p) for p in self.pos])
        self.index = np.concatenate(
            [np.stack([np.full(n, k), np.arange(n)], 1) for k, n in enumerate(self.lengths)]
        )

    def __len__(self) -> int:
        return len(self.index)

    def actions(self, k: int, t: int) -> np.ndarray:
        a = self.args
        T = self.lengths[k]
        idx = np.minimum(t + a.waypoint_spacing * np.arange(1, a.len_traj_pred + 1), T - 1)
        c, s = math.cos(self.yaw[k][t]), math.sin(self.yaw[k][t])
        d = self.pos[k][idx] - self.pos[k][t]
        local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], 1)
        local /= a.metric_spacing * a.waypoint_spacing
        deltas = np.diff(np.concatenate([np.zeros((1, 2)), local]), axis=0)
        return (deltas - ACTION_MIN) / (ACTION_MAX - ACTION_MIN) * 2 - 1

    def batch(self, rows: np.ndarray):
        """(context, goal, actions, distance, action mask, goal mask) for dataset rows.
        Each sample's goal is masked with probability `goal_mask_prob` (NoMaD's
        exploration: no distance label, the expert's actions kept); an unmasked positive
        goal is shown as its clear view with probability `clear_goal_prob`."""
        a = self.args
        ctx_idx, goal_idx, goal_clear, acts, dist, amask, gmask = [], [], [], [], [], [], []
        for r in rows:
            k, t = self.index[r]
            base = self.offsets[k]
            ctx = [max(t - a.context_spacing * j, 0) for j in range(a.context_size, -1, -1)]
            ctx_idx.append([base + c for c in ctx])
            left = (self.lengths[k] - 1 - t) // a.waypoint_spacing
            d = int(self.rng.integers(0, min(a.max_dist, left) + 1))
            masked = bool(self.rng.random() < a.goal_mask_prob)
            clear = bool(self.rng.random() < a.clear_goal_prob)
            if d == 0 and len(self.lengths) > 1:
                k2 = int(self.rng.integers(0, len(self.lengths) - 1))
                k2 += k2 >= k
                goal_idx.append(self.offsets[k2] + int(self.rng.integers(0, self.lengths[k2])))
                dist.append(a.max_dist)
                amask.append(1.0 if masked else 0.0)
            else:
                d = max(d, min(1, left))  # one trajectory: no negatives to draw
                goal_idx.append(base + t + d * a.waypoint_spacing)
                dist.append(d)
                amask.append(1.0 if masked else float(a.min_action_dist < d <= a.max_dist))
            goal_clear.append(clear)
            gmask.append(int(masked))
            acts.append(self.actions(k, t))
        ctx = self.images[torch.tensor(ctx_idx)]  # [B, P+1, 3, S, S]
        b, p1 = ctx.shape[:2]
        ctx = normalize(ctx.flatten(0, 1)).reshape(b, p1 * 3, *ctx.shape[-2:])
        gi = torch.tensor(goal_idx)
        use_clear = torch.tensor(goal_clear).view(-1, 1, 1, 1)
        goal = normalize(torch.where(use_clear, self.clear[gi], self.images[gi]))
        return (
            ctx,
            goal,
            torch.tensor(np.array(acts), dtype=torch.float32),
            torch.tensor(dist, dtype=torch.float32),
            torch.tensor(amask, dtype=torch.float32),
            torch.tensor(gmask, dtype=torch.long),
        )


def normalize(u8: torch.Tensor) -> torch.Tensor:
    return (u8.float() / 255.0 - MEAN) / STD


def losses(model: NoMaD, batch, abar: torch.Tensor, lambda_d: float):
    """Eq. 5, L_sem = ||eta - eps_theta(c_t, w^k, k)||^2 + lambda_d l_d(d^_t, d_t): returns
    (total, diffusion term, distance term). The squared error is averaged over the waypoint
    values and over the samples that keep an action label; l_d is the MSE over the samples
    whose goal is not masked (as NoMaD)."""
    obs, goal, actions, dist, amask, mask = batch
    b = obs.shape[0]
    cond = model.vision_encoder(obs, goal, mask)
    dist_pred = model.dist_pred_net(cond).squeeze(-1)
    seen = (1 - mask).float()
    dist_loss = (((dist_pred - dist) ** 2) * seen).sum() / seen.sum().clamp(min=1.0)
    noise = torch.randn_like(actions)
    t = torch.randint(0, DIFFUSION_STEPS, (b,))
    ab = abar[t].view(b, 1, 1)
    noisy = ab.sqrt() * actions + (1 - ab).sqrt() * noise
    pred = model.noise_pred_net(noisy, t, cond)
    per = ((pred - noise) ** 2).mean(dim=(1, 2))
    diff_loss = (per * amask).mean() / (amask.mean() + 1e-2)
    return diff_loss + lambda_d * dist_loss, diff_loss, dist_loss


def lr_at(step: int, args) -> float:
    if step < args.warmup:
        return args.lr * (step + 1) / args.warmup
    p = min(1.0, (step - args.warmup) / max(1, args.steps - args.warmup))
    return args.min_lr + 0.5 * (args.lr - args.min_lr) * (1 + math.cos(math.pi * p))


def ema_update(ema: NoMaD, model: NoMaD, step: int, max_decay: float) -> None:
    decay = min(max_decay, (1 + step) / (10 + step))
    with torch.no_grad():
        for pe, pm in zip(ema.parameters(), model.parameters()):
            pe.mul_(decay).add_(pm.detach(), alpha=1 - decay)
        for be, bm in zip(ema.buffers(), model.buffers()):
            be.copy_(bm)


def plot_losses(rows: list[dict], path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not rows:
        return
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    steps = [r["step"] for r in rows]
    for ax, key, title in [(axes[0], "diffusion", "diffusion (epsilon MSE)"), (axes[1], "distance", "distance (MSE, steps^2)")]:
        ax.plot(steps, [r[f"train_{key}"] for r in rows], label="train")
        val = [(r["step"], r[f"val_{key}"]) for r in rows if r.get(f"val_{key}") is not None]
        if val:
            ax.plot(*zip(*val), "o-", label="validation (EMA)")
        ax.set_yscale("log")
        ax.set_xlabel("step")
        ax.set_title(title)
        ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def export_ema(ema: NoMaD, out: pathlib.Path, image_size: int, context_spacing: int, waypoint_spacing_m: float, resize: str) -> None:
    """The graphs, model.toml and `weights.pt` (the EMA state dict, the point to continue
    training from with `--init`)."""
    torch.backends.mha.set_fastpath_enabled(False)
    out.mkdir(parents=True, exist_ok=True)
    torch.save(ema.state_dict(), out / "weights.pt")
    export_dir(
        ema.eval(),
        out,
        "split",
        image_size,
        context_spacing=context_spacing,
        waypoint_spacing_m=waypoint_spacing_m,
        resize=resize,
    )


def export_checkpoint(path: pathlib.Path, out: pathlib.Path | None) -> None:
    if out is None:
        raise SystemExit("--export-only needs --export MODEL_DIR")
    ck = torch.load(path, map_location="cpu", weights_only=False)
    a = ck["args"]
    ema = NoMaD(config_named(a["config"]))
    ema.load_state_dict(ck["ema"])
    export_ema(ema, out, a["image_size"], a["context_spacing"], a["metric_spacing"] * a["waypoint_spacing"], a.get("resize", "bilinear"))
    print(f"exported the EMA weights of {path} (step {ck['step']}) to {out}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=pathlib.Path, help="dataset folder (semgeonav-hil datagen)")
    ap.add_argument("--out", required=True, type=pathlib.Path, help="run folder (checkpoints, curves)")
    ap.add_argument("--export", type=pathlib.Path, help="model directory to export the EMA weights to")
    ap.add_argument("--config", default="sim", choices=["full", "small", "sim", "tiny"])
    ap.add_argument("--image-size", type=int, default=64)
    ap.add_argument("--resize", default="pillow-bicubic", choices=RESIZES, help="how frames are resized (written to model.toml)")
    ap.add_argument("--steps", type=int, default=7000)
    ap.add_argument("--max-minutes", type=float, default=115.0, help="stop (and save) after this long")
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--min-lr", type=float, default=1e-5)
    ap.add_argument("--warmup", type=int, default=200)
    ap.add_argument("--weight-decay", type=float, default=1e-4)
    ap.add_argument("--ema", type=float, default=0.999)
    ap.add_argument("--lambda-d", type=float, default=1e-3)
    ap.add_argument("--context-spacing", type=int, default=1)
    ap.add_argument("--waypoint-spacing", type=int, default=2, help="frames between waypoints")
    ap.add_argument("--len-traj-pred", type=int, default=8)
    ap.add_argument("--max-dist", type=int, default=60, help="goal offsets, in waypoint steps")
    ap.add_argument("--min-action-dist", type=int, default=2)
    ap.add_argument("--goal-mask-prob", type=float, default=0.25, help="share of samples trained without a goal (exploration)")
    ap.add_argument("--clear-goal-prob", type=float, default=0.5, help="share of goals shown without the obstacles (datagen's clear views)")
    ap.add_argument("--init", type=pathlib.Path, help="start from these weights (a model directory's weights.pt) instead of random ones")
    ap.add_argument("--val-fraction", type=float, default=0.05)
    ap.add_argument("--val-every", type=int, default=250)
    ap.add_argument("--save-every", type=int, default=250)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resume", action="store_true", help="continue from RUN_DIR/last.pt")
    ap.add_argument("--export-only", action="store_true", help="export RUN_DIR/last.pt's EMA weights and exit")
    args = ap.parse_args()
    if args.export_only:
        export_checkpoint(args.out / "last.pt", args.export)
        return
    if args.data is None:
        raise SystemExit("--data is required for training")

    from tqdm import tqdm

    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    random.seed(args.seed)
    rng = np.random.default_rng(args.seed)
    args.out.mkdir(parents=True, exist_ok=True)

    cfg_text = (args.data / "data_config.yaml").read_text()
    args.metric_spacing = float(cfg_text.split("metric_waypoint_spacing:")[1].split()[0])
    names = sorted(p.parent.name for p in args.data.glob("*/traj_data.pkl"))
    if len(names) < 2:
        raise SystemExit(f"{args.data}: fewer than 2 trajectories")
    split = np.random.default_rng(12345).permutation(len(names))
    n_val = max(1, int(len(names) * args.val_fraction))
    val_names = sorted(names[i] for i in split[:n_val])
    train_names = sorted(names[i] for i in split[n_val:])
    cfg = config_named(args.config)
    args.context_size = cfg.context_size
    if args.len_traj_pred != cfg.trajectory_length:
        raise SystemExit("--len-traj-pred must equal the model's trajectory length")

    model = NoMaD(cfg)
    ema = copy.deepcopy(model).eval()
    for p in ema.parameters():
        p.requires_grad_(False)
    opt = torch.optim.AdamW(model.parameters(), lr=args.lr, weight_decay=args.weight_decay)
    step, history = 0, []
    last = args.out / "last.pt"
    if args.init is not None and not (args.resume and last.exists()):
        weights = torch.load(args.init, map_location="cpu", weights_only=True)
        model.load_state_dict(weights)
        ema.load_state_dict(weights)
        print(f"initialized from {args.init}")
    if args.resume and last.exists():
        ck = torch.load(last, map_location="cpu", weights_only=False)
        model.load_state_dict(ck["model"])
        ema.load_state_dict(ck["ema"])
        opt.load_state_dict(ck["opt"])
        step, history = ck["step"], ck["history"]
        rng = ck["rng"]
        torch.set_rng_state(ck["torch_rng"])
        print(f"resumed at step {step}")
    params = sum(p.numel() for p in model.parameters())
    print(f"model {args.config}: {params / 1e6:.2f} M parameters")

    train = Dataset(args.data, train_names, args, rng)
    val = Dataset(args.data, val_names, args, np.random.default_rng(7))
    print(f"train: {len(train_names)} trajectories, {len(train)} frames; val: {len(val_names)}, {len(val)}")
    vrows = np.random.default_rng(3).choice(len(val), size=min(len(val), 4 * args.batch), replace=False)
    val_batches = [val.batch(vrows[i : i + args.batch]) for i in range(0, len(vrows), args.batch)]
    abar = alphas_cumprod()

    stop = {"now": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))

    def save() -> None:
        ck = {
            "model": model.state_dict(),
            "ema": ema.state_dict(),
            "opt": opt.state_dict(),
            "step": step,
            "history": history,
            "rng": rng,
            "torch_rng": torch.get_rng_state(),
            "args": {k: (str(v) if isinstance(v, pathlib.Path) else v) for k, v in vars(args).items()},
        }
        torch.save(ck, args.out / "last.tmp")
        (args.out / "last.tmp").replace(last)
        with open(args.out / "losses.csv", "w", newline="") as f:
            keys = ["step", "train_loss", "train_diffusion", "train_distance", "val_diffusion", "val_distance", "lr", "elapsed_s"]
            w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
            w.writeheader()
            w.writerows(history)
        plot_losses(history, args.out / "losses.png")

    started = time.time()
    elapsed0 = history[-1]["elapsed_s"] if history else 0.0
    bar = tqdm(total=args.steps, initial=step, desc="training", dynamic_ncols=True)
    acc = {"loss": 0.0, "diffusion": 0.0, "distance": 0.0, "n": 0}
    model.train()
    while step < args.steps and not stop["now"]:
        if (time.time() - started) / 60 + elapsed0 / 60 > args.max_minutes:
            print(f"\nstopping at the time limit ({args.max_minutes} min)")
            break
        for g in opt.param_groups:
            g["lr"] = lr_at(step, args)
        rows = rng.integers(0, len(train), size=args.batch)
        loss, dl, tl = losses(model, train.batch(rows), abar, args.lambda_d)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
        opt.step()
        ema_update(ema, model, step, args.ema)
        step += 1
        acc["loss"] += loss.item()
        acc["diffusion"] += dl.item()
        acc["distance"] += tl.item()
        acc["n"] += 1
        bar.update(1)
        bar.set_postfix(diff=f"{dl.item():.3f}", dist=f"{tl.item():.1f}")
        if step % args.val_every == 0 or step == args.steps:
            row = {
                "step": step,
                "train_loss": acc["loss"] / acc["n"],
                "train_diffusion": acc["diffusion"] / acc["n"],
                "train_distance": acc["distance"] / acc["n"],
                "lr": lr_at(step, args),
                "elapsed_s": elapsed0 + time.time() - started,
            }
            acc = {"loss": 0.0, "diffusion": 0.0, "distance": 0.0, "n": 0}
            with torch.no_grad():
                torch.manual_seed(1000)
                v = [losses(ema, b, abar, args.lambda_d) for b in val_batches]
            row["val_diffusion"] = float(np.mean([x[1].item() for x in v]))
            row["val_distance"] = float(np.mean([x[2].item() for x in v]))
            history.append(row)
            tqdm.write(json.dumps({k: round(x, 5) if isinstance(x, float) else x for k, x in row.items()}))
        if step % args.save_every == 0:
            save()
    bar.close()
    save()
    print(f"saved {last} at step {step}")
    if args.export:
        export_ema(ema, args.export, args.image_size, args.context_spacing, args.metric_spacing * args.waypoint_spacing, args.resize)
        print(f"exported the EMA weights to {args.export}")


if __name__ == "__main__":
    main()
