"""distance_head.py end to end: the tiny split fixture, a dataset from `semgeonav-hil
datagen`, a few steps, and an exported head that the model's own graphs still feed.

Needs PyTorch, onnxruntime and the hil binary (SEMGEONAV_HIL, set by the test command);
skipped without.
"""

import json
import os
import pathlib
import shutil
import subprocess
import sys

import numpy as np
import pytest

torch = pytest.importorskip("torch")
ort = pytest.importorskip("onnxruntime")
HERE = pathlib.Path(__file__).resolve().parent
FIXTURE = HERE.parent / "fixtures" / "tiny" / "split"
sys.path.insert(0, str(HERE))

import distance_head  # noqa: E402
import weights_from_onnx  # noqa: E402

HIL = os.environ.get("SEMGEONAV_HIL")


def test_the_head_read_from_onnx_reproduces_it():
    dim = distance_head.model_toml(FIXTURE)["encoding_size"]
    head = distance_head.head_from_onnx(FIXTURE / "distance.onnx", dim)
    x = np.random.default_rng(0).standard_normal((16, dim)).astype(np.float32)
    want = ort.InferenceSession(str(FIXTURE / "distance.onnx")).run(None, {"obsgoal_cond": x})[0]
    got = head(torch.from_numpy(x)).detach().numpy()
    assert np.allclose(got.reshape(-1), want.reshape(-1), atol=1e-5)


def test_bands_split_the_errors_by_true_distance():
    pred = np.array([0.5, 1.5, 2.0, 61.0], np.float32)
    label = np.array([0.0, 1.0, 2.5, 60.0], np.float32)
    rows = {tuple(r["band_units"]): r for r in distance_head.band_errors(pred, label)}
    assert rows[(0.0, 1.0)]["mean_error"] == pytest.approx(0.5)
    assert rows[(1.0, 3.0)]["samples"] == 2
    assert rows[(1.0, 3.0)]["mean_abs_error"] == pytest.approx(0.5)
    assert rows[(59.0, 61.0)]["mean_prediction"] == pytest.approx(61.0)


def test_draw_labels_frames_in_half_units_and_negatives_at_max_dist():
    class A:
        max_dist, near_units, near_fraction, negative_fraction, clear_goal_prob = 60, 8, 0.25, 0.1, 0.5

    offsets, lengths = np.array([0, 50]), np.array([50, 200])
    rows = distance_head.draw(np.random.default_rng(1), offsets, lengths, 4000, A)
    labels = np.array([r[4] for r in rows])
    assert labels.min() == 0.0 and 0.5 in labels
    assert np.all(labels <= 60.0)
    for k, t, goal, _, label in rows:
        if label < 60.0:
            # On the same trajectory, label * 2 frames ahead.
            assert goal == offsets[k] + t + round(label * 2)
    negatives = np.mean(labels == 60.0)
    assert 0.05 < negatives < 0.15


@pytest.mark.skipif(not HIL, reason="SEMGEONAV_HIL not set")
def test_retrain_continue_and_export(tmp_path):
    data = tmp_path / "ds"
    subprocess.run([HIL, "datagen", "--out", str(data), "--trajectories", "4", "--seed", "9"], check=True, timeout=300)
    run, model, src = tmp_path / "run", tmp_path / "model", tmp_path / "src"
    # The fixture with its state dict beside the graphs, as a shipped model has it.
    shutil.copytree(FIXTURE, src)
    recovered, _ = weights_from_onnx.recover(FIXTURE, "tiny")
    torch.save(recovered.state_dict(), src / "weights.pt")
    base = [sys.executable, str(HERE / "distance_head.py"), "--model", str(src), "--data", str(data),
            "--out", str(run), "--samples", "256", "--val-samples", "64", "--val-fraction", "0.25",
            "--batch", "32", "--steps", "20"]
    subprocess.run(base + ["--export", str(model)], check=True, timeout=600)
    metrics = json.loads((run / "metrics.json").read_text())
    assert metrics["train_trajectories"] == 3 and metrics["val_trajectories"] == 1
    assert np.isfinite(metrics["val_mse_new"]) and len(metrics["curve"]) == 1
    # The other graphs are the fixture's; the head is new and has the same interface.
    for g in ["obs_encoder", "goal_encoder", "fusion", "noise_pred"]:
        assert (model / f"{g}.onnx").read_bytes() == (FIXTURE / f"{g}.onnx").read_bytes()
    dim = distance_head.model_toml(FIXTURE)["encoding_size"]
    x = np.ones((2, dim), np.float32)
    new = ort.InferenceSession(str(model / "distance.onnx")).run(None, {"obsgoal_cond": x})[0]
    old = ort.InferenceSession(str(FIXTURE / "distance.onnx")).run(None, {"obsgoal_cond": x})[0]
    assert new.shape == (2, 1) and not np.allclose(new, old)
    # weights.pt now carries the new head, and everything else as before.
    head = torch.load(run / "head.pt", weights_only=True)
    state = torch.load(model / "weights.pt", weights_only=True)
    before = recovered.state_dict()
    for k, v in state.items():
        if k.startswith("dist_pred_net."):
            assert torch.equal(v, head[k.removeprefix("dist_pred_net.")]), k
        else:
            assert torch.equal(v, before[k]), k
    # Continued from the first run's head.pt.
    subprocess.run(base + ["--out", str(tmp_path / "run2"), "--init", str(run / "head.pt")], check=True, timeout=600)
    assert (tmp_path / "run2" / "head.pt").is_file()
