"""Trains the NoMaD-style policy on visualnav-transformer datasets and exports it.

    python train.py --data DIR[:WEIGHT] [--data DIR2[:WEIGHT2] ...] --out RUN_DIR
                    [--config sim] [--steps N] [--max-minutes M] [--batch 128]
                    [--image-size 64] [--threads 2] [--export MODEL_DIR] [--resume]
                    [--init weights.pt] [--freeze-obs-encoder]
    python train.py --out RUN_DIR --export MODEL_DIR --export-only   # from RUN_DIR/last.pt
    torchrun --nproc_per_node N train.py ...   # DistributedDataParallel (gloo on CPU,
                                               # NCCL on GPUs), the same run folder format

Objective (the paper's L_sem, eq. 5): epsilon-prediction DDPM loss on normalized waypoint
deltas plus lambda_d times the MSE of the temporal distance head. As NoMaD, a share of the
samples (`--goal-mask-prob`) is trained with the goal masked (exploration: the expert's
actions, no distance label). An unmasked goal is shown, for a route drive (datagen's
`route/` views), as the route's view of the place the robot reaches at the goal's time with
probability `--route-goal-prob`; otherwise, with probability `--clear-goal-prob`, as the
clear view datagen renders from the same pose without the obstacles, as a route recorded
before the obstacles were placed shows it.

Data pipeline (NoMaD's ViNT dataset sampling):
- several datasets can be mixed: `--data DIR:WEIGHT` draws that share of each batch from
  DIR (weights are relative; 1 when left out), uniformly over its current frames;
- a sample is a trajectory and a current frame t; the context is frames t - P*s .. t
  (s = context spacing, clamped at the trajectory's start, as the runtime's queue does). A
  trajectory folder with `labels.json` (`{"sample_from": a, "sample_to": b}`, written for
  on-policy relabelled states) is sampled only at a <= t < b: its earlier frames are
  context, not labelled states;
- the goal offset d is drawn uniformly from 0..min(max_dist, frames left / waypoint
  spacing); d = 0 draws a negative instead: a frame of another trajectory, distance label
  max_dist, no action loss. A route view shows the place on the route the robot has
  progressed to at the goal's time, which may still lie beside the robot: its distance
  label is d plus how far beside that place the robot then is, in waypoint units (the
  time to cover it at cruise speed), so "there" means there and arrival is not declared
  from beside the destination (`--no-beside-label`: d alone). With probability
  `--near-goal-prob` d is drawn from 0..`--near-goal-max` instead, d = 0 included as a
  positive (the place itself, distance 0): a route's subgoal is a node or two ahead. With probability `--behind-goal-prob` the goal
  is a place the robot has already passed, 1..`--near-goal-max` steps back (no action
  label), labelled `BEHIND_UNITS` plus twice the steps back: a route's localization scores
  the nodes behind the robot too, and one it has just passed must not read as the closest;
- action labels: the next 8 positions every `waypoint_spacing` frames (padded with the last
  pose at the end of a trajectory), in the current robot frame, divided by the metric
  spacing, turned into deltas and normalized with NoMaD's ACTION_STATS to [-1, 1];
- the action loss is kept where min_action_dist < d <= max_dist and the goal is positive.

Frames are decoded once, centre-cropped to 4:3 and resized with Pillow's bicubic filter
(upstream's `transform_images`; the runtime's `resize = "pillow-bicubic"`) or bilinear
sampling, then kept as uint8 in memory.

`--freeze-obs-encoder` keeps the per-frame observation encoder (and its projection) fixed
and computes every frame's encoding once, so a step runs one CNN per sample (the goal
encoder) instead of five; the goal encoder, fusion, noise net and distance head train.

Training: AdamW, linear warmup then cosine decay, EMA weights (the exported ones), gradient
clipping, a held-out validation split by trajectory, checkpoints every `--save-every` steps
and on exit (resume with `--resume`, also after a stop at `--max-minutes`), loss curves as
`losses.png` and `losses.csv`. Under torchrun every rank draws its own share of the batch
(`--batch` is the global batch); gradients are averaged by DDP, so every rank holds the same
weights; rank 0 validates and writes the run folder.
"""

