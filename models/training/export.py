"""Exports NoMaD to ONNX model directories for the Rust runtime (tract).

    python export.py --out DIR [--checkpoint nomad.pth] [--config full|small|sim|tiny]
                     [--layout nomad3|split|both] [--image-size 96]

Without --checkpoint the weights are random (for timing). With one, the official
checkpoint is loaded with strict=True (only for --config full). Graphs: opset 17, the
legacy TorchScript exporter (dynamo=False), symbolic batch axes. Each layout goes to its
own subdirectory with a model.toml.
"""

from __future__ import annotations

import argparse
import pathlib

import torch
import torch.nn as nn

from nomad import NoMaD, NoMaDConfig

OPSET = 17


def config_named(name: str) -> NoMaDConfig:
    if name == "full":
        return NoMaDConfig()
    if name == "small":
        return NoMaDConfig.small()
    if name == "sim":
        return NoMaDConfig.sim()
    if name == "tiny":
        return NoMaDConfig(
            encoding_size=32,
            mha_heads=2,
            mha_layers=1,
            mha_ff_factor=2,
            encoder="compact",
            compact_channels=(8, 16, 32),
            down_dims=(8, 16, 32),
            step_embed_dim=16,
        )
    raise SystemExit(f"unknown config {name!r}")


class Encoder(nn.Module):
    def __init__(self, m: NoMaD):
        super().__init__()
        self.v = m.vision_encoder

    def forward(self, obs_img, goal_img, input_goal_mask):
        return self.v(obs_img, goal_img, input_goal_mask)


class ObsFrameEncoder(nn.Module):
    def __init__(self, m: NoMaD):
        super().__init__()
        self.v = m.vision_encoder

    def forward(self, frame):
        return self.v.encode_obs(frame)


class GoalEncoder(nn.Module):
    def __init__(self, m: NoMaD):
        super().__init__()
        self.v = m.vision_encoder

    def forward(self, current, goal_img):
        return self.v.encode_goal(current, goal_img)


class Fusion(nn.Module):
    def __init__(self, m: NoMaD):
        super().__init__()
        self.v = m.vision_encoder

    def forward(self, obs_tokens, goal_token, input_goal_mask):
        return self.v.fuse(obs_tokens, goal_token, input_goal_mask)


class Noise(nn.Module):
    def __init__(self, m: NoMaD):
        super().__init__()
        self.n = m.noise_pred_net

    def forward(self, sample, timestep, global_cond):
        return self.n(sample, timestep, global_cond)


class Distance(nn.Module):
    def __init__(self, m: NoMaD):
        super().__init__()
        self.d = m.dist_pred_net

    def forward(self, obsgoal_cond):
        return self.d(obsgoal_cond)


def export(module, args, path, inputs, outputs, dynamic):
    torch.onnx.export(
        module.eval(),
        args,
        str(path),
        input_names=inputs,
        output_names=outputs,
        dynamic_axes=dynamic,
        opset_version=OPSET,
        do_constant_folding=True,
        dynamo=False,
    )


def model_toml(
    cfg: NoMaDConfig,
    layout: str,
    image_size: int,
    context_spacing: int = 1,
    waypoint_spacing_m: float = 0.05,
    resize: str = "pillow-bicubic",
) -> str:
    return f"""layout = "{layout}"
image_size = [{image_size}, {image_size}]
context_size = {cfg.context_size}
context_spacing = {context_spacing}
trajectory_length = {cfg.trajectory_length}
encoding_size = {cfg.encoding_size}
waypoint_spacing_m = {waypoint_spacing_m}
resize = "{resize}"

[action_stats]
min = [-2.5, -4.0]
max = [5.0, 4.0]

[normalization]
mean = [0.485, 0.456, 0.406]
std = [0.229, 0.224, 0.225]

[diffusion]
train_steps = 10
beta_schedule = "squaredcos_cap_v2"
clip_sample = true
prediction = "epsilon"
variance = "fixed_small"
"""


