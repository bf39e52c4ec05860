"""The SILK model file (.safetensors + JSON config), the ONNX export and the C++ parity fixture.

Model file (layout in models/train/README.md, "The model file"): the tensors of
SilkTransformer's state_dict under their PyTorch names, float32, Linear weights (out, in)
row-major; and in __metadata__ one key, "config", whose value is a JSON object:

    format "silk-model", format_version 1, preset,
    network   {n_layer, n_head, d_model, d_head, d_ff, d_in, d_out, layer_norm_eps, ...}
    features  {layout "silk-root-space", layout_version 1, velocity_mode, output_mode, context,
               joints, input_size, output_size, min_std}   (output_mode absent: "absolute")
    skeleton  {profile, hip, forward, joints, parents, offsets}
    normalisation {input_mean, input_std, output_mean, output_std}   (float64 as JSON numbers)
    training  {dataset, files, windows, steps, ...}                   (free-form record)
"""
import json
import math
import os
from collections import OrderedDict
from dataclasses import asdict

import numpy as np
import torch

import safetensors_io
from model import SilkConfig, SilkTransformer, parameter_count

FORMAT = "silk-model"
FORMAT_VERSION = 1
FEATURE_LAYOUT = "silk-root-space"
FEATURE_LAYOUT_VERSION = 1


def network_config(cfg):
    return {"n_layer": cfg.n_layer, "n_head": cfg.n_head, "d_model": cfg.d_model,
            "d_head": cfg.d_head, "d_ff": cfg.d_ff, "d_in": cfg.d_in, "d_out": cfg.d_out,
            "layer_norm_eps": cfg.ln_eps, "norm": "pre-ln", "activation": "relu",
            "linear_bias": True, "attention_scale": "1/sqrt(d_head)",
            "relative_position": "mlp(1->d_head) prelu mlp(d_head->d_head) of j-i, shared",
            "parameters": parameter_count(cfg)}


def skeleton_config(profile, names, parents, offsets):
    """From a silk_core Profile and a skeleton's joint names, parents and (J, 3) offsets."""
    return {"profile": profile.name, "hip": int(profile.hip),
            "forward": [float(v) for v in np.asarray(profile.forward).reshape(3)],
            "joints": list(names), "parents": [int(p) for p in parents],
            "offsets": [[float(v) for v in row] for row in np.asarray(offsets).reshape(-1, 3)]}


def stats_config(stats_dict):
    """FeatureStats.to_dict() -> lists of float64 (JSON keeps them exactly)."""
    return {k: [float(v) for v in np.asarray(stats_dict[k], dtype=np.float64)]
            for k in ("input_mean", "input_std", "output_mean", "output_std")}


def model_config(cfg, preset, mode, skeleton, stats, training, min_std=1e-3, context=10, output="absolute",
                 reference_poses=None):
    joints = len(skeleton["joints"])
    # The statistics come from the core's features of this skeleton, so their sizes are the
    # core's input and output sizes; the network must have the same.
    sizes = (len(stats["input_mean"]), len(stats["output_mean"]))
    if (cfg.d_in, cfg.d_out) != sizes:
        raise ValueError(f"network sizes {cfg.d_in}/{cfg.d_out} do not fit the features of {joints} joints "
                         f"({sizes[0]}/{sizes[1]})")
    return {"format": FORMAT, "format_version": FORMAT_VERSION, "preset": preset,
            "network": network_config(cfg),
            "features": {"layout": FEATURE_LAYOUT, "layout_version": FEATURE_LAYOUT_VERSION,
                         "velocity_mode": mode, "output_mode": output, "context": context, "joints": joints,
                         "input_size": cfg.d_in, "output_size": cfg.d_out, "min_std": min_std},
            "skeleton": skeleton, "normalisation": stats_config(stats), "training": training,
            **({} if reference_poses is None else {"retarget": retarget_config(reference_poses)})}


def retarget_config(poses):
    """Poses of the training motion (rows of static features) the core's retargeting measures
    the model's skeleton on; float32 digits are all they hold."""
    rows = np.asarray(poses, dtype=np.float64)
    return {"reference_poses": [[float(f"{v:.7g}") for v in row] for row in rows],
            "source": f"{len(rows)} frames of the training windows, evenly spaced"}


def save_model(path, model, config):
    tensors = OrderedDict((k, v.detach().cpu().float().contiguous())
                          for k, v in model.state_dict().items())
    safetensors_io.save(path, tensors, {"config": json.dumps(config)})


def config_from_json(config):
    n = config["network"]
    return SilkConfig(n_layer=n["n_layer"], n_head=n["n_head"], d_model=n["d_model"],
                      d_ff=n["d_ff"], d_in=n["d_in"], d_out=n["d_out"], ln_eps=n["layer_norm_eps"])


def load_model(path):
    """-> (SilkTransformer in eval mode, config dict). Refuses a file that does not fit."""
    tensors, metadata = safetensors_io.load(path)
    if "config" not in metadata:
        raise ValueError(f"{path}: no 'config' in the safetensors metadata: not a SILK model file")
    config = json.loads(metadata["config"])
    if config.get("format") != FORMAT or config.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: format {config.get('format')!r} version "
                         f"{config.get('format_version')!r}, expected {FORMAT!r} {FORMAT_VERSION}")
    model = SilkTransformer(config_from_json(config))
    expected = model.state_dict()
    if set(tensors) != set(expected):
        missing, extra = sorted(set(expected) - set(tensors)), sorted(set(tensors) - set(expected))
        raise ValueError(f"{path}: tensors do not match the network: missing {missing}, extra {extra}")
    for k, v in tensors.items():
        if tuple(v.shape) != tuple(expected[k].shape):
            raise ValueError(f"{path}: {k} has shape {tuple(v.shape)}, expected {tuple(expected[k].shape)}")
    model.load_state_dict({k: torch.from_numpy(v) for k, v in tensors.items()})
    return model.eval(), config