from __future__ import annotations

import argparse
import copy
import csv
import json
import math
import os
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
# The distance label of a goal just behind the robot (plus two per waypoint step back): above
# the route's close and arrival thresholds (3).
BEHIND_UNITS = 4.0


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
        if resize == "pillow-bicubic":
            img = img.resize((size, size), Image.BICUBIC)
        frames.append(np.asarray(img))
    if resize == "pillow-bicubic":
        return torch.from_numpy(np.stack(frames)).permute(0, 3, 1, 2).contiguous()
    # One call per size (frames of one folder share theirs): bilinear sampling is per image.
    out = torch.empty((count, 3, size, size), dtype=torch.uint8)
    by_size: dict[tuple, list[int]] = {}
    for i, f in enumerate(frames):
        by_size.setdefault(f.shape, []).append(i)
    for idx in by_size.values():
        x = torch.from_numpy(np.stack([frames[i] for i in idx])).permute(0, 3, 1, 2).float()
        y = F.interpolate(x, size=(size, size), mode="bilinear", align_corners=False, antialias=False)
        out[idx] = y.round().clamp(0, 255).to(torch.uint8)
    return out


def cached_frames(path: pathlib.Path, count: int, size: int, resize: str) -> torch.Tensor:
    """`load_frames`, kept beside the frames as `.frames-SIZE-RESIZE.npy` after the first
    load (decoding and resizing cost far more than reading the array back)."""
    cache = path / f".frames-{size}-{resize}.npy"
    if cache.is_file():
        try:
            x = np.load(cache)
            if x.shape == (count, 3, size, size) and x.dtype == np.uint8:
                return torch.from_numpy(x)
        except (OSError, ValueError):
            pass
    x = load_frames(path, count, size, resize)
    try:
        tmp = path / f".frames-{size}-{resize}.{os.getpid()}.tmp.npy"
        np.save(tmp, x.numpy())
        tmp.replace(cache)
    except OSError:
        pass
    return x


def load_trajectory(path: pathlib.Path, size: int, resize: str = "pillow-bicubic"):
    """(frames, clear views or None, positions, yaws) of one trajectory folder. The clear
    views (`clear/`, written by datagen) show the same poses without the obstacles."""
    with open(path / "traj_data.pkl", "rb") as f:
        data = pickle.load(f)
    pos = np.asarray(data["position"], dtype=np.float64)
    yaw = np.asarray(data["yaw"], dtype=np.float64)
    if pos.ndim != 2 or pos.shape[1] != 2 or yaw.shape != (pos.shape[0],):
        raise ValueError(f"{path}: position {pos.shape} / yaw {yaw.shape}")
    x = cached_frames(path, len(pos), size, resize)
    clear = None
    if (path / "clear" / "traj_data.pkl").is_file():
        clear = cached_frames(path / "clear", len(pos), size, resize)
    return x, clear, pos, yaw


def load_route_views(path: pathlib.Path, count: int, size: int, resize: str):
    """A route drive's `route/` views (the route's view of the place the robot has reached
    at each frame) and the route poses they were taken at [count, 2], or None."""
    f = path / "route" / "traj_data.pkl"
    if not f.is_file():
        return None
    with open(f, "rb") as fh:
        pos = np.asarray(pickle.load(fh)["position"], dtype=np.float64)
    if pos.shape != (count, 2):
        raise ValueError(f"{f}: position {pos.shape}, the trajectory has {count} frames")
    return cached_frames(path / "route", count, size, resize), pos


def sample_range(path: pathlib.Path, count: int) -> tuple[int, int]:
    """The frames of a trajectory that are labelled states: `labels.json`'s
    [sample_from, sample_to), all of them without one."""
    f = path / "labels.json"
    if not f.is_file():
        return 0, count
    lab = json.loads(f.read_text())
    a, b = int(lab.get("sample_from", 0)), int(lab.get("sample_to", count))
    if not 0 <= a < b <= count:
        raise ValueError(f"{f}: sample range [{a}, {b}) outside 0..{count}")
    return a, b


