"""NoMaD (visualnav-transformer) in PyTorch with the official checkpoint's parameter layout.

`NoMaD(vision_encoder, noise_pred_net, dist_pred_net)` with the default configuration has
exactly the 645 parameter names and shapes of the official `nomad.pth` (checked by
`test_state_dict.py` against `shared/nomad/state_dict_keys.tsv`), so an official checkpoint
loads with `strict=True`.

Parts (with the paper's equation numbers, section 3.1):
- `NoMaDViNT`: EfficientNet-B0 observation encoder psi (3 channels, per frame) and goal
  encoder phi (6 channels: current frame + goal) of eq. 1, BatchNorm replaced by GroupNorm
  with 16 channels per group, 1280 -> D projections, fixed sinusoidal positional encoding
  over P + 2 tokens, a pre-norm GELU TransformerEncoder (F_theta of eq. 2), mean over
  tokens -> context c_t [B, D]. The goal mask is supported for checkpoint compatibility;
  SemGeoNav always passes 0 (use the goal).
- `ConditionalUnet1D` (diffusion_policy): FiLM-bias conditioned 1D U-Net over [N, T, 2], the
  noise network epsilon_theta(c_t, w^k, k) of eq. 4-5 that models p(w_t | c_t) (eq. 3).
- `DenseNetwork`: the temporal distance head D -> D/4 -> D/16 -> 1, d^_t of eq. 5.

A small configuration (`NoMaDConfig.small()`) swaps EfficientNet-B0 for a compact CNN
with the same interface, for test fixtures and the simulator model, where a 4 M-parameter
encoder per stream is more than the task needs. It does not match the official layout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch
import torch.nn as nn
import torch.nn.functional as F


@dataclass
class NoMaDConfig:
    """Architecture settings; the defaults are NoMaD's released model."""

    context_size: int = 3
    encoding_size: int = 256
    mha_heads: int = 4
    mha_layers: int = 4
    mha_ff_factor: int = 4
    encoder: str = "efficientnet-b0"  # or "compact"
    compact_channels: tuple[int, ...] = (16, 32, 64, 128)
    down_dims: tuple[int, ...] = (64, 128, 256)
    step_embed_dim: int = 256
    kernel_size: int = 3
    n_groups: int = 8
    trajectory_length: int = 8

    @staticmethod
    def small() -> "NoMaDConfig":
        """A compact model for fixtures and simulation (not checkpoint compatible)."""
        return NoMaDConfig(
            encoding_size=64,
            mha_heads=4,
            mha_layers=2,
            encoder="compact",
            down_dims=(32, 64, 128),
            step_embed_dim=64,
        )

    @staticmethod
    def sim() -> "NoMaDConfig":
        """The simulator model (`models/sim-nomad`): a compact encoder sized to train on two
        CPU cores in about two hours; same graph interface as the released model."""
        return NoMaDConfig(
            encoding_size=128,
            mha_heads=4,
            mha_layers=2,
            encoder="compact",
            compact_channels=(32, 64, 128, 256),
            down_dims=(32, 64, 128),
            step_embed_dim=64,
        )


