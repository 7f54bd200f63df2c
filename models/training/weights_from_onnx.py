"""Reads a `split` model directory's ONNX graphs back into the PyTorch state dict they were
exported from, so that training can continue from a shipped model whose run folder is gone.

    python weights_from_onnx.py --model ../sim-nomad --config sim [--out ../sim-nomad/weights.pt]

How: the exporter keeps most parameters under their own names but stores some under
anonymous ones (GroupNorm's scale and shift as `onnx::Mul_N` / `onnx::Add_N` of shape
[C, 1, 1], linear weights transposed as `onnx::MatMul_N`). A fresh model of the same
configuration, whose parameters are all distinct random numbers, is exported with
export.py; each of its initializers is matched by value to the parameter it came from
(as stored, reshaped or transposed), which gives, initializer by initializer, the parameter
and the transform, keyed by the node and input it feeds. The shipped graphs feed the same
nodes (through the Identity nodes of merged equal initializers), so the same map reads
their values back. Parameters no graph carries
are listed and keep a fresh model's values (upstream NoMaD carries an unused `sa_layer`
template). Then the recovered model is checked against onnxruntime on
the shipped graphs with random inputs (`--tolerance`).

Writes `weights.pt` (the state dict; train.py's `--init` continues from it).
"""

from __future__ import annotations

import argparse
import pathlib
import tempfile

import numpy as np
import torch

from distance_head import model_toml
from export import Distance, GoalEncoder, Noise, ObsFrameEncoder, Fusion, config_named, export_dir
from nomad import NoMaD

GRAPHS = ["obs_encoder", "goal_encoder", "fusion", "noise_pred", "distance"]


class RecoveryError(Exception):
    pass


def inputs_from_initializers(path: pathlib.Path) -> dict[tuple[str, int], np.ndarray]:
    """Every node input fed by an initializer, keyed by (node name, input index), through
    the Identity nodes the exporter inserts where it merged initializers of equal value."""
    import onnx
    from onnx import numpy_helper

    graph = onnx.load(str(path)).graph
    values = {i.name: numpy_helper.to_array(i) for i in graph.initializer}
    for node in graph.node:
        if node.op_type == "Identity" and node.input[0] in values:
            values[node.output[0]] = values[node.input[0]]
    return {
        (node.name, k): values[x]
        for node in graph.node
        if node.op_type != "Identity"
        for k, x in enumerate(node.input)
        if x in values
    }


def lookup(inputs: dict[tuple[str, int], np.ndarray], key: tuple[str, int]) -> np.ndarray | None:
    """The input at `key`, or where the other graph was exported through another wrapper
    (`/d/network/...` against `/network/...`), the one input whose node name ends the
    same way."""
    if key in inputs:
        return inputs[key]
    node, k = key
    near = [v for (n, j), v in inputs.items() if j == k and (node.endswith(n) or n.endswith(node))]
    return near[0] if len(near) == 1 else None


def match(value: np.ndarray, params: dict[str, np.ndarray]) -> tuple[str, str] | None:
    """The parameter `value` was exported from and how: "same" (any reshape) or "t"
    (a transposed matrix)."""
    flat = value.reshape(-1)
    for name, p in params.items():
        if p.size != value.size:
            continue
        if np.array_equal(p.reshape(-1), flat):
            return name, "same"
        if p.ndim == 2 and value.ndim == 2 and np.array_equal(p.T.reshape(-1), flat):
            return name, "t"
    return None