def parse_data(specs: list[str]) -> list[tuple[pathlib.Path, float]]:
    """`DIR[:WEIGHT]` arguments -> (folder, weight)."""
    out = []
    for spec in specs:
        path, weight = spec, 1.0
        head, sep, tail = spec.rpartition(":")
        if sep and head:
            try:
                weight = float(tail)
                path = head
            except ValueError:
                path = spec
        if not weight > 0:
            raise SystemExit(f"--data {spec}: the weight must be positive")
        out.append((pathlib.Path(path), weight))
    return out


def load_one(job):
    """A trajectory folder's arrays: (frames, clear views, route views, positions, yaws,
    sample range)."""
    path, size, resize = job
    torch.set_num_threads(1)
    x, clear, p, y = load_trajectory(path, size, resize)
    route = load_route_views(path, len(p), size, resize)
    return x, clear, route, p, y, sample_range(path, len(p))


def load_all(paths: list[pathlib.Path], size: int, resize: str, workers: int):
    """`load_one` over `paths` in order, on `workers` processes."""
    jobs = [(p, size, resize) for p in paths]
    if workers <= 1:
        threads = torch.get_num_threads()
        try:
            for job in jobs:
                yield load_one(job)
        finally:
            torch.set_num_threads(threads)
        return
    import multiprocessing as mp

    with mp.get_context("fork").Pool(workers) as pool:
        yield from pool.imap(load_one, jobs, chunksize=8)


