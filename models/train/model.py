"""SILK's network: one pre-LN Transformer encoder over the frames of a window.

The SILK paper, §3.2 and §4.2; models/train/README.md, "The network". Everything is written out by hand (no
nn.MultiheadAttention, no nn.TransformerEncoderLayer) so that the C++ engine can mirror it
operation for operation:

    x   = tokens @ W_in + b_in                              (T, d_in) -> (T, d_model)
    r   = rel(δ) for δ = -(T-1) .. T-1                      once per forward, (2T-1, d_head)
          rel = Linear(1 -> d_head) -> PReLU(one slope) -> Linear(d_head -> d_head)
    per layer:
      h = LN1(x);  q, k, v = h W_q + b_q, h W_k + b_k, h W_v + b_v     (split in n_head heads)
      logits[h, i, j] = (q_i · k_j + q_i · r(j - i)) / sqrt(d_head)   no mask
      x = x + softmax_j(logits) v  W_o + b_o                           (heads concatenated)
      x = x + W_2 relu(W_1 LN2(x) + b_1) + b_2
    out = LN_f(x) @ W_out + b_out                           (T, d_model) -> (T, d_out)

Choices the paper leaves open (it says only "similar to" TST): the relative-position MLP is TST's (a
continuous function of the offset, unclipped, shared by every head and layer); the scale is
1/sqrt(d_head) (standard, not TST's 1/sqrt(d_model)); the residual is x + Sublayer(LN x)
(standard pre-LN, not TST's LN(x) + Attn(LN x)); every Linear has a bias (the paper's 76 M
parameters count them), including q/k/v/out; ReLU; no dropout; PyTorch's default init.
LayerNorm eps is 1e-5 (PyTorch's default; the model file records it).
"""
import math
from dataclasses import dataclass, asdict

import torch
from torch import nn
import torch.nn.functional as F


@dataclass(frozen=True)
class SilkConfig:
    n_layer: int
    n_head: int
    d_model: int
    d_ff: int
    d_in: int = 0     # the token and output widths: set by with_joints from the core's
    d_out: int = 0    # feature layout, or read back from a model file or checkpoint
    ln_eps: float = 1e-5

    @property
    def d_head(self):
        return self.d_model // self.n_head

    def with_joints(self, joints):
        """This network for a skeleton of `joints` joints: d_in and d_out are the core's feature
        sizes (silk_core.input_size, output_size), so the layout is written down once, in C++."""
        import silk_core  # the trainer has put the extension on the path (silk_train.import_core)
        d = asdict(self)
        d.update(d_in=silk_core.input_size(joints), d_out=silk_core.output_size(joints))
        return SilkConfig(**d)


# Presets: the network's sizes (with_joints adds the feature widths). `paper` is the paper's
# model (§4.2): GPU only. `small` is the CPU-trainable
# default (see models/train/README.md for how it was sized); `medium`, twice as wide, trains on
# a CPU across sessions (`--resume`) and still runs interactively in the browser; `tiny` is for
# tests and the C++ engine's parity fixture.
PRESETS = {
    "paper": SilkConfig(n_layer=6, n_head=8, d_model=1024, d_ff=4096),
    "medium": SilkConfig(n_layer=4, n_head=8, d_model=256, d_ff=1024),
    "small": SilkConfig(n_layer=4, n_head=4, d_model=128, d_ff=512),
    "tiny": SilkConfig(n_layer=2, n_head=2, d_model=32, d_ff=64),
}

# Training defaults per preset. Noam schedule: lr = base · min(s · W^-1.5, s^-0.5), peak
# base / sqrt(W) at s = W. TST uses W = 8000, base 0.0625 for d_model 512 (peak 7e-4); the
# paper preset keeps TST's constants (its configs/lafan1_context_model.json); the paper gives no step budget
# (200k is our default). The smaller presets train for far fewer steps, so they warm up faster,
# and being narrow they take a larger peak: 7e-4 (medium, TST's for a wider model), 1e-3 (small),
# 2e-3 (tiny). `medium` runs as long as the shipped small model's stages together.
SCHEDULES = {
    "paper": dict(warmup=8000, base_lr=0.0625, steps=200000),
    "medium": dict(warmup=2000, base_lr=7e-4 * math.sqrt(2000), steps=140000),
    "small": dict(warmup=2000, base_lr=1e-3 * math.sqrt(2000), steps=40000),
    "tiny": dict(warmup=100, base_lr=2e-3 * math.sqrt(100), steps=2000),
}


