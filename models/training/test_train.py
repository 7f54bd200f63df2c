"""train.py end to end on a tiny dataset from `semgeonav-hil datagen`: a few steps of the
`tiny` configuration, a checkpoint, a resume, and an export the Rust runtime can load.

Needs PyTorch and the hil binary (SEMGEONAV_HIL, set by the test command); skipped without.
"""

import math
import os
import pathlib
import pickle
import subprocess
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")
HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import train  # noqa: E402

HIL = os.environ.get("SEMGEONAV_HIL")


def test_schedule_matches_the_reference_table():
    """abar_k behind eq. 4-5 against diffusers' float64 table."""
    abar = train.alphas_cumprod()
    assert abar.shape == (10,)
    for t, want in [(0, 0.972093), (4, 0.493844), (9, 2.4e-05)]:
        assert abs(abar[t].item() - want) < 1e-6


@pytest.mark.skipif(not HIL, reason="SEMGEONAV_HIL not set")
def test_train_resume_and_export(tmp_path):
    data = tmp_path / "ds"
    subprocess.run([HIL, "datagen", "--out", str(data), "--trajectories", "4", "--seed", "9"], check=True, timeout=300)
    run = tmp_path / "run"
    model = tmp_path / "model"
    base = [sys.executable, str(HERE / "train.py"), "--data", str(data), "--out", str(run), "--config", "tiny",
            "--image-size", "32", "--batch", "8", "--val-every", "2", "--save-every", "2", "--warmup", "1"]
    subprocess.run(base + ["--steps", "2"], check=True, timeout=600)
    ck = torch.load(run / "last.pt", map_location="cpu", weights_only=False)
    assert ck["step"] == 2
    subprocess.run(base + ["--steps", "4", "--resume", "--export", str(model)], check=True, timeout=600)
    ck = torch.load(run / "last.pt", map_location="cpu", weights_only=False)
    assert ck["step"] == 4 and len(ck["history"]) == 2
    assert all(math.isfinite(r["train_loss"]) for r in ck["history"])
    assert (run / "losses.png").is_file() and (run / "losses.csv").is_file()
    toml = (model / "model.toml").read_text()
    assert 'layout = "split"' in toml and "waypoint_spacing_m = 0.2" in toml
    for g in ["obs_encoder", "goal_encoder", "fusion", "noise_pred", "distance"]:
        assert (model / f"{g}.onnx").is_file()


def test_action_labels_follow_nomads_normalization(tmp_path):
    # A straight run at 0.1 m per frame along +x: every delta is one waypoint unit
    # (2 frames x 0.1 m = 0.2 m), normalized with ACTION_STATS.
    class A:
        waypoint_spacing, len_traj_pred, metric_spacing = 2, 8, 0.1

    ds = train.Dataset.__new__(train.Dataset)
    ds.args = A()
    ds.lengths = np.array([40])
    ds.pos = [np.stack([np.arange(40) * 0.1, np.zeros(40)], 1)]
    ds.yaw = [np.zeros(40)]
    a = ds.actions(0, 0)
    want_x = (1.0 - (-2.5)) / 7.5 * 2 - 1
    want_y = (0.0 - (-4.0)) / 8.0 * 2 - 1
    assert np.allclose(a[:, 0], want_x) and np.allclose(a[:, 1], want_y)
    # Facing +y, the same motion is to the robot's right (negative y).
    ds.yaw = [np.full(40, math.pi / 2)]
    a = ds.actions(0, 0)
    assert np.allclose(a[:, 1], ((-1.0) + 4.0) / 8.0 * 2 - 1)
    # Padded with the last pose at the end: zero deltas.
    ds.yaw = [np.zeros(40)]
    a = ds.actions(0, 38)
    assert np.allclose(a[1:, 0], (0 + 2.5) / 7.5 * 2 - 1)


def test_goal_mask_and_clear_views_in_batches():
    # Two trajectories of 40 frames; clear views differ from the frames by a constant.
    class A:
        waypoint_spacing, len_traj_pred, metric_spacing = 2, 8, 0.1
        context_size, context_spacing, max_dist, min_action_dist = 3, 1, 10, 2
        goal_mask_prob, clear_goal_prob = 0.0, 1.0

    ds = train.Dataset.__new__(train.Dataset)
    ds.args = A()
    ds.rng = np.random.default_rng(0)
    ds.lengths = np.array([40, 40])
    ds.offsets = [0, 40]
    ds.pos = [np.stack([np.arange(40) * 0.1, np.zeros(40)], 1)] * 2
    ds.yaw = [np.zeros(40)] * 2
    ds.index = np.concatenate([np.stack([np.full(40, k), np.arange(40)], 1) for k in range(2)])
    ds.images = torch.zeros(80, 3, 4, 4, dtype=torch.uint8)
    ds.clear = torch.full((80, 3, 4, 4), 255, dtype=torch.uint8)
    rows = np.arange(0, 30)
    ctx, goal, _, dist, amask, gmask = ds.batch(rows)
    white = train.normalize(torch.full((1, 3, 4, 4), 255, dtype=torch.uint8))
    assert torch.allclose(goal, white.expand_as(goal)), "every goal is its clear view"
    assert torch.allclose(ctx, train.normalize(torch.zeros(1, 3, 4, 4, dtype=torch.uint8)).repeat(1, 4, 1, 1).expand_as(ctx))
    assert gmask.sum() == 0
    # Masked goals keep the expert's actions and carry no distance loss.
    A.goal_mask_prob, A.clear_goal_prob = 1.0, 0.0
    batch = ds.batch(rows)
    assert batch[5].tolist() == [1] * len(rows) and batch[4].tolist() == [1.0] * len(rows)
    assert torch.allclose(batch[1], train.normalize(torch.zeros(1, 3, 4, 4, dtype=torch.uint8)).expand_as(batch[1]))

    class Probe(torch.nn.Module):
        def __init__(self):
            super().__init__()
            self.vision_encoder = lambda obs, goal, mask: torch.zeros(obs.shape[0], 4)
            self.dist_pred_net = lambda cond: torch.full((cond.shape[0], 1), 1e6)
            self.noise_pred_net = lambda noisy, t, cond: torch.zeros_like(noisy)

    _, _, dist_loss = train.losses(Probe(), batch, train.alphas_cumprod(), 1e-3)
    assert dist_loss.item() == 0.0, "no distance label when the goal is masked"