def export_dir(
    model: NoMaD,
    out: pathlib.Path,
    layout: str,
    image_size: int,
    context_spacing: int = 1,
    waypoint_spacing_m: float = 0.05,
    resize: str = "pillow-bicubic",
) -> None:
    """Writes the graphs of `layout` and model.toml. `context_spacing` (frames between
    context frames), `waypoint_spacing_m` (metres per unit of the unnormalized actions) and
    `resize` (how frames were resized for training) describe the data the model was
    trained on; the defaults are the released model's."""
    cfg = model.cfg
    out.mkdir(parents=True, exist_ok=True)
    h = w = image_size
    p1 = cfg.context_size + 1
    d = cfg.encoding_size
    b = {0: "batch"}
    with torch.no_grad():
        if layout == "nomad3":
            export(
                Encoder(model),
                (torch.randn(1, 3 * p1, h, w), torch.randn(1, 3, h, w), torch.zeros(1, dtype=torch.long)),
                out / "encoder.onnx",
                ["obs_img", "goal_img", "input_goal_mask"],
                ["obs_cond"],
                {"obs_img": b, "goal_img": b, "input_goal_mask": b, "obs_cond": b},
            )
        else:
            export(
                ObsFrameEncoder(model),
                (torch.randn(1, 3, h, w),),
                out / "obs_encoder.onnx",
                ["frame"],
                ["obs_encoding"],
                {"frame": b, "obs_encoding": b},
            )
            export(
                GoalEncoder(model),
                (torch.randn(1, 3, h, w), torch.randn(1, 3, h, w)),
                out / "goal_encoder.onnx",
                ["current_img", "goal_img"],
                ["goal_encoding"],
                {"current_img": b, "goal_img": b, "goal_encoding": b},
            )
            export(
                Fusion(model),
                (torch.randn(1, p1, d), torch.randn(1, d), torch.zeros(1, dtype=torch.long)),
                out / "fusion.onnx",
                ["obs_tokens", "goal_token", "input_goal_mask"],
                ["obs_cond"],
                {"obs_tokens": b, "goal_token": b, "input_goal_mask": b, "obs_cond": b},
            )
        n = {0: "samples"}
        export(
            Noise(model),
            (torch.randn(8, cfg.trajectory_length, 2), torch.full((8,), 9, dtype=torch.long), torch.randn(8, d)),
            out / "noise_pred.onnx",
            ["sample", "timestep", "global_cond"],
            ["noise_pred"],
            {"sample": n, "timestep": n, "global_cond": n, "noise_pred": n},
        )
        export(
            Distance(model),
            (torch.randn(1, d),),
            out / "distance.onnx",
            ["obsgoal_cond"],
            ["dist"],
            {"obsgoal_cond": b, "dist": b},
        )
    (out / "model.toml").write_text(
        model_toml(cfg, layout, image_size, context_spacing, waypoint_spacing_m, resize)
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=pathlib.Path)
    ap.add_argument("--checkpoint", type=pathlib.Path)
    ap.add_argument("--config", default="full", choices=["full", "small", "sim", "tiny"])
    ap.add_argument("--layout", default="both", choices=["nomad3", "split", "both"])
    ap.add_argument("--image-size", type=int, default=96)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    torch.manual_seed(a.seed)
    # The fused transformer fast path has no ONNX export; the plain ops do.
    torch.backends.mha.set_fastpath_enabled(False)
    model = NoMaD(config_named(a.config)).eval()
    if a.checkpoint:
        if a.config != "full":
            raise SystemExit("--checkpoint needs --config full (the official layout)")
        state = torch.load(a.checkpoint, map_location="cpu", weights_only=True)
        model.load_state_dict(state, strict=True)
    layouts = ["nomad3", "split"] if a.layout == "both" else [a.layout]
    for layout in layouts:
        export_dir(model, a.out / layout, layout, a.image_size)
        print(f"wrote {a.out / layout}")


if __name__ == "__main__":
    main()