def replace_bn_with_gn(root: nn.Module, features_per_group: int = 16) -> nn.Module:
    """Replaces every BatchNorm2d with GroupNorm(C // features_per_group, C), in place."""
    for name, child in list(root.named_children()):
        if isinstance(child, nn.BatchNorm2d):
            setattr(
                root,
                name,
                nn.GroupNorm(child.num_features // features_per_group, child.num_features),
            )
        else:
            replace_bn_with_gn(child, features_per_group)
    return root


class CompactEncoder(nn.Module):
    """A small CNN with EfficientNet's encoder interface (`extract_features`, pooling)."""

    def __init__(self, in_channels: int, channels: tuple[int, ...]):
        super().__init__()
        layers: list[nn.Module] = []
        prev = in_channels
        for c in channels:
            layers += [
                nn.Conv2d(prev, c, 3, stride=2, padding=1),
                nn.GroupNorm(max(1, c // 16), c),
                nn.SiLU(),
            ]
            prev = c
        self.features = nn.Sequential(*layers)
        self.out_features = prev

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.adaptive_avg_pool2d(self.features(x), 1).flatten(1)


def make_efficientnet(in_channels: int) -> nn.Module:
    from efficientnet_pytorch import EfficientNet

    net = EfficientNet.from_name("efficientnet-b0", in_channels=in_channels)
    # The memory-efficient swish is a custom autograd function that ONNX cannot export.
    net.set_swish(memory_efficient=False)
    return replace_bn_with_gn(net)


class PositionalEncoding(nn.Module):
    """Fixed sinusoidal positional encoding over `max_seq_len` tokens."""

    def __init__(self, d_model: int, max_seq_len: int):
        super().__init__()
        pos_enc = torch.zeros(max_seq_len, d_model)
        position = torch.arange(0, max_seq_len, dtype=torch.float).unsqueeze(1)
        div_term = torch.exp(
            torch.arange(0, d_model, 2).float() * (-math.log(10000.0) / d_model)
        )
        pos_enc[:, 0::2] = torch.sin(position * div_term)
        pos_enc[:, 1::2] = torch.cos(position * div_term)
        self.register_buffer("pos_enc", pos_enc.unsqueeze(0))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.pos_enc[:, : x.size(1), :]


class NoMaDViNT(nn.Module):
    """Observation + goal encoders (eq. 1) and the transformer fusion (eq. 2) -> context
    c_t [B, D]."""

    def __init__(self, cfg: NoMaDConfig):
        super().__init__()
        self.cfg = cfg
        d = cfg.encoding_size
        self.context_size = cfg.context_size
        if cfg.encoder == "efficientnet-b0":
            # Attribute names are the checkpoint's: obs_encoder / goal_encoder hold the
            # EfficientNet modules directly.
            self.obs_encoder = make_efficientnet(3)
            self.goal_encoder = make_efficientnet(6)
            n_obs = self.obs_encoder._fc.in_features
            n_goal = self.goal_encoder._fc.in_features
        elif cfg.encoder == "compact":
            self.obs_encoder = CompactEncoder(3, cfg.compact_channels)
            self.goal_encoder = CompactEncoder(6, cfg.compact_channels)
            n_obs = n_goal = self.obs_encoder.out_features
        else:
            raise ValueError(f"unknown encoder {cfg.encoder!r}")
        self.compress_obs_enc = nn.Linear(n_obs, d) if n_obs != d else nn.Identity()
        self.compress_goal_enc = nn.Linear(n_goal, d) if n_goal != d else nn.Identity()
        self.positional_encoding = PositionalEncoding(d, max_seq_len=cfg.context_size + 2)
        self.sa_layer = nn.TransformerEncoderLayer(
            d_model=d,
            nhead=cfg.mha_heads,
            dim_feedforward=cfg.mha_ff_factor * d,
            activation="gelu",
            batch_first=True,
            norm_first=True,
        )
        self.sa_encoder = nn.TransformerEncoder(
            self.sa_layer, num_layers=cfg.mha_layers, enable_nested_tensor=False
        )
        n = cfg.context_size + 2
        goal_mask = torch.zeros((1, n), dtype=torch.bool)
        goal_mask[:, -1] = True
        no_mask = torch.zeros((1, n), dtype=torch.bool)
        # Plain attributes, not buffers: they are not in the checkpoint.
        self.all_masks = torch.cat([no_mask, goal_mask], dim=0)
        self.avg_pool_mask = torch.cat(
            [1 - no_mask.float(), (1 - goal_mask.float()) * (n / (n - 1))], dim=0
        )

    def encode(self, encoder: nn.Module, x: torch.Tensor) -> torch.Tensor:
        if isinstance(encoder, CompactEncoder):
            return encoder(x)
        f = encoder.extract_features(x)
        f = encoder._avg_pooling(f).flatten(1)
        return encoder._dropout(f)

    def encode_obs(self, frames: torch.Tensor) -> torch.Tensor:
        """Eq. 1, z_i = psi(o_i): [K, 3, H, W] frames -> [K, D] per-frame encodings."""
        return self.compress_obs_enc(self.encode(self.obs_encoder, frames))

    def encode_goal(self, current: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Eq. 1, z_g = phi(o_g): current frame [B, 3, H, W] and goal [B, 3, H, W] -> [B, D].
        As in NoMaD, phi sees the goal stacked on the current frame."""
        obsgoal = torch.cat([current, goal], dim=1)
        return self.compress_goal_enc(self.encode(self.goal_encoder, obsgoal))

    def fuse(
        self, obs_tokens: torch.Tensor, goal_token: torch.Tensor, goal_mask: torch.Tensor
    ) -> torch.Tensor:
        """Eq. 2, c_t = F_theta([z..., z_g]): [B, P+1, D] observation tokens and [B, D] goal
        -> context [B, D]."""
        tokens = torch.cat([obs_tokens, goal_token.unsqueeze(1)], dim=1)
        mask_index = goal_mask.long()
        padding = torch.index_select(self.all_masks.to(tokens.device), 0, mask_index)
        tokens = self.positional_encoding(tokens)
        out = self.sa_encoder(tokens, src_key_padding_mask=padding)
        avg = torch.index_select(self.avg_pool_mask.to(tokens.device), 0, mask_index)
        return torch.mean(out * avg.unsqueeze(-1), dim=1)

    def forward(
        self, obs_img: torch.Tensor, goal_img: torch.Tensor, input_goal_mask: torch.Tensor
    ) -> torch.Tensor:
        b = obs_img.shape[0]
        p1 = self.context_size + 1
        current = obs_img[:, 3 * self.context_size :, :, :]
        goal = self.encode_goal(current, goal_img)
        frames = torch.cat(torch.split(obs_img, 3, dim=1), dim=0)  # [(P+1) B, 3, H, W]
        obs = self.encode_obs(frames).reshape(p1, b, -1).transpose(0, 1)
        return self.fuse(obs, goal, input_goal_mask)


class SinusoidalPosEmb(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.dim = dim

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        half = self.dim // 2
        emb = math.log(10000) / (half - 1)
        emb = torch.exp(torch.arange(half, device=x.device) * -emb)
        emb = x.float()[:, None] * emb[None, :]
        return torch.cat((emb.sin(), emb.cos()), dim=-1)


class Mish(nn.Module):
    """x * tanh(softplus(x)), written out so every exporter emits Softplus + Tanh + Mul."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * torch.tanh(F.softplus(x))


class Conv1dBlock(nn.Module):
    def __init__(self, inp: int, out: int, kernel: int, n_groups: int = 8):
        super().__init__()
        self.block = nn.Sequential(
            nn.Conv1d(inp, out, kernel, padding=kernel // 2),
            nn.GroupNorm(n_groups, out),
            Mish(),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.block(x)


class ConditionalResidualBlock1D(nn.Module):
    def __init__(self, inp: int, out: int, cond_dim: int, kernel: int, n_groups: int):
        super().__init__()
        self.blocks = nn.ModuleList(
            [Conv1dBlock(inp, out, kernel, n_groups), Conv1dBlock(out, out, kernel, n_groups)]
        )
        # FiLM with bias only (cond_predict_scale = False).
        self.cond_encoder = nn.Sequential(Mish(), nn.Linear(cond_dim, out))
        self.residual_conv = nn.Conv1d(inp, out, 1) if inp != out else nn.Identity()

    def forward(self, x: torch.Tensor, cond: torch.Tensor) -> torch.Tensor:
        y = self.blocks[0](x) + self.cond_encoder(cond).unsqueeze(-1)
        y = self.blocks[1](y)
        return y + self.residual_conv(x)


class Downsample1d(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.conv = nn.Conv1d(dim, dim, 3, 2, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv(x)


class Upsample1d(nn.Module):
    def __init__(self, dim: int):
        super().__init__()
        self.conv = nn.ConvTranspose1d(dim, dim, 4, 2, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv(x)


class ConditionalUnet1D(nn.Module):
    """diffusion_policy's ConditionalUnet1D: [N, T, input_dim] -> predicted noise
    epsilon_theta(c_t, w^k, k) (eq. 4-5; the diffusion policy p(w_t | c_t) of eq. 3)."""

    def __init__(
        self,
        input_dim: int,
        global_cond_dim: int,
        diffusion_step_embed_dim: int = 256,
        down_dims: tuple[int, ...] = (64, 128, 256),
        kernel_size: int = 3,
        n_groups: int = 8,
    ):
        super().__init__()
        all_dims = [input_dim, *down_dims]
        dsed = diffusion_step_embed_dim
        self.diffusion_step_encoder = nn.Sequential(
            SinusoidalPosEmb(dsed), nn.Linear(dsed, dsed * 4), Mish(), nn.Linear(dsed * 4, dsed)
        )
        cond_dim = dsed + global_cond_dim
        in_out = list(zip(all_dims[:-1], all_dims[1:]))
        mid = all_dims[-1]

        def crb(i: int, o: int) -> ConditionalResidualBlock1D:
            return ConditionalResidualBlock1D(i, o, cond_dim, kernel_size, n_groups)

        self.mid_modules = nn.ModuleList([crb(mid, mid), crb(mid, mid)])
        self.down_modules = nn.ModuleList(
            nn.ModuleList(
                [
                    crb(din, dout),
                    crb(dout, dout),
                    Downsample1d(dout) if i < len(in_out) - 1 else nn.Identity(),
                ]
            )
            for i, (din, dout) in enumerate(in_out)
        )
        self.up_modules = nn.ModuleList(
            nn.ModuleList(
                [
                    crb(dout * 2, din),
                    crb(din, din),
                    Upsample1d(din) if i < len(in_out) - 1 else nn.Identity(),
                ]
            )
            for i, (din, dout) in enumerate(reversed(in_out[1:]))
        )
        start = down_dims[0]
        self.final_conv = nn.Sequential(
            Conv1dBlock(start, start, kernel_size, n_groups), nn.Conv1d(start, input_dim, 1)
        )

    def forward(
        self, sample: torch.Tensor, timestep: torch.Tensor, global_cond: torch.Tensor
    ) -> torch.Tensor:
        x = sample.transpose(1, 2)  # [N, 2, T]
        t = timestep.reshape(-1).expand(x.shape[0])
        cond = torch.cat([self.diffusion_step_encoder(t), global_cond], dim=-1)
        skips = []
        for res1, res2, down in self.down_modules:
            x = res2(res1(x, cond), cond)
            skips.append(x)
            x = down(x)
        for m in self.mid_modules:
            x = m(x, cond)
        for res1, res2, up in self.up_modules:
            x = torch.cat((x, skips.pop()), dim=1)
            x = up(res2(res1(x, cond), cond))
        return self.final_conv(x).transpose(1, 2)


class DenseNetwork(nn.Module):
    """Temporal distance head: D -> D/4 -> D/16 -> 1, the d^_t of eq. 5."""

    def __init__(self, embedding_dim: int):
        super().__init__()
        self.embedding_dim = embedding_dim
        self.network = nn.Sequential(
            nn.Linear(embedding_dim, embedding_dim // 4),
            nn.ReLU(),
            nn.Linear(embedding_dim // 4, embedding_dim // 16),
            nn.ReLU(),
            nn.Linear(embedding_dim // 16, 1),
        )

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.network(x.reshape((-1, self.embedding_dim)))


class NoMaD(nn.Module):
    """The three parts under the checkpoint's prefixes."""

    def __init__(self, cfg: NoMaDConfig | None = None):
        super().__init__()
        cfg = cfg or NoMaDConfig()
        self.cfg = cfg
        self.vision_encoder = NoMaDViNT(cfg)
        self.noise_pred_net = ConditionalUnet1D(
            input_dim=2,
            global_cond_dim=cfg.encoding_size,
            diffusion_step_embed_dim=cfg.step_embed_dim,
            down_dims=cfg.down_dims,
            kernel_size=cfg.kernel_size,
            n_groups=cfg.n_groups,
        )
        self.dist_pred_net = DenseNetwork(cfg.encoding_size)
