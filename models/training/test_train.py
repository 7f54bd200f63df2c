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


@pytest.mark.skipif(not HIL, reason="SEMGEONAV_HIL not set")
def test_two_ranks_under_torchrun_agree_and_resume(tmp_path):
    """DistributedDataParallel on two CPU processes (gloo): the ranks hold the same weights
    at every checkpoint (train.py compares their digests and stops if they differ), and a
    second torchrun continues the run from its checkpoint."""
    data = tmp_path / "ds"
    subprocess.run([HIL, "datagen", "--out", str(data), "--trajectories", "4", "--seed", "9", "--expert", "route"],
                   check=True, timeout=300)
    assert (data / sorted(p.name for p in data.iterdir() if p.is_dir())[0] / "route" / "0.jpg").is_file()
    run = tmp_path / "run"
    torchrun = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2"]
    base = [str(HERE / "train.py"), "--data", f"{data}:1", "--out", str(run), "--config", "tiny", "--image-size", "32",
            "--batch", "8", "--val-every", "2", "--save-every", "2", "--warmup", "1", "--threads", "1",
            "--near-goal-prob", "0.5", "--freeze-obs-encoder"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    subprocess.run(torchrun + base + ["--steps", "2"], check=True, timeout=600, env=env)
    ck = torch.load(run / "last.pt", map_location="cpu", weights_only=False)
    assert ck["step"] == 2 and ck["world_size"] == 2
    assert len(ck["rank_digests"]) == 2 and len(set(ck["rank_digests"])) == 1
    assert ck["rank_digests"][0] == train.weights_digest(_model_from(ck))
    first = ck["model"]
    subprocess.run(torchrun + base + ["--steps", "4", "--resume"], check=True, timeout=600, env=env)
    ck = torch.load(run / "last.pt", map_location="cpu", weights_only=False)
    assert ck["step"] == 4 and len(ck["history"]) == 2
    assert len(set(ck["rank_digests"])) == 1
    # It went on from the checkpoint: the trained weights moved, the frozen encoder did not.
    moved = [k for k in first if not torch.equal(first[k], ck["model"][k])]
    assert any(k.startswith("noise_pred_net.") for k in moved)
    assert not any(k.startswith("vision_encoder.obs_encoder.") for k in moved)


def _model_from(ck):
    from export import config_named
    from nomad import NoMaD

    m = NoMaD(config_named(ck["args"]["config"]))
    m.load_state_dict(ck["model"])
    return m


def test_mixed_datasets_route_views_sample_ranges_and_near_goals(tmp_path):
    """Two dataset folders mixed 3:1; a route drive's goals come from its route views; a
    trajectory with labels.json is sampled only in its range; near goals include the place
    itself as a positive at distance 0."""
    import json
    from PIL import Image

    def traj(root, name, n, colour, route=None, labels=None):
        d = root / name
        d.mkdir(parents=True)
        for i in range(n):
            Image.new("RGB", (16, 12), colour).save(d / f"{i}.jpg")
        with open(d / "traj_data.pkl", "wb") as f:
            pickle.dump({"position": np.stack([np.arange(n) * 0.1, np.zeros(n)], 1), "yaw": np.zeros(n)}, f)
        if route is not None:
            (d / "route").mkdir()
            for i in range(n):
                Image.new("RGB", (16, 12), route).save(d / "route" / f"{i}.jpg")
            with open(d / "route" / "traj_data.pkl", "wb") as f:
                # The route runs 0.4 m to the left of the drive for its first 20 frames,
                # then under it.
                rpos = np.stack([np.arange(n) * 0.1, np.where(np.arange(n) < 20, 0.4, 0.0)], 1)
                pickle.dump({"position": rpos, "yaw": np.zeros(n)}, f)
        if labels is not None:
            (d / "labels.json").write_text(json.dumps(labels))

    a, b = tmp_path / "a", tmp_path / "b"
    traj(a, "t0", 40, (0, 0, 0), route=(255, 255, 255))
    traj(a, "t1", 40, (0, 0, 0), route=(255, 255, 255))
    traj(b, "t0", 40, (128, 128, 128), labels={"sample_from": 3, "sample_to": 10})

    class A:
        waypoint_spacing, len_traj_pred, metric_spacing = 2, 8, 0.1
        context_size, context_spacing, max_dist, min_action_dist = 3, 1, 10, 2
        goal_mask_prob, clear_goal_prob, route_goal_prob = 0.0, 0.0, 1.0
        near_goal_prob, near_goal_max = 1.0, 4
        image_size, resize = 4, "bilinear"

    ds = train.Dataset([(a, ["t0", "t1"], 3.0), (b, ["t0"], 1.0)], A(), np.random.default_rng(0), quiet=True)
    # Only [3, 10) of b's trajectory is labelled.
    assert len(ds) == 40 + 40 + 7
    rows = ds.draw(4000, np.random.default_rng(1))
    from_b = rows >= 80
    assert abs(from_b.mean() - 0.25) < 0.03, from_b.mean()
    assert set(ds.index[rows[from_b]][:, 1]) == set(range(3, 10))
    ctx_idx, gi, source, _, dist, amask, _ = ds.sample(rows[:400])
    on_a = torch.from_numpy(rows[:400] < 80)
    # Route drives show their route views, the other dataset its frames.
    assert (source[on_a] == 2).all() and (source[~on_a] == 0).all()
    goals = ds.goals(gi, source)
    white = train.normalize(torch.full((1, 3, 4, 4), 255, dtype=torch.uint8))
    assert torch.allclose(goals[on_a], white.expand_as(goals[on_a]), atol=1e-3)
    # Near goals: 0..4 steps ahead of the current frame, 0 included as a positive; no
    # action label within 2 steps.
    steps = (gi - ctx_idx[:, -1]) // 2
    assert torch.equal(gi, ctx_idx[:, -1] + 2 * steps)
    assert set(steps.tolist()) == {0, 1, 2, 3, 4}
    assert (amask[steps <= 2] == 0).all() and (amask[steps > 2] == 1).all()
    # The distance label: the steps, plus, for a route view whose place the robot is then
    # 0.4 m beside (frames before 20 of a), 0.4 m / 0.2 m a unit = 2 units.
    frame = gi - torch.tensor([ds.offsets[k] for k in ds.index[rows[:400]][:, 0]])
    extra = torch.where(on_a & (frame < 20), 2.0, 0.0)
    assert torch.allclose(dist, steps.float() + extra), (dist, steps, extra)
    assert (extra > 0).any() and (extra == 0).any()
    # --no-beside-label: the steps alone.
    ds.args.no_beside_label = True
    ctx_idx, gi, _, _, dist, _, _ = ds.sample(rows[:400])
    steps = (gi - ctx_idx[:, -1]) // 2
    assert torch.allclose(dist, steps.float())


def test_goals_behind_the_robot_read_as_not_reached():
    """--behind-goal-prob: a place 1..near_goal_max steps back, labelled BEHIND_UNITS plus two
    per step, without an action label."""

    class A:
        waypoint_spacing, len_traj_pred, metric_spacing = 2, 8, 0.1
        context_size, context_spacing, max_dist, min_action_dist = 3, 1, 60, 2
        goal_mask_prob, clear_goal_prob = 0.0, 0.0
        near_goal_prob, near_goal_max, behind_goal_prob = 0.0, 4, 1.0

    ds = train.Dataset.__new__(train.Dataset)
    ds.args = A()
    ds.rng = np.random.default_rng(0)
    ds.lengths = np.array([40])
    ds.offsets = [0]
    ds.pos = [np.stack([np.arange(40) * 0.1, np.zeros(40)], 1)]
    ds.yaw = [np.zeros(40)]
    ds.index = np.stack([np.zeros(40, dtype=int), np.arange(40)], 1)
    ds.images = torch.zeros(40, 3, 4, 4, dtype=torch.uint8)
    ds.clear = ds.images
    rows = np.arange(40)
    ctx_idx, gi, _, _, dist, amask, _ = ds.sample(rows)
    back = (ctx_idx[:, -1] - gi) // 2
    # Frames 0 and 1 have nothing behind them: they fall back to goals ahead.
    ahead = rows < 2
    assert (gi[ahead] >= ctx_idx[ahead, -1]).all()
    b = ~torch.from_numpy(ahead)
    assert (back[b] >= 1).all() and (back[b] <= 4).all()
    assert (back[b] <= torch.from_numpy(rows)[b] // 2).all()
    assert torch.allclose(dist[b], train.BEHIND_UNITS + 2.0 * back[b].float())
    assert (amask[b] == 0).all()
