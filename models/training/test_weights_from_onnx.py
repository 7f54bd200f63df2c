"""weights_from_onnx.py: a model exported by export.py reads back into the state dict it came
from, and the committed fixtures and shipped model read back into one that reproduces
onnxruntime.

Needs PyTorch, onnx and onnxruntime; skipped without.
"""

import pathlib
import sys

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")
HERE = pathlib.Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import weights_from_onnx as w  # noqa: E402
from export import config_named, export_dir  # noqa: E402
from nomad import NoMaD  # noqa: E402


def test_an_export_reads_back_into_the_weights_it_came_from(tmp_path):
    torch.backends.mha.set_fastpath_enabled(False)
    torch.manual_seed(3)
    model = NoMaD(config_named("tiny")).eval()
    with torch.no_grad():
        for p in model.parameters():
            p.add_(0.05 * torch.randn_like(p))
    export_dir(model, tmp_path, "split", 32)
    got, unused = w.recover(tmp_path, "tiny")
    want = model.state_dict()
    assert set(got.state_dict()) == set(want)
    for name, value in got.state_dict().items():
        if name in unused:
            continue
        assert torch.equal(value, want[name]), name
    # Only the transformer's unused layer template is not in a graph.
    assert unused and all(".sa_layer." in n for n in unused)
    assert max(w.check(got, tmp_path, 1e-5).values()) <= 1e-5


def test_the_fixture_and_the_shipped_model_reproduce_onnxruntime():
    for model_dir, config in [(HERE.parent / "fixtures" / "tiny" / "split", "tiny"), (HERE.parent / "sim-nomad", "sim")]:
        model, _ = w.recover(model_dir, config)
        assert max(w.check(model, model_dir, 1e-4).values()) <= 1e-4


def test_another_configuration_is_refused_naming_the_file():
    with pytest.raises(w.RecoveryError, match="obs_encoder.onnx"):
        w.recover(HERE.parent / "fixtures" / "tiny" / "split", "sim")


def test_a_model_differing_in_a_parameter_is_caught(tmp_path):
    torch.backends.mha.set_fastpath_enabled(False)
    model = NoMaD(config_named("tiny")).eval()
    export_dir(model, tmp_path, "split", 32)
    got, _ = w.recover(tmp_path, "tiny")
    with torch.no_grad():
        got.dist_pred_net.network[0].bias.add_(1.0)
    with pytest.raises(w.RecoveryError, match="distance"):
        w.check(got, tmp_path, 1e-5)
