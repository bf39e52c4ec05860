"""Tests of the trainer and exporters in models/train/ (the network, training, resume, several
processes, the model file, ONNX, the C++ engine's fixture, eval).

Run with `/usr/bin/python3 -m pytest -p no:cacheprovider tests/python`. Features come from the
silk_core extension: $SILK_PYTHON_BUILD, else build/release/python. Training runs use the
bundled Bandai Namco samples (samples/bandai: four train clips, 106 windows).
"""
import csv
import dataclasses
import json
import os
import shutil
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

ROOT = Path(__file__).resolve().parents[2]
TRAIN_DIR = ROOT / "models" / "train"
BUILD = Path(os.environ.get("SILK_PYTHON_BUILD", ROOT / "build" / "release" / "python")).resolve()
SAMPLES = ROOT / "samples" / "bandai"
FIXTURES = ROOT / "models" / "fixtures"
# The shared motion capture: $SILK_SHARED_DATA, else ../shared/data beside the checkout.
SHARED = Path(os.environ.get("SILK_SHARED_DATA") or ROOT.parent / "shared" / "data").resolve()
TRAINER = TRAIN_DIR / "silk_train.py"
PYTHON = "/usr/bin/python3"
sys.path.insert(0, str(TRAIN_DIR))
sys.path.insert(0, str(BUILD))

import export  # noqa: E402
import safetensors_io  # noqa: E402
import silk_train  # noqa: E402
from model import PRESETS, SilkTransformer, parameter_count  # noqa: E402

ENV = dict(os.environ, SILK_PYTHON_BUILD=str(BUILD), OMP_NUM_THREADS="1")
TINY = ["--preset", "tiny", "--batch", "16", "--log-every", "5", "--threads", "1"]


def network(preset, joints=22):
    """A preset's network for a skeleton of `joints` joints (22: the bundled clips')."""
    return PRESETS[preset].with_joints(joints)


def core():
    try:
        import silk_core
    except ImportError as e:
        pytest.fail(f"the silk_core extension is not built in {BUILD} ({e})")
    return silk_core


def run(*args, cwd=ROOT, timeout=120):
    r = subprocess.run([PYTHON, *map(str, args)], cwd=cwd, env=ENV, capture_output=True, text=True,
                       timeout=timeout)
    assert r.returncode == 0, f"{args} failed:\n{r.stdout}\n{r.stderr}"
    return r


def train(out, *extra, data=SAMPLES):
    return run(TRAINER, "train", "--data", data, "--out", out, *TINY, *extra)


def torchrun(out, *extra, data=SAMPLES):
    # --redirects/--tee: Debian's torch 1.13 launcher fails on Python 3.11 with their default "0"
    # (IntFlag no longer iterates its zero member); 2 = stderr, teed to the console.
    with socket.socket() as s:  # a free port for the static rendezvous (lighter than --standalone)
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return run("-m", "torch.distributed.run", "--nnodes", "1", "--master_addr", "127.0.0.1",
               "--master_port", port, "--nproc_per_node", "2",
               "--redirects", "2", "--tee", "2", TRAINER, "train", "--data", data, "--out", out,
               *TINY, *extra, timeout=180)


def losses(run_dir):
    with open(Path(run_dir) / "train_log.csv") as f:
        return [(int(r["step"]), float(r["loss"])) for r in csv.DictReader(f)]


def assert_same_state(a, b):
    a, b = torch.load(a, map_location="cpu", weights_only=False), torch.load(b, map_location="cpu", weights_only=False)
    assert a["step"] == b["step"]
    for k in a["model"]:
        assert torch.equal(a["model"][k], b["model"][k]), k
    sa, sb = a["optimizer"]["state"], b["optimizer"]["state"]
    for i in sa:
        for k in sa[i]:
            assert torch.equal(torch.as_tensor(sa[i][k]), torch.as_tensor(sb[i][k])), (i, k)
    assert a["scheduler"] == b["scheduler"]


@pytest.fixture(scope="module")
def data_with_validation(tmp_path_factory):
    """The four train samples plus one copy named as a validation take (dataset-2, ID 005)."""
    d = tmp_path_factory.mktemp("bandai")
    for f in SAMPLES.glob("*.bvh"):
        if core().bandai_split(f.name) == "train":
            shutil.copy(f, d / f.name)
    shutil.copy(SAMPLES / "dataset-2_walk_normal_002.bvh", d / "dataset-2_walk_normal_005.bvh")
    return d


# ---- the network ------------------------------------------------------------------------------

@pytest.mark.parametrize("preset", ["tiny", "small", "medium"])
def test_preset_shapes_and_parameter_count(preset):
    cfg = network(preset)
    model = SilkTransformer(cfg)
    assert sum(p.numel() for p in model.parameters()) == parameter_count(cfg)
    for T in (16, 41, 56):  # 56 tokens (L = 45) is longer than any training sequence
        assert model(torch.zeros(2, T, cfg.d_in)).shape == (2, T, cfg.d_out)