def parameter_count(cfg):
    """Parameters of SilkTransformer(cfg), counted analytically (checked against the module)."""
    d, f, dh = cfg.d_model, cfg.d_ff, cfg.d_head
    linear = lambda i, o: i * o + o
    ln = 2 * d
    block = ln + 4 * linear(d, d) + ln + linear(d, f) + linear(f, d)
    rel = linear(1, dh) + 1 + linear(dh, dh)
    return linear(cfg.d_in, d) + rel + cfg.n_layer * block + ln + linear(d, cfg.d_out)


class RelativePosition(nn.Module):
    """r(δ): the learned relative positional encoding of TST, a function of the scalar offset."""

    def __init__(self, d_head):
        super().__init__()
        self.fc1 = nn.Linear(1, d_head)
        self.act = nn.PReLU()  # one learned slope, init 0.25
        self.fc2 = nn.Linear(d_head, d_head)

    def forward(self, length):
        # Offsets δ = j - i of a length-T sequence, -(T-1) .. T-1, as float scalars.
        delta = torch.arange(1 - length, length, dtype=torch.float32).unsqueeze(1)
        r = self.fc2(self.act(self.fc1(delta)))          # (2T-1, d_head)
        # R[i, j] = r(j - i): row i of R is r at indices (T-1-i) .. (2T-2-i).
        pos = torch.arange(length)
        index = pos.unsqueeze(0) - pos.unsqueeze(1) + (length - 1)  # (T, T), j - i + T - 1
        return r[index]                                    # (T, T, d_head)


class Attention(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.n_head, self.d_head = cfg.n_head, cfg.d_head
        self.q = nn.Linear(cfg.d_model, cfg.d_model)
        self.k = nn.Linear(cfg.d_model, cfg.d_model)
        self.v = nn.Linear(cfg.d_model, cfg.d_model)
        self.out = nn.Linear(cfg.d_model, cfg.d_model)

    def forward(self, x, rel):
        B, T, D = x.shape
        split = lambda t: t.view(B, T, self.n_head, self.d_head).transpose(1, 2)  # (B, H, T, dh)
        q, k, v = split(self.q(x)), split(self.k(x)), split(self.v(x))
        content = q @ k.transpose(-1, -2)                    # q_i · k_j
        position = torch.einsum("bhid,ijd->bhij", q, rel)    # q_i · r(j - i)
        att = torch.softmax((content + position) * (1.0 / math.sqrt(self.d_head)), dim=-1)
        y = (att @ v).transpose(1, 2).reshape(B, T, D)
        return self.out(y)


class Block(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.ln1 = nn.LayerNorm(cfg.d_model, eps=cfg.ln_eps)
        self.attn = Attention(cfg)
        self.ln2 = nn.LayerNorm(cfg.d_model, eps=cfg.ln_eps)
        self.ff1 = nn.Linear(cfg.d_model, cfg.d_ff)
        self.ff2 = nn.Linear(cfg.d_ff, cfg.d_model)

    def forward(self, x, rel):
        x = x + self.attn(self.ln1(x), rel)
        return x + self.ff2(F.relu(self.ff1(self.ln2(x))))


class SilkTransformer(nn.Module):
    def __init__(self, cfg):
        super().__init__()
        self.cfg = cfg
        self.inp = nn.Linear(cfg.d_in, cfg.d_model)
        self.rel = RelativePosition(cfg.d_head)
        self.blocks = nn.ModuleList(Block(cfg) for _ in range(cfg.n_layer))
        self.ln_f = nn.LayerNorm(cfg.d_model, eps=cfg.ln_eps)
        self.head = nn.Linear(cfg.d_model, cfg.d_out)

    def forward(self, tokens):
        """tokens (B, T, d_in) normalised, missing frames zero -> (B, T, d_out) normalised."""
        rel = self.rel(tokens.shape[1])  # computed once, shared by every head and layer
        x = self.inp(tokens)
        for block in self.blocks:
            x = block(x, rel)
        return self.head(self.ln_f(x))
