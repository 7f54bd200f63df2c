"""The default NoMaD has exactly the official checkpoint's 645 parameter names and shapes."""

import pathlib

import torch

from nomad import NoMaD, NoMaDConfig

KEYS = pathlib.Path(__file__).resolve().parents[3] / "shared" / "nomad" / "state_dict_keys.tsv"


def official_layout() -> dict[str, list[int]]:
    rows = KEYS.read_text().strip().splitlines()[1:]
    out = {}
    for row in rows:
        key, shape = row.split("\t")
        out[key] = [int(x) for x in shape.strip("[]").split(",") if x.strip()]
    return out


def test_state_dict_matches_the_official_checkpoint():
    want = official_layout()
    assert len(want) == 645
    got = {k: list(v.shape) for k, v in NoMaD().state_dict().items()}
    missing = sorted(set(want) - set(got))
    extra = sorted(set(got) - set(want))
    assert not missing and not extra, f"missing {missing[:5]}, extra {extra[:5]}"
    wrong = [k for k in want if want[k] != got[k]]
    assert not wrong, f"shape mismatch: {[(k, want[k], got[k]) for k in wrong[:5]]}"
    # And a checkpoint with that layout loads strictly.
    NoMaD().load_state_dict(NoMaD().state_dict(), strict=True)


def test_forward_shapes_full_and_small():
    for cfg in (NoMaDConfig(), NoMaDConfig.small()):
        m = NoMaD(cfg).eval()
        p1 = cfg.context_size + 1
        with torch.no_grad():
            ctx = m.vision_encoder(
                torch.randn(2, 3 * p1, 96, 96), torch.randn(2, 3, 96, 96), torch.zeros(2, dtype=torch.long)
            )
            assert ctx.shape == (2, cfg.encoding_size)
            eps = m.noise_pred_net(torch.randn(8, 8, 2), torch.tensor([9]), ctx[:1].expand(8, -1))
            assert eps.shape == (8, 8, 2)
            assert m.dist_pred_net(ctx).shape == (2, 1)