class Dataset:
    """Trajectories in memory (from one or more dataset folders) and NoMaD's sampling of
    (context, goal, actions, distance)."""

    def __init__(self, parts: list[tuple[pathlib.Path, list[str], float]], args, rng: np.random.Generator, quiet: bool = False):
        from tqdm import tqdm

        self.args = args
        self.rng = rng
        frames, clears, routes, self.pos, self.yaw, self.offsets = [], [], [], [], [], []
        has_route, index, weights, beside = [], [], [], []
        total = 0
        k = 0
        for root, names, weight in parts:
            rows_before = len(index)
            loaded = load_all([root / n for n in names], args.image_size, args.resize, getattr(args, "loaders", 1))
            for x, clear, route, p, y, (a, b) in tqdm(loaded, total=len(names), desc=f"loading {len(names)} trajectories of {root.name}", leave=False, disable=quiet):
                if route is not None:
                    route, route_pos = route
                    beside.append(np.linalg.norm(p - route_pos, axis=1))
                else:
                    beside.append(np.zeros(len(p)))
                frames.append(x)
                clears.append(x if clear is None else clear)
                routes.append(x if route is None else route)
                has_route.append(route is not None)
                self.pos.append(p)
                self.yaw.append(y)
                self.offsets.append(total)
                index.append(np.stack([np.full(b - a, k), np.arange(a, b)], 1))
                total += len(p)
                k += 1
            n = sum(len(r) for r in index[rows_before:])
            weights.append(np.full(n, weight / max(n, 1)))
        self.images = torch.cat(frames)  # [N, 3, S, S] uint8
        self.clear = torch.cat(clears)  # the same frames without obstacles where recorded
        self.route = torch.cat(routes)  # the route's views where recorded
        self.has_route = np.array(has_route)
        # Per frame: how far the robot is from the route's pose of its route view, metres.
        self.beside = np.concatenate(beside)
        self.lengths = np.array([len(p) for p in self.pos])
        self.index = np.concatenate(index)
        w = np.concatenate(weights)
        self.p = w / w.sum()

    def __len__(self) -> int:
        return len(self.index)

    def draw(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n rows, each dataset's share as its weight says."""
        return rng.choice(len(self.index), size=n, p=self.p)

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

    def sample(self, rows: np.ndarray):
        """Indices and labels for dataset rows: (context frame indices [B, P+1], goal
        indices, goal source per sample (0 frame, 1 clear view, 2 route view), actions,
        distance, action mask, goal mask). Each sample's goal is masked with probability
        `goal_mask_prob` (NoMaD's exploration: no distance label, the expert's actions
        kept)."""
        a = self.args
        near_prob = getattr(a, "near_goal_prob", 0.0)
        behind_prob = getattr(a, "behind_goal_prob", 0.0)
        near_max = getattr(a, "near_goal_max", 8)
        route_prob = getattr(a, "route_goal_prob", 0.0)
        no_beside = getattr(a, "no_beside_label", False)
        has_route = getattr(self, "has_route", None)
        ctx_idx, goal_idx, source, acts, dist, amask, gmask = [], [], [], [], [], [], []
        for r in rows:
            k, t = self.index[r]
            base = self.offsets[k]
            ctx = [max(t - a.context_spacing * j, 0) for j in range(a.context_size, -1, -1)]
            ctx_idx.append([base + c for c in ctx])
            left = (self.lengths[k] - 1 - t) // a.waypoint_spacing
            near = near_prob > 0 and bool(self.rng.random() < near_prob)
            back = min(near_max, t // a.waypoint_spacing)
            behind = behind_prob > 0 and back >= 1 and bool(self.rng.random() < behind_prob)
            if behind:
                d = -int(self.rng.integers(1, back + 1))  # steps back
            elif near:
                d = int(self.rng.integers(0, min(near_max, left) + 1))
            else:
                d = int(self.rng.integers(0, min(a.max_dist, left) + 1))
            masked = bool(self.rng.random() < a.goal_mask_prob)
            clear = bool(self.rng.random() < a.clear_goal_prob)

            def route_view() -> bool:
                return has_route is not None and bool(has_route[k]) and bool(self.rng.random() < route_prob)

            if behind:
                goal_idx.append(base + t + d * a.waypoint_spacing)
                dist.append(min(float(a.max_dist), BEHIND_UNITS - 2.0 * d))
                amask.append(1.0 if masked else 0.0)
                source.append(2 if route_view() else (1 if clear else 0))
            elif d == 0 and not near and len(self.lengths) > 1:
                k2 = int(self.rng.integers(0, len(self.lengths) - 1))
                k2 += k2 >= k
                goal_idx.append(self.offsets[k2] + int(self.rng.integers(0, self.lengths[k2])))
                dist.append(a.max_dist)
                amask.append(1.0 if masked else 0.0)
                source.append(1 if clear else 0)
            else:
                if not near:
                    d = max(d, min(1, left))  # one trajectory: no negatives to draw
                goal_idx.append(base + t + d * a.waypoint_spacing)
                dist.append(d)
                amask.append(1.0 if masked else float(a.min_action_dist < d <= a.max_dist))
                on_route = route_view()
                source.append(2 if on_route else (1 if clear else 0))
                if on_route and not masked and not no_beside:
                    dist[-1] += float(self.beside[goal_idx[-1]]) / (a.metric_spacing * a.waypoint_spacing)
            gmask.append(int(masked))
            acts.append(self.actions(k, t))
        return (
            torch.tensor(ctx_idx),
            torch.tensor(goal_idx),
            torch.tensor(source),
            torch.tensor(np.array(acts), dtype=torch.float32),
            torch.tensor(dist, dtype=torch.float32),
            torch.tensor(amask, dtype=torch.float32),
            torch.tensor(gmask, dtype=torch.long),
        )

    def goals(self, gi: torch.Tensor, source: torch.Tensor) -> torch.Tensor:
        route = getattr(self, "route", self.images)
        s = source.view(-1, 1, 1, 1)
        g = torch.where(s == 1, self.clear[gi], self.images[gi])
        return normalize(torch.where(s == 2, route[gi], g))

    def batch(self, rows: np.ndarray):
        """(context, goal, actions, distance, action mask, goal mask) for dataset rows."""
        ctx_idx, gi, source, acts, dist, amask, gmask = self.sample(rows)
        ctx = self.images[ctx_idx]  # [B, P+1, 3, S, S]
        b, p1 = ctx.shape[:2]
        ctx = normalize(ctx.flatten(0, 1)).reshape(b, p1 * 3, *ctx.shape[-2:])
        return ctx, self.goals(gi, source), acts, dist, amask, gmask

    def batch_frozen(self, rows: np.ndarray, feats: torch.Tensor):
        """As `batch`, with the context as precomputed frame encodings [B, P+1, D] and the
        current frame [B, 3, S, S] beside it (the goal encoder's input)."""
        ctx_idx, gi, source, acts, dist, amask, gmask = self.sample(rows)
        current = normalize(self.images[ctx_idx[:, -1]])
        return (feats[ctx_idx], current), self.goals(gi, source), acts, dist, amask, gmask


def normalize(u8: torch.Tensor) -> torch.Tensor:
    return (u8.float() / 255.0 - MEAN) / STD


@torch.no_grad()
def frame_features(model: NoMaD, images: torch.Tensor, device: torch.device, chunk: int = 512) -> torch.Tensor:
    """Every frame's observation encoding z_i = psi(o_i) (eq. 1), [N, D], on the CPU."""
    model.eval()
    out = []
    for i in range(0, len(images), chunk):
        out.append(model.vision_encoder.encode_obs(normalize(images[i : i + chunk]).to(device)).cpu())
    return torch.cat(out)


class Objective(torch.nn.Module):
    """Eq. 5 as a module (what DistributedDataParallel wraps):
    L_sem = ||eta - eps_theta(c_t, w^k, k)||^2 + lambda_d l_d(d^_t, d_t); returns (total,
    diffusion term, distance term). The squared error is averaged over the waypoint values
    and over the samples that keep an action label; l_d is the MSE over the samples whose
    goal is not masked (as NoMaD). A context given as (frame encodings, current frame) skips
    the observation encoder."""

    def __init__(self, model: NoMaD, abar: torch.Tensor, lambda_d: float):
        super().__init__()
        self.model = model
        self.register_buffer("abar", abar.clone(), persistent=False)
        self.lambda_d = lambda_d

    def forward(self, obs, goal, actions, dist, amask, mask):
        model = self.model
        v = model.vision_encoder
        if isinstance(obs, (tuple, list)):
            feats, current = obs
            cond = v.fuse(feats, v.encode_goal(current, goal), mask)
        else:
            cond = v(obs, goal, mask)
        b = actions.shape[0]
        dist_pred = model.dist_pred_net(cond).squeeze(-1)
        seen = (1 - mask).float()
        dist_loss = (((dist_pred - dist) ** 2) * seen).sum() / seen.sum().clamp(min=1.0)
        noise = torch.randn_like(actions)
        t = torch.randint(0, len(self.abar), (b,), device=actions.device)
        ab = self.abar[t].view(b, 1, 1)
        noisy = ab.sqrt() * actions + (1 - ab).sqrt() * noise
        pred = model.noise_pred_net(noisy, t, cond)
        per = ((pred - noise) ** 2).mean(dim=(1, 2))
        diff_loss = (per * amask).mean() / (amask.mean() + 1e-2)
        return diff_loss + self.lambda_d * dist_loss, diff_loss, dist_loss


def losses(model: NoMaD, batch, abar: torch.Tensor, lambda_d: float):
    """Eq. 5 on one batch (see `Objective`): (total, diffusion term, distance term)."""
    return Objective(model, abar, lambda_d)(*batch)


def to_device(batch, device: torch.device):
    def move(x):
        if isinstance(x, (tuple, list)):
            return tuple(move(y) for y in x)
        return x.to(device, non_blocking=True)

    return tuple(move(x) for x in batch)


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
    ema = copy.deepcopy(ema).cpu().eval()
    torch.save(ema.state_dict(), out / "weights.pt")
    export_dir(
        ema,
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


def weights_digest(model: torch.nn.Module) -> str:
    """SHA-256 of every parameter and buffer, in state-dict order."""
    import hashlib

    h = hashlib.sha256()
    for k, v in model.state_dict().items():
        h.update(k.encode())
        h.update(v.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()


class Dist:
    """The process group under torchrun (WORLD_SIZE > 1), or a single process."""

    def __init__(self, device_arg: str):
        self.world = int(os.environ.get("WORLD_SIZE", "1"))
        self.rank = int(os.environ.get("RANK", "0"))
        local = int(os.environ.get("LOCAL_RANK", "0"))
        cuda = torch.cuda.is_available() and device_arg in ("auto", "cuda")
        if device_arg == "cuda" and not torch.cuda.is_available():
            raise SystemExit("--device cuda: no CUDA device")
        self.device = torch.device(f"cuda:{local}" if cuda else "cpu")
        if cuda:
            torch.cuda.set_device(self.device)
        if self.world > 1:
            import torch.distributed as dist

            dist.init_process_group(backend="nccl" if cuda else "gloo")
            self.dist = dist
        else:
            self.dist = None

    @property
    def main(self) -> bool:
        return self.rank == 0

    def any(self, flag: bool) -> bool:
        """Whether any rank says `flag` (every rank must call it at the same step)."""
        if self.dist is None:
            return flag
        t = torch.tensor([1.0 if flag else 0.0], device=self.device)
        self.dist.all_reduce(t)
        return bool(t.item() > 0)

    def gather(self, obj):
        """Every rank's `obj`, in rank order (a collective)."""
        if self.dist is None:
            return [obj]
        out = [None] * self.world
        self.dist.all_gather_object(out, obj)
        return out

    def close(self) -> None:
        if self.dist is not None:
            self.dist.barrier()
            self.dist.destroy_process_group()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", action="append", default=[], metavar="DIR[:WEIGHT]", help="dataset folder (semgeonav-hil datagen), with its share of each batch; repeat to mix")
    ap.add_argument("--out", required=True, type=pathlib.Path, help="run folder (checkpoints, curves)")
    ap.add_argument("--export", type=pathlib.Path, help="model directory to export the EMA weights to")
    ap.add_argument("--config", default="sim", choices=["full", "small", "sim", "tiny"])
    ap.add_argument("--image-size", type=int, default=64)
    ap.add_argument("--resize", default="pillow-bicubic", choices=RESIZES, help="how frames are resized (written to model.toml)")
    ap.add_argument("--steps", type=int, default=7000)
    ap.add_argument("--max-minutes", type=float, default=115.0, help="stop (and save) after this long")
    ap.add_argument("--batch", type=int, default=128, help="global batch (split over the ranks under torchrun)")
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
    ap.add_argument("--route-goal-prob", type=float, default=0.8, help="share of a route drive's goals shown as the route's view (datagen's route/ views)")
    ap.add_argument("--near-goal-prob", type=float, default=0.0, help="share of samples whose goal is 0..--near-goal-max steps ahead")
    ap.add_argument("--near-goal-max", type=int, default=8, help="the near goals' largest offset, in waypoint steps")
    ap.add_argument("--behind-goal-prob", type=float, default=0.0, help="share of samples whose goal is a place 1..--near-goal-max steps behind")
    ap.add_argument("--no-beside-label", action="store_true", help="a route view's distance label is the goal offset alone, without how far beside that place the robot is")
    ap.add_argument("--freeze-obs-encoder", action="store_true", help="keep the per-frame encoder fixed and encode every frame once")
    ap.add_argument("--init", type=pathlib.Path, help="start from these weights (a model directory's weights.pt) instead of random ones")
    ap.add_argument("--val-fraction", type=float, default=0.05)
    ap.add_argument("--val-every", type=int, default=250)
    ap.add_argument("--save-every", type=int, default=250)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--loaders", type=int, default=2, help="processes decoding the frames (the first load of a folder; later ones read its cache)")
    ap.add_argument("--device", default="auto", choices=["auto", "cpu", "cuda"])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resume", action="store_true", help="continue from RUN_DIR/last.pt")
    ap.add_argument("--export-only", action="store_true", help="export RUN_DIR/last.pt's EMA weights and exit")
    args = ap.parse_args()
    if args.export_only:
        export_checkpoint(args.out / "last.pt", args.export)
        return
    if not args.data:
        raise SystemExit("--data is required for training")
    data = parse_data(args.data)
    args.data = [f"{p}:{w}" for p, w in data]

    from tqdm import tqdm

    ddp = Dist(args.device)
    if args.batch % ddp.world:
        raise SystemExit(f"--batch {args.batch} does not split over {ddp.world} ranks")
    local_batch = args.batch // ddp.world
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    random.seed(args.seed)
    rng = np.random.default_rng([args.seed, ddp.rank])
    args.out.mkdir(parents=True, exist_ok=True)

    spacings = set()
    train_parts, val_parts = [], []
    for root, weight in data:
        cfg_text = (root / "data_config.yaml").read_text()
        spacings.add(float(cfg_text.split("metric_waypoint_spacing:")[1].split()[0]))
        names = sorted(p.parent.name for p in root.glob("*/traj_data.pkl"))
        if len(names) < 2:
            raise SystemExit(f"{root}: fewer than 2 trajectories")
        split = np.random.default_rng(12345).permutation(len(names))
        n_val = max(1, int(len(names) * args.val_fraction))
        val_parts.append((root, sorted(names[i] for i in split[:n_val]), weight))
        train_parts.append((root, sorted(names[i] for i in split[n_val:]), weight))
    if len(spacings) != 1:
        raise SystemExit(f"the datasets disagree on metric_waypoint_spacing: {sorted(spacings)}")
    args.metric_spacing = spacings.pop()
    cfg = config_named(args.config)
    args.context_size = cfg.context_size
    if args.len_traj_pred != cfg.trajectory_length:
        raise SystemExit("--len-traj-pred must equal the model's trajectory length")

    device = ddp.device
    model = NoMaD(cfg)
    ema = copy.deepcopy(model).eval()
    for p in ema.parameters():
        p.requires_grad_(False)
    step, history = 0, []
    last = args.out / "last.pt"
    if args.init is not None and not (args.resume and last.exists()):
        weights = torch.load(args.init, map_location="cpu", weights_only=True)
        model.load_state_dict(weights)
        ema.load_state_dict(weights)
        if ddp.main:
            print(f"initialized from {args.init}")
    # NoMaD's `sa_layer` is the template its encoder layers were copied from; no graph uses it.
    frozen = [model.vision_encoder.sa_layer]
    if args.freeze_obs_encoder:
        frozen += [model.vision_encoder.obs_encoder, model.vision_encoder.compress_obs_enc]
    for m in frozen:
        for p in m.parameters():
            p.requires_grad_(False)
    ck = None
    if args.resume and last.exists():
        ck = torch.load(last, map_location="cpu", weights_only=False)
        model.load_state_dict(ck["model"])
        ema.load_state_dict(ck["ema"])
        step, history = ck["step"], ck["history"]
    model.to(device)
    ema.to(device)
    trainable = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(trainable, lr=args.lr, weight_decay=args.weight_decay)
    if ck is not None:
        opt.load_state_dict(ck["opt"])
        rngs = ck.get("rngs") or [ck.get("rng")]
        if len(rngs) == ddp.world and rngs[ddp.rank] is not None:
            rng = rngs[ddp.rank]
            torch_rngs = ck.get("torch_rngs") or [ck.get("torch_rng")]
            torch.set_rng_state(torch_rngs[ddp.rank])
        elif ddp.main:
            print(f"resuming on {ddp.world} rank(s) from a run of {len(rngs)}: sampling reseeded")
        if ddp.main:
            print(f"resumed at step {step}")
    params = sum(p.numel() for p in model.parameters())
    if ddp.main:
        print(f"model {args.config}: {params / 1e6:.2f} M parameters ({sum(p.numel() for p in trainable) / 1e6:.2f} M trained), {ddp.world} rank(s) on {device}")

    train = Dataset(train_parts, args, rng, quiet=not ddp.main)
    val = Dataset(val_parts, args, np.random.default_rng(7), quiet=not ddp.main)
    if ddp.main:
        print(f"train: {len(train.lengths)} trajectories, {len(train)} labelled frames; val: {len(val.lengths)}, {len(val)}")
    feats = val_feats = None
    if args.freeze_obs_encoder:
        t0 = time.time()
        feats = frame_features(model, train.images, device)
        val_feats = frame_features(model, val.images, device)
        if ddp.main:
            print(f"encoded {len(feats) + len(val_feats)} frames once in {time.time() - t0:.0f} s (frozen observation encoder)")

    def make_batch(ds: Dataset, rows: np.ndarray, f):
        return ds.batch_frozen(rows, f) if f is not None else ds.batch(rows)

    vrows = np.random.default_rng(3).choice(len(val), size=min(len(val), 4 * args.batch), replace=False)
    val_batches = [make_batch(val, vrows[i : i + args.batch], val_feats) for i in range(0, len(vrows), args.batch)]
    abar = alphas_cumprod()
    objective = Objective(model, abar, args.lambda_d).to(device)
    ema_objective = Objective(ema, abar, args.lambda_d).to(device)
    if ddp.dist is not None:
        from torch.nn.parallel import DistributedDataParallel

        step_fn = DistributedDataParallel(objective, device_ids=[device.index] if device.type == "cuda" else None)
    else:
        step_fn = objective

    stop = {"now": False}
    signal.signal(signal.SIGTERM, lambda *_: stop.update(now=True))
    signal.signal(signal.SIGINT, lambda *_: stop.update(now=True))

    def save() -> None:
        rngs = ddp.gather(rng)
        torch_rngs = ddp.gather(torch.get_rng_state())
        digests = ddp.gather(weights_digest(model))
        if len(set(digests)) != 1:
            raise SystemExit(f"the ranks' weights differ at step {step}: {digests}")
        if not ddp.main:
            return
        ck = {
            "model": model.state_dict(),
            "ema": ema.state_dict(),
            "opt": opt.state_dict(),
            "step": step,
            "history": history,
            "rng": rngs[0],
            "rngs": rngs,
            "torch_rng": torch_rngs[0],
            "torch_rngs": torch_rngs,
            "world_size": ddp.world,
            "rank_digests": digests,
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
    bar = tqdm(total=args.steps, initial=step, desc="training", dynamic_ncols=True, disable=not ddp.main)
    acc = {"loss": 0.0, "diffusion": 0.0, "distance": 0.0, "n": 0}
    model.train()
    while step < args.steps:
        over = (time.time() - started) / 60 + elapsed0 / 60 > args.max_minutes
        if ddp.any(over or stop["now"]):
            if over and ddp.main:
                print(f"\nstopping at the time limit ({args.max_minutes} min)")
            break
        for g in opt.param_groups:
            g["lr"] = lr_at(step, args)
        rows = train.draw(local_batch, rng)
        loss, dl, tl = step_fn(*to_device(make_batch(train, rows, feats), device))
        opt.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(trainable, 1.0)
        opt.step()
        ema_update(ema, model, step, args.ema)
        step += 1
        acc["loss"] += loss.item()
        acc["diffusion"] += dl.item()
        acc["distance"] += tl.item()
        acc["n"] += 1
        bar.update(1)
        bar.set_postfix(diff=f"{dl.item():.3f}", dist=f"{tl.item():.1f}")
        if ddp.main and (step % args.val_every == 0 or step == args.steps):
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
                state = torch.get_rng_state()
                torch.manual_seed(1000)
                v = [ema_objective(*to_device(b, device)) for b in val_batches]
                torch.set_rng_state(state)
            row["val_diffusion"] = float(np.mean([x[1].item() for x in v]))
            row["val_distance"] = float(np.mean([x[2].item() for x in v]))
            history.append(row)
            tqdm.write(json.dumps({k: round(x, 5) if isinstance(x, float) else x for k, x in row.items()}))
        if step % args.save_every == 0:
            save()
    bar.close()
    save()
    if ddp.main:
        print(f"saved {last} at step {step}")
        if args.export:
            export_ema(ema, args.export, args.image_size, args.context_spacing, args.metric_spacing * args.waypoint_spacing, args.resize)
            print(f"exported the EMA weights to {args.export}")
    ddp.close()


if __name__ == "__main__":
    main()