def recover(model_dir: pathlib.Path, config: str) -> tuple[NoMaD, list[str]]:
    toml = model_toml(model_dir)
    if toml.get("layout") != "split":
        raise RecoveryError(f"{model_dir / 'model.toml'}: layout {toml.get('layout')!r}, only `split` is read back")
    size = int(toml["image_size"][0])
    torch.backends.mha.set_fastpath_enabled(False)
    torch.manual_seed(12345)
    fresh = NoMaD(config_named(config))
    with torch.no_grad():
        for p in fresh.parameters():
            p.copy_(torch.randn_like(p))
    params = {k: v.detach().numpy().copy() for k, v in fresh.named_parameters()}
    state = {k: v.clone() for k, v in fresh.state_dict().items()}
    found: set[str] = set()
    with tempfile.TemporaryDirectory() as tmp:
        ref_dir = pathlib.Path(tmp)
        export_dir(fresh, ref_dir, "split", size)
        for graph in GRAPHS:
            path = model_dir / f"{graph}.onnx"
            shipped = inputs_from_initializers(path)
            for key, rval in inputs_from_initializers(ref_dir / f"{graph}.onnx").items():
                hit = match(rval, params)
                if hit is None:
                    continue  # a buffer or a folded constant: `check` compares the outputs
                name, how = hit
                sval = lookup(shipped, key)
                if sval is None or sval.size != rval.size:
                    raise RecoveryError(
                        f"{path}: node {key[0]} input {key[1]} is not the {list(rval.shape)} initializer "
                        f"a `{config}` export feeds it ({name}): another configuration or exporter"
                    )
                value = sval.T if how == "t" else sval.reshape(params[name].shape)
                if name in found and not np.array_equal(state[name].numpy(), value):
                    raise RecoveryError(f"{path}: {name} differs between the nodes that read it")
                state[name] = torch.from_numpy(np.array(value, copy=True)).to(state[name].dtype)
                found.add(name)
    # Parameters no graph reads do not change any output (upstream NoMaD keeps the
    # unused `sa_layer` template that nn.TransformerEncoder copies its layers from); they
    # keep a fresh model's values. `check` proves the outputs match without them.
    unused = sorted(set(params) - found)
    fresh_state = NoMaD(config_named(config)).state_dict()
    for name in unused:
        state[name] = fresh_state[name]
    model = NoMaD(config_named(config))
    model.load_state_dict(state, strict=True)
    return model.eval(), unused


def check(model: NoMaD, model_dir: pathlib.Path, tolerance: float) -> dict[str, float]:
    """Largest absolute difference between the recovered model and onnxruntime on the
    shipped graphs, per graph, on random inputs."""
    import onnxruntime as ort

    toml = model_toml(model_dir)
    h = w = int(toml["image_size"][0])
    cfg = model.cfg
    p1, d = cfg.context_size + 1, cfg.encoding_size
    g = torch.Generator().manual_seed(1)
    inputs = {
        "obs_encoder": (ObsFrameEncoder(model), [torch.randn(4, 3, h, w, generator=g)]),
        "goal_encoder": (GoalEncoder(model), [torch.randn(4, 3, h, w, generator=g), torch.randn(4, 3, h, w, generator=g)]),
        "fusion": (Fusion(model), [torch.randn(4, p1, d, generator=g), torch.randn(4, d, generator=g), torch.zeros(4, dtype=torch.long)]),
        "noise_pred": (
            Noise(model),
            [torch.randn(8, cfg.trajectory_length, 2, generator=g), torch.full((8,), 5, dtype=torch.long), torch.randn(8, d, generator=g)],
        ),
        "distance": (Distance(model), [torch.randn(4, d, generator=g)]),
    }
    out = {}
    for graph, (module, args) in inputs.items():
        sess = ort.InferenceSession(str(model_dir / f"{graph}.onnx"), providers=["CPUExecutionProvider"])
        feed = {i.name: a.numpy() for i, a in zip(sess.get_inputs(), args)}
        want = sess.run(None, feed)[0]
        with torch.no_grad():
            got = module.eval()(*args).numpy()
        out[graph] = float(np.abs(got - want).max())
        if not out[graph] <= tolerance:
            raise RecoveryError(f"{graph}: recovered model differs from onnxruntime by {out[graph]:.3g} (> {tolerance})")
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True, type=pathlib.Path, help="a `split` model directory")
    ap.add_argument("--config", default="sim", choices=["full", "small", "sim", "tiny"])
    ap.add_argument("--out", type=pathlib.Path, help="where to write the state dict (default MODEL/weights.pt)")
    ap.add_argument("--tolerance", type=float, default=1e-4)
    args = ap.parse_args()
    torch.set_num_threads(2)
    try:
        model, unused = recover(args.model, args.config)
        diffs = check(model, args.model, args.tolerance)
    except RecoveryError as e:
        raise SystemExit(f"weights_from_onnx: {e}") from e
    out = args.out or args.model / "weights.pt"
    torch.save(model.state_dict(), out)
    print("max |torch - onnxruntime|: " + ", ".join(f"{k} {v:.2e}" for k, v in diffs.items()))
    if unused:
        print(f"{len(unused)} parameters no graph reads kept a fresh model's values: " + ", ".join(unused))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