def test_paper_preset_size():
    cfg = network("paper")
    assert (cfg.n_layer, cfg.n_head, cfg.d_model, cfg.d_ff, cfg.d_head) == (6, 8, 1024, 4096, 128)
    assert (cfg.d_in, cfg.d_out) == (404, 202)
    assert 75.5e6 < parameter_count(cfg) < 76.5e6  # the paper's sizes (§4.2) with every bias: about 76 M
    # The analytic count is the module's (checked on a two-layer slice of the same widths).
    two = dataclasses.replace(cfg, n_layer=2)
    assert sum(p.numel() for p in SilkTransformer(two).parameters()) == parameter_count(two)


def test_relative_encoding_is_one_function_shared_by_every_layer():
    torch.manual_seed(0)
    model = SilkTransformer(network("tiny")).eval()
    rels = [m for m in model.modules() if type(m).__name__ == "RelativePosition"]
    assert len(rels) == 1
    calls, seen = [], []
    rels[0].register_forward_hook(lambda m, i, o: calls.append(o))
    for block in model.blocks:
        block.attn.register_forward_hook(lambda m, i, o: seen.append(i[1]))
    with torch.no_grad():
        model(torch.randn(1, 20, network("tiny").d_in))
    assert len(calls) == 1 and len(seen) == network("tiny").n_layer
    assert all(r is calls[0] for r in seen)  # one tensor, every layer (and every head inside it)
    R = calls[0]
    assert R.shape == (20, 20, network("tiny").d_head)
    for i, j in [(0, 0), (3, 7), (7, 3), (0, 18), (18, 0)]:  # R[i, j] depends on j - i alone
        assert torch.equal(R[i, j], R[i + 1, j + 1])
        with torch.no_grad():
            r = rels[0].fc2(rels[0].act(rels[0].fc1(torch.tensor([[float(j - i)]]))))[0]
        assert torch.allclose(R[i, j], r, atol=1e-6)


def test_no_mask_every_token_sees_every_token():
    torch.manual_seed(0)
    cfg = network("tiny")
    model = SilkTransformer(cfg).eval()
    x = torch.randn(1, 26, cfg.d_in)
    x[:, 10:25] = 0  # missing frames are zeros
    with torch.no_grad():
        base = model(x)
        for k in (0, 9, 12, 25):
            y = x.clone()
            y[0, k] += 1.0
            changed = (model(y) - base).abs().amax(dim=-1)[0]
            assert bool((changed > 0).all()), f"perturbing token {k} left some outputs unchanged"


def test_batch_plan_is_a_function_of_seed_and_step():
    n, batch = 1000, 64
    per_epoch = n // batch
    seen = np.concatenate([silk_train.batch_plan(3, s, n, batch)[0] for s in range(per_epoch)])
    assert len(np.unique(seen)) == per_epoch * batch  # an epoch visits windows without repeats
    Ls = [silk_train.batch_plan(3, s, n, batch)[1] for s in range(400)]
    assert min(Ls) == 5 and max(Ls) == 30
    a, b = silk_train.batch_plan(3, 123, n, batch), silk_train.batch_plan(3, 123, n, batch)
    assert np.array_equal(a[0], b[0]) and a[1] == b[1]
    assert not np.array_equal(a[0], silk_train.batch_plan(4, 123, n, batch)[0])


def test_long_gaps_draw_a_share_of_the_batches_beyond_30():
    n, batch, steps = 1000, 64, 2000
    plain = [silk_train.batch_plan(3, s, n, batch)[1] for s in range(steps)]
    assert [silk_train.batch_plan(3, s, n, batch, 0.0)[1] for s in range(steps)] == plain  # old runs unchanged
    Ls = np.array([silk_train.batch_plan(3, s, n, batch, 0.25)[1] for s in range(steps)])
    long = Ls > 30
    assert 0.2 < long.mean() < 0.3 and Ls[long].min() == 31 and Ls.max() == 45 and Ls.min() == 5
    assert np.array_equal(Ls[~long], np.array(plain)[~long])  # the other batches keep their L
    assert silk_train.window_frames(0.0) == 42 and silk_train.window_frames(0.25) == 57