def export_onnx(model, path, sequence=41):
    """ONNX opset 14: "tokens" (batch, seq, d_in) -> "output" (batch, seq, d_out)."""
    model = model.eval()
    example = torch.zeros(1, sequence, model.cfg.d_in)
    with torch.no_grad():
        torch.onnx.export(model, (example,), path, opset_version=14, input_names=["tokens"],
                          output_names=["output"], do_constant_folding=True,
                          dynamic_axes={"tokens": {0: "batch", 1: "seq"},
                                        "output": {0: "batch", 1: "seq"}})


def check_onnx(path):
    """onnx.checker, then shape inference: -> (input dims, output dims) as str/int lists."""
    import onnx
    proto = onnx.load(path)
    onnx.checker.check_model(proto, full_check=True)
    inferred = onnx.shape_inference.infer_shapes(proto)
    dims = lambda v: [d.dim_param or d.dim_value for d in v.type.tensor_type.shape.dim]
    (inp,), (out,) = inferred.graph.input, inferred.graph.output
    if inp.name != "tokens" or out.name != "output":
        raise ValueError(f"{path}: graph is {inp.name} -> {out.name}, expected tokens -> output")
    return dims(inp), dims(out)


# ---- the C++ engine's parity fixture ---------------------------------------------------------

FIXTURE_SEED = 1234
FIXTURE_LENGTHS = (5, 15, 30, 45)  # 16, 26, 41, 56 tokens


def _short(x):
    """Six significant digits: plenty for the parity test's 1e-4, and half the size."""
    return float(f"{float(x):.6g}")


def _compact_json(value):
    """JSON with arrays' numbers at six significant digits ("0" for zero): a third smaller."""
    if isinstance(value, np.ndarray):
        if value.ndim == 1:
            return "[" + ",".join(f"{float(v):.6g}" for v in value) + "]"
        return "[" + ",".join(_compact_json(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ",".join(json.dumps(k) + ":" + _compact_json(v) for k, v in value.items()) + "}"
    if isinstance(value, list):
        return "[" + ",".join(_compact_json(v) for v in value) + "]"
    return json.dumps(value)


def write_fixture(out_dir, core, data_dir, preset_cfg=None):
    """tiny.safetensors + tiny.onnx + tiny_io.json in out_dir.

    The tiny network, random init with a fixed seed, and the real statistics and skeleton of
    the bundled Bandai Namco samples (data_dir: their train files give the statistics, the
    first test-takes window the inputs, at L = 5, 15, 30, 45). The inputs are rounded to six
    significant digits and the outputs are PyTorch's for exactly those rounded inputs.
    """
    from model import PRESETS
    files = sorted(os.path.join(data_dir, f) for f in os.listdir(data_dir) if f.endswith(".bvh"))
    train = [f for f in files if core.bandai_split(os.path.basename(f)) == "train"]
    test = [f for f in files if core.bandai_split(os.path.basename(f)) == "test-takes"]
    if not train or not test:
        raise ValueError(f"{data_dir}: the fixture needs Bandai Namco train and test-takes files")
    mode = "causal"
    ts = core.TrainingSet(train)
    stats = ts.feature_stats(mode)
    torch.manual_seed(FIXTURE_SEED)
    cfg = (preset_cfg or PRESETS["tiny"]).with_joints(ts.joints)
    model = SilkTransformer(cfg).eval()
    skeleton = skeleton_config(ts.profile, ts.names, ts.parents, ts.offsets)
    training = {"dataset": "none: random init (torch.manual_seed(%d)), a parity fixture" % FIXTURE_SEED,
                "statistics": "Bandai Namco samples (samples/bandai, train files), %d windows" % len(ts),
                "steps": 0}
    config = model_config(cfg, "tiny", mode, skeleton, stats.to_dict(), training)
    os.makedirs(out_dir, exist_ok=True)
    save_model(os.path.join(out_dir, "tiny.safetensors"), model, config)
    export_onnx(model, os.path.join(out_dir, "tiny.onnx"))
    bench = core.Benchmark(train, test)
    cases = []
    for L in FIXTURE_LENGTHS:
        x = bench.model_inputs(L, mode, stats)[:1]
        x = np.array([[[_short(v) for v in row] for row in x[0]]], dtype=np.float32)
        with torch.no_grad():
            y = model(torch.from_numpy(x)).numpy()
        cases.append({"missing": L, "tokens": int(x.shape[1]), "input": x[0], "output": y[0]})
    io = {"about": "Inputs and PyTorch outputs of tiny.safetensors / tiny.onnx (batch 1, one window "
                   "of the bundled test-takes sample at each L). Written by `models/train/silk_train.py "
                   "fixture`. Numbers have six significant digits; an engine should match the outputs "
                   "to 1e-4.",
          "model": "tiny.safetensors", "onnx": "tiny.onnx", "tolerance": 1e-4,
          "d_in": cfg.d_in, "d_out": cfg.d_out, "cases": cases}
    with open(os.path.join(out_dir, "tiny_io.json"), "w") as f:
        f.write(_compact_json(io) + "\n")
    return model, config, io