def test_epoch_pool_repeats_the_dataset1_windows():
    names = ["dataset-1_bow_active_001.bvh", "dataset-2_walk_normal_002.bvh", "dataset-1_kick_sad_001.bvh"]
    window_file = [0, 0, 1, 1, 1, 2]
    assert list(silk_train.epoch_pool(names, window_file, 1)) == list(range(6))
    pool = silk_train.epoch_pool(names, window_file, 3)
    assert sorted(np.bincount(pool)) == [1, 1, 1, 3, 3, 3]
    assert all(np.bincount(pool)[[0, 1, 5]] == 3)
    seen = np.concatenate([silk_train.batch_plan(0, s, pool, 4)[0] for s in range(len(pool) // 4)])
    assert set(seen) <= set(range(6)) and len(seen) == 12  # batches draw from the pool


def test_noam_schedule():
    f = silk_train.noam(100)
    assert f(0) == pytest.approx(100 ** -1.5)            # first step: base · W^-1.5, not 0
    assert f(99) == pytest.approx(100 ** -0.5)           # the peak at s = W
    assert f(399) == pytest.approx(400 ** -0.5)          # then s^-0.5


def test_validation_files_are_train_files_and_never_test_files():
    sc = core()
    files = [f"dataset-2_walk_normal_{i:03d}.bvh" for i in range(1, 60)] + \
            [f"dataset-1_bow_{s}_001.bvh" for s in ("active", "angry", "childish", "happy")]
    train, val = silk_train.split_files(sc, files)
    assert val == [f"dataset-2_walk_normal_{i:03d}.bvh" for i in (5, 15, 25, 35, 45, 55)]
    assert not set(train) & set(val)
    for f in train + val:
        assert sc.bandai_split(f) == "train"
    assert "dataset-1_bow_angry_001.bvh" not in train and "dataset-2_walk_normal_011.bvh" not in train


def test_held_out_styles_leave_training_whole():
    files = [f"dataset-1_bow_{s}_00{i}.bvh" for s in ("old", "proud", "happy") for i in (1, 2)] + \
            ["dataset-2_walk_normal_001.bvh", "dataset-1_walk-back_old_003.bvh"]
    train, held = silk_train.hold_out_styles(files, ["old", "proud"])
    assert held == ["dataset-1_bow_old_001.bvh", "dataset-1_bow_old_002.bvh", "dataset-1_bow_proud_001.bvh",
                    "dataset-1_bow_proud_002.bvh", "dataset-1_walk-back_old_003.bvh"]
    assert train == ["dataset-1_bow_happy_001.bvh", "dataset-1_bow_happy_002.bvh", "dataset-2_walk_normal_001.bvh"]
    assert silk_train.style_of("dataset-2_walk_normal_001.bvh") is None


@pytest.mark.parametrize("output", ["absolute", "interpolation-residual"])
def test_rotation_degeneracy_is_zero_on_captured_rotations_only(output):
    sc = core()
    data = sc.TrainingSet([str(SAMPLES / "dataset-2_walk_normal_001.bvh")], window=42, offset=5)
    stats = data.feature_stats("causal")
    std, mean = (torch.tensor(np.asarray(stats.to_dict()[k]), dtype=torch.float32) for k in ("output_std", "output_mean"))
    crops, L = data.statics[:8], 20
    degeneracy = lambda out: silk_train.rotation_degeneracy(torch.from_numpy(out), torch.from_numpy(crops), L,
                                                            data.joints, output, std, mean).item()
    truth = sc.model_targets(crops, L, stats, output=output)
    assert degeneracy(truth) < 1e-3
    # Halfway from the truth to zero: absolute outputs fall to the mean pose's short columns,
    # residual outputs to halfway between the truth and the blend. Both leave unit length.
    assert degeneracy(0.5 * truth) > 2e-3
    assert degeneracy(np.zeros_like(truth)) > (0.05 if output == "absolute" else 1e-3)


# ---- training ---------------------------------------------------------------------------------

def test_loss_falls_on_real_windows(tmp_path):
    train(tmp_path, "--steps", "30", "--warmup", "10")
    log = losses(tmp_path)
    assert [s for s, _ in log] == [5, 10, 15, 20, 25, 30]
    first, last = log[0][1], np.mean([l for _, l in log[-2:]])
    assert last < 0.85 * first, log
    assert (tmp_path / "model.safetensors").exists()


def test_resume_is_bit_for_bit(tmp_path):
    a, b = tmp_path / "straight", tmp_path / "resumed"
    train(a, "--steps", "16", "--checkpoint-every", "8")
    train(b, "--steps", "8", "--checkpoint-every", "8", "--snapshot-every", "4")
    train(b, "--steps", "16", "--checkpoint-every", "8", "--resume")
    assert_same_state(a / "last.pt", b / "last.pt")
    assert sorted(p.name for p in b.glob("step-*.pt")) == ["step-12.pt", "step-16.pt", "step-4.pt", "step-8.pt"]
    steps = [s for s, _ in losses(b)]
    assert steps == sorted(set(steps)) and steps[-1] == 16  # the log goes on, no duplicate rows
    assert losses(a)[-1] == losses(b)[-1]
    # Resumed with neither --preset nor --steps, a run keeps its own preset and total: it is
    # finished, so nothing trains (the command line's default preset would run on to its 40,000).
    r = run(TRAINER, "train", "--data", SAMPLES, "--out", b, "--batch", "16", "--threads", "1", "--resume", timeout=60)
    assert "step 17" not in r.stdout + r.stderr and losses(b)[-1] == losses(a)[-1]
    assert torch.load(b / "last.pt", map_location="cpu", weights_only=False)["step"] == 16


def test_two_processes_train_validate_and_resume(tmp_path, data_with_validation):
    a, b = tmp_path / "straight", tmp_path / "resumed"
    common = ["--val-every", "10", "--checkpoint-every", "10", "--warmup", "10"]
    r = torchrun(a, "--steps", "20", *common, data=data_with_validation)
    assert "2 process(es)" in r.stdout + r.stderr
    log = losses(a)
    assert log[-1][1] < 0.9 * log[0][1], log
    with open(a / "val_log.csv") as f:
        val = list(csv.DictReader(f))
    assert [int(r["step"]) for r in val] == [10, 20]
    assert all(float(r["L2P@30"]) > 0 for r in val)
    best = torch.load(a / "best.pt", map_location="cpu", weights_only=False)["best"]
    assert set(best["scores"]) == {"5", "15", "30", "45"}
    torchrun(b, "--steps", "10", *common, data=data_with_validation)
    torchrun(b, "--steps", "20", *common, "--resume", data=data_with_validation)
    assert_same_state(a / "last.pt", b / "last.pt")
    model, config = export.load_model(a / "model.safetensors")
    assert config["training"]["steps"] == best["step"]
    assert config["training"]["validation"]["step"] == best["step"]


def test_init_starts_a_new_stage_that_continues_the_schedule(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    for f in SAMPLES.glob("*.bvh"):
        if core().bandai_split(f.name) == "train":
            shutil.copy(f, data / f.name)
    shutil.copy(SAMPLES / "dataset-2_run_normal_002.bvh", data / "dataset-1_run_happy_001.bvh")
    straight, first, stage = tmp_path / "straight", tmp_path / "first", tmp_path / "stage"
    train(straight, "--steps", "16", "--checkpoint-every", "8", data=data)
    train(first, "--steps", "8", "--checkpoint-every", "8", data=data)
    before = (first / "last.pt").read_bytes()
    # Same data plan: the stage is the straight run's second half, bit for bit.
    train(stage, "--steps", "16", "--checkpoint-every", "8", "--init", first / "last.pt", data=data)
    assert_same_state(straight / "last.pt", stage / "last.pt")
    assert (first / "last.pt").read_bytes() == before  # the first stage is never touched
    assert [s for s, _ in losses(stage)] == [10, 15, 16]
    # Another plan: dataset 1 drawn 4 times per epoch, recorded in the checkpoint and model file.
    styled = tmp_path / "styled"
    r = train(styled, "--steps", "16", "--checkpoint-every", "8", "--init", first / "last.pt",
              "--dataset1-repeat", "4", data=data)
    assert "(dataset 1 ×4)" in r.stderr
    ckpt = torch.load(styled / "last.pt", map_location="cpu", weights_only=False)
    assert ckpt["step"] == 16 and ckpt["args"]["dataset1_repeat"] == 4
    assert ckpt["args"]["stages"] == [{"from": "last.pt", "step": 8, "dataset1_repeat": 4, "output": "absolute",
                                       "long_gaps": 0.0}]
    plain = torch.load(stage / "last.pt", map_location="cpu", weights_only=False)
    assert not torch.equal(ckpt["model"]["head.weight"], plain["model"]["head.weight"])  # other batches
    _, config = export.load_model(styled / "model.safetensors")
    assert config["training"]["stages"][0]["step"] == 8 and config["training"]["dataset1_repeat"] == 4
    # A resumed stage keeps its plan; a folder that holds a run is not started over.
    train(styled, "--steps", "20", "--resume", data=data)
    assert torch.load(styled / "last.pt", weights_only=False)["args"]["dataset1_repeat"] == 4
    r = subprocess.run([PYTHON, TRAINER, "train", "--data", data, "--out", styled, *TINY, "--steps", "30",
                        "--init", first / "last.pt"], env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "already holds a run" in r.stderr


def test_a_stage_starts_from_a_model_file(tmp_path):
    first, stage = tmp_path / "first", tmp_path / "stage"
    train(first, "--steps", "8", "--warmup", "4")
    shipped = first / "model.safetensors"
    r = train(stage, "--steps", "14", "--init", shipped, "--long-gaps", "0.5", "--log-every", "1")
    assert "windows of 57 frames" in r.stderr
    ckpt = torch.load(stage / "last.pt", map_location="cpu", weights_only=False)
    _, config = export.load_model(shipped)
    assert ckpt["step"] == 14 and ckpt["args"]["fresh_from"] == 8
    assert ckpt["args"]["stages"] == [{"from": "model.safetensors", "step": 8, "dataset1_repeat": 1,
                                       "output": "absolute", "long_gaps": 0.5}]
    for k, v in config["normalisation"].items():  # the network keeps the file's normalisation
        assert np.array_equal(np.asarray(ckpt["stats"][k]), np.asarray(v)), k
    # The fresh optimiser ramps up: its first step runs at 1/FRESH_WARMUP of the schedule's rate.
    with open(stage / "train_log.csv") as f:
        lr = [float(row["lr"]) for row in csv.DictReader(f)]
    noam = silk_train.noam(4)
    assert lr[0] == pytest.approx(noam(9) * 2 / silk_train.FRESH_WARMUP * config["training"]["schedule"]["base_lr"],
                                  rel=1e-4)
    assert all(a < b for a, b in zip(lr, lr[1:]))
    _, staged = export.load_model(stage / "model.safetensors")
    assert staged["training"]["long_transition"] == {"share": 0.5, "range": [31, 45]}
    r = subprocess.run([PYTHON, TRAINER, "train", "--data", SAMPLES, "--out", stage, *TINY, "--steps", "20",
                        "--resume", shipped], env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "is a model file" in r.stderr


def test_model_files_hold_reference_poses_of_the_training_motion(tmp_path):
    train(tmp_path / "run", "--steps", "4")
    model, config = export.load_model(tmp_path / "run" / "model.safetensors")
    poses = np.asarray(config["retarget"]["reference_poses"])
    joints = len(config["skeleton"]["joints"])
    assert poses.shape == (silk_train.REFERENCE_POSES, core().static_size(joints))
    assert np.all(np.isfinite(poses)) and np.unique(poses, axis=0).shape[0] > 1  # real, varied frames
    # A file without them (written before them) gets the same poses from its training files.
    del config["retarget"]
    export.save_model(tmp_path / "old.safetensors", model, config)
    run(TRAINER, "export", tmp_path / "old.safetensors", "--out", tmp_path / "new.safetensors", "--data", SAMPLES)
    _, renewed = export.load_model(tmp_path / "new.safetensors")
    assert np.allclose(np.asarray(renewed["retarget"]["reference_poses"]), poses, rtol=1e-6, atol=1e-6)
    r = subprocess.run([PYTHON, TRAINER, "export", tmp_path / "old.safetensors", "--out", tmp_path / "old.safetensors",
                        "--data", SAMPLES], env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "another path than the source" in r.stderr  # never over the given file


def test_arm_turns_are_recorded_and_leave_the_reference_poses_as_captured(tmp_path):
    plain, turned = tmp_path / "plain", tmp_path / "turned"
    train(plain, "--steps", "4")
    train(turned, "--steps", "4", "--arm-turns", "40")
    _, a = export.load_model(plain / "model.safetensors")
    _, b = export.load_model(turned / "model.safetensors")
    assert b["training"]["arm_turns_degrees"] == 40 and "arm_turns_degrees" not in a["training"]
    assert b["training"]["windows"] == 2 * a["training"]["windows"]
    # The retargeting measures the model's skeleton on the takes as captured.
    np.testing.assert_array_equal(np.asarray(a["retarget"]["reference_poses"]),
                                  np.asarray(b["retarget"]["reference_poses"]))
    train(turned, "--steps", "6", "--resume")
    assert torch.load(turned / "last.pt", weights_only=False)["args"]["arm_turns"] == 40


def test_average_is_the_mean_of_the_networks(tmp_path):
    a, other = tmp_path / "a", tmp_path / "other"
    train(a, "--steps", "16", "--snapshot-every", "8")
    assert sorted(p.name for p in a.glob("step-*.pt")) == ["step-16.pt", "step-8.pt"]
    run(TRAINER, "average", a / "step-8.pt", a / "step-16.pt", "--out", tmp_path / "mean.pt")
    mean = torch.load(tmp_path / "mean.pt", map_location="cpu", weights_only=False)
    ca, cb = (torch.load(a / p, map_location="cpu", weights_only=False) for p in ("step-8.pt", "step-16.pt"))
    assert_same_state(a / "step-16.pt", a / "last.pt")
    for k, v in mean["model"].items():
        assert torch.allclose(v, (ca["model"][k] + cb["model"][k]) / 2, atol=1e-7), k
    assert not torch.equal(ca["model"]["head.weight"], cb["model"]["head.weight"])
    assert mean["step"] == 16 and mean["args"]["averaged"] == [8, 16]
    run(TRAINER, "export", tmp_path / "mean.pt", "--out", tmp_path / "mean.safetensors")
    _, config = export.load_model(tmp_path / "mean.safetensors")
    assert config["training"]["averaged"] == [8, 16]
    # Another normalisation (other training files) is another model: refused.
    data = tmp_path / "data"
    data.mkdir()
    for f in [f for f in sorted(SAMPLES.glob("*.bvh")) if core().bandai_split(f.name) == "train"][1:]:
        shutil.copy(f, data / f.name)  # one training file fewer: other statistics
    train(other, "--steps", "8", data=data)
    r = subprocess.run([PYTHON, TRAINER, "average", a / "step-8.pt", other / "last.pt", "--out", tmp_path / "x.pt"],
                       env=ENV, capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "cannot average" in r.stderr and not (tmp_path / "x.pt").exists()


# ---- model file, ONNX, fixture ----------------------------------------------------------------

def test_safetensors_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    tensors = {"a": rng.standard_normal((3, 4)).astype(np.float32), "b": np.arange(5, dtype=np.int64),
               "c": rng.standard_normal(7), "scalar": np.array(2.5, dtype=np.float32),
               "empty": np.zeros((0, 3), np.float32)}
    meta = {"config": json.dumps({"x": [1, 2]}), "note": "ü"}
    safetensors_io.save(tmp_path / "t.safetensors", tensors, meta)
    blob = (tmp_path / "t.safetensors").read_bytes()
    n = int.from_bytes(blob[:8], "little")
    assert n % 8 == 0 and json.loads(blob[8:8 + n])["__metadata__"] == meta
    back, meta_back = safetensors_io.load(tmp_path / "t.safetensors")
    assert meta_back == meta and list(back) == list(tensors)
    for k in tensors:
        assert back[k].dtype == tensors[k].dtype and np.array_equal(back[k], tensors[k])
    (tmp_path / "cut.safetensors").write_bytes(blob[:-4])
    with pytest.raises(ValueError):
        safetensors_io.load(tmp_path / "cut.safetensors")


def tiny_model_file(path):
    torch.manual_seed(5)
    cfg = network("tiny")
    model = SilkTransformer(cfg).eval()
    names = [f"j{i}" for i in range(22)]
    skeleton = {"profile": "bandai-namco", "hip": 1, "forward": [0.0, 0.0, 1.0], "joints": names,
                "parents": [-1] + list(range(21)), "offsets": [[0.0, 1.0, 0.0]] * 22}
    stats = {"input_mean": np.zeros(404), "input_std": np.ones(404),
             "output_mean": np.zeros(202), "output_std": np.ones(202)}
    export.save_model(path, model, export.model_config(cfg, "tiny", "causal", skeleton, stats, {"steps": 0}))
    return model


def test_model_file_loads_back_to_identical_outputs(tmp_path):
    model = tiny_model_file(tmp_path / "m.safetensors")
    back, config = export.load_model(tmp_path / "m.safetensors")
    assert config["format"] == "silk-model" and config["format_version"] == 1
    assert config["features"] == {"layout": "silk-root-space", "layout_version": 1, "velocity_mode": "causal",
                                  "output_mode": "absolute", "context": 10, "joints": 22, "input_size": 404, "output_size": 202,
                                  "min_std": 1e-3}
    assert config["network"]["parameters"] == parameter_count(network("tiny"))
    tensors, meta = safetensors_io.load(tmp_path / "m.safetensors")
    assert list(meta) == ["config"] and all(v.dtype == np.float32 for v in tensors.values())
    x = torch.randn(3, 41, 404)
    with torch.no_grad():
        assert torch.equal(model(x), back(x))
    # A file whose tensors do not fit its config is refused.
    tensors["head.bias"] = tensors["head.bias"][:-1]
    safetensors_io.save(tmp_path / "bad.safetensors", tensors, meta)
    with pytest.raises(ValueError, match="head.bias"):
        export.load_model(tmp_path / "bad.safetensors")


def run_onnx(proto, feeds):
    """A reference evaluator for the few ONNX ops the exported graph uses (numpy, float32)."""
    from onnx import helper, mapping, numpy_helper
    v = {i.name: numpy_helper.to_array(i) for i in proto.graph.initializer}
    v.update(feeds)
    for n in proto.graph.node:
        a = {x.name: helper.get_attribute_value(x) for x in n.attribute}
        i = [v[k] if k else None for k in n.input]
        op = n.op_type
        if op == "Constant":
            r = numpy_helper.to_array(a["value"])
        elif op == "Identity":
            r = i[0]
        elif op == "Shape":
            r = np.array(i[0].shape, dtype=np.int64)
        elif op == "Gather":
            r = np.take(i[0], i[1], axis=a.get("axis", 0))
        elif op == "Cast":
            r = i[0].astype(mapping.TENSOR_TYPE_TO_NP_TYPE[a["to"]])
        elif op == "Range":
            r = np.arange(i[0], i[1], i[2]).astype(i[0].dtype)
        elif op == "Unsqueeze":
            r = np.expand_dims(i[0], tuple(int(x) for x in i[1]))
        elif op == "Concat":
            r = np.concatenate(i, axis=a["axis"])
        elif op == "Reshape":
            shape = [d if d != 0 else i[0].shape[k] for k, d in enumerate(i[1])]
            r = i[0].reshape(shape)
        elif op == "Transpose":
            r = np.transpose(i[0], a["perm"])
        elif op == "Gemm":
            assert a.get("transB") == 1 and not a.get("transA")
            r = a.get("alpha", 1.0) * i[0] @ i[1].T + a.get("beta", 1.0) * i[2]
        elif op == "Einsum":
            r = np.einsum(a["equation"].decode(), *i)
        elif op == "ReduceMean":
            r = i[0].mean(axis=tuple(a["axes"]), keepdims=bool(a.get("keepdims", 1)))
        elif op == "Softmax":
            e = np.exp(i[0] - i[0].max(axis=a["axis"], keepdims=True))
            r = e / e.sum(axis=a["axis"], keepdims=True)
        elif op == "PRelu":
            r = np.where(i[0] < 0, i[0] * i[1], i[0])
        else:
            r = {"Add": np.add, "Sub": np.subtract, "Mul": np.multiply, "Div": np.divide,
                 "Pow": np.power, "MatMul": np.matmul, "Sqrt": np.sqrt,
                 "Relu": lambda x: np.maximum(x, 0)}[op](*i)
        v[n.output[0]] = np.asarray(r, dtype=r.dtype if op in ("Shape", "Cast", "Range") else None)
    return v[proto.graph.output[0].name]


def test_onnx_export_is_valid_with_a_dynamic_length(tmp_path):
    onnx = pytest.importorskip("onnx")
    torch.manual_seed(2)
    model = SilkTransformer(network("tiny")).eval()
    export.export_onnx(model, tmp_path / "m.onnx", sequence=41)
    assert export.check_onnx(tmp_path / "m.onnx") == (["batch", "seq", 404], ["batch", "seq", 202])
    proto = onnx.load(tmp_path / "m.onnx")
    assert proto.opset_import[0].version == 14
    for T in (16, 56):  # exported at 41 tokens, run at others
        x = np.random.default_rng(T).standard_normal((2, T, 404)).astype(np.float32)
        with torch.no_grad():
            want = model(torch.from_numpy(x)).numpy()
        got = run_onnx(proto, {"tokens": x})
        assert got.shape == (2, T, 202)
        assert np.abs(got - want).max() < 1e-4


def have_onnx():
    """python3-onnx checks the ONNX files; without it (not a build dependency) only that is skipped."""
    try:
        import onnx  # noqa: F401
        return True
    except ImportError:
        return False


def test_export_cli_checkpoint_to_model_file_and_onnx(tmp_path):
    train(tmp_path, "--steps", "5")
    run(TRAINER, "export", tmp_path / "last.pt", "--out", tmp_path / "e.safetensors", "--onnx", tmp_path / "e.onnx")
    model, config = export.load_model(tmp_path / "e.safetensors")
    ckpt = torch.load(tmp_path / "last.pt", map_location="cpu", weights_only=False)
    for k, w in model.state_dict().items():
        assert torch.equal(w, ckpt["model"][k])
    assert config["preset"] == "tiny" and config["training"]["steps"] == 5
    assert config["skeleton"]["profile"] == "bandai-namco" and len(config["skeleton"]["joints"]) == 22
    assert config["skeleton"]["joints"][:2] == ["joint_Root", "Hips"] and config["skeleton"]["parents"][1] == 0
    assert np.allclose(config["normalisation"]["input_std"], ckpt["stats"]["input_std"], rtol=0, atol=0)
    assert (tmp_path / "e.onnx").stat().st_size > 0
    if have_onnx():
        assert export.check_onnx(tmp_path / "e.onnx")[0] == ["batch", "seq", 404]


def test_fixture_for_the_engine(tmp_path):
    run(TRAINER, "fixture", "--out", tmp_path)
    written = {p.name: p.stat().st_size for p in tmp_path.iterdir()}
    assert set(written) == {"tiny.safetensors", "tiny.onnx", "tiny_io.json"}
    assert sum(written.values()) < 1024 * 1024
    # The committed fixture: written by this code (same weights), and its outputs are the
    # committed model's on the committed inputs.
    assert FIXTURES.is_dir(), "models/fixtures is missing: run models/train/silk_train.py fixture"
    new, _ = safetensors_io.load(tmp_path / "tiny.safetensors")
    old, _ = safetensors_io.load(FIXTURES / "tiny.safetensors")
    assert list(new) == list(old) and all(np.array_equal(new[k], old[k]) for k in new)
    model, config = export.load_model(FIXTURES / "tiny.safetensors")
    io = json.loads((FIXTURES / "tiny_io.json").read_text())
    assert [c["tokens"] for c in io["cases"]] == [16, 26, 41, 56]
    for c in io["cases"]:
        x = torch.tensor([c["input"]], dtype=torch.float32)
        assert x.shape == (1, c["tokens"], 404) and bool((x[0, 10:c["tokens"] - 1] == 0).all())
        with torch.no_grad():
            y = model(x)[0].numpy()
        want = np.array(c["output"])
        assert bool((np.abs(y - want) <= 1e-5 * (1 + np.abs(want))).all())  # six digits
    if have_onnx():
        assert export.check_onnx(FIXTURES / "tiny.onnx") == (["batch", "seq", 404], ["batch", "seq", 202])


def test_eval_prints_the_benchmark_with_the_model_row(tmp_path):
    r = run(TRAINER, "eval", "--model", FIXTURES / "tiny.safetensors", "--data", SAMPLES, "--split",
            "test-takes", "--json")
    result = json.loads(r.stdout)
    assert set(result["methods"]) == {"zerov", "interp", "silk"}
    assert result["protocol"] == "bandai" and result["windows"] > 0
    for m in result["methods"].values():
        assert set(m) == {"L2P", "L2Q", "NPSS", "FS", "KA", "RS", "POP", "bone_length_error"} and set(m["L2P"]) == {"5", "15", "30", "45"}
    cli = BUILD.parent / "silk"
    if cli.exists():  # the baselines are the CLI's, to the digit
        ref = json.loads(subprocess.run([str(cli), "benchmark", "bandai", "--data", str(SAMPLES), "--json"],
                                        capture_output=True, text=True, check=True).stdout)
        assert ref["methods"]["interp"] == result["methods"]["interp"]
        assert ref["methods"]["zerov"] == result["methods"]["zerov"]
    table = run(TRAINER, "eval", "--model", FIXTURES / "tiny.safetensors", "--data", SAMPLES).stdout
    assert "silk" in table and "interp" in table and "L2P" in table


def test_lafan1_split_trains_on_subjects_1_to_4_and_scores_subject_5(tmp_path):
    names = [f"{theme}{take}_subject{s}.bvh" for theme in ("walk", "run", "jumps") for take in (1, 2, 3) for s in range(1, 6)]
    train_files, val_files = silk_train.split_files(core(), names, "lafan1")
    train_all, test = silk_train.benchmark_split(core(), "lafan1", names)
    assert all("subject5" in f for f in test) and len(test) == 9
    assert not any("subject5" in f for f in train_files + val_files)
    assert sorted(train_files + val_files) == sorted(train_all)
    assert len(val_files) == len(train_all) // 8

    # The real excerpts: a few tiny steps, then eval through silk benchmark lafan1's code.
    lafan = tmp_path / "lafan1"
    lafan.mkdir()
    for f in (SHARED / "lafan1-excerpts").glob("*.bvh"):
        shutil.copy(f, lafan / (f.name.split("__")[0] + ".bvh"))
    assert any(lafan.glob("*.bvh")), f"no LaFAN1 excerpts under {SHARED} (SILK_SHARED_DATA)"
    out = tmp_path / "run"
    train(out, "--dataset", "lafan1", "--steps", "6", "--val-every", "0", data=lafan)
    r = run(TRAINER, "eval", "--model", out / "model.safetensors", "--data", lafan, "--dataset", "lafan1", "--json")
    result = json.loads(r.stdout)
    assert result["protocol"] == "lafan1" and set(result["methods"]) == {"zerov", "interp", "silk"}
    cli = subprocess.run([str(BUILD.parent / "silk"), "benchmark", "lafan1", "--data", str(lafan), "--json"],
                         capture_output=True, text=True, check=True)
    assert json.loads(cli.stdout)["methods"]["interp"] == result["methods"]["interp"]


def test_an_interpolation_residual_stage_trains_exports_and_scores_alike_in_both_engines(tmp_path):
    first, stage = tmp_path / "first", tmp_path / "residual"
    train(first, "--steps", "8", "--checkpoint-every", "8")
    train(stage, "--steps", "24", "--warmup", "10", "--init", first / "last.pt", "--output", "interpolation-residual")
    ckpt = torch.load(stage / "last.pt", map_location="cpu", weights_only=False)
    assert ckpt["args"]["output"] == "interpolation-residual"
    assert ckpt["args"]["stages"][-1]["output"] == "interpolation-residual"
    _, config = export.load_model(stage / "model.safetensors")
    assert config["features"]["output_mode"] == "interpolation-residual"
    train(stage, "--steps", "28", "--resume")  # a resumed stage keeps its output mode
    assert torch.load(stage / "last.pt", weights_only=False)["args"]["output"] == "interpolation-residual"
    test_cli_benchmark_with_the_model_equals_the_python_evaluation(stage / "model.safetensors")


def test_cli_benchmark_with_the_model_equals_the_python_evaluation(model=FIXTURES / "tiny.safetensors"):
    """`silk benchmark bandai --model` (C++ engine) and `silk_train.py eval` (PyTorch) agree."""
    py = json.loads(run(TRAINER, "eval", "--model", model, "--data", SAMPLES, "--json").stdout)
    cli = subprocess.run([str(ROOT / "build" / "release" / "silk"), "benchmark", "bandai", "--data", str(SAMPLES),
                          "--model", str(model), "--json"], capture_output=True, text=True, check=True)
    cpp = json.loads(cli.stdout)
    assert cpp["windows"] == py["windows"]
    assert set(py["methods"]) == {"zerov", "interp", "silk"}
    # The CLI adds mirror averaging and the core's IK settings on top of the network's output.
    assert set(cpp["methods"]) == set(py["methods"]) | {"silk+mirror", "silk+mirror+limbs", "silk+mirror+limbs+feet"}
    for method, metrics in py["methods"].items():
        for metric, by_length in metrics.items():
            for L, value in by_length.items():
                assert abs(cpp["methods"][method][metric][L] - value) <= 1e-4, (method, metric, L)
